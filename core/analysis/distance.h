#pragma once
// Distances between surfaces: the closest point on a triangle mesh to a query point, with a
// uniform grid over the triangles, and a sampled symmetric Hausdorff / RMS distance.

#include <cstdint>
#include <limits>
#include <vector>

#include "core/mesh/mesh.h"

namespace facet {

//! Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection §5.1.5).
Vec3d closest_point_on_triangle(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c);

//! The faces of `mesh` as triangles (polygons fan-triangulated), in double precision.
std::vector<std::array<Vec3d, 3>> triangle_soup(const Mesh& mesh);

class SurfaceDistance {
 public:
  //! Indexes the faces of `mesh` (polygons are fan-triangulated).
  explicit SurfaceDistance(const Mesh& mesh);
  struct Nearest {
    double distance = std::numeric_limits<double>::infinity();
    std::uint32_t triangle = UINT32_MAX;  //!< its index in triangle_soup(mesh); UINT32_MAX without triangles
  };
  //! The triangle nearest to p, and the distance to it (one thread at a time). Of triangles
  //! equally near, the first met.
  Nearest nearest(const Vec3d& p) const;
  //! Unsigned distance from p to the surface: nearest(p).distance.
  double distance(const Vec3d& p) const;

 private:
  template <bool kWhich>  // whether it tracks which triangle (the distance alone is faster)
  Nearest search(const Vec3d& p) const;
  std::vector<std::array<Vec3f, 3>> tris_;
  Vec3d origin_;
  double cell_ = 1;
  std::array<int, 3> dims_{1, 1, 1};
  std::vector<std::uint32_t> cell_start_, cell_tris_;
  mutable std::vector<std::uint32_t> stamp_;  // per triangle: the query that last tested it
  mutable std::uint32_t query_ = 0;
};

//! The generalised winding number of a triangle soup (Jacobson et al. 2013): the solid angle
//! the triangles subtend at p over 4π, 1 inside a closed outward-facing surface, 0 outside,
//! and near ½ across a hole, so w > ½ is a sensible inside for meshes with gaps. Evaluated
//! over a bounding volume hierarchy: a cluster far from p (farther than `beta` times its
//! radius) counts as its dipole, its area-weighted normal at its centroid (Barill et al.
//! 2018, first order); nearer ones triangle by triangle. The same hierarchy answers
//! nearest-triangle queries, whose cost does not grow with the distance from the surface.
//! Thread-safe.
class WindingNumber {
 public:
  explicit WindingNumber(const std::vector<std::array<Vec3d, 3>>& triangles, double beta = 2.0);
  double operator()(const Vec3d& p) const;
  //! The exact distance from p to the nearest triangle (infinity without triangles), or
  //! `limit` when none is nearer than that (the search skips what lies beyond it).
  double distance(const Vec3d& p, double limit = std::numeric_limits<double>::infinity()) const;
  //! The hierarchy's leaves whose boxes come within `limit` of the box [lo, hi]: every
  //! triangle nearer than `limit` to a point of that box is in one of them.
  void leaves_near(const Vec3d& lo, const Vec3d& hi, double limit, std::vector<std::uint32_t>& out) const;
  //! distance(p, limit) over the triangles of `leaves` alone: the same value where the
  //! leaves are leaves_near(box, limit) of a box holding p, without descending the hierarchy
  //! for each point. `start`, where given, is the place in `leaves` to try first (a
  //! neighbouring point's nearest, whose distance then bounds the rest), and receives p's.
  double distance(const Vec3d& p, double limit, const std::vector<std::uint32_t>& leaves, std::size_t* start = nullptr) const;

 private:
  struct Node {
    Vec3d lo = Vec3d::Zero(), hi = Vec3d::Zero();        // bounding box
    Vec3d centre = Vec3d::Zero(), area = Vec3d::Zero();  // area-weighted centroid, Σ ½ (b − a) × (c − a)
    double radius = 0;    // from the centre to the farthest box corner
    std::uint32_t begin = 0, end = 0, left = 0, right = 0;  // triangles [begin, end); children (leaf: left == 0)
  };
  std::vector<std::array<Vec3d, 3>> tris_;
  std::vector<Node> nodes_;
  double beta_;
};

struct SurfaceDeviation {
  double hausdorff = 0;  //!< max over samples of both surfaces, model units
  double rms = 0;        //!< root mean square over the same samples
};

//! Samples the vertices of each mesh (and with `dense` also edge midpoints and face
//! centroids) and measures their distance to the other surface, both ways. Not thread-safe
//! per SurfaceDistance; each call builds its own.
SurfaceDeviation surface_deviation(const Mesh& a, const Mesh& b, bool dense = true);

}  // namespace facet
