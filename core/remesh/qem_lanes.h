// The arithmetic of an edge collapse's quadric cost, written once for one double and for lanes of
// several (SSE2 in decimate.cpp, AVX2 in qem_avx2.cpp), so that every width takes the same IEEE
// operations in the same order and gives the same bits. Internal to decimation.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

namespace facet {

// Internal linkage: each file that includes this compiles its own copy for its own instruction
// set (a shared copy built for AVX2 could be the one the linker keeps for every caller).
namespace {

// q(x) for a quadric's ten coefficients (upper triangle: xx xy xz xw yy yz yw zz zw ww). T is
// double, or lanes of several (Lanes: two, Lanes4: four), each lane taking the same operations in the
// same order.
template <class T>
T quadric_at(const T* q, T x, T y, T z) {
  return q[0] * x * x + T(2) * q[1] * x * y + T(2) * q[2] * x * z + T(2) * q[3] * x + q[4] * y * y + T(2) * q[5] * y * z +
         T(2) * q[6] * y + q[7] * z * z + T(2) * q[8] * z + q[9];
}

// An edge's collapse at its quadric's minimiser: the point, the cost there, and what says whether
// it is to be taken (usable()).
template <class T>
struct AtMinimiser {
  T x, y, z, cost;
  T det, bound;  // the 3×3 part's determinant; below this, the part is taken as singular
  T scale;       // the largest magnitude on its diagonal (0: no quadric)
  T off, reach;  // squared distance from the edge's midpoint; twice the edge's length, squared
};

// What Lanes does lane by lane, for one double.
inline double lane_abs(double a) { return std::abs(a); }
inline double lane_max(double a, double b) { return std::max(a, b); }
inline bool lane_finite(double a) { return std::isfinite(a); }
inline double lane_select(bool m, double a, double b) { return m ? a : b; }
inline double lane_sqrt(double a) { return std::sqrt(a); }
inline bool lane_and_not(bool a, bool b) { return a && !b; }

// q: the edge's quadric (its ends' summed), pu and pv its ends' positions.
template <class T>
AtMinimiser<T> at_minimiser(const T* q, const T* pu, const T* pv) {
  // The symmetric 3×3 part [a b c; b d e; c e f] inverted by its adjugate.
  const T a = q[0], b = q[1], c = q[2], d = q[4], e = q[5], f = q[7];
  const T A = d * f - e * e, B = c * e - b * f, C = b * e - c * d;
  AtMinimiser<T> m;
  m.det = a * A + b * B + c * C;
  m.scale = lane_max(lane_max(lane_abs(a), lane_abs(d)), lane_abs(f));
  m.bound = T(1e-10) * m.scale * m.scale * m.scale;
  const T D = a * f - c * c, E = b * c - a * e, F = a * d - b * b;
  const T r = T(-1) / m.det, u = q[3] * r, v = q[6] * r, w = q[8] * r;
  m.x = A * u + B * v + C * w;
  m.y = B * u + D * v + E * w;
  m.z = C * u + E * v + F * w;
  const T dx = m.x - T(0.5) * (pu[0] + pv[0]), dy = m.y - T(0.5) * (pu[1] + pv[1]), dz = m.z - T(0.5) * (pu[2] + pv[2]);
  const T ex = pu[0] - pv[0], ey = pu[1] - pv[1], ez = pu[2] - pv[2];
  m.off = dx * dx + dy * dy + dz * dz;
  m.reach = T(4) * (ex * ex + ey * ey + ez * ez);
  m.cost = quadric_at(q, m.x, m.y, m.z);
  return m;
}

// Whether the minimiser is where the edge goes: the 3×3 part well conditioned, and the point
// within two edge lengths of the edge's midpoint. Otherwise the edge is costed along itself.
// (For Lanes, a mask of the lanes where it is.)
template <class T>
auto usable(const AtMinimiser<T>& m) {
  return (lane_abs(m.det) > m.bound) & (m.scale != T(0)) & lane_finite(m.x) & lane_finite(m.y) & lane_finite(m.z) &
         (m.off <= m.reach);
}

// The cheapest of the points at fractions ts of the way from pu to pv for the quadric q: its cost,
// and the point in pos (pu where no cost is below infinity).
template <class T>
T cheapest_along(const T* q, const T* pu, const T* pv, std::span<const double> ts, T* pos) {
  T best = INFINITY;
  for (int k = 0; k < 3; ++k) pos[k] = pu[k];
  for (double t : ts) {
    const T p[3] = {T(1 - t) * pu[0] + T(t) * pv[0], T(1 - t) * pu[1] + T(t) * pv[1], T(1 - t) * pu[2] + T(t) * pv[2]};
    const T e = quadric_at(q, p[0], p[1], p[2]);
    const auto cheaper = e < best;
    best = lane_select(cheaper, e, best);
    for (int k = 0; k < 3; ++k) pos[k] = lane_select(cheaper, p[k], pos[k]);
  }
  return best;
}

// Whether the quadric q does not change along the edge from pu to pv, up to rounding (for Lanes,
// a mask): along the edge q is q(pu) + 2bt + at² (t from 0 at pu to 1 at pv), and a quadric of
// squared distances, bounded below, is flat along any direction where it does not curve (a = 0).
// Such an edge (in the flat parts of a mesh) goes to its midpoint: along it every point costs the
// same but for rounding, which chose among the points of cheapest_along().
template <class T>
auto flat_along(const T* q, const T* pu, const T* pv) {
  const T d[3] = {pv[0] - pu[0], pv[1] - pu[1], pv[2] - pu[2]};
  const T ad[3] = {q[0] * d[0] + q[1] * d[1] + q[2] * d[2], q[1] * d[0] + q[4] * d[1] + q[5] * d[2], q[2] * d[0] + q[5] * d[1] + q[7] * d[2]};
  const T a = d[0] * ad[0] + d[1] * ad[1] + d[2] * ad[2];
  const T scale = lane_max(lane_max(lane_abs(q[0]), lane_abs(q[4])), lane_abs(q[7]));
  return a <= T(1e-12) * scale * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}
// The edge's midpoint in pos, and its cost.
template <class T>
T at_midpoint(const T* q, const T* pu, const T* pv, T* pos) {
  for (int k = 0; k < 3; ++k) pos[k] = T(0.5) * (pu[k] + pv[k]);
  return quadric_at(q, pos[0], pos[1], pos[2]);
}

// A face (from, a, b) whose corner `from` moves to `to`: whether it neither degenerates nor (with
// prevent_flips) turns by more than the angle whose cosine is flip_cos; its unit normals after and
// before in after[3] and before[3] (before: 0 where it was degenerate). Eigen's cross, norm and
// dot products, written out in the order Eigen takes them (the same bits as on Vec3d).
template <class T>
auto face_move(const T* from, const T* a, const T* b, const T* to, T flip_cos, bool prevent_flips, T* after, T* before) {
  auto cross = [](const T* u, const T* w, T* out) {
    out[0] = u[1] * w[2] - u[2] * w[1];
    out[1] = u[2] * w[0] - u[0] * w[2];
    out[2] = u[0] * w[1] - u[1] * w[0];
  };
  auto dot = [](const T* u, const T* w) { return u[0] * w[0] + u[1] * w[1] + u[2] * w[2]; };
  T e1[3], e2[3], f1[3], f2[3], n0[3], n1[3];
  for (int k = 0; k < 3; ++k) {
    e1[k] = a[k] - from[k];
    e2[k] = b[k] - from[k];
    f1[k] = a[k] - to[k];
    f2[k] = b[k] - to[k];
  }
  cross(e1, e2, n0);
  cross(f1, f2, n1);
  const T l0 = lane_sqrt(dot(n0, n0)), l1 = lane_sqrt(dot(n1, n1));
  auto ok = l1 > T(1e-12) * lane_max(l0, dot(f1, f1));
  const auto was = l0 > T(0);
  if (prevent_flips) ok = lane_and_not(ok, was & (dot(n0, n1) < flip_cos * l0 * l1));
  for (int k = 0; k < 3; ++k) {
    after[k] = n1[k] / l1;
    before[k] = lane_select(was, n0[k] / l0, T(0));
  }
  return ok;
}

// Where an edge goes whose quadric's minimiser is not usable(): the cheapest of these points.
constexpr double kAlongEdge[] = {0.0, 0.25, 0.5, 0.75, 1.0};

}  // namespace

namespace detail {

// Whether edge_costs_avx2 may be called: built for x86-64 and the processor has AVX2.
bool has_avx2_edge_costs();

// The quadric cost of collapsing each edge (u, v) of e[0, n) at its minimiser, or along it where
// the minimiser is not usable(), as at_minimiser and cheapest_along give it for one double, four
// edges at a time: cost[i] for i below the returned count (n rounded down to a multiple of 4).
// e: the ends' vertex indices; q: ten coefficients per vertex; p: three coordinates per vertex.
// The quadrics and positions of the edges `ahead` places on are asked for (0: none).
std::size_t edge_costs_avx2(const double* q, const double* p, const std::array<std::uint32_t, 2>* e, std::size_t n, double* cost, std::size_t ahead);

// The planes of the faces t[0, n) (corners' vertices; p: three coordinates per vertex), four at a
// time, with the bits of Eigen's cross product, norm and division for one face: the unit normal
// (b − a) × (c − a) / |…| and the offset −n·a in plane[4f, 4f + 4), and ok[f] = 0 where the face has
// no normal. Returns how many it did (n rounded down to a multiple of 4).
std::size_t face_planes_avx2(const double* p, const std::array<std::uint32_t, 3>* t, std::size_t n, double* plane, unsigned char* ok);

}  // namespace detail
}  // namespace facet
