// Quadric error metric edge collapse: Garland and Heckbert 1997, "Surface Simplification
// Using Quadric Error Metrics"; constraint planes at boundaries as in their §6.
#include "core/remesh/decimate.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <Eigen/Cholesky>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <numbers>
#include <span>
#include <utility>

#include "core/mesh/big_vector.h"
#include "core/mesh/errors.h"
#include "core/mesh/halfedge_mesh.h"
#include "core/mesh/mesh_ops.h"
#include "core/remesh/fit.h"
#include "core/remesh/qem_lanes.h"

namespace facet {

namespace {

#if defined(__SSE2__)
// Two doubles for two edges, with what at_minimiser(), usable() and cheapest_along() ask of a
// number, lane by lane: the same IEEE operations as on one double, so the same bits.
struct Lanes {
  __m128d v;
  Lanes() = default;
  Lanes(double x) : v(_mm_set1_pd(x)) {}  // (for constants)
  explicit Lanes(__m128d x) : v(x) {}
  static Lanes of(const double& first, const double& second) { return Lanes(_mm_loadh_pd(_mm_load_sd(&first), &second)); }
  double lane(int k) const { return k == 0 ? _mm_cvtsd_f64(v) : _mm_cvtsd_f64(_mm_unpackhi_pd(v, v)); }
  friend Lanes operator+(Lanes a, Lanes b) { return Lanes(_mm_add_pd(a.v, b.v)); }
  friend Lanes operator-(Lanes a, Lanes b) { return Lanes(_mm_sub_pd(a.v, b.v)); }
  friend Lanes operator*(Lanes a, Lanes b) { return Lanes(_mm_mul_pd(a.v, b.v)); }
  friend Lanes operator/(Lanes a, Lanes b) { return Lanes(_mm_div_pd(a.v, b.v)); }
  friend Lanes lane_abs(Lanes a) { return Lanes(_mm_andnot_pd(_mm_set1_pd(-0.0), a.v)); }
  friend Lanes lane_max(Lanes a, Lanes b) { return Lanes(_mm_max_pd(a.v, b.v)); }
  // Comparisons: all bits set in the lanes where it holds.
  struct Mask {
    __m128d m;
    friend Mask operator&(Mask a, Mask b) { return {_mm_and_pd(a.m, b.m)}; }
    bool operator[](int k) const { return (_mm_movemask_pd(m) >> k) & 1; }
  };
  friend Mask operator<(Lanes a, Lanes b) { return {_mm_cmplt_pd(a.v, b.v)}; }
  friend Mask operator>(Lanes a, Lanes b) { return {_mm_cmpgt_pd(a.v, b.v)}; }
  friend Mask operator<=(Lanes a, Lanes b) { return {_mm_cmple_pd(a.v, b.v)}; }
  friend Mask operator!=(Lanes a, Lanes b) { return {_mm_cmpneq_pd(a.v, b.v)}; }
  friend Mask lane_finite(Lanes a) {  // (a − a is 0 for finite a, NaN otherwise)
    const __m128d z = _mm_sub_pd(a.v, a.v);
    return {_mm_cmpeq_pd(z, z)};
  }
  friend Lanes lane_select(Mask m, Lanes a, Lanes b) { return Lanes(_mm_or_pd(_mm_and_pd(m.m, a.v), _mm_andnot_pd(m.m, b.v))); }
  friend Mask lane_and_not(Mask a, Mask b) { return {_mm_andnot_pd(b.m, a.m)}; }
  friend Lanes lane_sqrt(Lanes a) { return Lanes(_mm_sqrt_pd(a.v)); }
  void store(double& first, double& second) const {
    _mm_storel_pd(&first, v);
    _mm_storeh_pd(&second, v);
  }
};
#endif

// Symmetric 4×4 quadric, upper triangle: xx xy xz xw yy yz yw zz zw ww.
struct Quadric {
  double q[10] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  static Quadric plane(const Vec3d& n, double d, double w) {
    Quadric r;
    const double a = n.x(), b = n.y(), c = n.z();
    r.q[0] = w * a * a; r.q[1] = w * a * b; r.q[2] = w * a * c; r.q[3] = w * a * d;
    r.q[4] = w * b * b; r.q[5] = w * b * c; r.q[6] = w * b * d;
    r.q[7] = w * c * c; r.q[8] = w * c * d; r.q[9] = w * d * d;
    return r;
  }
  Quadric& operator+=(const Quadric& o) {
    for (int i = 0; i < 10; ++i) q[i] += o.q[i];
    return *this;
  }
  friend Quadric operator+(Quadric a, const Quadric& b) { return a += b; }
  double eval(const Vec3d& p) const { return quadric_at(q, p.x(), p.y(), p.z()); }
};

// A planned collapse: its place in the order (the quadric error, or the view heuristic) and
// its edge, lower vertex first. Where it goes and what it costs are worked out again when it
// is made, which is for a fraction of the candidates only.
struct Candidate {
  Candidate() {}  // (uninitialised: a merge sizes its buffer before it writes it)
  Candidate(std::uint32_t k, Index a, Index b, std::uint32_t p) : key(k), u(a), v(b), born(p) {}
  std::uint32_t key;  // order_bits of the priority
  Index u, v;
  std::uint32_t born;  // the pass that planned it (0: before the first)
};

// A face around a vertex, in the vertex's face list: the face and the vertex's place in it,
// and the face's two other vertices in its order after the vertex. The collapse check reads a
// vertex's ring from its list alone, without going to the faces, which come at random: a
// quarter less time for the check.
struct Corner {
  Corner() {}  // (uninitialised: a collapse sizes the storage for a new list before it writes it)
  Corner(Index fk_, Index a_, Index b_) : fk(fk_), a(a_), b(b_) {}
  Index fk;    // face · 4 + the vertex's place in it (0, 1 or 2)
  Index a, b;  // the vertices after it in the face
  Index face() const { return fk >> 2; }
  int k() const { return int(fk & 3); }
};

// A sorted run of candidates.
struct Run {
  BigVector<Candidate> c;  // by key
  std::size_t head = 0;    // before it: gone
  std::size_t stop = 0;    // how far the passes went
  std::size_t reached = 0; // how far the last pass went
};

// Sorts by key(x), a 32-bit unsigned, stably: a radix sort, all digits counted in one read, and
// a digit that every key shares passed over (a pool bucket's keys share their top bits). Digits
// of 11 bits, or of 8 up to 4096 (clearing and adding up the counts of three 11-bit digits took
// longer than a fourth pass over so few); up to 128 by insertion (the new plans of a pass below
// the pool's threshold are mostly this few: spot 4-5% faster).
template <int kBits, class Vector, class Key>
void radix_sort_by(Vector& c, Vector& scratch, Key key) {
  using T = typename Vector::value_type;
  constexpr int kDigits = (32 + kBits - 1) / kBits;
  constexpr std::uint32_t kMask = (1u << kBits) - 1;
  std::array<std::array<std::size_t, kMask + 1>, kDigits> count{};
  for (const T& x : c) {
    const std::uint32_t k = key(x);
    for (int d = 0; d < kDigits; ++d) ++count[d][(k >> (kBits * d)) & kMask];
  }
  scratch.resize(c.size());
  const std::uint32_t first = key(c[0]);
  for (int d = 0; d < kDigits; ++d) {
    const int shift = kBits * d;
    auto& n = count[d];
    if (n[(first >> shift) & kMask] == c.size()) continue;  // (one digit for all)
    std::size_t sum = 0;
    for (std::size_t& k : n) sum += std::exchange(k, sum);
    for (const T& x : c) scratch[n[(key(x) >> shift) & kMask]++] = x;
    c.swap(scratch);
  }
}
template <class Vector, class Key>
void radix_sort(Vector& c, Vector& scratch, Key key) {
  using T = typename Vector::value_type;
  if (c.size() <= 128) {
    for (std::size_t i = 1; i < c.size(); ++i) {
      const T x = c[i];
      std::size_t j = i;
      for (; j > 0 && key(c[j - 1]) > key(x); --j) c[j] = c[j - 1];
      c[j] = x;
    }
  } else if (c.size() <= 4096) {
    radix_sort_by<8>(c, scratch, key);
  } else {
    radix_sort_by<11>(c, scratch, key);
  }
}

// A float's bits made monotone: a < b exactly where order_bits(a) < order_bits(b).
std::uint32_t order_bits(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, sizeof b);
  return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
}

void sort_by_key(BigVector<Candidate>& c, BigVector<Candidate>& scratch) {
  radix_sort(c, scratch, [](const Candidate& x) { return x.key; });
}

// Collapses are made in passes over the candidates in cost order. A collapse locks the
// vertices around it for the rest of its pass, so every collapse of a pass sees its
// neighbourhood as it was planned (the costs of its candidates are exact), but for those that
// cost nothing, which no new plan could undercut. The kept vertices' edges are planned again
// (on meshes within the caches when the pass ends, 2-3% faster than right after each collapse,
// with the same keys) and join the order when the pass ends. A pass goes no further in the
// order than a quarter of the collapses still needed, so it stays close to the
// cheapest-first order of one collapse at a time.
class Decimator {
 public:
  Decimator(const Mesh& input, const DecimateOptions& o) : opt_(o) {
    Mesh triangulated;  // only where the input has polygons, and only here
    if (!input.is_triangle_mesh()) triangulated = triangulate(input);
    const Mesh& tri = input.is_triangle_mesh() ? input : triangulated;
    if (tri.num_faces() >= (std::size_t(1) << 30)) throw InvalidInput("decimate takes fewer than 2^30 triangles");
    has_tex_ = !tri.texcoords.empty();
    has_col_ = !tri.colors.empty();
    tex_values_ = tri.texcoords.values;
    col_values_ = tri.colors.values;
    // The boundary: (u, v, w) for each face (u, v, w) whose edge u→v has no other face.
    std::vector<std::array<Index, 3>> rim;
    BigVector<std::array<Index, 2>> edges;  // each once, lower end first
    if (!load_manifold(tri, rim, edges)) {
      load_repaired(tri, rim);
      slot_.assign(P_.size(), 0);
      list_edges(edges);
    }
    const std::size_t V = P_.size();
    // Plane quadrics, and constraint planes along the boundary (through the edge,
    // perpendicular to its face).
    Q_.assign(V, Quadric{});
    auto unit_normal = [&](Index a, Index b, Index c, Vec3d& n) {
      n = (P_[b] - P_[a]).cross(P_[c] - P_[a]);
      const double len = n.norm();
      if (!(len > 0)) return false;
      n /= len;
      return true;
    };
    {
      // The faces' planes in blocks, four at a time where there is AVX2 (the scans 1.5-2.5%
      // faster: the square root and division of each face's normal waited one after another).
      constexpr std::size_t kBlock = 256;
      double plane[4 * kBlock];
      unsigned char ok[kBlock];
      for (std::size_t f0 = 0; f0 < tri_.size(); f0 += kBlock) {
        const std::size_t m = std::min(kBlock, tri_.size() - f0);
        std::size_t done = avx2_ ? detail::face_planes_avx2(P_.data()->data(), tri_.data() + f0, m, plane, ok) : 0;
        for (; done < m; ++done) {
          Vec3d n;
          ok[done] = unit_normal(tri_[f0 + done][0], tri_[f0 + done][1], tri_[f0 + done][2], n);
          for (int k = 0; k < 3; ++k) plane[4 * done + k] = n[k];
          plane[4 * done + 3] = ok[done] ? -n.dot(P_[tri_[f0 + done][0]]) : 0;
        }
        for (std::size_t f = 0; f < m; ++f) {
          if (!ok[f]) continue;
          const Quadric q = Quadric::plane(Vec3d(plane[4 * f], plane[4 * f + 1], plane[4 * f + 2]), plane[4 * f + 3], 1.0);
          for (Index v : tri_[f0 + f]) Q_[v] += q;
        }
      }
    }
    boundary_.assign(V, 0);
    for (const auto& [u, v, w] : rim) {
      boundary_[u] = boundary_[v] = 1;
      Vec3d n;
      if (!unit_normal(u, v, w, n)) continue;
      Vec3d m = (P_[v] - P_[u]).cross(n);
      if (!(m.norm() > 0)) continue;
      m.normalize();
      const Quadric q = Quadric::plane(m, -m.dot(P_[u]), opt_.boundary_weight);
      Q_[u] += q;
      Q_[v] += q;
    }
    // Seams: vertices whose corners carry different attribute values stay where they are.
    seam_.assign(V, 0);
    ref_tex_.assign(has_tex_ ? V : 0, kInvalidIndex);
    ref_col_.assign(has_col_ ? V : 0, kInvalidIndex);
    if (has_tex_ || has_col_)
      for (Index f = 0; f < tri_.size(); ++f)
        for (int k = 0; k < 3; ++k) {
          const Index v = tri_[f][k];
          if (has_tex_) {
            if (ref_tex_[v] == kInvalidIndex) ref_tex_[v] = tex_[3 * f + k];
            else if (ref_tex_[v] != tex_[3 * f + k]) seam_[v] = 1;
          }
          if (has_col_) {
            if (ref_col_[v] == kInvalidIndex) ref_col_[v] = col_[3 * f + k];
            else if (ref_col_[v] != col_[3 * f + k]) seam_[v] = 1;
          }
        }
    locked_.assign(V, 0);
    for (Index v = 0; v < V; ++v) locked_[v] = seam_[v] || (opt_.preserve_boundary && boundary_[v]);
    beyond_cache_ = V * (sizeof(Vec3d) + sizeof(Quadric)) > (std::size_t(16) << 20);
    busy_.assign(V, 0);
    // Quadric costs up to this are nothing: a 10^10th of the box's diagonal, squared (rounding, in
    // the flat parts of a mesh). Of the bench's scans only fandisk has them: the cheapest eighth
    // of its first plans all cost less than 10^-26 of it.
    if (opt_.cost == CollapseCost::Quadric) zero_key_ = order_bits(float(1e-20 * diagonal_ * diagonal_));
    changed_.assign(V, 0);
    slot_.resize(V);
    mark_.assign(V, 0);
    if (opt_.cost == CollapseCost::View) {
      // Normalisers of the view heuristic, from the input.
      for (Index v = 0; v < V; ++v) {
        if (vf_[v].count == 0) continue;  // in no face
        max_eye_ = std::max(max_eye_, (P_[v] - opt_.eye).norm());
        max_len_ = std::max(max_len_, mean_edge(v));
      }
      if (!(max_eye_ > 0)) max_eye_ = 1;
      if (!(max_len_ > 0)) max_len_ = 1;
    }
    tri_ = BigVector<std::array<Index, 3>>();  // (the lists hold the faces now)
    plan(std::move(edges));
  }

  DecimateResult run(Progress& progress) {
    const std::size_t faces_in = alive_faces_;
    std::size_t target = 0;
    if (opt_.target_faces) target = *opt_.target_faces;
    if (opt_.target_ratio) target = std::max(target, static_cast<std::size_t>(std::llround(*opt_.target_ratio * double(faces_in))));
    if (!opt_.target_faces && !opt_.target_ratio) target = 0;  // max_error alone
    const double max_cost = opt_.max_error ? (*opt_.max_error) * (*opt_.max_error) : INFINITY;
    // Keys above it cost more than max_cost (the largest float not above it, as bits).
    std::uint32_t cost_stop = UINT32_MAX;
    if (opt_.cost == CollapseCost::Quadric && max_cost < INFINITY) {
      const double x = max_cost * (1 + 1e-6);
      float t = float(x);
      if (double(t) > x) t = std::nextafter(t, -INFINITY);
      cost_stop = order_bits(t);
    }
    const std::size_t planned = faces_in > target ? (faces_in - target) / 2 + 1 : 1;
    std::size_t collapses = 0, next_report = 0;
    double err_sum = 0, err_max = 0;
    // One pass: the candidates in order, up to the one at `rank` among those still current
    // (when `limited`); returns the collapses made, and whether the rank stopped it.
    auto pass = [&](std::size_t rank, bool limited, bool& stopped) {
      std::size_t made = 0, current = 0;
      std::uint32_t limit = UINT32_MAX;
      stopped = false;
      Run &A = runs_[0], &B = runs_[1];
      std::size_t i = A.head, j = B.head;
      for (;;) {
        // The cheapest at the runs' heads, the older run's first on ties; where it costs more
        // than the pool's threshold, the pool's cheapest join the order first.
        const bool from_a = i < A.c.size() && (j >= B.c.size() || A.c[i].key <= B.c[j].key);
        constexpr std::uint64_t kNone = std::uint64_t(1) << 32;
        const std::uint64_t next = from_a ? A.c[i].key : j < B.c.size() ? B.c[j].key : kNone;
        if (next > threshold_ && pooled_ > 0) {
          refill();
          continue;
        }
        if (next == kNone) break;
        Run& run = from_a ? A : B;
        std::size_t& at = from_a ? i : j;
        Candidate& c = run.c[at];
        {
          // The ends of the candidates ahead, which come at random (in cost order): their
          // face lists, positions, quadrics and pass stamps 16 ahead, the lists themselves
          // (whose start is in cache by then) 8 ahead. Where the mesh is beyond the caches,
          // also their faces 4 ahead and those faces' corners 2 ahead. A fifth of the time on
          // the million-triangle mesh; the last two would cost the small meshes 5%, the first
          // two cost them nothing. (As a member function, GCC 12 lost the gain.)
          const BigVector<Candidate>& r = run.c;
          if (at + 16 < r.size() && r[at + 16].u != kInvalidIndex) {
            const Candidate& x = r[at + 16];
            __builtin_prefetch(&vf_[x.u]);
            __builtin_prefetch(&vf_[x.v]);
            __builtin_prefetch(&P_[x.u]);
            __builtin_prefetch(&P_[x.v]);
            prefetch(Q_[x.u]);
            prefetch(Q_[x.v]);
            __builtin_prefetch(&changed_[x.u]);
            __builtin_prefetch(&changed_[x.v]);
          }
          if (at + 8 < r.size() && r[at + 8].u != kInvalidIndex) {
            const Candidate& x = r[at + 8];
            for (Index w : {x.u, x.v}) {
              const char* list = reinterpret_cast<const char*>(vface_.data() + vf_[w].start);
              __builtin_prefetch(list);
              __builtin_prefetch(list + 64);
            }
          }
          auto ready = [&](std::size_t n) { return at + n < r.size() && r[at + n].u != kInvalidIndex && !busy_[r[at + n].u] && !busy_[r[at + n].v]; };
          if (beyond_cache_ && ready(2))
            for (Index w : {r[at + 2].u, r[at + 2].v})
              for (const Corner& c : faces(w))
                for (Index corner : {c.a, c.b}) {  // (for the fold check, the link check, the collapse)
                  __builtin_prefetch(&P_[corner]);
                  __builtin_prefetch(&mark_[corner]);
                  __builtin_prefetch(&vf_[corner]);
                }
        }
        if (c.key > limit) {
          stopped = true;
          break;
        }
        if (c.key > cost_stop) break;  // the rest cost more
        ++at;
        // Dropped or stale: passed over; next to a collapse of this pass: held back for the
        // next, where neither end is one of its collapses' (those are stale once it ends, and
        // go now). One that costs nothing is tried now unless an end moved: no plan can be
        // cheaper. Without a branch but the one to the collapse (each way went at random: 1-2.5%).
        const bool now = is_current(c);
        const Index u = now ? c.u : 0, v = now ? c.v : 0;
        const std::uint8_t near = busy_[u] | busy_[v];
        const bool held = now & (near > (c.key <= zero_key_ ? kNext : 0));
        limit = limited & now & (current == rank) ? c.key : limit;
        current += now;
        const int k = from_a ? 0 : 1;
        if (held_n_[k] == held_[k].size()) held_[k].resize(2 * held_[k].size() + 256);
        held_[k][held_n_[k]] = at - 1;
        held_n_[k] += held & (near == kNext);
        if (!now || held) continue;
        Index keep, gone;
        Vec3d pos;
        double cost = 0;  // (set wherever target_of succeeds; GCC cannot tell once it is inlined)
        const bool ok = target_of(c.u, c.v, keep, gone, pos, cost) && cost <= max_cost && valid(gone, keep, pos);
        c.u = kInvalidIndex;  // made or refused: dropped until one of its ends changes
        if (!ok) continue;
        collapse(gone, keep, pos);
        ++collapses;
        ++made;
        const double e = std::sqrt(std::max(0.0, cost));
        err_sum += e;
        err_max = std::max(err_max, e);
        if (collapses >= next_report) {
          progress.update("collapse", std::min(1.0, double(collapses) / double(planned)));
          next_report = collapses + std::max<std::size_t>(1, planned / 100);
        }
        if (alive_faces_ <= target) break;
      }
      A.reached = i;
      B.reached = j;
      A.stop = std::max(A.stop, i);
      B.stop = std::max(B.stop, j);
      return made;
    };
    // At or below the target already: the faces are written back from the lists as they are
    // (the passes' last end does it otherwise; the output was empty).
    if (alive_faces_ <= target) end_pass(false);
    while (alive_faces_ > target) {
      std::fill(busy_.begin(), busy_.end(), 0);
      ++pass_;
      // Nothing dearer than the candidate at a quarter of the rank where the target would be
      // reached if no collapse got in another's way: a pass then makes no collapse that costs
      // much more than what one collapse at a time would still have found. (The whole rank
      // gave a third more Hausdorff error on the million-triangle bench mesh at 10%, half of
      // it as much again at 1%.) Where all of those are refused, the rest are tried.
      const std::size_t needed = (alive_faces_ - target + 1) / 2;
      bool stopped = false;
      std::size_t made = pass(needed / 4, true, stopped);
      if (made == 0 && stopped) made = pass(0, false, stopped);
      const bool more = made > 0 && alive_faces_ > target;
      end_pass(more);
      if (more) continue;
      // Stuck short of the target: every collapse left is refused. Where the 60° bound may be
      // what refuses them (a few dozen faces left), the rest may turn faces by up to about 80°,
      // the bound that used to hold throughout, and every edge is planned again.
      const bool stuck = made == 0 && alive_faces_ > target && (opt_.target_faces || opt_.target_ratio);
      if (!stuck || !opt_.prevent_flips || flip_cos_ == kLooseFlipCos) break;
      flip_cos_ = kLooseFlipCos;
      BigVector<std::array<Index, 2>> edges;
      list_edges(edges);
      plan(std::move(edges));  // (nothing was made: no new plans wait)
    }
    if (fits_ && collapses > 0) fit_to_input(progress);
    progress.update("collapse", 1.0);
    DecimateResult r;
    r.mesh = output();
    r.report.faces_in = faces_in;
    r.report.faces_out = r.mesh.num_faces();
    r.report.vertices_out = r.mesh.num_vertices();
    r.report.collapses = collapses;
    r.report.max_error = err_max;
    r.report.mean_error = collapses ? err_sum / double(collapses) : 0;
    r.report.reached_target = (opt_.target_faces || opt_.target_ratio) ? alive_faces_ <= target : true;
    if (opt_.quadric_ellipsoids > 0) r.ellipsoids = ellipsoids(opt_.quadric_ellipsoids);
    return r;
  }

 private:
  std::span<const Corner> faces(Index v) const { return {vface_.data() + vf_[v].start, vf_[v].count}; }
  // The corner of the face f in w's list (w is in f: its list holds it).
  Corner& corner_of(Index w, Index f) {
    Corner* const list = vface_.data() + vf_[w].start;
    const Index n = vf_[w].count;
    // Eight compares without a branch (the reads stay in the list), where a loop's exit
    // would be mispredicted.
    Index at = 0;
    for (Index k = 0; k < 8; ++k) {
      const Index i = std::min(k, n - 1);
      at = list[i].face() == f ? i : at;
    }
    for (Index k = 8; k < n; ++k) at = list[k].face() == f ? k : at;
    return list[at];
  }
  // A corner's other two vertices in the order the face holds them.
  static std::array<Index, 2> in_order(const Corner& c) { return c.k() == 1 ? std::array<Index, 2>{c.b, c.a} : std::array<Index, 2>{c.a, c.b}; }

  // Takes the input as it is where it is a manifold without degenerate faces, as most are;
  // fills P_, tri_, the corners' attributes, the face lists, `rim` and `edges`. Otherwise
  // returns false.
  bool load_manifold(const Mesh& tri, std::vector<std::array<Index, 3>>& rim, BigVector<std::array<Index, 2>>& edges) {
    const std::size_t F = tri.num_faces();
    const Index* corners = tri.corners.data();
    for (std::size_t f = 0; f < F; ++f) {
      const Index* c = corners + 3 * f;
      if (c[0] == c[1] || c[1] == c[2] || c[2] == c[0]) return false;
    }
    load_ordered(
        tri.num_vertices(), [&](Index v) { return tri.positions[v].cast<double>(); }, F,
        [&](Index f) { return std::array<Index, 3>{corners[3 * f], corners[3 * f + 1], corners[3 * f + 2]}; },
        has_tex_ ? (tri.texcoords.per_corner() ? tri.texcoords.indices : tri.corners) : std::span<const Index>(),
        has_col_ ? (tri.colors.per_corner() ? tri.colors.indices : tri.corners) : std::span<const Index>());
    build_face_lists();
    // Around each vertex: every edge out of it in one face (so into it in at most one), and
    // the faces one fan (a walk across the edges meets them all). The edges go to `edges`,
    // each once, from its lower end, in the order they are first met.
    constexpr std::size_t kMost = 64;  // faces around a vertex (more: the repair path)
    Index next[kMost], prev[kMost];
    std::array<Index, 2> listed[2 * kMost + 1];  // a vertex's new edges (two per face, and one written past them)
    // Per neighbour w of the vertex v at hand: the face around v whose edge runs v → w, and
    // the one whose edge runs w → v (valid where `of` is v).
    struct Link {
      Index out_of = kInvalidIndex, out = 0, in_of = kInvalidIndex, in = 0;
    };
    BigVector<Link> link(P_.size());
    for (Index v = 0; v < P_.size(); ++v) {
      const auto fl = faces(v);
      const std::size_t d = fl.size();
      if (d == 0) continue;  // in no face (the walk below would start from nothing)
      if (d > kMost) return false;
      std::size_t found = 0;
      for (std::size_t i = 0; i < d; ++i) {
        const Corner& c = fl[i];
        const Index n = next[i] = c.a, p = prev[i] = c.b;
        for (Index w : in_order(c)) {  // (written without a branch, which went either way at random)
          listed[found] = {v, w};
          found += (w > v) & (link[w].out_of != v) & (link[w].in_of != v);
        }
        if (link[n].out_of == v || link[p].in_of == v) return false;  // an edge in two faces the same way
        link[n].out_of = v, link[n].out = Index(i);
        link[p].in_of = v, link[p].in = Index(i);
      }
      std::size_t start = 0, open = 0;
      for (std::size_t i = 0; i < d; ++i) {
        if (link[next[i]].in_of != v) rim.push_back({v, next[i], prev[i]});  // no face across v → next
        if (link[prev[i]].out_of != v) start = i, ++open;                   // the first face of an open fan
      }
      if (open > 1) return false;
      std::size_t seen = 1;
      for (std::size_t i = start;;) {  // across v → next: the face whose edge runs next → v
        const Link& l = link[next[i]];
        if (l.in_of != v || l.in == start) break;
        i = l.in;
        ++seen;
      }
      if (seen != d) return false;
      edges.insert(edges.end(), listed, listed + found);
    }
    return true;
  }

  // Any other input: through the half-edge mesh, which cuts non-manifold edges and vertices,
  // and drops degenerate faces.
  void load_repaired(const Mesh& tri, std::vector<std::array<Index, 3>>& rim) {
    RepairReport repair;
    const HalfedgeMesh hm = HalfedgeMesh::build(tri, &repair);
    const std::size_t V = hm.num_vertices(), F = hm.num_faces();
    std::vector<Index> tex(has_tex_ ? 3 * F : 0), col(has_col_ ? 3 * F : 0);
    for (Index f = 0; f < F; ++f) {
      const Index input_face = hm.face_origin(f);
      for (int k = 0; k < 3; ++k) {
        const Index ic = tri.face_offsets[input_face] + k;
        const Index iv = tri.corners[ic];
        if (has_tex_) tex[3 * f + k] = tri.texcoords.per_corner() ? tri.texcoords.indices[ic] : iv;
        if (has_col_) col[3 * f + k] = tri.colors.per_corner() ? tri.colors.indices[ic] : iv;
      }
    }
    const std::vector<Index> to = load_ordered(
        V, [&](Index v) { return hm.position(v).cast<double>(); }, F,
        [&](Index f) {
          const Index h = hm.face_halfedge(f);
          return std::array<Index, 3>{hm.from(h), hm.from(h + 1), hm.from(h + 2)};
        },
        tex, col);
    build_face_lists();
    rim.clear();
    for (Index b = static_cast<Index>(hm.num_corners()); b < hm.num_halfedges(); ++b) {
      const Index t = hm.twin(b);
      rim.push_back({to[hm.from(t)], to[hm.to(t)], to[hm.to(hm.next(t))]});
    }
  }

  // Vertex-to-face lists, each in face order, from tri_. A collapse writes its kept vertex's
  // new list at the end of the storage. During the passes the lists are the only record of the
  // faces: tri_ is let go after the setup (2-8% less peak memory on the bench's
  // million-triangle mesh) and written again from the lists, without the dead, before they are
  // built again.
  void build_face_lists() {
    if (!vf_.empty()) write_back_faces();
    faces_ = tri_.size();
    const std::size_t V = P_.size();
    vf_.assign(V, {0, 0});
    for (const auto& t : tri_)
      for (Index v : t) ++vf_[v].count;
    Index sum = 0;
    for (std::size_t v = 0; v < V; ++v) {
      vf_[v].start = sum;
      sum += std::exchange(vf_[v].count, 0);
    }
    vface_.reserve(std::size_t(sum) + sum / 4 + 1024);  // (room for the collapses' new lists: with a 10th, more peak memory)
    vface_.resize(sum);
    for (Index f = 0; f < tri_.size(); ++f) {
      const auto& t = tri_[f];
      for (int k = 0; k < 3; ++k) vface_[vf_[t[k]].start + vf_[t[k]].count++] = {f << 2 | Index(k), t[(k + 1) % 3], t[(k + 2) % 3]};
    }
    layout_.resize(V);
    for (Index v = 0; v < V; ++v) layout_[v] = v;
    laid_out_ = sum;
    appended_.clear();
  }

  // tri_ and the corners' attributes from the lists: the faces still in them, in face order.
  void write_back_faces() {
    std::vector<Index> to(faces_, kInvalidIndex);
    for (Index v = 0; v < vf_.size(); ++v)
      for (const Corner& c : faces(v)) to[c.face()] = 0;
    Index n = 0;
    for (Index f = 0; f < faces_; ++f) {
      if (to[f] == kInvalidIndex) continue;
      for (int k = 0; k < 3; ++k) {
        if (has_tex_) tex_[3 * n + k] = tex_[3 * f + k];
        if (has_col_) col_[3 * n + k] = col_[3 * f + k];
      }
      to[f] = n++;
    }
    tri_.resize(n);
    for (Index v = 0; v < vf_.size(); ++v)
      for (const Corner& c : faces(v)) tri_[to[c.face()]][c.k()] = v;
    if (has_tex_) tex_.resize(3 * n);
    if (has_col_) col_.resize(3 * n);
  }

  // The lists moved together in place, in the order they lie in the storage, each as it is
  // (the faces keep their numbers, and the dead theirs, until the lists are built again). Up to
  // laid_out_, the lists lie in the order of layout_; after it, in the order of appended_, where
  // a list still starts where it was appended. (Copied to a second store instead, the bench's
  // million-triangle mesh took a third more peak memory.)
  void compact_lists() {
    Corner* const base = vface_.data();
    Index to = 0;
    auto move = [&](Index v) {
      FaceList& l = vf_[v];
      if (l.start != to) std::memmove(static_cast<void*>(base + to), base + l.start, l.count * sizeof(Corner));
      l.start = to;
      to += l.count;
    };
    std::size_t n = 0;
    for (Index v : layout_)
      if (vf_[v].count > 0 && vf_[v].start < laid_out_) {
        move(v);
        layout_[n++] = v;
      }
    layout_.resize(n);
    for (const auto& [v, at] : appended_)
      if (vf_[v].count > 0 && vf_[v].start == at) {
        move(v);
        layout_.push_back(v);
      }
    appended_.clear();
    laid_out_ = to;
    vface_.resize(to);
  }

  // nb_: the neighbours of v, each with the number of faces it shares with v, in the order
  // they are first met.
  void neighbours(Index v) {
    nb_.clear();
    for (const Corner& c : faces(v))
      for (Index w : in_order(c)) {
        Index& at = slot_[w];
        if (at < nb_.size() && nb_[at].v == w) ++nb_[at].shared;
        else {
          at = static_cast<Index>(nb_.size());
          nb_.push_back({w, 1});
        }
      }
  }

  // P_ and tri_ from the V positions pos(v) and the F faces face(f), tex_ and col_ from the
  // corners' attributes (3 per face, in face order; empty where there are none), each written
  // once, in its new order: vertices along a Morton curve through their box, faces by their
  // lowest vertex. A collapse then finds its neighbourhood in a few cache lines, wherever it
  // is. Returns each input vertex's new index.
  template <class Position, class Face>
  std::vector<Index> load_ordered(std::size_t V, Position pos, std::size_t F, Face face, std::span<const Index> tex_in, std::span<const Index> col_in) {
    BoundingBox box;
    for (Index v = 0; v < V; ++v) box.add(pos(v));
    const Vec3d lo = box.min, size = box.max - box.min;
    diagonal_ = size.norm();
    const double scale = 1023.0 / std::max({size.x(), size.y(), size.z(), 1e-300});
    auto spread = [](std::uint32_t x) {  // 10 bits to every third of 30
      x = (x | (x << 16)) & 0x030000FFu;
      x = (x | (x << 8)) & 0x0300F00Fu;
      x = (x | (x << 4)) & 0x030C30C3u;
      return (x | (x << 2)) & 0x09249249u;
    };
    BigVector<std::pair<std::uint32_t, Index>> keyed(V), scratch;  // (code, vertex)
    for (Index v = 0; v < V; ++v) {
      const Vec3d q = ((pos(v) - lo) * scale).cwiseMax(0.0).cwiseMin(1023.0);
      const std::uint32_t code = spread(std::uint32_t(q.x())) | (spread(std::uint32_t(q.y())) << 1) | (spread(std::uint32_t(q.z())) << 2);
      keyed[v] = {code, v};
    }
    radix_sort(keyed, scratch, [](const auto& x) { return x.first; });
    std::vector<Index> to(V);
    for (Index i = 0; i < V; ++i) to[keyed[i].second] = i;
    scratch = decltype(scratch)();
    P_.resize(V);
    origin_.resize(fits_ ? V : 0);  // (for fit_to_input(): where each vertex was)
    for (Index i = 0; i < V; ++i) {
      P_[i] = pos(keyed[i].second);
      if (fits_) origin_[i] = P_[i].cast<float>();
    }
    keyed = decltype(keyed)();
    // Faces by their lowest vertex (a counting sort), corners' attributes with them.
    auto renumbered = [&](Index f) {
      const std::array<Index, 3> t = face(f);
      return std::array<Index, 3>{to[t[0]], to[t[1]], to[t[2]]};
    };
    auto lowest = [](const std::array<Index, 3>& t) { return std::min({t[0], t[1], t[2]}); };
    std::vector<Index> start(V + 1, 0);
    for (Index f = 0; f < F; ++f) ++start[lowest(renumbered(f)) + 1];
    for (std::size_t v = 0; v < V; ++v) start[v + 1] += start[v];
    tri_.resize(F);
    tex_.resize(tex_in.size());
    col_.resize(col_in.size());
    for (Index f = 0; f < F; ++f) {
      const std::array<Index, 3> t = renumbered(f);
      const Index g = start[lowest(t)]++;
      tri_[g] = t;
      for (int k = 0; k < 3; ++k) {
        if (!tex_in.empty()) tex_[3 * g + k] = tex_in[3 * f + k];
        if (!col_in.empty()) col_[3 * g + k] = col_in[3 * f + k];
      }
    }
    alive_faces_ = F;
    vf_.clear();  // (an earlier load's lists no longer hold)
    vface_.clear();
    return to;
  }

  // A candidate planned before one of its ends last changed (its cost is not current).
  bool stale(const Candidate& c) const { return changed_[c.u] > c.born || changed_[c.v] > c.born; }
  // Whether it still stands: not dropped, not stale. Without branches, for merges, where
  // which do is as good as random. (Where the pass went, most are dropped, and the branches
  // that skip them were faster.)
  bool is_current(const Candidate& c) const {
    const bool live = c.u != kInvalidIndex;
    const Index u = live ? c.u : 0, v = live ? c.v : 0;
    return live & (changed_[u] <= c.born) & (changed_[v] <= c.born);
  }

  // The pass ends: the vertices it changed are marked, and the plans of the kept vertices'
  // edges join the order (when `replan`). The candidates are two sorted runs, the newer small (the
  // plans of the last passes), and a pool of plans dearer than a threshold; a pass walks the
  // runs as one, and the pool's cheapest join the newer run when the pass comes to the
  // threshold. Candidates that went stale are dropped where a run is rewritten: where the pass
  // went, and when the new plans join the newer run, or the newer the older (when it has grown to
  // half of it); in the pool, when they would join a run, or when most of the pool is stale.
  void end_pass(bool replan) {
    // At the end, the faces are written back from the lists. Within the caches, the lists are
    // moved together where the live ones (3 per face) fill less than a 10th of the storage.
    // (At a fifth the scans took 1-3% longer; never, 1-2% longer.)
    if (!replan) build_face_lists();
    else if (!beyond_cache_ && vface_.size() > 30 * alive_faces_ + 1024) compact_lists();
    if (!replan) {
      pending_.clear();
      any_late_ = false;
      held_n_[0] = held_n_[1] = 0;
      return;
    }
    if (any_late_) drop_late();
    plan_pending();
    for (std::size_t i = pass_kept_; i < kept_.size(); ++i) changed_[kept_[i]] = changed_[gone_[i]] = pass_;
    if (fits_) {
      pass_kept_ = kept_.size();  // (fit_to_input() reads them all)
    } else {
      kept_.clear();
      gone_.clear();
    }
    for (int k = 0; k < 2; ++k) {  // what the passes went over: the current kept, in order, at its end
      Run& r = runs_[k];
      std::size_t w = r.stop;
      for (std::size_t i = r.stop; i-- > r.reached;)  // (an earlier pass's, which this one did not reach)
        if (r.c[i].u != kInvalidIndex && !stale(r.c[i])) r.c[--w] = r.c[i];
      // This pass's: the held back alone, as they are. (Current, their ends having been busy,
      // but where a collapse that cost nothing moved one later: those are dropped where the
      // next pass comes to them. Those at one of the pass's collapses, which went stale, were
      // not held: 2-3.5% faster than dropping them where the next pass came to them.)
      for (std::size_t i = held_n_[k]; i-- > 0;)
        r.c[--w] = r.c[held_[k][i]];
      held_n_[k] = 0;
      r.head = w;
    }
    // The new plans no dearer than the threshold join the newer run; the others wait in the
    // pool, unsorted, until a pass comes to them (most go stale before: they are sorted and
    // merged no more; on the scans 2-5% faster than joining the runs all).
    pool_above_threshold(fresh_);
    if (pooled_ > 2 * pool_floor_) {  // (most of the pool has gone stale: it goes)
      pooled_ = 0;
      for (std::vector<Candidate>& p : pool_) {
        p.resize(std::size_t(keep_current_to(p.data(), p.data() + p.size(), p.data()) - p.data()));
        if (p.capacity() > 2 * p.size() + 1024) p.shrink_to_fit();
        pooled_ += p.size();
      }
      pool_floor_ = std::max<std::size_t>(pooled_, 4096);
    }
    sort_by_key(fresh_, spare_);
    Run &A = runs_[0], &B = runs_[1];
    merge(B, fresh_.data(), fresh_.data() + fresh_.size());
    fresh_.clear();
    if (B.c.size() - B.head > (A.c.size() - A.head) / 2) {
      merge(A, B.c.data() + B.head, B.c.data() + B.c.size());
      spare_ = BigVector<Candidate>();  // (the older run's old storage, where it went through it)
      B.c.clear();
      B.head = B.stop = 0;
    }
  }

  // The plans dearer than the threshold out of `plans` (the others keep their order), into the pool.
  void pool_above_threshold(BigVector<Candidate>& plans) {
    std::size_t low = 0;
    for (const Candidate& x : plans)
      if (x.key <= threshold_) plans[low++] = x;
      else {
        pool_[x.key >> kPoolShift].push_back(x);
        ++pooled_;
      }
    plans.resize(low);
  }

  // The pool's cheapest bucket that still holds current candidates, those sorted, after the newer
  // run's: the threshold rises to the bucket's top. (A pass asks for it where every candidate left
  // in the runs costs more than the threshold, so the newer run, which holds none above it, is
  // through; taking the buckets up to that candidate's at once is the same in time.)
  void refill() {
    batch_.clear();
    for (std::size_t b = threshold_ >> kPoolShift; b < kPoolBuckets && pooled_ > 0 && batch_.empty(); ++b) {
      std::vector<Candidate>& p = pool_[b];
      batch_.resize(p.size());
      batch_.resize(std::size_t(keep_current_to(p.data(), p.data() + p.size(), batch_.data()) - batch_.data()));
      pooled_ -= p.size();
      p = std::vector<Candidate>();  // (no plan joins it again)
      threshold_ = b + 1 == kPoolBuckets ? UINT32_MAX : std::uint32_t(((b + 1) << kPoolShift) - 1);
    }
    sort_by_key(batch_, spare_);
    runs_[1].c.insert(runs_[1].c.end(), batch_.begin(), batch_.end());
  }

  // Every edge of the faces, each once, lower end first, from the face lists.
  void list_edges(BigVector<std::array<Index, 2>>& edges) {
    edges.clear();
    for (Index v = 0; v < P_.size(); ++v) {
      neighbours(v);
      for (const Neighbour& n : nb_)
        if (n.v > v && n.shared <= 2) edges.push_back({v, n.v});
    }
  }

  // The order from scratch: a plan for each edge, as the only run. (The edges go before the
  // sort's scratch comes, and the scratch after the sort: a tenth of the peak memory.)
  void plan(BigVector<std::array<Index, 2>> edges) {
    for (Run& r : runs_) {
      r.c.clear();
      r.head = r.stop = r.reached = 0;
    }
    for (auto& p : pool_) p.clear();
    pooled_ = 0;
    BigVector<Candidate>& order = runs_[0].c;
    order.reserve(edges.size());
    plan_edges(edges.data(), edges.size(), order);
    edges = BigVector<std::array<Index, 2>>();
    // Plans dearer than an eighth of these wait in the pool (where exactly is of little moment:
    // a 30th or a half was as fast on the scans), these from the start: only the cheapest eighth
    // is sorted now (most of the others go stale before a pass comes to them). Not beyond the
    // caches: there the pool was no faster, and its buckets took 15% more memory than plans
    // merged into the runs' storage.
    threshold_ = UINT32_MAX;
    if (!beyond_cache_ && !order.empty()) {
      // The threshold: the top of the bucket, and then of the 512th of it, that the plan an
      // eighth of the way in falls in (a selection by counts, 5 times faster than nth_element).
      std::array<std::size_t, kPoolBuckets> count{}, finer{};
      for (const Candidate& x : order) ++count[x.key >> kPoolShift];
      std::size_t rank = order.size() / 8, top = 0;
      while (rank >= count[top]) rank -= count[top++];
      for (const Candidate& x : order) finer[(x.key >> (kPoolShift - 9)) & 511] += (x.key >> kPoolShift) == top;
      std::size_t sub = 0;
      while (rank >= finer[sub]) rank -= finer[sub++];
      threshold_ = std::uint32_t((top << kPoolShift) | (sub << (kPoolShift - 9)) | ((std::size_t(1) << (kPoolShift - 9)) - 1));
      for (std::size_t b = (threshold_ >> kPoolShift) + 1; b < kPoolBuckets; ++b) pool_[b].reserve(count[b]);
      pool_above_threshold(order);
      pool_floor_ = std::max<std::size_t>(pooled_, 4096);
    }
    sort_by_key(order, spare_);
    spare_ = BigVector<Candidate>();  // (the merges into the newer run need far less)
  }

  // Plans the edges [e, e + n) into `out`, in their order, as candidate() would one by one, but
  // four at a time (AVX2) or two (Lanes, SSE2) where the cost is the quadric's, with the same keys
  // to the bit. (Two lanes: 30% fewer instructions per plan than one; four: the scans 5-8% faster
  // than two.)
  void plan_edges(const std::array<Index, 2>* e, std::size_t n, BigVector<Candidate>& out, std::size_t ahead = 0) {
    std::size_t i = 0;
    if (avx2_ && opt_.placement == Placement::Optimal && opt_.cost == CollapseCost::Quadric) {
      // In blocks whose costs stay in the first-level cache. (The quadrics and positions are
      // read as arrays of 10 and 3 doubles.)
      static_assert(sizeof(Quadric) == 10 * sizeof(double) && sizeof(Vec3d) == 3 * sizeof(double));
      constexpr std::size_t kBlock = 512;
      costs_.resize(kBlock);
      for (std::size_t done; i + 4 <= n; i += done) {
        done = detail::edge_costs_avx2(Q_.data()->q, P_.data()->data(), e + i, std::min(kBlock, n - i), costs_.data(), ahead);
        for (std::size_t k = 0; k < done; ++k) add_plan(e[i + k], costs_[k], out);
      }
    }
#if defined(__SSE2__)
    if (opt_.placement == Placement::Optimal && opt_.cost == CollapseCost::Quadric)
      for (; i + 1 < n; i += 2) {
        if (ahead && i + ahead + 1 < n)
          for (std::size_t k = i + ahead; k < i + ahead + 2; ++k) {
            prefetch(Q_[e[k][0]]);
            prefetch(Q_[e[k][1]]);
            __builtin_prefetch(&P_[e[k][0]]);
            __builtin_prefetch(&P_[e[k][1]]);
          }
        plan_two(e[i], e[i + 1], out);
      }
#endif
    for (; i < n; ++i)
      if (auto c = candidate(e[i][0], e[i][1])) out.push_back(*c);
  }
#if defined(__SSE2__)
  void plan_two(const std::array<Index, 2>& e0, const std::array<Index, 2>& e1, BigVector<Candidate>& out) const {
    const Quadric &a0 = Q_[e0[0]], &b0 = Q_[e0[1]], &a1 = Q_[e1[0]], &b1 = Q_[e1[1]];
    Lanes q[10], pu[3], pv[3];
    for (int k = 0; k < 10; ++k) q[k] = Lanes::of(a0.q[k], a1.q[k]) + Lanes::of(b0.q[k], b1.q[k]);
    for (int k = 0; k < 3; ++k) {
      pu[k] = Lanes::of(P_[e0[0]][k], P_[e1[0]][k]);
      pv[k] = Lanes::of(P_[e0[1]][k], P_[e1[1]][k]);
    }
    const AtMinimiser<Lanes> m = at_minimiser(q, pu, pv);
    const Lanes::Mask ok = usable(m);
    Lanes cost = m.cost;
    if (!ok[0] || !ok[1]) {  // costed along the edge, as target_of() does
      Lanes pos[3];
      const Lanes::Mask flat = flat_along(q, pu, pv);
      Lanes along = at_midpoint(q, pu, pv, pos);
      if (!(ok[0] || flat[0]) || !(ok[1] || flat[1])) along = lane_select(flat, along, cheapest_along(q, pu, pv, kAlongEdge, pos));
      cost = lane_select(ok, cost, along);
    }
    for (int k = 0; k < 2; ++k) add_plan(k ? e1 : e0, cost.lane(k), out);
  }
#endif
  // The plan of the edge e whose quadric cost at its minimiser (or along it) is `cost`.
  void add_plan(const std::array<Index, 2>& e, double cost, BigVector<Candidate>& out) const {
    if (locked_[e[0]] || locked_[e[1]]) {  // (the cost is at the locked end)
      if (auto c = candidate(e[0], e[1])) out.push_back(*c);
    } else {
      out.push_back(Candidate{order_bits(float(std::max(0.0, cost))), e[0], e[1], pass_});
    }
  }

  // Copies the current candidates of [first, last) to out, in order; returns their end.
  Candidate* keep_current_to(const Candidate* first, const Candidate* last, Candidate* out) const {
    for (; first != last; ++first) {
      *out = *first;
      out += is_current(*first);
    }
    return out;
  }

  // r ← r's current candidates merged with the sorted [first, last), all current (after them
  // on ties). (The new plans are current when the pass ends: every vertex next to a collapse is
  // busy for the rest of its pass, and those that a collapse costing nothing moved after all
  // were dropped by drop_late(); and so is the newer run just after they join it.)
  // In place where r's storage holds both: r's candidates move up to just after room for the
  // new ones, and the merge writes from the front, always behind what it reads (it has read
  // at least as many as it has written, less the room). Otherwise through spare_. In place, the
  // older run needs no second copy of itself: 7% less peak memory on the bench's big mesh.
  void merge(Run& r, const Candidate* first, const Candidate* last) {
    const std::size_t live = r.c.size() - r.head, n = std::size_t(last - first);
    const bool in_place = r.c.capacity() >= live + n;
    Candidate* out;
    const Candidate *a, *a_end;
    if (in_place) {
      const std::size_t size = r.c.size();
      if (n < r.head) {
        std::copy(r.c.begin() + std::ptrdiff_t(r.head), r.c.end(), r.c.begin() + std::ptrdiff_t(n));
      } else if (n > r.head) {
        r.c.resize(live + n);
        std::copy_backward(r.c.begin() + std::ptrdiff_t(r.head), r.c.begin() + std::ptrdiff_t(size), r.c.end());
      }
      out = r.c.data();
      a = r.c.data() + n;
      a_end = a + live;
    } else {
      spare_.resize(live + n);  // (at most)
      out = spare_.data();
      a = r.c.data() + r.head;
      a_end = r.c.data() + r.c.size();
    }
    Candidate* const begin = out;
    while (a != a_end && first != last) {  // r's candidates that are not current are passed over
      const bool take = first->key < a->key;
      *out = *(take ? first : a);
      out += take | is_current(*a);
      first += take;
      a += !take;
    }
    out = std::copy(first, last, keep_current_to(a, a_end, out));
    if (in_place) {
      r.c.resize(std::size_t(out - begin));
    } else {
      spare_.resize(std::size_t(out - begin));
      r.c.swap(spare_);
    }
    r.head = r.stop = 0;
  }

  // The cheapest of the points at fractions ts of the way from u to v, for the quadric q.
  void along(const Quadric& q, Index u, Index v, std::span<const double> ts, Vec3d& pos, double& cost) const {
    cost = cheapest_along(q.q, P_[u].data(), P_[v].data(), ts, pos.data());
  }
  // The points placement: endpoint chooses between.
  static constexpr double kEnds[] = {0.0, 1.0};

  // Where the edge (u, v) collapses to and at what cost; which end stays. (Inlined, so that
  // planning, which needs the cost alone, skips the rest: 3% of the instructions.)
  [[gnu::always_inline]] bool target_of(Index u, Index v, Index& keep, Index& gone, Vec3d& pos, double& cost) const {
    if (locked_[u] && locked_[v]) return false;
    const Quadric q = Q_[u] + Q_[v];
    if (locked_[u] || locked_[v]) {
      keep = locked_[u] ? u : v;
      gone = keep == u ? v : u;
      pos = P_[keep];
      cost = q.eval(pos);
      return true;
    }
    keep = v;
    gone = u;
    switch (opt_.placement) {
      case Placement::Midpoint:
        pos = 0.5 * (P_[u] + P_[v]);
        cost = q.eval(pos);
        break;
      case Placement::Endpoint:
        along(q, u, v, kEnds, pos, cost);
        break;
      case Placement::Optimal: {
        const AtMinimiser<double> m = at_minimiser(q.q, P_[u].data(), P_[v].data());
        if (usable(m)) {
          pos = {m.x, m.y, m.z};
          cost = m.cost;
        } else if (flat_along(q.q, P_[u].data(), P_[v].data())) {  // flat along the edge: its midpoint
          cost = at_midpoint(q.q, P_[u].data(), P_[v].data(), pos.data());
        } else {  // singular or far away: the cheapest of points along the edge
          along(q, u, v, kAlongEdge, pos, cost);
        }
        break;
      }
    }
    if (!boundary_[gone] || boundary_[keep]) return true;
    // A boundary vertex folds into an interior one: keep the boundary vertex instead.
    std::swap(keep, gone);
    return true;
  }

  // Asks for both cache lines of a quadric (80 bytes) before they are read. Planning a kept
  // vertex's edges waited on its neighbours' quadrics one after another otherwise: a tenth
  // of the time on the million-triangle mesh.
  static void prefetch(const Quadric& q) {
    __builtin_prefetch(q.q);
    __builtin_prefetch(q.q + 9);
  }

  bool valid(Index gone, Index keep, const Vec3d& pos) {
    // The faces that move are listed as the lists are walked for the link condition, and then
    // tested: none may flip or degenerate (every test must pass, so their order does not matter).
    // (By place: the walk of keep's list writes every face, and counts the moved ones.)
    if (moved_.size() < std::size_t(vf_[keep].count) + vf_[gone].count) moved_.resize(2 * (std::size_t(vf_[keep].count) + vf_[gone].count));
    Moved* const moved = moved_.data();
    std::size_t n = 0;
    auto list = [&](const Corner& c, bool moves) {  // (written in any case, counted where it moves)
      moved[n] = Moved(c.a, c.b);
      __builtin_prefetch(&P_[c.a]);  // (for moves_well, after the walk)
      __builtin_prefetch(&P_[c.b]);
      n += moves;
    };
    const auto fg = faces(gone);
    for (const Corner& c : fg) __builtin_prefetch(&c);  // (keep's branches would hold these loads back)
    // The faces on the edge give the vertices opposite it; keep's ring is marked.
    const std::uint32_t stamp = next_stamp();
    Index opp[3], n_opp = 0;
    for (const Corner& c : faces(keep)) {  // (without a branch on whether the face is on the edge, which went at random)
      mark_[c.a] = mark_[c.b] = stamp;
      const bool on_edge = (c.a == gone) | (c.b == gone);
      list(c, !on_edge);
      opp[std::min<Index>(n_opp, 2)] = c.a ^ c.b ^ gone;
      n_opp += on_edge;
    }
    if (n_opp == 0 || n_opp > 2) return false;  // no face on the edge / a third
    const std::size_t moved_by_keep = n;
    for (Index k = 0; k < n_opp; ++k) __builtin_prefetch(vface_.data() + vf_[opp[k]].start);  // the collapse edits them
    if (n_opp == 2 && (opp[0] == opp[1] || (boundary_[gone] && boundary_[keep]))) return false;  // twice the same face / would pinch
    if (n_opp == 1) opp[1] = opp[0];  // (one face on the edge: the tests below read both)
    // Link condition: the vertices next to both ends are exactly the opposite ones. With the
    // vertices it asks the same of edges: a face (gone, o₁, o₂) and a face (keep, o₁, o₂)
    // would become one face twice (a tetrahedron collapsing).
    auto spans = [&](const Corner& c) { return (c.a == opp[0] && c.b == opp[1]) || (c.a == opp[1] && c.b == opp[0]); };
    auto shared = [&](Index w) { return mark_[w] == stamp && w != opp[0] && w != opp[1]; };
    bool spans_gone = false;
    for (const Corner& c : fg) {
      if (c.a == keep || c.b == keep) continue;  // on the edge
      if (shared(c.a) || shared(c.b)) return false;
      spans_gone = spans_gone || (n_opp == 2 && spans(c));
      list(c, true);
      if (beyond_cache_) {  // (the collapse edits their lists)
        __builtin_prefetch(vface_.data() + vf_[c.a].start);
        __builtin_prefetch(vface_.data() + vf_[c.b].start);
      } else {
        __builtin_prefetch(&vf_[c.a]);
        __builtin_prefetch(&vf_[c.b]);
      }
    }
    if (spans_gone)
      for (const Corner& c : faces(keep))
        if (spans(c)) return false;
    if (!beyond_cache_)
      for (std::size_t i = moved_by_keep; i < n; ++i) {  // (asked for above: their lists now)
        __builtin_prefetch(vface_.data() + vf_[moved_[i].a].start);
        __builtin_prefetch(vface_.data() + vf_[moved_[i].b].start);
      }
    n_moved_ = n;
    return moves_well(keep, gone, moved_by_keep, pos) && (!opt_.prevent_flips || folds_ok());
  }

  // Whether the faces in moved_ (the first `by_keep` around keep, the others around gone) neither
  // degenerate nor turn by more than 60° when keep and gone move to pos; their normals go to
  // moved_. (At about 80°, the bound before, the bench's Hausdorff error was 28% higher for spot
  // at 1%, 21% for camelhead at 1%, 15% for the big mesh at 1%.) Two faces at a time where there
  // is SSE2, with the same bits: 1-2% faster than one by one as the lists are walked.
  bool moves_well(Index keep, Index gone, std::size_t by_keep, const Vec3d& pos) {
    std::size_t i = 0;
#if defined(__SSE2__)
    for (; i + 2 <= n_moved_; i += 2) {
      Moved &m0 = moved_[i], &m1 = moved_[i + 1];
      const Vec3d &from0 = P_[i < by_keep ? keep : gone], &from1 = P_[i + 1 < by_keep ? keep : gone];
      Lanes from[3], a[3], b[3], to[3], after[3], before[3];
      for (int k = 0; k < 3; ++k) {
        from[k] = Lanes::of(from0[k], from1[k]);
        a[k] = Lanes::of(P_[m0.a][k], P_[m1.a][k]);
        b[k] = Lanes::of(P_[m0.b][k], P_[m1.b][k]);
        to[k] = Lanes(pos[k]);
      }
      const Lanes::Mask ok = face_move(from, a, b, to, Lanes(flip_cos_), opt_.prevent_flips, after, before);
      if (!ok[0] || !ok[1]) return false;
      for (int k = 0; k < 3; ++k) {
        after[k].store(m0.after[k], m1.after[k]);
        before[k].store(m0.before[k], m1.before[k]);
      }
    }
#endif
    for (; i < n_moved_; ++i) {
      Moved& m = moved_[i];
      if (!face_move(P_[i < by_keep ? keep : gone].data(), P_[m.a].data(), P_[m.b].data(), pos.data(), flip_cos_, opt_.prevent_flips,
                     m.after, m.before))
        return false;
    }
    return true;
  }

  // After the move, no two moved faces next to each other may fold onto each other: no
  // dihedral sharper than about 135° that was not already there. (Checking the faces across
  // their third edges as well, which do not move, cost a sixth of the time and changed two of
  // the bench's twenty error figures, both for the worse.)
  struct Moved {  // a face the collapse moves: its other vertices, unit normals after and before
    Moved() {}
    Moved(Index a_, Index b_) : a(a_), b(b_) {}  // (the normals: by moves_well)
    Index a, b;
    double after[3], before[3];
  };
  static bool folds(const Moved& f, const Moved& g) {
    auto dot = [](const double* u, const double* w) { return u[0] * w[0] + u[1] * w[1] + u[2] * w[2]; };
    const double after = dot(f.after, g.after);
    return after < -0.7 && after < dot(f.before, g.before) - 1e-9;
  }
  bool folds_ok() {
    // Faces next to each other share one of their moved-around vertices, and in a fan each of
    // those has two of the faces: they are paired through it (slot_ holds the first face;
    // mark_ says whether one or two were met). A third face at a vertex: every pair is tried.
    const std::uint32_t once = next_stamp(), twice = next_stamp();
    for (std::size_t i = 0; i < n_moved_; ++i)
      for (Index w : {moved_[i].a, moved_[i].b}) {
        if (mark_[w] == twice) return folds_ok_all();
        if (mark_[w] != once) {
          mark_[w] = once;
          slot_[w] = Index(i);
        } else {
          mark_[w] = twice;
          if (folds(moved_[slot_[w]], moved_[i])) return false;
        }
      }
    return true;
  }
  bool folds_ok_all() const {
    for (std::size_t i = 0; i < n_moved_; ++i)
      for (std::size_t j = i + 1; j < n_moved_; ++j) {
        const Moved &f = moved_[i], &g = moved_[j];
        if ((f.a == g.a || f.a == g.b || f.b == g.a || f.b == g.b) && folds(f, g)) return false;
      }
    return true;
  }

  // A stamp no per-vertex mark holds yet.
  std::uint32_t next_stamp() {
    if (++stamp_ == 0) {  // wrapped: no mark may look current
      std::fill(mark_.begin(), mark_.end(), 0u);
      stamp_ = 1;
    }
    return stamp_;
  }

  // Texture coordinates and colours of the corners that a collapse moves to keep.
  void carry_attributes(Index gone, Index keep, const Vec3d& pos) {
    // Attribute of `gone`'s corners once they belong to `keep`.
    Index seam_tex = kInvalidIndex, seam_col = kInvalidIndex;
    for (const Corner& c : faces(gone))
      if (c.a == keep || c.b == keep) {  // keep's corner: the one after gone's, or the one after that
        const Index corner = 3 * c.face() + Index((c.k() + (c.a == keep ? 1 : 2)) % 3);
        if (has_tex_) seam_tex = tex_[corner];
        if (has_col_) seam_col = col_[corner];
      }
    const bool interpolate = !locked_[keep] && !locked_[gone];
    Index new_tex = seam_tex, new_col = seam_col;
    if (interpolate) {
      const Vec3d e = P_[keep] - P_[gone];
      const double t = e.squaredNorm() > 0 ? std::clamp((pos - P_[gone]).dot(e) / e.squaredNorm(), 0.0, 1.0) : 0.5;
      if (has_tex_) {
        tex_values_.push_back((1 - t) * tex_values_[ref_tex_[gone]] + t * tex_values_[ref_tex_[keep]]);
        new_tex = static_cast<Index>(tex_values_.size() - 1);
        ref_tex_[keep] = new_tex;
      }
      if (has_col_) {
        col_values_.push_back(float(1 - t) * col_values_[ref_col_[gone]] + float(t) * col_values_[ref_col_[keep]]);
        new_col = static_cast<Index>(col_values_.size() - 1);
        ref_col_[keep] = new_col;
      }
    } else if (!seam_[keep]) {  // locked by preserve_boundary only: one value at keep
      if (has_tex_) new_tex = ref_tex_[keep];
      if (has_col_) new_col = ref_col_[keep];
    }
    // Gone's corners take keep's attributes (off the edge's faces, which go); with
    // interpolation, every corner of keep takes the new values.
    for (Index moved : {gone, keep}) {
      if (moved == keep && !interpolate) continue;
      const Index other = moved == gone ? keep : gone;
      for (const Corner& c : faces(moved)) {
        if (c.a == other || c.b == other) continue;  // on the edge
        const Index corner = 3 * c.face() + Index(c.k());
        if (has_tex_) tex_[corner] = new_tex;
        if (has_col_) col_[corner] = new_col;
      }
    }
  }

  void collapse(Index gone, Index keep, const Vec3d& pos) {
    if (has_tex_ || has_col_) carry_attributes(gone, keep, pos);
    // The faces on the edge (in both lists) go; gone's others move to keep, whose new list
    // (the two merged, in face order) goes to the end of the storage. Every vertex of these
    // faces waits for the next pass. Keep's edges are met on the way, each once (the mesh is a
    // manifold, so each is in at most two faces), in the order neighbours() would meet them.
    const std::uint32_t met = next_stamp();
    mark_[keep] = met;
    if (busy_[gone] | busy_[keep]) {
      // Next to an earlier collapse of this pass (it costs nothing): that one's new edges (to
      // plan, or planned) with these ends are out of date. The entries before these go when the
      // pass ends; this collapse lists its own.
      const std::size_t listed = plans_at_once() ? fresh_.size() : pending_.size();
      if (late_.empty()) late_.assign(P_.size(), {0, 0});  // (only where a mesh has such collapses)
      late_[gone] = late_[keep] = {pass_, Index(listed)};
      any_late_ = true;
    }
    std::size_t start = vface_.size();
    const std::size_t most = vf_[gone].count + vf_[keep].count;
    if (vface_.capacity() < start + most) {
      // Full. Beyond the caches: the lists moved together where they fill at most three
      // quarters of it, which after the first time is always (a collapse takes 6 corners
      // away), otherwise half as much room again; the peak memory stays near the lists' first
      // size. Within them, twice the room (moved together here, 1-3% slower).
      if (beyond_cache_ && 4 * (3 * alive_faces_ + most) <= 3 * vface_.capacity()) compact_lists();
      else vface_.reserve(std::max(start + most, beyond_cache_ ? vface_.capacity() + vface_.capacity() / 2 : 2 * vface_.capacity()));
      start = vface_.size();
    }
    vface_.resize(start + most);
    appended_.push_back({keep, Index(start)});
    Corner* merged = vface_.data() + start;
    const auto fg = faces(gone), fk = faces(keep);  // (after the storage has grown)
    for (auto i = fg.begin(), j = fk.begin(); i != fg.end() || j != fk.end();) {
      const bool of_gone = j == fk.end() || (i != fg.end() && i->face() <= j->face());
      const bool of_keep = i == fg.end() || (j != fk.end() && j->face() <= i->face());
      const Corner c = of_gone ? *i : *j;
      const Index f = c.face();
      i += of_gone;
      j += of_keep;
      if (of_gone && of_keep) {  // on the edge: out of the opposite vertex's list too
        --alive_faces_;
        const Index w = c.a == keep ? c.b : c.a;
        // f out of w's list, which keeps its order: without branches or a call to memmove
        // (the lists are short).
        Corner* const list = vface_.data() + vf_[w].start;
        const Index n = vf_[w].count--;
        Index kept = 0;
        for (Index k = 0; k < n; ++k) {
          const Corner g = list[k];
          list[kept] = g;
          kept += g.face() != f;
        }
        continue;
      }
      if (of_gone) {  // the face (gone, a, b) becomes (keep, a, b): a's corner is (b, gone), b's (gone, a)
        corner_of(c.a, f).b = keep;
        corner_of(c.b, f).a = keep;
      }
      *merged++ = c;
      for (Index w : in_order(c))
        if (mark_[w] != met) {
          mark_[w] = met;
          busy_[w] |= kNext;
          if (beyond_cache_) prefetch(Q_[w]);  // (planned right away, below)
          pending_.push_back({std::min(keep, w), std::max(keep, w)});
        }
    }
    // Busy: every vertex of these faces. (An opposite vertex is in another of them, or, once
    // the edge's faces go, in no face at all: nothing can collapse into it.)
    busy_[gone] = busy_[keep] = kMoved;
    vf_[gone].count = 0;
    vf_[keep] = {static_cast<Index>(start), static_cast<Index>(merged - (vface_.data() + start))};
    vface_.resize(start + vf_[keep].count);
    P_[keep] = pos;
    Q_[keep] += Q_[gone];
    boundary_[keep] = boundary_[keep] || boundary_[gone];
    kept_.push_back(keep);
    gone_.push_back(gone);
    // Keep's edges are planned again when the pass ends. Their quadric costs cannot change
    // before: every vertex next to keep is busy, so neither their quadrics and positions nor
    // keep's faces change again in this pass (but by a collapse that costs nothing, after which
    // drop_late() drops the edges listed here with its ends: it lists its own). Where the mesh
    // is beyond the caches they are planned right away, while the neighbourhood is still in
    // cache (at the pass's end, the million-triangle mesh took 1-2.5% longer). So is the view
    // cost, whose mean edge length may see a later collapse two rings out.
    if (plans_at_once()) plan_pending();
  }
  bool plans_at_once() const { return beyond_cache_ || opt_.cost == CollapseCost::View; }

  // The new edges of this pass's collapses, to plan (pending_) or planned (fresh_), less those
  // listed before a later collapse of the pass moved or removed one of their ends.
  void drop_late() {
    auto late = [&](Index w, std::size_t i) { return late_[w].pass == pass_ && i < late_[w].listed; };
    auto drop = [&](auto& list, auto ends) {
      std::size_t n = 0;
      for (std::size_t i = 0; i < list.size(); ++i) {
        const auto [a, b] = ends(list[i]);
        if (!late(a, i) && !late(b, i)) list[n++] = list[i];
      }
      list.resize(n);
    };
    if (plans_at_once()) drop(fresh_, [](const Candidate& c) { return std::array<Index, 2>{c.u, c.v}; });
    else drop(pending_, [](const std::array<Index, 2>& e) { return e; });
    any_late_ = false;
  }

  // This pass's kept vertices' edges, planned into fresh_ in the order they were met, with the
  // quadrics and positions of the edges 8 ahead asked for.
  void plan_pending() {
    plan_edges(pending_.data(), pending_.size(), fresh_, kAhead);
    pending_.clear();
  }
  static constexpr std::size_t kAhead = 8;

  double mean_edge(Index v) const {
    double sum = 0;
    std::size_t n = 0;
    for (const Corner& c : faces(v))
      for (Index w : in_order(c)) {
        sum += (P_[w] - P_[v]).norm();
        ++n;
      }
    return n ? sum / double(n) : 0.0;
  }
  double view_priority(Index v) const {
    return -(P_[v] - opt_.eye).norm() / max_eye_ + mean_edge(v) / max_len_;
  }

  std::optional<Candidate> candidate(Index u, Index v) const {
    Index keep = u, gone = v;
    Vec3d pos = Vec3d::Zero();
    double cost = 0;
    if (!target_of(u, v, keep, gone, pos, cost)) return std::nullopt;
    double priority = std::max(0.0, cost);
    if (opt_.cost == CollapseCost::View) priority = view_priority(gone);
    return Candidate{order_bits(float(priority)), u, v, pass_};
  }

  // The N output vertices with the largest quadric error, with their quadrics' ellipsoids.
  std::vector<ErrorEllipsoid> ellipsoids(std::size_t n) const {
    std::vector<std::pair<double, Index>> order;
    std::vector<char> used(P_.size(), 0);
    for (const auto& t : tri_)
      for (Index v : t) used[v] = 1;
    for (Index v = 0; v < P_.size(); ++v)
      if (used[v]) order.emplace_back(std::max(0.0, Q_[v].eval(P_[v])), v);
    n = std::min(n, order.size());
    std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(n), order.end(), std::greater<>());
    std::vector<ErrorEllipsoid> out;
    double largest = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const Quadric& q = Q_[order[i].second];
      Eigen::Matrix3d A;
      A << q.q[0], q.q[1], q.q[2], q.q[1], q.q[4], q.q[5], q.q[2], q.q[5], q.q[7];
      // Flat regions make A singular (no constraint along the surface): regularise.
      A += Eigen::Matrix3d::Identity() * (1e-3 * A.trace() + 1e-12);
      Eigen::LLT<Eigen::Matrix3d> llt(A);
      if (llt.info() != Eigen::Success) continue;
      // x = c + L^{-T} u maps the unit sphere onto (x − c)ᵀ A (x − c) = 1.
      const Eigen::Matrix3d axes = llt.matrixU().solve(Eigen::Matrix3d::Identity());
      ErrorEllipsoid e;
      e.center = P_[order[i].second];
      e.axes = axes;
      e.error = std::sqrt(order[i].first);
      largest = std::max(largest, axes.colwise().norm().maxCoeff());
      out.push_back(e);
    }
    // One scale for all, so their sizes compare: the largest semi-axis is 5% of the extent.
    BoundingBox box;
    for (Index v = 0; v < P_.size(); ++v)
      if (used[v]) box.add(P_[v]);
    const double scale = largest > 0 ? 0.05 * box.diagonal().norm() / largest : 1.0;
    for (auto& e : out) e.axes *= scale;
    return out;
  }

  // After the collapses, a vertex stands where its quadric is least, at the planes' crossing: on
  // a curved part the faces between such vertices cut through the surface (inside where it is
  // convex). One step of fitting them to the input vertices follows (fit.h), each input vertex
  // with the vertex it collapsed into: from the collapses in reverse order (a kept vertex that
  // collapsed later already has its own). Where there are many more than kFitPoints per output
  // vertex, every `every`-th input vertex alone (the vertices are in Morton order: evenly over the
  // surface). (In a file of its own: in this one, it changed how GCC 12 laid out and inlined the
  // passes, 1-2% slower.)
  static constexpr double kFitStep = 0.4;
  void fit_to_input(const Progress& progress) {
    for (Run& r : runs_) r.c = BigVector<Candidate>();  // (done with: less peak memory below)
    spare_ = BigVector<Candidate>();
    fresh_ = BigVector<Candidate>();
    for (std::vector<Candidate>& p : pool_) p = std::vector<Candidate>();
    const std::size_t V = P_.size();
    // The output's vertices by number, and per input vertex the number of the one it went into.
    std::vector<Index> vertex(V), into(V);
    Index n = 0;
    for (Index v = 0; v < V; ++v) {  // (without a branch)
      const bool out = vf_[v].count != 0;
      into[v] = out ? n : kInvalidIndex;
      vertex[n] = v;
      n += out;
    }
    vertex.resize(n);
    for (std::size_t i = gone_.size(); i-- > 0;) into[gone_[i]] = into[kept_[i]];
    const std::size_t every = std::max<std::size_t>(1, V / (detail::kFitPoints * (n + 1)));
    detail::fit_to_points({P_.data(), V}, {tri_.data(), tri_.size()}, vertex, into, {locked_.data(), V}, {origin_.data(), V}, into,
                          every, kFitStep, opt_.prevent_flips, progress);  // (an input vertex in the output: its own number)
  }

  Mesh output() const {
    Mesh m;
    std::vector<Index> remap(P_.size(), kInvalidIndex);
    std::vector<Index> tex_remap(tex_values_.size(), kInvalidIndex), col_remap(col_values_.size(), kInvalidIndex);
    for (Index f = 0; f < tri_.size(); ++f) {
      Index c[3];
      for (int k = 0; k < 3; ++k) {
        const Index v = tri_[f][k];
        if (remap[v] == kInvalidIndex) {
          remap[v] = static_cast<Index>(m.positions.size());
          m.positions.push_back(P_[v].cast<float>());
        }
        c[k] = remap[v];
        if (has_tex_) {
          Index& t = tex_remap[tex_[3 * f + k]];
          if (t == kInvalidIndex) {
            t = static_cast<Index>(m.texcoords.values.size());
            m.texcoords.values.push_back(tex_values_[tex_[3 * f + k]]);
          }
          m.texcoords.indices.push_back(t);
        }
        if (has_col_) {
          Index& t = col_remap[col_[3 * f + k]];
          if (t == kInvalidIndex) {
            t = static_cast<Index>(m.colors.values.size());
            m.colors.values.push_back(col_values_[col_[3 * f + k]]);
          }
          m.colors.indices.push_back(t);
        }
      }
      m.add_face({c[0], c[1], c[2]});
    }
    return m;
  }

  DecimateOptions opt_;
  BigVector<Vec3d> P_;
  BigVector<std::array<Index, 3>> tri_;  // the faces, where the lists were built from them or wrote them
  std::vector<char> boundary_, locked_, seam_;
  std::size_t alive_faces_ = 0;
  std::size_t faces_ = 0;  // face numbers in use in the lists (dead faces keep theirs until tri_ is written)
  struct FaceList {
    Index start, count;  // in vface_
  };
  BigVector<FaceList> vf_;  // vertex-to-face lists
  BigVector<Corner> vface_;
  std::vector<Index> layout_;  // the vertices whose lists lie before laid_out_, in that order
  std::size_t laid_out_ = 0;
  std::vector<std::pair<Index, Index>> appended_;  // the lists written after it: (vertex, start), in order
  BigVector<Quadric> Q_;
  bool has_tex_ = false, has_col_ = false;
  std::vector<Index> tex_, col_, ref_tex_, ref_col_;
  std::vector<Vec2f> tex_values_;
  std::vector<Vec4f> col_values_;
  Run runs_[2];                              // the candidates: older, newer
  // Candidates dearer than threshold_ (all of the pool's are), by the top bits of their key.
  static constexpr int kPoolShift = 23;
  static constexpr std::size_t kPoolBuckets = std::size_t(1) << (32 - kPoolShift);
  std::vector<Candidate> pool_[kPoolBuckets];  // (not in huge pages: a bucket in use would hold a 2 MiB page each)
  std::size_t pooled_ = 0, pool_floor_ = 4096;  // candidates in the pool; twice this: the stale go
  std::uint32_t threshold_ = UINT32_MAX;
  BigVector<Candidate> batch_;
  BigVector<Candidate> spare_, fresh_;       // scratch; this pass's new plans
  std::uint32_t pass_ = 0;
  std::uint32_t zero_key_ = 0;               // keys up to it cost nothing (0: none do)
  double diagonal_ = 0;                      // of the positions' box
  struct Late {
    std::uint32_t pass;  // the pass of the collapse that moved or removed the vertex
    Index listed;        // how many new edges that pass had listed before it
  };
  std::vector<Late> late_;                   // per vertex, once a collapse next to another has been made
  bool any_late_ = false;                    // in this pass
  static constexpr double kLooseFlipCos = 0.2;  // cos of about 80°
  double flip_cos_ = 0.5;                    // a moved face turns by less than this angle's cosine
  bool beyond_cache_ = false;                // positions and quadrics over 16 MiB: prefetch deeper
  std::vector<std::uint8_t> busy_;           // vertices of this pass's collapses: kMoved, and/or kNext (in their faces)
  static constexpr std::uint8_t kNext = 1, kMoved = 2;
  BigVector<std::uint32_t> changed_;         // per vertex: the last pass that moved or removed it
  std::vector<Index> kept_, gone_;           // each collapse's kept and removed vertex: this pass's from pass_kept_ on
  std::size_t pass_kept_ = 0;                // (every pass's are kept where fits_)
  std::vector<std::size_t> held_[2];         // where this pass's held-back candidates are, by run: the first held_n_
  std::size_t held_n_[2] = {0, 0};
  struct Neighbour {
    Index v;
    int shared;  // faces
  };
  std::vector<Neighbour> nb_;
  std::vector<std::array<Index, 2>> pending_;  // the kept vertices' edges, to plan when the pass ends
  BigVector<Index> slot_;          // per vertex: its place in nb_ (when nb_ agrees), or the fold check's first face
  BigVector<std::uint32_t> mark_;  // per vertex: the stamp of the last check (link or fold) that marked it
  std::uint32_t stamp_ = 0;
  std::vector<Moved> moved_;  // the first n_moved_
  std::size_t n_moved_ = 0;
  const bool avx2_ = detail::has_avx2_edge_costs();
  const bool fits_ = opt_.placement == Placement::Optimal;  // (declared after opt_)
  BigVector<Vec3f> origin_;  // per input vertex: its position in the input
  std::vector<double> costs_;  // plan_edges' scratch
  double max_eye_ = 0, max_len_ = 0;
};

}  // namespace

Mesh ellipsoid_mesh(const std::vector<ErrorEllipsoid>& ellipsoids, int segments) {
  Mesh m;
  const int rings = std::max(3, segments / 2), seg = std::max(3, segments);
  for (const ErrorEllipsoid& e : ellipsoids) {
    const Index base = static_cast<Index>(m.positions.size());
    for (int i = 0; i <= rings; ++i) {
      const double th = std::numbers::pi * i / rings;
      for (int j = 0; j < seg; ++j) {
        const double ph = 2 * std::numbers::pi * j / seg;
        const Vec3d u(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
        m.positions.push_back((e.center + e.axes * u).cast<float>());
      }
    }
    auto at = [&](int i, int j) { return static_cast<Index>(base + i * seg + (j % seg)); };
    const bool flip = e.axes.determinant() < 0;
    for (int i = 0; i < rings; ++i)
      for (int j = 0; j < seg; ++j) {
        Index a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
        if (flip) std::swap(b, d);
        if (i > 0) m.add_face({a, b, d});
        if (i + 1 < rings) m.add_face({b, c, d});
      }
  }
  return m;
}

DecimateResult decimate(const Mesh& mesh, const DecimateOptions& options, Progress& progress) {
  if (!options.target_faces && !options.target_ratio && !options.max_error)
    throw InvalidInput("decimate needs one of target_faces, target_ratio or max_error");
  if (options.target_ratio && !(*options.target_ratio > 0 && *options.target_ratio <= 1))
    throw InvalidInput("target_ratio must be in (0, 1]");
  if (options.max_error && !(*options.max_error >= 0)) throw InvalidInput("max_error must be at least 0");
  mesh.validate("decimate input");  // (indices in range, finite values: the fast path trusts them)
  progress.update("prepare", 0.0);
  Decimator d(mesh, options);
  return d.run(progress);
}

}  // namespace facet
