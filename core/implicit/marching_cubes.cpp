#include "core/implicit/marching_cubes.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <exception>
#include <stdexcept>

#include "core/mesh/errors.h"

namespace facet::implicit {

namespace {

constexpr int kEdgeCorners[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                                     {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};

Vec3d corner_position(int c) { return Vec3d(c & 1, (c >> 1) & 1, (c >> 2) & 1); }

int edge_between(int a, int b) {
  for (int e = 0; e < 12; ++e)
    if ((kEdgeCorners[e][0] == a && kEdgeCorners[e][1] == b) || (kEdgeCorners[e][0] == b && kEdgeCorners[e][1] == a)) return e;
  return -1;
}

// The six faces: four corners counter-clockwise seen from outside, and the outward normal.
struct Face {
  std::array<int, 4> corners;
  Vec3d normal;
};

std::vector<Face> cube_faces() {
  std::vector<Face> faces;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      Face f;
      f.normal = Vec3d::Zero();
      f.normal[axis] = side ? 1 : -1;
      std::vector<int> cs;
      for (int c = 0; c < 8; ++c)
        if (((c >> axis) & 1) == side) cs.push_back(c);
      // Order around the face centre, counter-clockwise about the outward normal.
      Vec3d centre = Vec3d::Zero();
      for (int c : cs) centre += corner_position(c) / 4.0;
      const Vec3d u = (corner_position(cs[0]) - centre).normalized(), v = f.normal.cross(u);
      std::sort(cs.begin(), cs.end(), [&](int a, int b) {
        const Vec3d pa = corner_position(a) - centre, pb = corner_position(b) - centre;
        return std::atan2(pa.dot(v), pa.dot(u)) < std::atan2(pb.dot(v), pb.dot(u));
      });
      std::copy(cs.begin(), cs.end(), f.corners.begin());
      faces.push_back(f);
    }
  return faces;
}

// Whether cube edges a and b lie on a common face (their corners agree on some axis).
Vec3d edge_midpoint(int e) { return 0.5 * (corner_position(kEdgeCorners[e][0]) + corner_position(kEdgeCorners[e][1])); }

bool share_face(int a, int b) {
  const Vec3d pa = edge_midpoint(a), pb = edge_midpoint(b);
  for (int axis = 0; axis < 3; ++axis)
    if (pa[axis] != 0.5 && pa[axis] == pb[axis]) return true;
  return false;
}

// Builds the triangles of one configuration as described in the header.
std::vector<std::array<std::uint8_t, 3>> build_case(int config, const std::vector<Face>& faces) {
  auto inside = [&](int c) { return (config >> c) & 1; };
  int next[12];
  std::fill(next, next + 12, -1);
  for (const Face& f : faces) {
    // Crossed edges of the face, in order around it; the corner before each.
    std::vector<int> crossed, before;
    for (int i = 0; i < 4; ++i) {
      const int a = f.corners[i], b = f.corners[(i + 1) % 4];
      if (inside(a) != inside(b)) {
        crossed.push_back(edge_between(a, b));
        before.push_back(i);
      }
    }
    if (crossed.empty()) continue;
    // Segments (p, q) with a reference corner: one that must lie on the inside's side.
    struct Segment {
      int p, q, corner;
      bool corner_inside;
    };
    std::vector<Segment> segments;
    if (crossed.size() == 2) {
      int c_in = -1;
      for (int c : f.corners)
        if (inside(c)) c_in = c;
      segments.push_back({crossed[0], crossed[1], c_in, true});
    } else {
      // Ambiguous: cut off each outside corner, joining its two edges (inside stays joined).
      for (int i = 0; i < 4; ++i) {
        const int c = f.corners[i];
        if (inside(c)) continue;
        segments.push_back({edge_between(f.corners[(i + 3) % 4], c), edge_between(c, f.corners[(i + 1) % 4]), c, false});
      }
    }
    for (auto [p, q, corner, corner_inside] : segments) {
      // Orient with the inside on the left, seen from outside: left = n × (q − p).
      const Vec3d mp = edge_midpoint(p), mq = edge_midpoint(q), m = 0.5 * (mp + mq);
      const Vec3d left = f.normal.cross(mq - mp);
      const bool on_left = (corner_position(corner) - m).dot(left) > 0;
      const bool keep = on_left == corner_inside;
      if (!keep) std::swap(p, q);
      if (next[p] != -1) throw std::logic_error("marching cubes table: a crossing starts two segments");
      next[p] = q;
    }
  }
  // Chain into loops and fan each, facing outside (the fan runs against the loop).
  std::vector<std::array<std::uint8_t, 3>> tris;
  bool used[12] = {};
  for (int start = 0; start < 12; ++start) {
    if (next[start] < 0 || used[start]) continue;
    std::vector<int> loop;
    for (int e = start; !used[e]; e = next[e]) {
      if (next[e] < 0) throw std::logic_error("marching cubes table: an open loop");
      used[e] = true;
      loop.push_back(e);
    }
    // Fan from an apex whose diagonals all cross the cube's inside: a diagonal between two
    // points of one face would lie in that face, where the neighbouring cube's triangles are.
    const std::size_t n = loop.size();
    std::size_t apex = n;
    for (std::size_t a = 0; a < n && apex == n; ++a) {
      bool ok = true;
      for (std::size_t i = 2; i + 1 < n && ok; ++i) ok = !share_face(loop[a], loop[(a + i) % n]);
      if (ok) apex = a;
    }
    if (apex == n) throw std::logic_error("marching cubes table: no fan apex for case " + std::to_string(config));
    for (std::size_t i = 1; i + 1 < n; ++i)
      tris.push_back({std::uint8_t(loop[apex]), std::uint8_t(loop[(apex + i + 1) % n]), std::uint8_t(loop[(apex + i) % n])});
  }
  return tris;
}

const std::vector<std::vector<std::array<std::uint8_t, 3>>>& table() {
  static const auto t = [] {
    const auto faces = cube_faces();
    std::vector<std::vector<std::array<std::uint8_t, 3>>> out(256);
    for (int c = 0; c < 256; ++c) out[c] = build_case(c, faces);
    return out;
  }();
  return t;
}

// Flattened table for the inner loop: up to 12 triangles (36 edge ids) per case.
struct FlatTable {
  std::uint8_t count[256];
  std::uint8_t edges[256][36];
  FlatTable() {
    for (int c = 0; c < 256; ++c) {
      const auto& t = table()[c];
      if (t.size() > 12) throw std::logic_error("marching cubes table: too many triangles");
      count[c] = std::uint8_t(t.size());
      for (std::size_t i = 0; i < t.size(); ++i)
        for (int k = 0; k < 3; ++k) edges[c][3 * i + k] = t[i][k];
    }
  }
};

const FlatTable& flat_table() {
  static const FlatTable t;
  return t;
}

// Eight sign bytes (each 0 or 1) as a word.
inline std::uint64_t word(const std::uint8_t* p) {
  std::uint64_t w;
  std::memcpy(&w, p, 8);
  return w;
}

// A byte set for each i + o (o < 8, i + o < n) where bytes a[i + o] and b[i + o] differ.
inline std::uint64_t differences(const std::uint8_t* a, const std::uint8_t* b, int i, int n) {
  std::uint64_t d = word(a + i) ^ word(b + i);
  if (n - i < 8) d &= (std::uint64_t(1) << (8 * (n - i))) - 1;
  return d;
}

// Calls fn(i) for each i in [i0, i1) where bytes a[i] and b[i] differ, eight at a time; a
// and b must be readable up to i1 + 7.
template <class F>
inline void for_each_difference(const std::uint8_t* a, const std::uint8_t* b, int i0, int i1, F&& fn) {
  for (int i = i0; i < i1; i += 8) {
    std::uint64_t d = differences(a, b, i, i1);
    while (d) {
      fn(i + (std::countr_zero(d) >> 3));
      d &= d - 1;
    }
  }
}

// Extraction of one cell layer at a time, between two layers of samples. As in Flying
// Edges, each row of samples is first reduced to its signs and the span of its sign
// changes, so empty rows cost nothing and a row is visited only between the first and the
// last place anything can cross. Each layer is then two passes: the first makes one vertex
// per crossed grid edge (x and y edges of the upper sample layer, z edges between the two;
// the lower layer's were made by the layer before) and keeps its id in a per-layer slot
// array; the second emits each cell's triangles, which only look their vertices up.
class LayerExtractor {
 public:
  LayerExtractor(const Grid& g, double iso, Mesh& out)
      : iso_(float(iso)), origin_{float(g.origin.x()), float(g.origin.y()), float(g.origin.z())},
        spacing_(float(g.spacing)), out_(out) {
    nx_ = g.samples[0];
    ny_ = g.samples[1];
    xlo_.assign(std::size_t(nx_ - 1) * ny_, kInvalidIndex);
    xhi_ = xlo_;
    ylo_.assign(std::size_t(nx_) * (ny_ - 1), kInvalidIndex);
    yhi_ = ylo_;
    z_.assign(std::size_t(nx_) * ny_, kInvalidIndex);
    // Eight bytes of padding: the sign comparisons read words.
    slo_.resize(std::size_t(nx_) * ny_ + 8);
    shi_.resize(slo_.size());
    rlo_.resize(ny_);
    rhi_.resize(ny_);
    row_.resize(std::size_t(36) * nx_);  // up to 12 triangles per cell
    // Surfaces scale with the grid's faces: reserve for a sphere-like one, so the output
    // arrays are not copied again and again as they grow.
    const double nz = g.samples[2];
    const double faces = 2.0 * (double(nx_) * ny_ + double(ny_) * nz + double(nx_) * nz);
    out_.positions.reserve(out_.positions.size() + std::size_t(faces));
    out_.corners.reserve(out_.corners.size() + std::size_t(6 * faces));
  }

  // Cells between sample layers k (lo) and k + 1 (hi); layers come in order from k = 0.
  // Rows whose `uniform` entry is ±1 (where given) are known to hold no crossed edge and to
  // lie wholly on that side of the isovalue; their values are not read.
  void layer(const float* lo, const float* hi, int k, const std::int8_t* lo_uniform = nullptr,
             const std::int8_t* hi_uniform = nullptr) {
    if (k == 0) {
      signs(lo, slo_, rlo_, lo_uniform);
      plane_vertices(lo, slo_.data(), rlo_.data(), k, xlo_.data(), ylo_.data());
    }
    signs(hi, shi_, rhi_, hi_uniform);
    plane_vertices(hi, shi_.data(), rhi_.data(), k + 1, xhi_.data(), yhi_.data());
    z_vertices(lo, hi, k);
    triangles();
    xlo_.swap(xhi_);
    ylo_.swap(yhi_);
    slo_.swap(shi_);
    rlo_.swap(rhi_);
  }

 private:
  struct Row {
    int first, last;  // the first and last x-edge with a sign change; nx and −1 when none
    std::uint8_t s0, s1;  // the signs at the row's ends
  };

  void signs(const float* v, std::vector<std::uint8_t>& s, std::vector<Row>& rows, const std::int8_t* uniform) const {
    const int nx = nx_;
    for (int j = 0; j < ny_; ++j) {
      const float* row = v + std::size_t(j) * nx;
      std::uint8_t* out = s.data() + std::size_t(j) * nx;
      if (uniform && uniform[j] != 0) {
        const std::uint8_t in = uniform[j] < 0;
        std::memset(out, in, std::size_t(nx));
        rows[j] = Row{nx, -1, in, in};
        continue;
      }
      for (int i = 0; i < nx; ++i) out[i] = row[i] < iso_;
      Row r{nx, -1, out[0], out[nx - 1]};
      // The first and the last x-edge whose two signs differ, a word at a time.
      for (int i = 0; i + 1 < nx; i += 8) {
        const std::uint64_t d = differences(out, out + 1, i, nx - 1);
        if (d) {
          r.first = i + (std::countr_zero(d) >> 3);
          break;
        }
      }
      if (r.first < nx)
        for (int i = (nx - 2) & ~7;; i -= 8) {
          const std::uint64_t d = differences(out, out + 1, i, nx - 1);
          if (d) {
            r.last = i + ((63 - std::countl_zero(d)) >> 3);
            break;
          }
        }
      rows[j] = r;
    }
  }

  // The samples [i0, i1) of two rows a and b between which a sign can change: outside it
  // both rows keep their end signs, and those agree.
  static std::array<int, 2> span(const Row& a, const Row& b, int nx) {
    if (a.last < 0 && b.last < 0 && a.s0 == b.s0) return {0, 0};
    const int i0 = a.s0 == b.s0 ? std::min(a.first, b.first) : 0;
    const int i1 = a.s1 == b.s1 ? std::max(a.last, b.last) + 2 : nx;
    return {i0, std::min(i1, nx)};
  }

  // Linear interpolation of the isovalue between values va and vb, kept off the ends so no
  // two vertices coincide.
  float crossing(float va, float vb) const { return std::clamp((iso_ - va) / (vb - va), 1e-4f, 1.0f - 1e-4f); }

  Index add(float x, float y, float z) {
    const Index id = Index(out_.positions.size());
    out_.positions.emplace_back(origin_[0] + spacing_ * x, origin_[1] + spacing_ * y, origin_[2] + spacing_ * z);
    return id;
  }

  // The vertices on the crossed x and y edges of sample layer k.
  void plane_vertices(const float* v, const std::uint8_t* s, const Row* rows, int k, Index* xs, Index* ys) {
    const int nx = nx_;
    for (int j = 0; j < ny_; ++j) {
      const std::uint8_t* sj = s + std::size_t(j) * nx;
      const float* vj = v + std::size_t(j) * nx;
      const Row& r = rows[j];
      if (r.last >= 0) {
        Index* xj = xs + std::size_t(j) * (nx - 1);
        for_each_difference(sj, sj + 1, r.first, r.last + 1,
                            [&](int i) { xj[i] = add(float(i) + crossing(vj[i], vj[i + 1]), float(j), float(k)); });
      }
      if (j + 1 < ny_) {
        const auto [i0, i1] = span(r, rows[j + 1], nx);
        Index* yj = ys + std::size_t(j) * nx;
        for_each_difference(sj, sj + nx, i0, i1,
                            [&](int i) { yj[i] = add(float(i), float(j) + crossing(vj[i], vj[i + nx]), float(k)); });
      }
    }
  }

  // The vertices on the crossed z edges between sample layers k and k + 1.
  void z_vertices(const float* lo, const float* hi, int k) {
    const int nx = nx_;
    for (int j = 0; j < ny_; ++j) {
      const auto [i0, i1] = span(rlo_[j], rhi_[j], nx);
      const std::size_t o = std::size_t(j) * nx;
      const float* a = lo + o;
      const float* b = hi + o;
      Index* zj = z_.data() + o;
      for_each_difference(slo_.data() + o, shi_.data() + o, i0, i1,
                          [&](int i) { zj[i] = add(float(i), float(j), float(k) + crossing(a[i], b[i])); });
    }
  }

  void triangles() {
    const FlatTable& t = flat_table();
    const int nx = nx_;
    for (int j = 0; j + 1 < ny_; ++j) {
      const Row* r[4] = {&rlo_[j], &rlo_[j + 1], &rhi_[j], &rhi_[j + 1]};
      const bool same_start = r[0]->s0 == r[1]->s0 && r[0]->s0 == r[2]->s0 && r[0]->s0 == r[3]->s0;
      const bool same_end = r[0]->s1 == r[1]->s1 && r[0]->s1 == r[2]->s1 && r[0]->s1 == r[3]->s1;
      int first = nx, last = -1;
      for (const Row* q : r) {
        first = std::min(first, q->first);
        last = std::max(last, q->last);
      }
      if (last < 0 && same_start) continue;  // four uniform rows of one sign: nothing here
      const int i0 = same_start ? first : 0;
      const int i1 = same_end ? last + 1 : nx - 1;
      const std::uint8_t* a0 = slo_.data() + std::size_t(j) * nx;
      const std::uint8_t* a1 = a0 + nx;
      const std::uint8_t* b0 = shi_.data() + std::size_t(j) * nx;
      const std::uint8_t* b1 = b0 + nx;
      // The vertex of cube edge e of cell i in this row is slots[e][i].
      const std::size_t xr = std::size_t(j) * (nx - 1), yr = std::size_t(j) * nx;
      const Index* const slots[12] = {&xlo_[xr], &xlo_[xr + nx - 1], &xhi_[xr], &xhi_[xr + nx - 1],
                                      &ylo_[yr], &ylo_[yr + 1],      &yhi_[yr], &yhi_[yr + 1],
                                      &z_[yr],   &z_[yr + 1],        &z_[yr + nx], &z_[yr + nx + 1]};
      // The row's corners go to a buffer first, then to the mesh at once.
      Index* w = row_.data();
      // Eight cells at a time: the signs are bytes of 0 or 1, so shifted by their corner
      // numbers and or-ed, each byte of the word is its cell's configuration.
      for (int i = i0; i < i1; i += 8) {
        std::uint64_t c = word(a0 + i) | word(a0 + i + 1) << 1 | word(a1 + i) << 2 | word(a1 + i + 1) << 3 |
                          word(b0 + i) << 4 | word(b0 + i + 1) << 5 | word(b1 + i) << 6 | word(b1 + i + 1) << 7;
        if (i1 - i < 8) {
          // Cells past the span count as outside.
          const std::uint64_t keep = (std::uint64_t(1) << (8 * (i1 - i))) - 1;
          if ((c & keep) == keep) continue;  // all inside
          c &= keep;
        } else if (c == ~std::uint64_t(0)) {
          continue;
        }
        for (int cell = i; c; c >>= 8, ++cell) {
          const int config = int(c & 0xff);
          if (config == 0 || config == 255) continue;
          const std::uint8_t* e = t.edges[config];
          for (int n = 0, m = 3 * t.count[config]; n < m; ++n) *w++ = slots[e[n]][cell];
        }
      }
      out_.corners.insert(out_.corners.end(), row_.data(), w);
    }
  }

  float iso_;
  float origin_[3], spacing_;
  Mesh& out_;
  int nx_, ny_;
  std::vector<Index> xlo_, xhi_, ylo_, yhi_, z_;
  std::vector<std::uint8_t> slo_, shi_;
  std::vector<Row> rlo_, rhi_;
  std::vector<Index> row_;
};

// Spawns OpenMP tasks that call work(r) for r in [0, rows), 16 rows to a task, each with
// its own copy of `work`; the caller waits for them (taskwait). (Plain tasks: clang 14
// fails to compile a taskloop in the lambda that spawns them.)
template <class F>
void spawn_rows(int rows, F work) {
  for (int r0 = 0; r0 < rows; r0 += 16) {
    const int r1 = std::min(rows, r0 + 16);
#pragma omp task default(none) firstprivate(r0, r1, work)
    for (int r = r0; r < r1; ++r) work(r);
  }
}

void finish_faces(Mesh& m) {
  const std::size_t F = m.corners.size() / 3;
  m.face_offsets.resize(F + 1);
  for (std::size_t f = 0; f <= F; ++f) m.face_offsets[f] = Index(3 * f);
}

void check_grid(const Grid& g) {
  for (int n : g.samples)
    if (n < 2) throw InvalidInput("the grid needs at least 2 samples along each axis");
  if (!(g.spacing > 0) || !g.origin.allFinite()) throw InvalidInput("the grid needs a positive spacing");
}

}  // namespace

Grid make_grid(const BoundingBox& bounds, int resolution) {
  if (bounds.empty() || !bounds.min.allFinite() || !bounds.max.allFinite())
    throw InvalidInput("bounds: need finite min and max");
  if (resolution < 1) throw InvalidInput("resolution must be at least 1");
  const Vec3d size = bounds.max - bounds.min;
  if (!(size.maxCoeff() > 0)) throw InvalidInput("bounds: the box is empty");
  Grid g;
  g.spacing = size.maxCoeff() / resolution;
  for (int a = 0; a < 3; ++a) g.samples[a] = std::max(2, int(std::ceil(size[a] / g.spacing - 1e-9)) + 1);
  // Centred on the box.
  const Vec3d span(g.spacing * (g.samples[0] - 1), g.spacing * (g.samples[1] - 1), g.spacing * (g.samples[2] - 1));
  g.origin = 0.5 * (bounds.min + bounds.max) - 0.5 * span;
  return g;
}

const std::vector<std::array<std::uint8_t, 3>>& case_triangles(int configuration) { return table().at(configuration); }

std::array<int, 2> edge_corners(int e) { return {kEdgeCorners[e][0], kEdgeCorners[e][1]}; }

Mesh marching_cubes(const float* values, const Grid& grid, double iso, Progress& progress) {
  check_grid(grid);
  Mesh out;
  LayerExtractor ex(grid, iso, out);
  const std::size_t layer = std::size_t(grid.samples[0]) * grid.samples[1];
  for (int k = 0; k + 1 < grid.samples[2]; ++k) {
    if ((k & 7) == 0) progress.update("marching cubes", double(k) / (grid.samples[2] - 1));
    ex.layer(values + k * layer, values + (k + 1) * layer, k);
  }
  finish_faces(out);
  return out;
}

Mesh marching_cubes(const Node& field, const Grid& grid, double iso, double gradient_step, Progress& progress,
                    ExtractStats* stats, bool normals) {
  check_grid(grid);
  constexpr int B = 4;  // cells per block side
  constexpr int kMaxBlocks = 4096;
  if ((grid.samples[0] - 2) / B + 1 > kMaxBlocks) throw InvalidInput("the grid is too wide (more than 16384 cells along x)");
  const int nx = grid.samples[0], ny = grid.samples[1], nz = grid.samples[2];
  const int bx = (nx - 2) / B + 1, by = (ny - 2) / B + 1, bz = (nz - 2) / B + 1;
  // Block states: 0 active (sampled), ±1 skipped with the sign of the field there.
  std::vector<std::int8_t> block(std::size_t(bx) * by * bz, 0);
  ExtractStats st;
  st.samples = grid.num_samples();
  st.blocks = block.size();
  std::uint64_t skipped = 0;
  const bool bound = field.is_distance_bound();
  const double h = grid.spacing;
  if (bound) {
    progress.update("skip empty space", 0.0);
#pragma omp parallel for schedule(dynamic, 4) reduction(+ : skipped)
    for (int kb = 0; kb < bz; ++kb)
      for (int jb = 0; jb < by; ++jb)
        for (int ib = 0; ib < bx; ++ib) {
          const int i0 = ib * B, j0 = jb * B, k0 = kb * B;
          const int i1 = std::min(i0 + B, nx - 1), j1 = std::min(j0 + B, ny - 1), k1 = std::min(k0 + B, nz - 1);
          const Vec3d lo = grid.point(i0, j0, k0), hi = grid.point(i1, j1, k1);
          const double d = field.value(0.5 * (lo + hi)) - iso;
          const double reach = 0.5 * (hi - lo).norm() * (1 + 1e-6) + 1e-12 * (1 + grid.spacing);
          if (std::abs(d) > reach) {
            block[(std::size_t(kb) * by + jb) * bx + ib] = d > 0 ? 1 : -1;
            ++skipped;
          }
        }
  }
  st.blocks_skipped = skipped;
  // The blocks holding sample index s along an axis of `nb` blocks: s / B, and s / B − 1 on
  // a block boundary.
  auto blocks_of = [](int s, int nb, int out[2]) {
    int n = 0;
    if (s / B < nb) out[n++] = s / B;
    if (s % B == 0 && s / B - 1 >= 0 && s / B - 1 < nb) out[n++] = s / B - 1;
    return n;
  };
  const std::size_t layer_size = std::size_t(nx) * ny;
  // Sampling runs a layer ahead of extraction: while one thread extracts the cells between
  // sample layers k and k + 1, the others (OpenMP tasks) sample layer k + 2, and the
  // extracting thread joins them when it is done. Three layers in turn, each with:
  struct Layer {
    std::vector<float> values;
    // Per row: ±1 when every block holding it is skipped (it is then left unwritten, wholly
    // on that side), 0 when it is sampled.
    std::vector<std::int8_t> uniform;
    // Per block of the layer's block rows: 0 when any block holding the layer there is
    // active, else the sign of the field there.
    std::vector<std::int8_t> plane;
    std::vector<std::uint32_t> evaluated;  // per row, samples evaluated
  } ring[3];
  for (Layer& l : ring) {
    l.values.resize(layer_size);
    l.uniform.resize(ny);
    l.plane.resize(std::size_t(bx) * by);
    l.evaluated.resize(ny);
  }
  // Skipped blocks that touch agree on their sign (their shared face holds no surface), so
  // combining states keeps any 0 and otherwise either sign.
  auto combine = [](std::int8_t a, std::int8_t b) -> std::int8_t { return a == 0 || b == 0 ? 0 : a; };
  std::uint64_t evaluated = 0;
  auto count_layer = [&](int k) {
    for (std::uint32_t c : ring[k % 3].evaluated) evaluated += c;
  };
  // Row j of sample layer k.
  auto sample_row = [&](int k, int j) {
    Layer& layer = ring[k % 3];
    int jbs[2] = {0, 0};
    const int njb = blocks_of(j, by, jbs);
    // Per block column: 0 when any block holding this row there is active, else its sign.
    std::int8_t column[kMaxBlocks];
    bool any_active = false;
    const std::int8_t* p0 = layer.plane.data() + std::size_t(jbs[0]) * bx;
    const std::int8_t* p1 = layer.plane.data() + std::size_t(jbs[njb - 1]) * bx;
    for (int ib = 0; ib < bx; ++ib) {
      column[ib] = combine(p0[ib], p1[ib]);
      any_active |= column[ib] == 0;
    }
    layer.uniform[j] = any_active ? 0 : column[0];
    layer.evaluated[j] = 0;
    if (!any_active) return;
    float* row = layer.values.data() + std::size_t(j) * nx;
    // Within active blocks, a distance bound also skips along the row: after a sample p
    // with |f(p) − iso| = d, a sample q whose own neighbours all lie within d of p (the
    // farthest, |q − p| + h away) is on p's side with every neighbour, so no crossed edge
    // touches it and it needs only that side: it gets p's sign at magnitude d − |q − p|,
    // which no interpolation ever reads. Crossed edges keep exact values at both ends, so
    // the mesh is the one dense sampling gives. Only half of d is trusted: a margin for
    // bounds that are nearly distances rather than strictly below them (a level set whose
    // |∇φ| drifted above 1 in motion, a blend's inside).
    std::uint32_t count = 0;
    int traced = -1;
    double traced_d = 0;
    auto eval = [&](int i) {
      if (traced >= 0) {
        const double gap = (i - traced) * h;
        if (gap + h < 0.5 * std::abs(traced_d)) {
          row[i] = float(iso + (traced_d > 0 ? 1 : -1) * (std::abs(traced_d) - gap));
          return;
        }
      }
      const double v = field.value(grid.point(i, j, k));
      row[i] = float(v);
      ++count;
      if (bound) {
        traced = i;
        traced_d = v - iso;
      }
    };
    // Column ib holds samples ib·B … ib·B + B (the last one shared with the next column).
    for (int ib = 0; ib < bx; ++ib) {
      const int s0 = ib * B, s1 = ib + 1 == bx ? nx - 1 : s0 + B - 1;
      if (column[ib] == 0) {
        for (int i = s0; i <= s1; ++i) eval(i);
        continue;
      }
      const float fill = float(iso) + (column[ib] > 0 ? 1e30f : -1e30f);  // no crossing can reach it
      if (ib > 0 && column[ib - 1] == 0) eval(s0);
      else row[s0] = fill;
      std::fill(row + s0 + 1, row + s1 + 1, fill);
    }
    layer.evaluated[j] = count;
  };
  // Spawns the tasks that sample layer k.
  auto sample_layer = [&](int k) {
    int kbs[2];
    const int nkb = blocks_of(k, bz, kbs);
    const std::size_t n = std::size_t(bx) * by;
    std::int8_t* plane = ring[k % 3].plane.data();
    for (std::size_t b = 0; b < n; ++b)
      plane[b] = nkb == 2 ? combine(block[kbs[0] * n + b], block[kbs[1] * n + b]) : block[kbs[0] * n + b];
    spawn_rows(ny, [&sample_row, k](int j) { sample_row(k, j); });
  };

  Mesh out;
  LayerExtractor ex(grid, iso, out);
  std::exception_ptr error;
#pragma omp parallel default(shared)
#pragma omp single
  {
    sample_layer(0);
    sample_layer(1);
#pragma omp taskwait
    count_layer(0);
    count_layer(1);
    for (int k = 0; k + 1 < nz && !error; ++k) {
      if (k + 2 < nz) sample_layer(k + 2);
      try {
        progress.update("marching cubes", double(k) / (nz - 1));
        const Layer &lo = ring[k % 3], &hi = ring[(k + 1) % 3];
        ex.layer(lo.values.data(), hi.values.data(), k, lo.uniform.data(), hi.uniform.data());
      } catch (...) {
        error = std::current_exception();
      }
#pragma omp taskwait
      if (k + 2 < nz) count_layer(k + 2);
    }
  }
  if (error) std::rethrow_exception(error);
  finish_faces(out);
  st.samples_evaluated = evaluated;
  if (normals) {
    progress.update("normals", 1.0);
    out.normals.values.resize(out.positions.size());
#pragma omp parallel for schedule(static)
    for (std::size_t v = 0; v < out.positions.size(); ++v) {
      const Vec3d g = gradient(field, out.positions[v].cast<double>(), gradient_step);
      out.normals.values[v] = g.norm() > 0 ? Vec3f(g.normalized().cast<float>()) : Vec3f(0, 0, 1);
    }
  }
  if (stats) *stats = st;
  return out;
}

}  // namespace facet::implicit
