#pragma once
// Parametric curves: Bézier of any degree, cubic Hermite splines and uniform cubic
// B-splines, evaluated from their basis functions and refined by subdivision, and swept
// into tube meshes.
//
// Bézier: the Bernstein basis B_{i,n}(t) = C(n,i) tⁱ (1−t)ⁿ⁻ⁱ and de Casteljau's repeated
// linear interpolation give the same point; subdivision splits the control polygon at
// t = 1/2 (de Casteljau), and the polygon converges to the curve.
// Hermite: each segment from p_k, m_k to p_{k+1}, m_{k+1} with h00 = 2t³−3t²+1,
// h10 = t³−2t²+t, h01 = −2t³+3t², h11 = t³−t².
// B-spline: C(t) = Σ P_i N(t − i) with the centred cubic B-spline N, whose support is
// [−2, 2], so at t only the points with |t − i| < 2 contribute; the curve spans
// t ∈ [1, n−2]. Knot insertion halves the spacing with the mask (1/8, 1/2, 3/4, 1/2, 1/8):
// edge points (P_i + P_{i+1})/2 and vertex points (P_{i−1} + 6P_i + P_{i+1})/8.

#include <array>
#include <span>
#include <vector>

#include "core/mesh/mesh.h"

namespace facet::curves {

//! The Bernstein polynomial B_{i,n}(t).
double bernstein(int n, int i, double t);
//! A Bézier curve point from the Bernstein basis.
Vec3d bezier_bernstein(std::span<const Vec3d> points, double t);
//! A Bézier curve point by de Casteljau's algorithm.
Vec3d bezier_de_casteljau(std::span<const Vec3d> points, double t);
//! The cubic and quartic cases in closed form.
Vec3d bezier_cubic(const std::array<Vec3d, 4>& p, double t);
Vec3d bezier_quartic(const std::array<Vec3d, 5>& p, double t);
//! The control polygon after `levels` de Casteljau splits at t = 1/2: 2^levels · n + 1 points.
std::vector<Vec3d> bezier_subdivide(std::span<const Vec3d> points, int levels);

//! The four cubic Hermite basis functions {h00, h10, h01, h11} at t.
std::array<double, 4> hermite_basis(double t);
Vec3d hermite(const Vec3d& p0, const Vec3d& m0, const Vec3d& p1, const Vec3d& m1, double t);

//! The centred uniform cubic B-spline basis function; zero outside (−2, 2).
double bspline_basis(double x);
//! The uniform cubic B-spline at t ∈ [1, n−2] (n ≥ 4 points), from the basis functions
//! whose support holds t.
Vec3d bspline_evaluate(std::span<const Vec3d> points, double t);
//! One knot-insertion step of an open polygon: E_0, V_1, E_1, …, V_{n−2}, E_{n−2}
//! (2n − 3 points; the end vertex points need neighbours the polygon does not have).
std::vector<Vec3d> bspline_refine(std::span<const Vec3d> points);
//! The parameter (on the original curve) of point j after `levels` refinements.
double bspline_refined_parameter(std::size_t j, int levels);

enum class Kind { Bezier, Hermite, BSpline };
enum class Method { Evaluate, Subdivide };

struct CurveOptions {
  Kind kind = Kind::Bezier;
  std::vector<Vec3d> points;
  std::vector<Vec3d> tangents;  //!< Hermite: one per point
  Method method = Method::Evaluate;
  int samples = 64;   //!< evaluate: points along the whole curve (≥ 2)
  int levels = 4;     //!< subdivide: refinement steps (0..16)
  double tube_radius = 0;  //!< > 0: sweep a closed tube instead of a polyline
  int tube_segments = 16;
};

struct CurveReport {
  std::size_t points_out = 0;
  double length = 0;                //!< of the output polyline (the tube's centre line)
  double basis_sum_max_error = 0;   //!< max |Σ basis − 1| over the samples
  double casteljau_max_difference = 0;  //!< Bézier: max |de Casteljau − Bernstein|
  //! Subdivision: the largest distance from a refined point to the evaluated curve at its
  //! parameter (it falls by about 4× per level).
  double limit_max_distance = 0;
};

//! Checks the options (InvalidInput naming the field) and builds the curve: a polyline in
//! Mesh::polylines, or a watertight tube mesh (capped) when tube_radius > 0.
Mesh make_curve(const CurveOptions& options, CurveReport* report = nullptr);

//! A capped tube of `radius` around a polyline, with rotation-minimising frames (parallel
//! transport), `segments` vertices around.
Mesh sweep_tube(std::span<const Vec3d> line, double radius, int segments);

}  // namespace facet::curves
