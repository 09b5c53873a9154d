// Edge collapse costs four edges at a time in AVX2 registers, for decimate.cpp's planning, and the
// faces' planes for its quadrics. Built with -mavx2 (and without FMA, so that no product and sum
// fuse into one rounding) and called only where the processor has AVX2: the same bits as the
// one-double code, in half the instructions of its two-lane SSE2 form. It includes nothing that
// defines inline functions other files also use (Eigen, say): a copy built for AVX2 could be the
// one the linker keeps for all of them. `nm` on its object shows its three functions and nothing
// else that links.
#include "core/remesh/qem_lanes.h"

#if defined(FACET_QEM_AVX2)
#include <immintrin.h>

namespace facet {
namespace {

// Four doubles for four edges, with what at_minimiser(), usable() and cheapest_along() ask of a
// number, lane by lane.
struct Lanes4 {
  __m256d v;
  Lanes4() = default;
  Lanes4(double x) : v(_mm256_set1_pd(x)) {}  // (for constants)
  explicit Lanes4(__m256d x) : v(x) {}
  friend Lanes4 operator+(Lanes4 a, Lanes4 b) { return Lanes4(_mm256_add_pd(a.v, b.v)); }
  friend Lanes4 operator-(Lanes4 a, Lanes4 b) { return Lanes4(_mm256_sub_pd(a.v, b.v)); }
  friend Lanes4 operator*(Lanes4 a, Lanes4 b) { return Lanes4(_mm256_mul_pd(a.v, b.v)); }
  friend Lanes4 operator/(Lanes4 a, Lanes4 b) { return Lanes4(_mm256_div_pd(a.v, b.v)); }
  friend Lanes4 lane_abs(Lanes4 a) { return Lanes4(_mm256_andnot_pd(_mm256_set1_pd(-0.0), a.v)); }
  friend Lanes4 lane_max(Lanes4 a, Lanes4 b) { return Lanes4(_mm256_max_pd(a.v, b.v)); }
  // Comparisons: all bits set in the lanes where it holds (ordered and quiet, as <, >, <=, != on
  // doubles are).
  struct Mask {
    __m256d m;
    friend Mask operator&(Mask a, Mask b) { return {_mm256_and_pd(a.m, b.m)}; }
    int bits() const { return _mm256_movemask_pd(m); }
  };
  friend Mask operator<(Lanes4 a, Lanes4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_LT_OQ)}; }
  friend Mask operator>(Lanes4 a, Lanes4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_GT_OQ)}; }
  friend Mask operator<=(Lanes4 a, Lanes4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_LE_OQ)}; }
  friend Mask operator!=(Lanes4 a, Lanes4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_NEQ_UQ)}; }
  friend Mask lane_finite(Lanes4 a) {  // (a − a is 0 for finite a, NaN otherwise)
    const __m256d z = _mm256_sub_pd(a.v, a.v);
    return {_mm256_cmp_pd(z, z, _CMP_EQ_OQ)};
  }
  friend Lanes4 lane_select(Mask m, Lanes4 a, Lanes4 b) { return Lanes4(_mm256_blendv_pd(b.v, a.v, m.m)); }
  friend Lanes4 lane_sqrt(Lanes4 a) { return Lanes4(_mm256_sqrt_pd(a.v)); }
};

// The rows r0..r3 (one edge each) as columns: out[k] holds element k of every row.
inline void transpose4(__m256d r0, __m256d r1, __m256d r2, __m256d r3, Lanes4* out) {
  const __m256d t0 = _mm256_unpacklo_pd(r0, r1), t1 = _mm256_unpackhi_pd(r0, r1);  // 00 10 02 12 | 01 11 03 13
  const __m256d t2 = _mm256_unpacklo_pd(r2, r3), t3 = _mm256_unpackhi_pd(r2, r3);
  out[0] = Lanes4(_mm256_permute2f128_pd(t0, t2, 0x20));
  out[1] = Lanes4(_mm256_permute2f128_pd(t1, t3, 0x20));
  out[2] = Lanes4(_mm256_permute2f128_pd(t0, t2, 0x31));
  out[3] = Lanes4(_mm256_permute2f128_pd(t1, t3, 0x31));
}

}  // namespace

namespace detail {

bool has_avx2_edge_costs() { return __builtin_cpu_supports("avx2"); }

std::size_t edge_costs_avx2(const double* q, const double* p, const std::array<std::uint32_t, 2>* e, std::size_t n, double* cost, std::size_t ahead) {
  std::size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    if (ahead && i + ahead + 4 <= n)
      for (std::size_t k = i + ahead; k < i + ahead + 4; ++k)
        for (std::uint32_t w : e[k]) {
          __builtin_prefetch(q + 10 * std::size_t(w));
          __builtin_prefetch(q + 10 * std::size_t(w) + 9);
          __builtin_prefetch(p + 3 * std::size_t(w));
        }
    // Each edge's quadric, its ends' summed (u's first, as Quadric's + does), then by coefficient.
    __m256d lo[4], mid[4];
    __m128d hi[4];
    for (int k = 0; k < 4; ++k) {
      const double *a = q + 10 * std::size_t(e[i + k][0]), *b = q + 10 * std::size_t(e[i + k][1]);
      lo[k] = _mm256_add_pd(_mm256_loadu_pd(a), _mm256_loadu_pd(b));
      mid[k] = _mm256_add_pd(_mm256_loadu_pd(a + 4), _mm256_loadu_pd(b + 4));
      hi[k] = _mm_add_pd(_mm_loadu_pd(a + 8), _mm_loadu_pd(b + 8));
    }
    Lanes4 Q[10];
    transpose4(lo[0], lo[1], lo[2], lo[3], Q);
    transpose4(mid[0], mid[1], mid[2], mid[3], Q + 4);
    const __m256d h01 = _mm256_set_m128d(hi[1], hi[0]), h23 = _mm256_set_m128d(hi[3], hi[2]);  // 8 9 | 8 9
    const __m256d q8 = _mm256_unpacklo_pd(h01, h23), q9 = _mm256_unpackhi_pd(h01, h23);      // lanes 0 2 1 3
    Q[8] = Lanes4(_mm256_permute4x64_pd(q8, 0xD8));
    Q[9] = Lanes4(_mm256_permute4x64_pd(q9, 0xD8));
    Lanes4 pu[3], pv[3];
    for (int c = 0; c < 3; ++c) {
      auto at = [&](int k, int end) { return p[3 * std::size_t(e[i + k][end]) + c]; };
      pu[c] = Lanes4(_mm256_set_pd(at(3, 0), at(2, 0), at(1, 0), at(0, 0)));
      pv[c] = Lanes4(_mm256_set_pd(at(3, 1), at(2, 1), at(1, 1), at(0, 1)));
    }
    const AtMinimiser<Lanes4> m = at_minimiser(Q, pu, pv);
    const Lanes4::Mask ok = usable(m);
    Lanes4 c = m.cost;
    if (ok.bits() != 0xF) {  // costed along the edge, as for one double
      Lanes4 pos[3];
      const Lanes4::Mask flat = flat_along(Q, pu, pv);
      Lanes4 along = at_midpoint(Q, pu, pv, pos);
      if ((ok.bits() | flat.bits()) != 0xF) along = lane_select(flat, along, cheapest_along(Q, pu, pv, kAlongEdge, pos));
      c = lane_select(ok, c, along);
    }
    _mm256_storeu_pd(cost + i, c.v);
  }
  return i;
}

std::size_t face_planes_avx2(const double* p, const std::array<std::uint32_t, 3>* t, std::size_t n, double* plane, unsigned char* ok) {
  std::size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    Lanes4 a[3], b[3], c[3];
    for (int k = 0; k < 3; ++k) {
      auto at = [&](int f, int corner) { return p[3 * std::size_t(t[i + f][corner]) + k]; };
      a[k] = Lanes4(_mm256_set_pd(at(3, 0), at(2, 0), at(1, 0), at(0, 0)));
      b[k] = Lanes4(_mm256_set_pd(at(3, 1), at(2, 1), at(1, 1), at(0, 1)));
      c[k] = Lanes4(_mm256_set_pd(at(3, 2), at(2, 2), at(1, 2), at(0, 2)));
    }
    const Lanes4 u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    Lanes4 nn[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    const Lanes4 len = lane_sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
    const int has = (len > Lanes4(0.0)).bits();
    for (int k = 0; k < 3; ++k) nn[k] = nn[k] / len;
    const Lanes4 d(_mm256_xor_pd((nn[0] * a[0] + nn[1] * a[1] + nn[2] * a[2]).v, _mm256_set1_pd(-0.0)));  // (−x, as for a double: −0 for 0)
    alignas(32) double x[4][4];
    _mm256_store_pd(x[0], nn[0].v);
    _mm256_store_pd(x[1], nn[1].v);
    _mm256_store_pd(x[2], nn[2].v);
    _mm256_store_pd(x[3], d.v);
    for (int f = 0; f < 4; ++f) {
      for (int k = 0; k < 4; ++k) plane[4 * (i + f) + k] = x[k][f];
      ok[i + f] = (has >> f) & 1;
    }
  }
  return i;
}

}  // namespace detail
}  // namespace facet

#else

namespace facet::detail {
bool has_avx2_edge_costs() { return false; }
std::size_t edge_costs_avx2(const double*, const double*, const std::array<std::uint32_t, 2>*, std::size_t, double*, std::size_t) { return 0; }
std::size_t face_planes_avx2(const double*, const std::array<std::uint32_t, 3>*, std::size_t, double*, unsigned char*) { return 0; }
}  // namespace facet::detail

#endif
