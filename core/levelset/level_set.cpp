#include "core/levelset/level_set.h"

#include <algorithm>
#include <bit>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <unordered_map>

#include "core/analysis/analyze.h"
#include "core/analysis/distance.h"
#include "core/mesh/errors.h"
#include "core/mesh/union_find.h"

namespace facet::levelset {

namespace {

// Godunov's upwind |∇φ| from backward (a) and forward (b) differences on each axis, for a
// front moving outward (φ decreasing, `outward`) or inward. It is homogeneous: differences
// of φ, undivided, give h·|∇φ|.
inline double godunov(const double a[3], const double b[3], bool outward) {
  double s = 0;
  for (int d = 0; d < 3; ++d) {
    const double x = outward ? std::max(a[d], 0.0) : std::min(a[d], 0.0);
    const double y = outward ? std::min(b[d], 0.0) : std::max(b[d], 0.0);
    s += std::max(x * x, y * y);
  }
  return std::sqrt(s);
}

// Sizes a buffer whose contents are about to be overwritten: when it must grow, it is
// allocated afresh (nothing copied) with a quarter to spare, so a band that grows a little
// at each rebuild does not reallocate, and page-fault, its buffers every time. (The spare
// quarter costs no memory until it is used: untouched pages are not mapped.)
template <class T>
void fit(std::vector<T>& v, std::size_t n) {
  if (n > v.capacity()) {
    std::vector<T>().swap(v);
    v.reserve(n + n / 4);
  }
  v.resize(n);
}

// A field's values at the grid's samples, each computed once, when first asked for, in
// blocks allocated as the front reaches them: a morph toward a mesh costs one distance query
// per sample rather than one per sample and step. Thread-safe.
class SampleCache {
 public:
  SampleCache(const implicit::Node& field, const implicit::Grid& grid, const std::array<int, 3>& blocks)
      : field_(field), grid_(grid), nb_(blocks), blocks_(std::size_t(blocks[0]) * blocks[1] * blocks[2]) {}
  ~SampleCache() {
    for (auto& b : blocks_) delete[] b.load(std::memory_order_relaxed);
  }
  double operator()(int i, int j, int k) {
    std::atomic<float*>& slot = blocks_[(std::size_t(k / kBlock) * nb_[1] + j / kBlock) * nb_[0] + i / kBlock];
    float* block = slot.load(std::memory_order_acquire);
    if (!block) {
      float* fresh = new float[kBlockVoxels];
      std::fill(fresh, fresh + kBlockVoxels, std::numeric_limits<float>::quiet_NaN());
      if (slot.compare_exchange_strong(block, fresh, std::memory_order_acq_rel)) block = fresh;
      else delete[] fresh;  // another thread's block won
    }
    std::atomic_ref<float> v(block[local_index(i, j, k)]);
    float x = v.load(std::memory_order_relaxed);
    if (std::isnan(x)) {
      x = float(field_.value(grid_.point(i, j, k)));
      v.store(x, std::memory_order_relaxed);
    }
    return x;
  }

 private:
  const implicit::Node& field_;
  const implicit::Grid& grid_;
  std::array<int, 3> nb_;
  std::vector<std::atomic<float*>> blocks_;
};

// Where the faces' edges do not cancel as a chain (each edge used as often from u to v as
// from v to u): the mesh's holes, as one ball per cluster of such edges that share vertices
// (its vertices' centroid and, as radius, their farthest distance from it), and the edges
// themselves with how often they are left over (the chain's boundary). None: closed and
// consistently oriented (non-manifold edges allowed), so the winding number is an integer off
// the surface, constant between crossings.
struct Hole {
  Vec3d centre;
  double radius;
};
struct RimEdge {
  Vec3d a, b;
  int count;  // |uses from u to v − uses from v to u|
};
struct Rims {
  std::vector<Hole> holes;
  std::vector<RimEdge> edges;
};
Rims rims_of(const Mesh& mesh) {
  std::unordered_map<std::uint64_t, int> balance;
  balance.reserve(2 * mesh.corners.size());
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const auto c = mesh.face(f);
    for (std::size_t k = 0; k < c.size(); ++k) {
      const Index u = c[k], v = c[(k + 1) % c.size()];
      if (u == v) continue;
      balance[std::uint64_t(std::min(u, v)) << 32 | std::max(u, v)] += u < v ? 1 : -1;
    }
  }
  // The unbalanced edges' vertices, in pieces joined by those edges.
  Rims rims;
  UnionFind pieces(mesh.positions.size());
  std::vector<char> on_hole(mesh.positions.size(), 0);
  for (const auto& [edge, count] : balance) {
    if (count == 0) continue;
    const Index u = Index(edge >> 32), v = Index(edge & 0xffffffffu);
    on_hole[u] = on_hole[v] = 1;
    pieces.unite(u, v);
    rims.edges.push_back({mesh.positions[u].cast<double>(), mesh.positions[v].cast<double>(), std::abs(count)});
  }
  std::unordered_map<Index, std::vector<Index>> members;
  for (Index v = 0; v < Index(on_hole.size()); ++v)
    if (on_hole[v]) members[pieces.find(v)].push_back(v);
  for (const auto& [root, vs] : members) {
    Vec3d c = Vec3d::Zero();
    for (Index v : vs) c += mesh.positions[v].cast<double>();
    c /= double(vs.size());
    double r = 0;
    for (Index v : vs) r = std::max(r, (mesh.positions[v].cast<double>() - c).norm());
    rims.holes.push_back({c, r});
  }
  return rims;
}

// An upper bound of |∇w| for the generalised winding number w over the box [lo, hi], off the
// surface. The gradient of a surface's solid angle is a line integral over its boundary (the
// Biot–Savart law: ∇Ω(p) = ∮ (x − p) × dx / |x − p|³), and for a triangle soup the shared
// edges cancel, leaving the rim edges: |∇w| ≤ Σ count·length / (4π dist(p, edge)²), with the
// distance bounded below by the one between the box and the edge's box. Infinite where a rim
// edge's box meets [lo, hi].
double winding_gradient_bound(const std::vector<RimEdge>& edges, const Vec3d& lo, const Vec3d& hi) {
  double g = 0;
  for (const RimEdge& e : edges) {
    const Vec3d elo = e.a.cwiseMin(e.b), ehi = e.a.cwiseMax(e.b);
    const Vec3d gap = (elo - hi).cwiseMax(lo - ehi).cwiseMax(0.0);
    const double d2 = gap.squaredNorm();
    if (!(d2 > 0)) return std::numeric_limits<double>::infinity();
    g += e.count * (e.b - e.a).norm() / d2;
  }
  return g / (4 * std::numbers::pi);
}

}  // namespace

// ---------------------------------------------------------------- storage

LevelSet::LevelSet(const implicit::Grid& grid, int band) : grid_(grid), band_(band) {
  if (band != 0 && (band < 2 || band > kBlock))
    throw InvalidInput("narrow_band must be 0 (dense) or 2.." + std::to_string(kBlock) + " voxels");
  for (int d = 0; d < 3; ++d) nb_[d] = (grid.samples[d] + kBlock - 1) / kBlock;
  table_.assign(std::size_t(nb_[0]) * nb_[1] * nb_[2], -1);
  sign_.assign(table_.size(), 1);
  background_ = band_ ? float(band_ * grid_.spacing) : 1e30f;
  edge_blocks_.assign(2 * kBlockVoxels, background_);
  std::fill_n(edge_blocks_.begin(), kBlockVoxels, -background_);
  if (dense()) {
    // Every block active, all outside until set.
    blocks_.reserve(table_.size());
    for (int bk = 0; bk < nb_[2]; ++bk)
      for (int bj = 0; bj < nb_[1]; ++bj)
        for (int bi = 0; bi < nb_[0]; ++bi) {
          table_[block_index(bi, bj, bk)] = std::int32_t(blocks_.size());
          blocks_.push_back({bi, bj, bk});
        }
    data_.assign(blocks_.size() * kBlockVoxels, float(grid_.spacing * (grid_.samples[0] + grid_.samples[1] + grid_.samples[2])));
  }
}

std::size_t LevelSet::memory_bytes() const {
  return (data_.capacity() + spare_.capacity()) * sizeof(float) + table_.capacity() * sizeof(std::int32_t) +
         sign_.capacity() + blocks_.capacity() * sizeof(blocks_[0]);
}

double LevelSet::sample(const Vec3d& p) const {
  const Vec3d q = (p - grid_.origin) / grid_.spacing;
  int c[3];
  double t[3];
  for (int d = 0; d < 3; ++d) {
    const double x = std::clamp(q[d], 0.0, double(grid_.samples[d] - 1));
    c[d] = std::min(int(x), grid_.samples[d] - 2);
    t[d] = x - c[d];
  }
  // The eight corners (x fastest): read in place when they share a block (49 times in 64
  // for a point anywhere), else one by one.
  float v[8];
  if ((c[0] & 7) < 7 && (c[1] & 7) < 7 && (c[2] & 7) < 7) {
    const std::size_t b = block_index(c[0] >> 3, c[1] >> 3, c[2] >> 3);
    const std::int32_t slot = table_[b];
    if (slot < 0) {
      std::fill(v, v + 8, sign_[b] * background_);
    } else {
      const float* d = &data_[std::size_t(slot) * kBlockVoxels + std::size_t(local_index(c[0], c[1], c[2]))];
      constexpr int off[8] = {0, 1, kBlock, kBlock + 1, kBlock * kBlock, kBlock * kBlock + 1, kBlock * kBlock + kBlock,
                              kBlock * kBlock + kBlock + 1};
      for (int q = 0; q < 8; ++q) v[q] = d[off[q]];
    }
  } else {
    for (int q = 0; q < 8; ++q) v[q] = at(c[0] + (q & 1), c[1] + (q >> 1 & 1), c[2] + (q >> 2));
  }
  const double x00 = v[0] + t[0] * (v[1] - v[0]), x10 = v[2] + t[0] * (v[3] - v[2]);
  const double x01 = v[4] + t[0] * (v[5] - v[4]), x11 = v[6] + t[0] * (v[7] - v[6]);
  const double y0 = x00 + t[1] * (x10 - x00), y1 = x01 + t[1] * (x11 - x01);
  return y0 + t[2] * (y1 - y0);
}

double LevelSet::sample_cubic(const Vec3d& p) const {
  // Catmull–Rom in each axis: third order, far less smearing than trilinear over many steps.
  // Per axis, the four taps' clamped block and in-block offsets, so each of the 64 taps is
  // two additions and a table lookup.
  const Vec3d q = (p - grid_.origin) / grid_.spacing;
  double w[3][4];
  std::size_t block[3][4];
  int local[3][4];
  const std::size_t stride[3] = {1, std::size_t(nb_[0]), std::size_t(nb_[0]) * nb_[1]};
  for (int d = 0; d < 3; ++d) {
    const double x = std::clamp(q[d], 0.0, double(grid_.samples[d] - 1));
    const int c = std::min(int(x), grid_.samples[d] - 2);
    const double t = x - c, t2 = t * t, t3 = t2 * t;
    w[d][0] = 0.5 * (-t3 + 2 * t2 - t);
    w[d][1] = 0.5 * (3 * t3 - 5 * t2 + 2);
    w[d][2] = 0.5 * (-3 * t3 + 4 * t2 + t);
    w[d][3] = 0.5 * (t3 - t2);
    for (int o = 0; o < 4; ++o) {
      const int i = std::clamp(c + o - 1, 0, grid_.samples[d] - 1);
      block[d][o] = std::size_t(i >> 3) * stride[d];
      local[d][o] = (i & 7) << (3 * d);
    }
  }
  double v = 0;
  for (int z = 0; z < 4; ++z)
    for (int y = 0; y < 4; ++y) {
      const double wyz = w[1][y] * w[2][z];
      const std::size_t byz = block[1][y] + block[2][z];
      const int lyz = local[1][y] + local[2][z];
      double row = 0;
      for (int x = 0; x < 4; ++x) row += w[0][x] * block_value(byz + block[0][x], std::size_t(lyz + local[0][x]));
      v += wyz * row;
    }
  return v;
}

template <class F>
void LevelSet::for_each_active(F&& f) const {
  const long n = long(blocks_.size());
#pragma omp parallel for schedule(static)
  for (long s = 0; s < n; ++s) {
    const auto [bi, bj, bk] = blocks_[std::size_t(s)];
    for (int z = 0; z < kBlock; ++z)
      for (int y = 0; y < kBlock; ++y)
        for (int x = 0; x < kBlock; ++x)
          f(bi * kBlock + x, bj * kBlock + y, bk * kBlock + z, std::size_t(s) * kBlockVoxels + (z * kBlock + y) * kBlock + x);
  }
}

template <int H>
void LevelSet::gather(std::size_t s, float* out, const std::vector<std::uint8_t>& mask) const {
  constexpr int W = Stencil<H>::kWidth;
  // Only the rows the mask's samples reach: its rows' span along y and z, H more each side.
  int y0 = 0, y1 = W - 1, z0 = 0, z1 = W - 1;
  if (!mask.empty()) {
    std::uint64_t layer[kBlock], rows = 0;
    std::memcpy(layer, &mask[s * kBlockRows], sizeof layer);
    for (int z = kBlock - 1; z >= 0; --z)
      if (layer[z]) z0 = z, rows |= layer[z];
    for (int z = 0; z < kBlock; ++z)
      if (layer[z]) z1 = z + 2 * H;
    if (rows == 0) return;
    y0 = std::countr_zero(rows) / kBlock, y1 = (63 - std::countl_zero(rows)) / kBlock + 2 * H;
  }
  const auto [bi, bj, bk] = blocks_[s];
  const int nx = grid_.samples[0], ny = grid_.samples[1], nz = grid_.samples[2];
  const int i0 = bi * kBlock, j0 = bj * kBlock - H, k0 = bk * kBlock - H;
  const bool whole = i0 + kBlock <= nx;  // the block's own columns all in the grid
  // A row's values come from three blocks along x: the one holding the (clamped) samples
  // before it, its own and the one after. They change only where the row's (clamped) j or k
  // enters another block: looked up then, at most nine times.
  const int left = std::clamp(i0 - H, 0, nx - 1) >> 3, right = std::min(i0 + kBlock, nx - 1) >> 3;
  // An inactive block reads as a block of its side's edge value.
  auto source = [&](int bx, int by, int bz) -> const float* {
    const std::size_t b = block_index(bx, by, bz);
    const std::int32_t slot = table_[b];
    return slot >= 0 ? &data_[std::size_t(slot) * kBlockVoxels] : &edge_blocks_[sign_[b] > 0 ? kBlockVoxels : 0];
  };
  // Where each column of a row is read, clamped at the grid's walls.
  int centre[kBlock], before[H], after[H];
  for (int x = 0; x < kBlock; ++x) centre[x] = std::min(i0 + x, nx - 1) & 7;
  for (int x = 0; x < H; ++x) {
    before[x] = std::clamp(i0 - H + x, 0, nx - 1) & 7;
    after[x] = std::min(i0 + kBlock + x, nx - 1) & 7;
  }
  int jb = -1, kb = -1;
  const float *l = nullptr, *c = nullptr, *r = nullptr;
  for (int z = z0; z <= z1; ++z) {
    const int k = std::clamp(k0 + z, 0, nz - 1);
    for (int y = y0; y <= y1; ++y) {
      const int j = std::clamp(j0 + y, 0, ny - 1);
      if ((j >> 3) != jb || (k >> 3) != kb) {
        jb = j >> 3, kb = k >> 3;
        l = source(left, jb, kb), c = source(bi, jb, kb), r = source(right, jb, kb);
      }
      const int at = local_index(0, j, k);
      float* row = out + (z * W + y) * W;
      if (whole)
        for (int x = 0; x < kBlock; ++x) row[H + x] = c[at + x];
      else
        for (int x = 0; x < kBlock; ++x) row[H + x] = c[at + centre[x]];
      for (int x = 0; x < H; ++x) {
        row[x] = l[at + before[x]];
        row[H + kBlock + x] = r[at + after[x]];
      }
    }
  }
}

bool LevelSet::idle(const std::vector<std::uint8_t>& mask, std::size_t s) {
  if (mask.empty()) return false;
  const std::uint8_t* rows = &mask[s * kBlockRows];
  return std::all_of(rows, rows + kBlockRows, [](std::uint8_t r) { return r == 0; });
}

template <int H, class F>
void LevelSet::for_each_live(F&& f) const {
  const long n = long(blocks_.size());
#pragma omp parallel for schedule(static)
  for (long s = 0; s < n; ++s) {
    if (idle(live_, std::size_t(s))) continue;
    float pad[Stencil<H>::kVolume];
    gather<H>(std::size_t(s), pad, live_);
    const auto [bi, bj, bk] = blocks_[std::size_t(s)];
    for (int row = 0; row < kBlockRows; ++row) {
      const std::size_t first = std::size_t(s) * kBlockVoxels + std::size_t(row) * kBlock;
      const int y = row & (kBlock - 1), z = row / kBlock;
      const float* centre = pad + ((z + H) * Stencil<H>::kWidth + y + H) * Stencil<H>::kWidth + H;
      for (unsigned b = row_bits(live_, first); b; b &= b - 1) {
        const int x = std::countr_zero(b);
        f(bi * kBlock + x, bj * kBlock + y, bk * kBlock + z, first + std::size_t(x), Stencil<H>{centre + x});
      }
    }
  }
}

template <class F>
double LevelSet::step(F&& update) {
  // One pass: the update, clamped to the band, and how far the zero set moved (the largest
  // change next to it).
  fit(spare_, data_.size());
  const float close = float(1.5 * grid_.spacing);
  const float bound = dense() ? std::numeric_limits<float>::infinity() : background_;
  const long n = long(data_.size());
  float most = 0;
#pragma omp parallel for schedule(static) reduction(max : most)
  for (long q = 0; q < n; ++q) {
    const std::size_t slot = std::size_t(q);
    const auto& c = blocks_[slot / kBlockVoxels];
    const int l = int(slot % kBlockVoxels);
    const float old = data_[slot];
    const float v = std::clamp(float(update(c[0] * kBlock + (l & 7), c[1] * kBlock + (l >> 3 & 7), c[2] * kBlock + (l >> 6), old, slot)), -bound, bound);
    spare_[slot] = v;
    if (std::abs(old) < close) most = std::max(most, std::abs(v - old));
  }
  std::swap(data_, spare_);
  return most;
}

template <class F>
double LevelSet::stencil_step(F&& update, const std::vector<std::uint8_t>& mask, bool synced) {
  // As step(), from each block's padded copy (gather), over the live samples: a row's others
  // keep their values, and a block with none is copied whole, unless the spare buffer holds
  // them already (`synced`).
  fit(spare_, data_.size());
  const float close = float(1.5 * grid_.spacing);
  const float bound = dense() ? std::numeric_limits<float>::infinity() : background_;
  const long n = long(blocks_.size());
  constexpr int W = Stencil<1>::kWidth;
  float most = 0;
#pragma omp parallel for schedule(static) reduction(max : most)
  for (long s = 0; s < n; ++s) {
    const std::size_t base = std::size_t(s) * kBlockVoxels;
    if (idle(mask, std::size_t(s))) {
      if (!synced) std::copy_n(&data_[base], kBlockVoxels, &spare_[base]);
      continue;
    }
    float pad[Stencil<1>::kVolume];
    gather<1>(std::size_t(s), pad, mask);
    const auto [bi, bj, bk] = blocks_[std::size_t(s)];
    float* out = spare_.data();
    for (int row = 0; row < kBlockRows; ++row) {
      const std::size_t first = base + std::size_t(row) * kBlock;
      const unsigned bits = row_bits(mask, first);
      if (bits != 0xffu && !synced) std::copy_n(&data_[first], kBlock, out + first);
      const int y = row & (kBlock - 1), z = row / kBlock;
      const float* centre = pad + ((z + 1) * W + y + 1) * W + 1;
      for (unsigned b = bits; b; b &= b - 1) {
        const int x = std::countr_zero(b);
        const std::size_t slot = first + std::size_t(x);
        const float old = centre[x];
        const Stencil<1> st{centre + x};
        // At the band's edge value with its six neighbours: the schemes' differences all
        // vanish (offset, morph, curvature flow) or push it past the edge (the
        // reinitialisation), so it stays. (Never in a dense grid: its bound is infinite.)
        if (std::abs(old) >= bound && st.at<-1, 0, 0>() == old && st.at<1, 0, 0>() == old && st.at<0, -1, 0>() == old &&
            st.at<0, 1, 0>() == old && st.at<0, 0, -1>() == old && st.at<0, 0, 1>() == old) {
          out[slot] = old;
          continue;
        }
        const float v = std::clamp(float(update(bi * kBlock + x, bj * kBlock + y, bk * kBlock + z, old, slot, st)), -bound, bound);
        out[slot] = v;
        if (std::abs(old) < close) most = std::max(most, std::abs(v - old));
      }
    }
  }
  std::swap(data_, spare_);
  return most;
}

void LevelSet::mark_live(double motion) {
  // The samples with |φ| below the band's edge value, grown by r voxels along each axis in
  // turn (a box). As bits: one byte per row of a block (bit x of row (y, z)).
  live_.clear();
  if (dense()) return;
  // For motion: how far the front can go before the next mark (a rebuild), and one voxel of
  // the stencil. (The samples below the edge value move with the front: under an upwind
  // scheme those at the band's edge go below it as the front comes, one voxel a step; under
  // semi-Lagrangian advection the values travel with the flow. So reaching the front's
  // motion past them is enough.) For a reinitialisation of a field that may be far from a
  // distance (a steep one is below the edge value only close to its zero set): the band and
  // a voxel, all the distances it must fill in. At most a block: a row reaches at most one
  // block beyond on either side.
  const int r = std::min(motion > 0 ? int(std::ceil(motion / grid_.spacing)) + 1 : band_ + 1, kBlock);
  const long n = long(blocks_.size());
  std::vector<std::uint8_t>& from = live_scratch_;
  from.resize(blocks_.size() * kBlockRows);
  live_.resize(from.size());
#pragma omp parallel for schedule(static)
  for (long s = 0; s < n; ++s)
    for (int row = 0; row < kBlockRows; ++row) {
      const float* v = &data_[std::size_t(s) * kBlockVoxels + std::size_t(row) * kBlock];
      std::uint8_t bits = 0;
      for (int x = 0; x < kBlock; ++x) bits |= std::uint8_t(std::abs(v[x]) < background_) << x;
      from[std::size_t(s) * kBlockRows + std::size_t(row)] = bits;
    }
  // A block's mask as eight words, one per z: byte y of word z is row (y, z), bit x of it
  // sample x. Grown along x, y and z in turn, each from the last, a block with its two
  // neighbours along the axis (none outside the grid or the band: no bits).
  using Words = std::array<std::uint64_t, kBlock>;
  auto words = [&](const std::vector<std::uint8_t>& mask, long s, int axis, int side) {
    Words w{};
    std::array<int, 3> c = blocks_[std::size_t(s)];
    c[axis] += side;
    if (c[axis] < 0 || c[axis] >= nb_[axis]) return w;
    const std::int32_t b = table_[block_index(c[0], c[1], c[2])];
    if (b >= 0) std::memcpy(w.data(), &mask[std::size_t(b) * kBlockRows], sizeof w);
    return w;
  };
  // The bits below d in every byte (its complement: those at or above d).
  auto low = [](int d) { return (0x0101010101010101ull * ((1u << d) - 1u)); };
  auto grow = [&](const std::vector<std::uint8_t>& in, std::vector<std::uint8_t>& out, int axis) {
#pragma omp parallel for schedule(static)
    for (long s = 0; s < n; ++s) {
      const Words below = words(in, s, axis, -1), self = words(in, s, axis, 0), above = words(in, s, axis, 1);
      Words grown = self;
      for (int z = 0; z < kBlock; ++z)
        for (int t = 1; t <= r; ++t) {
          if (axis == 0) {
            // Bit x takes bit x − t (from the block below past the byte's start) and x + t.
            const std::uint64_t hi = ~low(t), keep = low(kBlock - t);
            grown[std::size_t(z)] |= ((self[std::size_t(z)] << t) & hi) | ((below[std::size_t(z)] >> (kBlock - t)) & ~hi) |
                                     ((self[std::size_t(z)] >> t) & keep) | ((above[std::size_t(z)] << (kBlock - t)) & ~keep);
          } else if (axis == 1) {
            // Byte y takes bytes y − t and y + t.
            const int bitsh = 8 * t;
            grown[std::size_t(z)] |= t == kBlock ? below[std::size_t(z)] | above[std::size_t(z)]
                                                 : (self[std::size_t(z)] << bitsh) | (below[std::size_t(z)] >> (64 - bitsh)) |
                                                       (self[std::size_t(z)] >> bitsh) | (above[std::size_t(z)] << (64 - bitsh));
          } else {
            // Word z takes words z − t and z + t.
            grown[std::size_t(z)] |= (z - t < 0 ? below[std::size_t(z - t + kBlock)] : self[std::size_t(z - t)]) |
                                     (z + t >= kBlock ? above[std::size_t(z + t - kBlock)] : self[std::size_t(z + t)]);
          }
        }
      std::memcpy(&out[std::size_t(s) * kBlockRows], grown.data(), sizeof grown);
    }
  };
  grow(from, live_, 0);
  grow(live_, from, 1);
  grow(from, live_, 2);
}

void LevelSet::clamp_to_band() {
  if (dense()) return;
  const long n = long(data_.size());
#pragma omp parallel for schedule(static)
  for (long q = 0; q < n; ++q) data_[std::size_t(q)] = std::clamp(data_[std::size_t(q)], -background_, background_);
}

// ---------------------------------------------------------------- the band

void LevelSet::rebuild_band(Progress& progress, double motion) {
  const bool upkeep = motion > 0;
  // Reinitialisation steps carry distances 0.45 voxels each: from a field that may be far
  // from a distance, from the zero set across the whole band (2·band + 2 steps); in upkeep,
  // from the samples within two voxels of the zero set (which keep their values) to the
  // band's edge, the rest having been a distance before the last stretch of motion. (Blocks
  // activated in upkeep are farther from the front than the band reaches: the blocks around
  // the last front, where it still is, were active already.)
  const int reach = dense() ? 3 : band_;
  const int iterations = upkeep ? int(std::ceil((reach - 2) / 0.45)) + 2 : 2 * reach + 2;
  if (dense()) {
    reinit_iterations(iterations, &progress, false);
    return;
  }
  const float h = float(grid_.spacing);
  // Blocks the zero set passes through (a sample within one voxel of it)...
  std::vector<char> zero(blocks_.size(), 0);
  std::vector<std::int8_t> sign(blocks_.size(), 1);
  const long n = long(blocks_.size());
#pragma omp parallel for schedule(static)
  for (long s = 0; s < n; ++s) {
    const float* v = &data_[std::size_t(s) * kBlockVoxels];
    float lo = background_;
    double sum = 0;
    for (int q = 0; q < kBlockVoxels; ++q) {
      lo = std::min(lo, std::abs(v[q]));
      sum += v[q];
    }
    zero[std::size_t(s)] = lo <= 1.01f * h;
    sign[std::size_t(s)] = sum < 0 ? -1 : 1;
  }
  // ...and their 26 neighbours make the new band (it reaches ≥ 8 voxels past the zero set).
  std::vector<char> want(table_.size(), 0);
  for (std::size_t s = 0; s < blocks_.size(); ++s) {
    if (!zero[s]) continue;
    const auto [bi, bj, bk] = blocks_[s];
    for (int dk = -1; dk <= 1; ++dk)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int a = bi + di, b = bj + dj, c = bk + dk;
          if (a < 0 || b < 0 || c < 0 || a >= nb_[0] || b >= nb_[1] || c >= nb_[2]) continue;
          want[block_index(a, b, c)] = 1;
        }
  }
  // The new band in place, so only the blocks that change are written: blocks that stay keep
  // their slots; dropped ones free theirs, which blocks just activated take first; the
  // holes left are filled by moving blocks from the end, the blocks left are appended.
  std::vector<std::int32_t> holes;  // in slot order
  for (std::size_t s = 0; s < blocks_.size(); ++s) {
    const std::size_t b = block_index(blocks_[s][0], blocks_[s][1], blocks_[s][2]);
    if (want[b]) continue;
    sign_[b] = sign[s];  // dropped: keeps its side
    table_[b] = -1;
    holes.push_back(std::int32_t(s));
  }
  std::vector<char> fresh(blocks_.size(), 0);
  std::size_t next = 0;  // the first hole not filled
  for (int bk = 0; bk < nb_[2]; ++bk)
    for (int bj = 0; bj < nb_[1]; ++bj)
      for (int bi = 0; bi < nb_[0]; ++bi) {
        const std::size_t b = block_index(bi, bj, bk);
        if (!want[b] || table_[b] >= 0) continue;
        std::size_t slot;
        if (next < holes.size()) {
          slot = std::size_t(holes[next++]);
          blocks_[slot] = {bi, bj, bk};
        } else {
          slot = blocks_.size();
          blocks_.push_back({bi, bj, bk});
          fresh.push_back(0);
          if (data_.capacity() < blocks_.size() * kBlockVoxels) data_.reserve(blocks_.size() * kBlockVoxels * 5 / 4);
          data_.resize(blocks_.size() * kBlockVoxels);
        }
        table_[b] = std::int32_t(slot);
        fresh[slot] = 1;  // its distances come from the reinitialisation
        std::fill_n(&data_[slot * kBlockVoxels], kBlockVoxels, sign_[b] * background_);
      }
  std::vector<char> hole(blocks_.size(), 0);
  for (std::size_t q = next; q < holes.size(); ++q) hole[std::size_t(holes[q])] = 1;
  std::size_t end = blocks_.size();
  for (std::size_t q = next; q < holes.size(); ++q) {
    while (end > 0 && hole[end - 1]) --end;
    const std::size_t to = std::size_t(holes[q]), from = end - 1;
    if (to >= end) break;  // the holes left are past the end
    std::copy_n(&data_[from * kBlockVoxels], kBlockVoxels, &data_[to * kBlockVoxels]);
    blocks_[to] = blocks_[from];
    fresh[to] = fresh[from];
    table_[block_index(blocks_[to][0], blocks_[to][1], blocks_[to][2])] = std::int32_t(to);
    hole[to] = 0;
    --end;
  }
  blocks_.resize(end);
  fresh.resize(end);
  data_.resize(end * kBlockVoxels);
  mark_live(motion);
  reinit_iterations(iterations, &progress, false, &fresh);
}

// ---------------------------------------------------------------- sources

bool LevelSet::may_hold_surface(const implicit::Node& field, int bi, int bj, int bk, double& centre_value) const {
  const double h = grid_.spacing;
  const Vec3d c = grid_.point(bi * kBlock, bj * kBlock, bk * kBlock) + Vec3d::Constant(0.5 * (kBlock - 1) * h);
  centre_value = field.value(c);
  const double half_diagonal = 0.5 * (kBlock - 1) * h * std::sqrt(3.0);
  return !field.is_distance_bound() || std::abs(centre_value) <= half_diagonal + background_;
}

void LevelSet::set_from(const implicit::Node& field, Progress& progress) {
  if (!dense()) {
    // Blocks that can hold the surface (all of them when the field is no distance bound).
    blocks_.clear();
    std::fill(table_.begin(), table_.end(), -1);
    for (int bk = 0; bk < nb_[2]; ++bk) {
      progress.update("activate", double(bk) / nb_[2]);
      for (int bj = 0; bj < nb_[1]; ++bj)
        for (int bi = 0; bi < nb_[0]; ++bi) {
          const std::size_t b = block_index(bi, bj, bk);
          double v = 0;
          const bool holds = may_hold_surface(field, bi, bj, bk, v);
          sign_[b] = v < 0 ? -1 : 1;
          if (!holds) continue;
          table_[b] = std::int32_t(blocks_.size());
          blocks_.push_back({bi, bj, bk});
        }
    }
    fit(data_, blocks_.size() * kBlockVoxels);  // (every value is set below)
  }
  for_each_active([&](int i, int j, int k, std::size_t slot) { data_[slot] = float(field.value(grid_.point(i, j, k))); });
  progress.update("sample", 1.0);
  clamp_to_band();
  rebuild_band(progress);
}

void LevelSet::set_from_mesh(const Mesh& mesh, Progress& progress) {
  const auto triangles = triangle_soup(mesh);
  if (triangles.empty()) throw InvalidInput("the mesh has no faces to take distances to");
  // One hierarchy answers both: the nearest triangle, and the winding number for the sign.
  const WindingNumber winding(triangles);
  const double h = grid_.spacing;
  // Blocks within the band of the surface, by the distance at their centre.
  const double half_diagonal = 0.5 * (kBlock - 1) * h * std::sqrt(3.0);
  const long nblocks = long(table_.size());
  std::vector<char> in_band(table_.size(), 1);
  std::vector<std::int8_t> side(table_.size(), 1);
  progress.update("distance", 0);
#pragma omp parallel for schedule(dynamic, 16)
  for (long b = 0; b < nblocks; ++b) {
    const int bi = int(b % nb_[0]), bj = int(b / nb_[0] % nb_[1]), bk = int(b / (long(nb_[0]) * nb_[1]));
    const Vec3d c = grid_.point(bi * kBlock, bj * kBlock, bk * kBlock) + Vec3d::Constant(0.5 * (kBlock - 1) * h);
    in_band[std::size_t(b)] = dense() || winding.distance(c, 2 * (half_diagonal + background_)) <= half_diagonal + background_;
    if (!in_band[std::size_t(b)]) side[std::size_t(b)] = winding(c) > 0.5 ? -1 : 1;
  }
  progress.update("distance", 0.1);
  if (!dense()) {
    blocks_.clear();
    std::fill(table_.begin(), table_.end(), -1);
    for (int bk = 0; bk < nb_[2]; ++bk)
      for (int bj = 0; bj < nb_[1]; ++bj)
        for (int bi = 0; bi < nb_[0]; ++bi) {
          const std::size_t b = block_index(bi, bj, bk);
          sign_[b] = side[b];
          if (!in_band[b]) continue;
          table_[b] = std::int32_t(blocks_.size());
          blocks_.push_back({bi, bj, bk});
        }
    fit(data_, blocks_.size() * kBlockVoxels);  // (every value is set below)
  }
  // Exact distances, signed by the winding number, block by block (a dense grid's out to 3
  // blocks, and that distance beyond).
  //
  // A closed surface's winding number is constant off the surface: two neighbouring samples,
  // h apart, share it when either is farther than h from every triangle (the segment between
  // them stays in that sample's empty ball). So on a closed mesh the sign is evaluated once
  // per region of the block and spread to the neighbours that rule allows: only the samples
  // within a voxel of the surface need their own. An open mesh (the bunny's holes) has a
  // winding number that varies off the surface and crosses ½ across each hole too, on a
  // surface spanning its rim; away from the holes it crosses ½ only at the mesh, so the same
  // spreading holds there. In blocks that meet a ball of twice a hole's radius around it (a
  // margin for how far the spanning surface bulges) a sign spreads only as far as w's
  // distance from ½ allows: each step of h along an empty segment changes w by at most h
  // times the bound on |∇w| that the rim edges give (winding_gradient_bound), so a neighbour
  // is on the same side while that distance, less a step's change per step, stays above 0.
  const Rims rims = rims_of(mesh);
  auto near_hole = [&](int bi, int bj, int bk) {
    const Vec3d lo = grid_.point(bi * kBlock, bj * kBlock, bk * kBlock) - Vec3d::Constant(h);
    const Vec3d hi = lo + Vec3d::Constant((kBlock + 1) * h);
    for (const Hole& hole : rims.holes)
      if ((hole.centre.cwiseMax(lo).cwiseMin(hi) - hole.centre).norm() <= 2 * hole.radius) return true;
    return false;
  };
  const double reach = dense() ? 3 * kBlock * h : double(background_);
  const double spread = h * (1 + 1e-9);
  const long n = long(blocks_.size());
  std::atomic<long> done{0};
  std::atomic<bool> stop{false};
#pragma omp parallel for schedule(dynamic, 1)
  for (long s = 0; s < n; ++s) {
    if (stop.load(std::memory_order_relaxed)) continue;
    const auto [bi, bj, bk] = blocks_[std::size_t(s)];
    auto point = [&, bi = bi, bj = bj, bk = bk](int q) {
      return grid_.point(bi * kBlock + (q & 7), bj * kBlock + (q >> 3 & 7), bk * kBlock + (q >> 6));
    };
    // How much w can change over one step of h within the block (0: signs spread freely).
    double step_change = 0;
    if (near_hole(bi, bj, bk)) {
      const Vec3d lo = point(0), hi = point(kBlockVoxels - 1);
      step_change = h * winding_gradient_bound(rims.edges, lo, hi);
    }
    double dist[kBlockVoxels];
    std::int8_t side[kBlockVoxels] = {};
    double margin[kBlockVoxels];  // a lower bound of |w − ½| (where step_change > 0)
    // The hierarchy's leaves near each eighth of the block (4³ samples), once; each sample's
    // search starts from the leaf that held its neighbour's nearest triangle (the previous
    // one along the row). Where there are many (a dense grid's reach of three blocks), each
    // sample descends the hierarchy instead.
    std::vector<std::uint32_t> leaves;
    constexpr int kHalf = kBlock / 2;
    for (int part = 0; part < 8; ++part) {
      const int x0 = (part & 1) * kHalf, y0 = (part >> 1 & 1) * kHalf, z0 = (part >> 2) * kHalf;
      const int corner = (z0 * kBlock + y0) * kBlock + x0;
      winding.leaves_near(point(corner), point(corner + ((kHalf - 1) * kBlock + kHalf - 1) * kBlock + kHalf - 1), reach, leaves);
      std::size_t start = 0;
      for (int z = z0; z < z0 + kHalf; ++z)
        for (int y = y0; y < y0 + kHalf; ++y)
          for (int x = x0; x < x0 + kHalf; ++x) {
            const int q = (z * kBlock + y) * kBlock + x;
            dist[q] = leaves.size() <= 256 ? winding.distance(point(q), reach, leaves, &start) : winding.distance(point(q), reach);
          }
    }
    int stack[6 * kBlockVoxels];
    for (int q = 0; q < kBlockVoxels; ++q) {
      if (side[q] != 0) continue;
      const double w = winding(point(q));
      side[q] = w > 0.5 ? -1 : 1;
      margin[q] = std::abs(w - 0.5);
      if (!(step_change < margin[q])) continue;
      int top = 0;
      stack[top++] = q;
      while (top > 0) {
        const int a = stack[--top];
        const double left = margin[a] - step_change;  // the neighbours' bound
        const int x = a & 7, y = a >> 3 & 7, z = a >> 6;
        const int nbr[6] = {x > 0 ? a - 1 : -1, x < 7 ? a + 1 : -1, y > 0 ? a - 8 : -1, y < 7 ? a + 8 : -1, z > 0 ? a - 64 : -1, z < 7 ? a + 64 : -1};
        for (int b : nbr)
          if (b >= 0 && (side[b] == 0 || (step_change > 0 && margin[b] < left)) && (dist[a] > spread || dist[b] > spread)) {
            // (A sample reached again with a larger margin spreads again, farther.)
            side[b] = side[a];
            margin[b] = left;
            if ((step_change == 0 || step_change < left) && top < int(std::size(stack))) stack[top++] = b;
          }
      }
    }
    float* out = &data_[std::size_t(s) * kBlockVoxels];
    for (int q = 0; q < kBlockVoxels; ++q) out[q] = float(side[q] * dist[q]);
    const long k = ++done;
    if (k % 64 == 0 && progress.cancelled()) stop = true;
  }
  progress.check();
  progress.update("distance", 1.0);
  clamp_to_band();  // exact already: no reinitialisation
}

void LevelSet::csg(Csg op, const implicit::Node& field, Progress& progress) {
  if (!dense()) {
    // The scene's surface may lie where the band is not: activate the blocks it crosses.
    for (int bk = 0; bk < nb_[2]; ++bk)
      for (int bj = 0; bj < nb_[1]; ++bj)
        for (int bi = 0; bi < nb_[0]; ++bi) {
          const std::size_t b = block_index(bi, bj, bk);
          if (table_[b] >= 0) continue;
          double f = 0;
          if (may_hold_surface(field, bi, bj, bk, f)) {
            table_[b] = std::int32_t(blocks_.size());
            blocks_.push_back({bi, bj, bk});
            data_.insert(data_.end(), kBlockVoxels, sign_[b] * background_);
          } else {
            // Wholly on one side of the scene's surface: the result's side follows.
            const bool in_self = sign_[b] < 0, in_scene = f < 0;
            const bool in = op == Csg::Union ? (in_self || in_scene) : op == Csg::Intersection ? (in_self && in_scene) : (in_self && !in_scene);
            sign_[b] = in ? -1 : 1;
          }
        }
  }
  step([&](int i, int j, int k, float phi, std::size_t) {
    const double f = field.value(grid_.point(i, j, k));
    return op == Csg::Union ? std::min<double>(phi, f) : op == Csg::Intersection ? std::max<double>(phi, f) : std::max<double>(phi, -f);
  });
  progress.update("csg", 1.0);
  rebuild_band(progress);
}

// ---------------------------------------------------------------- reinitialisation

void LevelSet::reinit_iterations(int iterations, Progress* progress, bool subcell, const std::vector<char>* fresh) {
  const double h = grid_.spacing;
  // One pass over φ₀ (the values now) for what the iterations need of it, one value per
  // sample: its smoothed sign S(φ₀) = φ₀ / √(φ₀² + h²), or, Russo–Smereka, for the samples
  // next to the interface (`pinned` bits), their distance estimate D = φ₀ / |∇φ₀|, which
  // they move to so the zero set stays where it is. Samples that keep their values (upkeep,
  // below) leave the iterations' mask; so do those outside live_.
  fit(reinit_value_, data_.size());
  if (live_.empty())
    reinit_mask_.assign(blocks_.size() * kBlockRows, 0xffu);
  else
    reinit_mask_ = live_;
  reinit_pinned_.assign(blocks_.size() * kBlockRows, 0);
  for_each_live<2>([&](int, int, int, std::size_t slot, const Stencil<2>& st) {
    const double p = data_[slot];
    const std::size_t row = slot / kBlock;
    const std::uint8_t bit = std::uint8_t(1u << (slot % kBlock));
    reinit_value_[slot] = float(p / std::sqrt(p * p + h * h));
    const float nbr[6] = {st.at<-1, 0, 0>(), st.at<1, 0, 0>(), st.at<0, -1, 0>(), st.at<0, 1, 0>(), st.at<0, 0, -1>(), st.at<0, 0, 1>()};
    bool crossing = p == 0;
    for (float q : nbr) crossing |= (q < 0) != (p < 0);
    // (Not in a block just activated: its values are placeholders, the band's edge value.)
    const bool upkeep = !subcell && std::abs(p) < 2 * h && !(fresh && (*fresh)[slot / kBlockVoxels]);
    if (!crossing && !upkeep) return;
    const float far[6] = {st.at<-2, 0, 0>(), st.at<2, 0, 0>(), st.at<0, -2, 0>(), st.at<0, 2, 0>(), st.at<0, 0, -2>(), st.at<0, 0, 2>()};
    if (upkeep) {
      // Upkeep: the samples within two voxels of a sign change stay as they are. (Not every
      // |φ| < 2h: where φ has flattened out with no zero set near, it must become a
      // distance again, or the flat region would pass for the surface's neighbourhood.)
      bool close = crossing;
      for (float q : far) close |= (q < 0) != (p < 0);
      if (close) {
        reinit_mask_[row] &= std::uint8_t(~bit);
        return;
      }
    }
    if (!crossing) return;
    // Fourth-order central differences: second order ones bias D by O(h²κ²), which repeated
    // reinitialisations (every band rebuild) would add up into a drift of the surface.
    double g2 = 0;
    for (int d = 0; d < 3; ++d) {
      const double diff = (8.0 * (nbr[2 * d + 1] - nbr[2 * d]) - (far[2 * d + 1] - far[2 * d])) / 12.0;
      g2 += diff * diff;
    }
    reinit_value_[slot] = float(p * h / std::max(std::sqrt(g2), 1e-6 * h));
    reinit_pinned_[row] |= bit;
  });
  for (int it = 0; it < iterations; ++it) {
    if (progress && it % 4 == 0) progress->check();
    stencil_step([&](int, int, int, float c, std::size_t slot, const Stencil<1>& st) { return reinit_update(slot, c, st); }, reinit_mask_,
                 it > 0);
  }
}

double LevelSet::reinit_update(std::size_t slot, double c, const Stencil<1>& st) const {
  const double h = grid_.spacing;
  const double dt = 0.45 * h;
  const float v = reinit_value_[slot];  // see reinit_iterations
  // Pinned: toward D (whose sign is φ₀'s).
  if (reinit_pinned_[slot / kBlock] >> (slot % kBlock) & 1u) return c - 0.45 * ((v < 0 ? -1 : 1) * std::abs(c) - v);
  const double s = v;
  double a[3], b[3];
  one_sided(st, c, a, b);
  return c - dt * s * (godunov(a, b, s > 0) / h - 1);
}

LevelSet::StepReport LevelSet::reinitialize(int iterations, Progress& progress) {
  // In stretches of 10, each starting from the last one's φ: the first estimates of the
  // distance next to the zero set come from a φ that may be far from a distance.
  mark_live(0);
  for (int done = 0; done < iterations; done += 10) reinit_iterations(std::min(10, iterations - done), &progress, true);
  progress.update("reinitialize", 1.0);
  return {0.45 * grid_.spacing, iterations};
}

// ---------------------------------------------------------------- motion

namespace {
// Runs `steps` steps of `one`, rebuilding the band whenever the front may have moved
// `budget`, and after the last step (once: not again right after a rebuild). `one(synced)`
// returns how far the front moved at most; `synced`: the step before was one of these, with
// no rebuild since (see stencil_step). `rebuild(last)` is told whether more steps follow.
template <class Step, class Rebuild>
void run_steps(int steps, double budget, const char* stage, Progress& progress, Step&& one, Rebuild&& rebuild) {
  double moved = 0;
  bool pending = false;  // steps since the last rebuild
  for (int s = 0; s < steps; ++s) {
    progress.update(stage, double(s) / steps);
    moved += one(pending);
    pending = true;
    if (moved >= budget) {
      rebuild(s + 1 == steps);
      moved = 0;
      pending = false;
    }
  }
  if (pending) rebuild(true);
}
}  // namespace

template <class F, class Trim>
void LevelSet::move_front(int steps, const char* stage, Progress& progress, F&& update, Trim&& trim) {
  const double budget = motion_budget(true);
  mark_live(budget);
  trim();
  run_steps(steps, budget, stage, progress, [&](bool synced) { return stencil_step(update, live_, synced); },
            [&](bool last) {
              rebuild_band(progress, last ? settled() : budget);
              if (!last) trim();
            });
}

LevelSet::StepReport LevelSet::offset(double distance, Progress& progress) {
  const double h = grid_.spacing;
  if (distance == 0) return {};
  const bool outward = distance > 0;
  const int steps = int(std::ceil(std::abs(distance) / (0.45 * h)));
  const double dt = std::abs(distance) / steps;  // speed 1: CFL dt ≤ 0.45 h
  // The samples behind the front at the band's edge value stay there (see below): they
  // leave live_, and blocks with nothing else go idle.
  auto drop_behind = [&] {
    if (live_.empty()) return;
    const float edge = outward ? -background_ : background_;
    const long n = long(blocks_.size());
#pragma omp parallel for schedule(static)
    for (long s = 0; s < n; ++s)
      for (int row = 0; row < kBlockRows; ++row) {
        const std::size_t first = std::size_t(s) * kBlockVoxels + std::size_t(row) * kBlock;
        std::uint8_t& bits = live_[first / kBlock];
        for (int x = 0; x < kBlock; ++x)
          if (outward ? data_[first + std::size_t(x)] <= edge : data_[first + std::size_t(x)] >= edge) bits &= std::uint8_t(~(1u << x));
      }
  };
  move_front(steps, outward ? "dilate" : "erode", progress, [&](int, int, int, float phi, std::size_t, const Stencil<1>& st) {
    // Behind the front at the band's edge value: no neighbour is past it, so the upwind
    // gradient is 0 and the sample stays.
    if (outward ? phi <= -background_ : phi >= background_) return double(phi);
    const double c = phi;
    double a[3], b[3];
    one_sided(st, c, a, b);
    return outward ? c - dt * godunov(a, b, true) / h : c + dt * godunov(a, b, false) / h;
  }, drop_behind);
  return {dt, steps};
}

LevelSet::StepReport LevelSet::morph(const implicit::Node& target, double time, Progress& progress) {
  const double h = grid_.spacing;
  if (time <= 0) return {};
  const double ramp = (dense() ? 3 : band_) * h;  // speed −φ_target / ramp, clamped to [−1, 1]
  const int steps = int(std::ceil(time / (0.45 * h)));
  const double dt = time / steps;
  SampleCache target_at(target, grid_, nb_);
  move_front(steps, "morph", progress, [&](int i, int j, int k, float phi, std::size_t, const Stencil<1>& st) {
    const double f = -std::clamp(target_at(i, j, k) / ramp, -1.0, 1.0);
    if (f == 0) return double(phi);
    const double c = phi;
    double a[3], b[3];
    one_sided(st, c, a, b);
    return c - dt * f * godunov(a, b, f > 0) / h;
  }, [] {});
  return {dt, steps};
}

LevelSet::StepReport LevelSet::mean_curvature_flow(int steps, double time, Progress& progress) {
  const double h = grid_.spacing;
  const double max_dt = 0.9 * h * h / 6;
  double dt = max_dt;
  if (steps <= 0) {
    if (time <= 0) return {};
    steps = int(std::ceil(time / max_dt));
    dt = time / steps;
  }
  move_front(steps, "smooth", progress, [&](int, int, int, float phi, std::size_t, const Stencil<1>& st) {
    const double c = phi;
    const double xm = st.at<-1, 0, 0>(), xp = st.at<1, 0, 0>(), ym = st.at<0, -1, 0>(), yp = st.at<0, 1, 0>();
    const double zm = st.at<0, 0, -1>(), zp = st.at<0, 0, 1>();
    const double px = (xp - xm) / (2 * h), py = (yp - ym) / (2 * h), pz = (zp - zm) / (2 * h);
    const double pxx = (xp - 2 * c + xm) / (h * h), pyy = (yp - 2 * c + ym) / (h * h), pzz = (zp - 2 * c + zm) / (h * h);
    const double pxy = (st.at<1, 1, 0>() - st.at<1, -1, 0>() - st.at<-1, 1, 0>() + st.at<-1, -1, 0>()) / (4 * h * h);
    const double pxz = (st.at<1, 0, 1>() - st.at<1, 0, -1>() - st.at<-1, 0, 1>() + st.at<-1, 0, -1>()) / (4 * h * h);
    const double pyz = (st.at<0, 1, 1>() - st.at<0, 1, -1>() - st.at<0, -1, 1>() + st.at<0, -1, -1>()) / (4 * h * h);
    const double g2 = px * px + py * py + pz * pz;
    if (g2 < 1e-12) return c;
    // κ|∇φ| with κ = ∇·(∇φ/|∇φ|), the sum of the principal curvatures.
    const double num = pxx * (py * py + pz * pz) + pyy * (px * px + pz * pz) + pzz * (px * px + py * py) -
                       2 * (px * py * pxy + px * pz * pxz + py * pz * pyz);
    return c + dt * num / g2;
  }, [] {});
  return {dt, steps};
}

LevelSet::StepReport LevelSet::advect(const std::function<Vec3d(const Vec3d&)>& velocity, double max_speed, double time,
                                      Progress& progress) {
  const double h = grid_.spacing;
  if (time <= 0 || max_speed <= 0) return {};
  // CFL 1 with the fastest speed where the band is (the field's bound elsewhere, dense).
  double fastest = max_speed;
  if (!dense()) {
    fastest = 0;
    for (const auto& b : blocks_)
      for (int c = 0; c < 8; ++c)
        fastest = std::max(fastest, velocity(grid_.point((b[0] + (c & 1)) * kBlock, (b[1] + (c >> 1 & 1)) * kBlock,
                                                         (b[2] + (c >> 2 & 1)) * kBlock)).norm());
    fastest = std::min(std::max(fastest, 1e-12), max_speed);
  }
  const int steps = int(std::ceil(time * fastest / h));
  const double dt = time / steps;
  run_steps(steps, motion_budget(), "advect", progress, [&](bool) { return advect_once(velocity, dt); },
            [&](bool last) { rebuild_band(progress, last ? settled() : motion_budget()); });
  return {dt, steps};
}

double LevelSet::advect_once(const std::function<Vec3d(const Vec3d&)>& velocity, double dt, bool cubic,
                             const std::function<Vec3d(int, int, int)>* at_sample) {
  return step([&](int i, int j, int k, float, std::size_t) {
    const Vec3d x = grid_.point(i, j, k);
    const Vec3d mid = x - 0.5 * dt * (at_sample ? (*at_sample)(i, j, k) : velocity(x));
    const Vec3d from = x - dt * velocity(mid);
    return cubic ? sample_cubic(from) : sample(from);
  });
}

void LevelSet::advect_step(const std::function<Vec3d(const Vec3d&)>& velocity, double max_speed, double dt,
                           Progress& progress, bool cubic, const std::function<Vec3d(int, int, int)>* at_sample) {
  if (dt <= 0) return;
  // A semi-Lagrangian step carries the clamped values along with the rest (a sample the front
  // nears takes the value from where the flow brings it), so what bounds a stretch of motion
  // between rebuilds is the active blocks: they hold at least kBlock − 1 voxels around the front of
  // the last rebuild, and a backtrace from the front of now must land inside them. Steps of
  // up to `reach` voxels, with a rebuild once the front has moved `reach` since the last one,
  // land within 2·reach ≤ kBlock − 1 of it. (Fewer resamplings also smear the surface less.)
  const double reach = std::min(double(band_ - 1), 0.5 * (kBlock - 1)) * grid_.spacing;
  const int steps = std::max(1, int(std::ceil(dt * max_speed / (dense() ? grid_.spacing : reach))));
  for (int s = 0; s < steps; ++s) {
    pending_motion_ += advect_once(velocity, dt / steps, cubic, at_sample);
    if (!dense() && pending_motion_ >= reach) {
      rebuild_band(progress, motion_budget());
      pending_motion_ = 0;
    }
  }
}

// ---------------------------------------------------------------- measures and output

LevelSet::Slice LevelSet::slice(int axis, double position, int scale) const {
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  const double h = grid_.spacing, step = h / scale;
  Slice out;
  out.width = std::max(1, (grid_.samples[u] - 1) * scale);
  out.height = std::max(1, (grid_.samples[v] - 1) * scale);
  const double u0 = grid_.origin[u], v0 = grid_.origin[v];
  const double u1 = u0 + out.width * step, v1 = v0 + out.height * step;
  auto point = [&](double a, double b) {
    Vec3d p;
    p[axis] = position;
    p[u] = a;
    p[v] = b;
    return p;
  };
  out.corners = {point(u0, v1), point(u1, v1), point(u1, v0), point(u0, v0)};
  // φ at the pixel centres (row 0 is the top: largest v).
  std::vector<double> phi(std::size_t(out.width) * out.height);
  const long rows = out.height;
#pragma omp parallel for schedule(static)
  for (long y = 0; y < rows; ++y)
    for (int x = 0; x < out.width; ++x)
      phi[std::size_t(y) * out.width + x] = sample(point(u0 + (x + 0.5) * step, v1 - (double(y) + 0.5) * step));
  out.range = dense() ? 0.0 : double(background_);
  if (dense())
    for (double p : phi) out.range = std::max(out.range, std::abs(p));
  if (!(out.range > 0)) out.range = h;
  out.rgba.resize(phi.size() * 4);
  auto srgb = [](float c) { return std::uint8_t(std::lround(255 * std::pow(std::clamp(double(c), 0.0, 1.0), 1 / 2.2))); };
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x) {
      const std::size_t i = std::size_t(y) * out.width + x;
      // The zero contour: a sign change to the right or below.
      const bool edge = (x + 1 < out.width && (phi[i] < 0) != (phi[i + 1] < 0)) ||
                        (y + 1 < out.height && (phi[i] < 0) != (phi[i + out.width] < 0));
      const Vec4f c = edge ? Vec4f(0, 0, 0, 1) : diverging_color(phi[i] / out.range);
      for (int k = 0; k < 3; ++k) out.rgba[4 * i + k] = srgb(c[k]);
      out.rgba[4 * i + 3] = 255;
    }
  return out;
}

double LevelSet::volume() const {
  const double h = grid_.spacing;
  const double cell = h * h * h;
  double inside = 0;
  std::vector<double> per(blocks_.size(), 0);
  const long n = long(blocks_.size());
#pragma omp parallel for schedule(static)
  for (long s = 0; s < n; ++s) {
    const auto [bi, bj, bk] = blocks_[std::size_t(s)];
    double sum = 0;
    for (int z = 0; z < kBlock; ++z)
      for (int y = 0; y < kBlock; ++y)
        for (int x = 0; x < kBlock; ++x) {
          const int i = bi * kBlock + x, j = bj * kBlock + y, k = bk * kBlock + z;
          if (i >= grid_.samples[0] || j >= grid_.samples[1] || k >= grid_.samples[2]) continue;
          sum += std::clamp(0.5 - data_[std::size_t(s) * kBlockVoxels + (z * kBlock + y) * kBlock + x] / h, 0.0, 1.0);
        }
    per[std::size_t(s)] = sum;
  }
  for (double v : per) inside += v;
  for (int bk = 0; bk < nb_[2]; ++bk)
    for (int bj = 0; bj < nb_[1]; ++bj)
      for (int bi = 0; bi < nb_[0]; ++bi) {
        const std::size_t b = block_index(bi, bj, bk);
        if (table_[b] >= 0 || sign_[b] > 0) continue;
        const auto count = [&](int bc, int d) { return std::min(kBlock, grid_.samples[d] - bc * kBlock); };
        inside += double(count(bi, 0)) * count(bj, 1) * count(bk, 2);
      }
  return inside * cell;
}

double LevelSet::gradient_error() const {
  const double h = grid_.spacing;
  const double within = (dense() ? 3 : band_ - 1) * h;
  double sum = 0;
  std::uint64_t count = 0;
  const long n = long(blocks_.size());
#pragma omp parallel for schedule(static) reduction(+ : sum, count)
  for (long s = 0; s < n; ++s) {
    const auto [bi, bj, bk] = blocks_[std::size_t(s)];
    for (int z = 0; z < kBlock; ++z)
      for (int y = 0; y < kBlock; ++y)
        for (int x = 0; x < kBlock; ++x) {
          const int i = bi * kBlock + x, j = bj * kBlock + y, k = bk * kBlock + z;
          if (i < 1 || j < 1 || k < 1 || i >= grid_.samples[0] - 1 || j >= grid_.samples[1] - 1 || k >= grid_.samples[2] - 1) continue;
          const std::size_t slot = std::size_t(s) * kBlockVoxels + std::size_t((z * kBlock + y) * kBlock + x);
          if (std::abs(data_[slot]) >= within) continue;
          const double gx = (near<1, 0, 0>(i, j, k, slot) - near<-1, 0, 0>(i, j, k, slot)) / (2 * h);
          const double gy = (near<0, 1, 0>(i, j, k, slot) - near<0, -1, 0>(i, j, k, slot)) / (2 * h);
          const double gz = (near<0, 0, 1>(i, j, k, slot) - near<0, 0, -1>(i, j, k, slot)) / (2 * h);
          sum += std::abs(std::sqrt(gx * gx + gy * gy + gz * gz) - 1);
          ++count;
        }
  }
  return count ? sum / double(count) : 0;
}

// The level set as a scene node, so the implicit module's marching cubes (with its block
// skipping: φ is a clamped distance) meshes it.
class LevelSetField final : public implicit::Node {
 public:
  explicit LevelSetField(const LevelSet& ls) : ls_(ls) {}
  double value(const Vec3d& p) const override { return ls_.sample(p); }
  bool is_distance_bound() const override { return true; }
  std::optional<BoundingBox> bounds() const override {
    const auto& g = ls_.grid();
    return BoundingBox{g.origin, g.point(g.samples[0] - 1, g.samples[1] - 1, g.samples[2] - 1)};
  }
  std::string kind() const override { return "levelset"; }

 private:
  const LevelSet& ls_;
};

Mesh LevelSet::extract(Progress& progress, implicit::ExtractStats* stats) const {
  return implicit::marching_cubes(LevelSetField(*this), grid_, 0.0, grid_.spacing, progress, stats);
}

// ---------------------------------------------------------------- velocity fields

Velocity constant_velocity(const Vec3d& v) {
  return {[v](const Vec3d&) { return v; }, v.norm()};
}

Velocity rotation_velocity(const Vec3d& center, const Vec3d& axis, double degrees_per_time, const BoundingBox& domain) {
  if (!(axis.norm() > 0)) throw InvalidInput("rotation: the axis must not be zero");
  const Vec3d w = axis.normalized() * (degrees_per_time * std::numbers::pi / 180);
  double reach = 0;
  for (int c = 0; c < 8; ++c) {
    const Vec3d p((c & 1) ? domain.max.x() : domain.min.x(), (c & 2) ? domain.max.y() : domain.min.y(),
                  (c & 4) ? domain.max.z() : domain.min.z());
    reach = std::max(reach, (p - center).norm());
  }
  return {[w, center](const Vec3d& p) { return Vec3d(w.cross(p - center)); }, w.norm() * reach};
}

Velocity swirl_velocity(const Vec3d& center, const Vec3d& axis, double strength, double radius) {
  if (!(axis.norm() > 0) || !(radius > 0)) throw InvalidInput("swirl: needs a non-zero axis and a radius > 0");
  const Vec3d a = axis.normalized();
  // max of r·exp(−r²/R²) is R/√(2e).
  return {[=](const Vec3d& p) {
            const Vec3d d = p - center;
            const Vec3d radial = d - a * a.dot(d);
            const double r2 = radial.squaredNorm();
            return Vec3d(strength * std::exp(-r2 / (radius * radius)) * a.cross(radial));
          },
          std::abs(strength) * radius / std::sqrt(2 * std::numbers::e)};
}

}  // namespace facet::levelset
