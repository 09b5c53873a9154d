#include "core/analysis/distance.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>

#include "core/mesh/mesh_ops.h"

namespace facet {

Vec3d closest_point_on_triangle(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Vec3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) return a;  // degenerate triangle
  const double v = vb / denom, w = vc / denom;
  return a + ab * v + ac * w;
}

namespace {
// The faces fan-triangulated, with their corners' positions (in floats, as a Mesh holds them,
// or in doubles).
template <class V>
std::vector<std::array<V, 3>> soup(const Mesh& mesh) {
  using S = typename V::Scalar;
  std::vector<std::array<V, 3>> tris;
  tris.reserve(mesh.corners.size() / 3);
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    auto c = mesh.face(f);
    for (std::size_t i = 1; i + 1 < c.size(); ++i)
      tris.push_back({mesh.positions[c[0]].cast<S>(), mesh.positions[c[i]].cast<S>(), mesh.positions[c[i + 1]].cast<S>()});
  }
  return tris;
}
}  // namespace

std::vector<std::array<Vec3d, 3>> triangle_soup(const Mesh& mesh) { return soup<Vec3d>(mesh); }

// (The triangles are kept in floats: the same values as the mesh's, in half the memory of
// doubles, which for a million triangles is 36 MB less to fault in.)
SurfaceDistance::SurfaceDistance(const Mesh& mesh) : tris_(soup<Vec3f>(mesh)) {
  BoundingBox box;
  for (const auto& t : tris_)
    for (const Vec3f& q : t) box.add(q.cast<double>());
  if (tris_.empty()) return;
  const Vec3d ext = box.diagonal().cwiseMax(1e-12);
  // About two triangles per cell along the surface.
  double area = 0;
  for (const auto& t : tris_) {
    const Vec3d a = t[0].cast<double>(), b = t[1].cast<double>(), c = t[2].cast<double>();
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  cell_ = std::max(std::sqrt(std::max(area, 1e-300) / double(tris_.size())) * 1.5, ext.maxCoeff() / 256.0);
  // And at most about two cells per triangle in the whole box (or 2 M, 8 MB): the surface
  // fills few of them. (A million triangles asked for 13 M cells before: their zeroing and
  // first touch took longer than all the queries of a decimation report.)
  const double budget = std::max(double(1 << 21), 2.0 * double(tris_.size()));
  const double box_cells = (ext[0] / cell_ + 1) * (ext[1] / cell_ + 1) * (ext[2] / cell_ + 1);
  if (box_cells > budget) cell_ *= std::cbrt(box_cells / budget);
  origin_ = box.min;
  for (int k = 0; k < 3; ++k) dims_[k] = std::max(1, std::min(1024, static_cast<int>(std::ceil(ext[k] / cell_)) + 1));
  const std::size_t cells = std::size_t(dims_[0]) * dims_[1] * dims_[2];
  auto index = [&](int x, int y, int z) { return (std::size_t(z) * dims_[1] + y) * dims_[0] + x; };
  // f(cell) for each cell that the triangle's bounding box touches.
  auto each_cell = [&](const std::array<Vec3f, 3>& t, auto&& f) {
    std::array<int, 3> lo, hi;
    for (int k = 0; k < 3; ++k) {
      const double mn = std::min({t[0][k], t[1][k], t[2][k]}), mx = std::max({t[0][k], t[1][k], t[2][k]});
      lo[k] = std::clamp(static_cast<int>((mn - origin_[k]) / cell_), 0, dims_[k] - 1);
      hi[k] = std::clamp(static_cast<int>((mx - origin_[k]) / cell_), 0, dims_[k] - 1);
    }
    for (int z = lo[2]; z <= hi[2]; ++z)
      for (int y = lo[1]; y <= hi[1]; ++y)
        for (int x = lo[0]; x <= hi[0]; ++x) f(index(x, y, z));
  };
  // One array (most cells are empty, and there may be millions): the counts, summed into where
  // each cell's list ends; then, from the last triangle back, each list filled from its end,
  // which leaves every cell's start there (and the lists in triangle order).
  cell_start_.assign(cells + 1, 0);
  for (const auto& t : tris_) each_cell(t, [&](std::size_t i) { ++cell_start_[i]; });
  for (std::size_t i = 1; i <= cells; ++i) cell_start_[i] += cell_start_[i - 1];
  cell_tris_.resize(cell_start_[cells]);
  for (std::uint32_t i = std::uint32_t(tris_.size()); i-- > 0;) each_cell(tris_[i], [&](std::size_t c) { cell_tris_[--cell_start_[c]] = i; });
}

SurfaceDistance::Nearest SurfaceDistance::nearest(const Vec3d& p) const { return search<true>(p); }
double SurfaceDistance::distance(const Vec3d& p) const { return search<false>(p).distance; }

template <bool kWhich>
SurfaceDistance::Nearest SurfaceDistance::search(const Vec3d& p) const {
  Nearest best;
  if (tris_.empty()) return best;
  if (stamp_.size() != tris_.size() || ++query_ == 0) {
    stamp_.assign(tris_.size(), 0);
    query_ = 1;
  }
  std::array<int, 3> c;
  for (int k = 0; k < 3; ++k) c[k] = std::clamp(static_cast<int>((p[k] - origin_[k]) / cell_), 0, dims_[k] - 1);
  // Distance from p to the grid box, so shells are counted from where p enters the grid.
  double outside = 0;
  for (int k = 0; k < 3; ++k) {
    const double lo = origin_[k], hi = origin_[k] + dims_[k] * cell_;
    if (p[k] < lo) outside += (lo - p[k]) * (lo - p[k]);
    if (p[k] > hi) outside += (p[k] - hi) * (p[k] - hi);
  }
  outside = std::sqrt(outside);
  const int max_r = std::max({dims_[0], dims_[1], dims_[2]});
  // Before shell r, every triangle that touches the block of cells within r − 1 of c was met.
  // One that was not lies wholly beyond one of the block's faces (on a side where the grid
  // goes on): at least as far from p as that face, which is at least r − 1 cells. (For most
  // points close to the surface, the own cell's faces suffice: (r − 1) cells alone would ask
  // for the 26 cells around it.)
  auto beyond_block = [&](int r) {
    double bound = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      if (c[k] - (r - 1) > 0) bound = std::min(bound, p[k] - (origin_[k] + (c[k] - r + 1) * cell_));
      if (c[k] + (r - 1) < dims_[k] - 1) bound = std::min(bound, origin_[k] + (c[k] + r) * cell_ - p[k]);
    }
    return bound;
  };
  for (int r = 0; r <= max_r; ++r) {
    // Done when no triangle not met yet can be nearer: beyond the block, and beyond the grid
    // box when p is outside it.
    if (best.distance <= std::max(outside, beyond_block(r))) break;
    // The shell only: whole rows where y or z is on it, else just the row's two ends in x;
    // what lies outside the grid is skipped.
    auto visit = [&](int x, int y, int z) {
      const std::size_t i = (std::size_t(z) * dims_[1] + y) * dims_[0] + x;
      for (std::uint32_t k = cell_start_[i]; k < cell_start_[i + 1]; ++k) {
        const std::uint32_t ti = cell_tris_[k];
        if (stamp_[ti] == query_) continue;  // met in another cell already
        stamp_[ti] = query_;
        const auto& t = tris_[ti];
        const double d = (closest_point_on_triangle(p, t[0].cast<double>(), t[1].cast<double>(), t[2].cast<double>()) - p).norm();
        if constexpr (kWhich) {
          if (d < best.distance) best = {d, ti};
        } else {
          best.distance = std::min(best.distance, d);
        }
      }
    };
    for (int z = std::max(0, c[2] - r); z <= std::min(dims_[2] - 1, c[2] + r); ++z)
      for (int y = std::max(0, c[1] - r); y <= std::min(dims_[1] - 1, c[1] + r); ++y) {
        if (std::abs(z - c[2]) == r || std::abs(y - c[1]) == r) {
          for (int x = std::max(0, c[0] - r); x <= std::min(dims_[0] - 1, c[0] + r); ++x) visit(x, y, z);
        } else {
          if (c[0] - r >= 0) visit(c[0] - r, y, z);
          if (c[0] + r < dims_[0]) visit(c[0] + r, y, z);
        }
      }
  }
  return best;
}

// ---------------------------------------------------------------- winding numbers

namespace {
// |p − box|², 0 inside it.
double squared_distance_to_box(const Vec3d& p, const Vec3d& lo, const Vec3d& hi) { return (p - p.cwiseMax(lo).cwiseMin(hi)).squaredNorm(); }

// Half the solid angle of triangle (a, b, c) seen from the origin is the argument of
// div + i·det (Van Oosterom and Strackee). A sum of them is the argument of the product of
// those numbers plus 2π for each time the product's angle passes π: one atan2 for a whole
// query instead of one per triangle.
class HalfAngleSum {
 public:
  void add(const Vec3d& a, const Vec3d& b, const Vec3d& c) {
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double det = a.dot(b.cross(c));
    const double div = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    if (det == 0 && div == 0) return;  // seen from its own edge: no angle, as atan2(0, 0)
    const double x = x_ * div - y_ * det, y = x_ * det + y_ * div;
    // Each factor turns the product by at most π, so the angle passed π exactly when the
    // product moved between the half planes the other way round from its turn: counter-
    // clockwise (det > 0) from y ≥ 0 to y < 0, or clockwise (det < 0) from y < 0 to y ≥ 0.
    if (det > 0 && y_ >= 0 && y < 0) ++turns_;
    else if (det < 0 && y_ < 0 && y >= 0) --turns_;
    x_ = x;
    y_ = y;
    // The factors' sizes go with the cube of the distance: every few, the product is scaled
    // back to about 1 by a power of two (exact, and no division in the chain of products).
    if (++count_ % 8 == 0) {
      int e = 0;
      std::frexp(std::max(std::abs(x_), std::abs(y_)), &e);
      x_ = std::ldexp(x_, -e);
      y_ = std::ldexp(y_, -e);
    }
  }
  double angle() const { return std::atan2(y_, x_) + 2 * std::numbers::pi * turns_; }

 private:
  double x_ = 1, y_ = 0;
  int turns_ = 0;
  unsigned count_ = 0;
};
}  // namespace

WindingNumber::WindingNumber(const std::vector<std::array<Vec3d, 3>>& triangles, double beta)
    : tris_(triangles), beta_(beta) {
  if (tris_.empty()) return;
  std::vector<Vec3d> centroid(tris_.size());
  for (std::size_t t = 0; t < tris_.size(); ++t) centroid[t] = (tris_[t][0] + tris_[t][1] + tris_[t][2]) / 3;
  std::vector<std::uint32_t> order(tris_.size());
  for (std::uint32_t t = 0; t < order.size(); ++t) order[t] = t;
  nodes_.reserve(2 * tris_.size() / 4 + 1);
  // Median splits along the longest side of the centroids' box, leaves of up to 8.
  std::function<std::uint32_t(std::uint32_t, std::uint32_t)> build = [&](std::uint32_t begin, std::uint32_t end) {
    const std::uint32_t id = std::uint32_t(nodes_.size());
    nodes_.push_back({});
    Node n;
    n.begin = begin;
    n.end = end;
    n.lo = Vec3d::Constant(std::numeric_limits<double>::infinity());
    n.hi = -n.lo;
    Vec3d clo = n.lo, chi = n.hi, weighted = Vec3d::Zero();
    double total = 0;
    n.area = Vec3d::Zero();
    for (std::uint32_t i = begin; i < end; ++i) {
      const auto& t = tris_[order[i]];
      for (const Vec3d& q : t) {
        n.lo = n.lo.cwiseMin(q);
        n.hi = n.hi.cwiseMax(q);
      }
      clo = clo.cwiseMin(centroid[order[i]]);
      chi = chi.cwiseMax(centroid[order[i]]);
      const Vec3d av = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]);
      n.area += av;
      const double a = av.norm();
      weighted += a * centroid[order[i]];
      total += a;
    }
    n.centre = total > 0 ? Vec3d(weighted / total) : Vec3d(0.5 * (n.lo + n.hi));
    n.radius = 0;
    for (int c = 0; c < 8; ++c) {
      const Vec3d corner((c & 1) ? n.hi.x() : n.lo.x(), (c & 2) ? n.hi.y() : n.lo.y(), (c & 4) ? n.hi.z() : n.lo.z());
      n.radius = std::max(n.radius, (corner - n.centre).norm());
    }
    if (end - begin > 8) {
      int axis = 0;
      (chi - clo).maxCoeff(&axis);
      const std::uint32_t mid = begin + (end - begin) / 2;
      std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                       [&](std::uint32_t x, std::uint32_t y) { return centroid[x][axis] < centroid[y][axis]; });
      n.left = build(begin, mid);
      n.right = build(mid, end);
    }
    nodes_[id] = n;
    return id;
  };
  build(0, std::uint32_t(tris_.size()));
  std::vector<std::array<Vec3d, 3>> sorted(tris_.size());
  for (std::size_t i = 0; i < order.size(); ++i) sorted[i] = tris_[order[i]];
  tris_ = std::move(sorted);
}

double WindingNumber::operator()(const Vec3d& p) const {
  if (nodes_.empty()) return 0;
  double omega = 0;  // the dipoles' solid angles
  HalfAngleSum exact;  // the nearby triangles', halved
  std::uint32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[stack[--top]];
    const Vec3d r = n.centre - p;
    const double d = r.norm();
    if (d > beta_ * n.radius) {
      omega += n.area.dot(r) / (d * d * d);  // the cluster as a dipole
    } else if (n.left == 0 || top + 2 > 128) {
      for (std::uint32_t t = n.begin; t < n.end; ++t) exact.add(tris_[t][0] - p, tris_[t][1] - p, tris_[t][2] - p);
    } else {
      stack[top++] = n.left;
      stack[top++] = n.right;
    }
  }
  return (omega + 2 * exact.angle()) / (4 * std::numbers::pi);
}

double WindingNumber::distance(const Vec3d& p, double limit) const {
  double best2 = limit * limit;
  if (nodes_.empty()) return limit;
  auto box_distance2 = [&p](const Node& n) { return squared_distance_to_box(p, n.lo, n.hi); };
  // Depth first, the nearer child first, pruning boxes farther than the best so far.
  std::pair<std::uint32_t, double> stack[128];
  int top = 0;
  stack[top++] = {0, box_distance2(nodes_[0])};
  while (top > 0) {
    const auto [id, d2] = stack[--top];
    if (d2 >= best2) continue;
    const Node& n = nodes_[id];
    if (n.left == 0 || top + 2 > 128) {
      for (std::uint32_t t = n.begin; t < n.end; ++t)
        best2 = std::min(best2, (closest_point_on_triangle(p, tris_[t][0], tris_[t][1], tris_[t][2]) - p).squaredNorm());
      continue;
    }
    const double dl = box_distance2(nodes_[n.left]), dr = box_distance2(nodes_[n.right]);
    if (dl < dr) {
      stack[top++] = {n.right, dr};
      stack[top++] = {n.left, dl};
    } else {
      stack[top++] = {n.left, dl};
      stack[top++] = {n.right, dr};
    }
  }
  return std::sqrt(best2);
}

void WindingNumber::leaves_near(const Vec3d& lo, const Vec3d& hi, double limit, std::vector<std::uint32_t>& out) const {
  out.clear();
  if (nodes_.empty()) return;
  const double limit2 = limit * limit;
  auto gap2 = [&](const Node& n) { return (n.lo - hi).cwiseMax(lo - n.hi).cwiseMax(0.0).squaredNorm(); };
  std::vector<std::uint32_t> stack{0};
  while (!stack.empty()) {
    const std::uint32_t id = stack.back();
    stack.pop_back();
    const Node& n = nodes_[id];
    if (gap2(n) >= limit2) continue;
    if (n.left == 0) {
      out.push_back(id);
    } else {
      stack.push_back(n.left);
      stack.push_back(n.right);
    }
  }
}

double WindingNumber::distance(const Vec3d& p, double limit, const std::vector<std::uint32_t>& leaves, std::size_t* start) const {
  double best2 = limit * limit;
  if (leaves.empty()) return limit;
  const std::size_t first = start && *start < leaves.size() ? *start : 0;
  std::size_t best = first;
  auto visit = [&](std::size_t k) {
    const Node& n = nodes_[leaves[k]];
    if (squared_distance_to_box(p, n.lo, n.hi) >= best2) return;
    for (std::uint32_t t = n.begin; t < n.end; ++t) {
      const double d2 = (closest_point_on_triangle(p, tris_[t][0], tris_[t][1], tris_[t][2]) - p).squaredNorm();
      if (d2 < best2) best2 = d2, best = k;
    }
  };
  visit(first);
  for (std::size_t k = 0; k < leaves.size(); ++k)
    if (k != first) visit(k);
  if (start) *start = best;
  return std::sqrt(best2);
}

SurfaceDeviation surface_deviation(const Mesh& a, const Mesh& b, bool dense) {
  SurfaceDeviation d;
  double sum = 0;
  std::size_t n = 0;
  auto one_way = [&](const Mesh& from, const SurfaceDistance& to) {
    auto sample = [&](const Vec3d& p) {
      const double x = to.distance(p);
      d.hausdorff = std::max(d.hausdorff, x);
      sum += x * x;
      ++n;
    };
    std::vector<bool> used(from.num_vertices(), false);
    for (Index v : from.corners) used[v] = true;
    for (std::size_t v = 0; v < from.num_vertices(); ++v)
      if (used[v]) sample(from.positions[v].cast<double>());
    for (std::size_t f = 0; dense && f < from.num_faces(); ++f) {
      auto c = from.face(f);
      Vec3d centroid = Vec3d::Zero();
      for (std::size_t i = 0; i < c.size(); ++i) {
        const Vec3d p = from.positions[c[i]].cast<double>(), q = from.positions[c[(i + 1) % c.size()]].cast<double>();
        centroid += p;
        if (c[i] < c[(i + 1) % c.size()]) sample(0.5 * (p + q));  // each interior edge once
      }
      sample(centroid / double(c.size()));
    }
  };
  one_way(a, SurfaceDistance(b));
  one_way(b, SurfaceDistance(a));
  d.rms = n ? std::sqrt(sum / double(n)) : 0;
  return d;
}

}  // namespace facet
