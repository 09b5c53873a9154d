// One step of fitting a simplified mesh's vertices to the points it came from (fit.h).
#include "core/remesh/fit.h"

#include <algorithm>
#include <bit>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <vector>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/analysis/distance.h"

namespace facet::detail {
namespace {

// Four floats, and a mask of four (GCC's vector extensions: SSE2 on x86-64).
using F4 = float __attribute__((vector_size(16)));
using I4 = std::int32_t __attribute__((vector_size(16)));
F4 max4(F4 a, F4 b) { return a > b ? a : b; }  // (maxps, minps, sqrtps on x86-64)
F4 min4(F4 a, F4 b) { return a < b ? a : b; }
F4 sqrt4(F4 x) {
#if defined(__SSE2__)
  return F4(_mm_sqrt_ps(__m128(x)));
#else
  for (int i = 0; i < 4; ++i) x[i] = std::sqrt(x[i]);
  return x;
#endif
}

// A face (a, b, c), relative to a: its unit normal n, what gives a point's barycentric
// coordinates (lb = p·u, lc = p·w, la = 1 − lb − lc), and its corners' heights over the opposite
// edges, negated. (Floats: the points are taken relative to a vertex of the face.)
struct Frame {
  float n[3], u[3], w[3], h[3];
};

constexpr std::size_t kBeyond = std::size_t(1) << 62;  // (a flag on a place in the fan)

}  // namespace

void fit_to_points(std::span<Vec3d> P, std::span<const std::array<Index, 3>> faces, std::span<const Index> vertex,
                   std::span<const Index> id, std::span<const char> locked, std::span<const Vec3f> points,
                   std::span<const Index> owner, std::size_t stride, double step_size, bool prevent_flips, const Progress& progress) {
  const std::size_t F = faces.size();
  const Index N = Index(vertex.size());
  // The vertices' fans (fan_first[r, r + 1) in fan_faces), and the points by their vertex
  // (first[r, r + 1) in members).
  std::vector<Index> fan_first(std::size_t(N) + 2, 0), fan_faces(3 * F);
  for (const auto& t : faces)
    for (Index v : t) ++fan_first[id[v] + 2];
  for (Index r = 0; r < N; ++r) fan_first[r + 2] += fan_first[r + 1];
  for (std::size_t f = 0; f < F; ++f)
    for (Index v : faces[f]) fan_faces[fan_first[id[v] + 1]++] = Index(f);
  std::vector<Index> first(std::size_t(N) + 2, 0);
  for (std::size_t i = 0; i < points.size(); i += stride)
    if (owner[i] != kInvalidIndex) ++first[owner[i] + 2];
  for (Index r = 0; r < N; ++r) first[r + 2] += first[r + 1];
  std::vector<Index> members(first[N + 1]);
  for (std::size_t i = 0; i < points.size(); i += stride)
    if (owner[i] != kInvalidIndex) members[first[owner[i] + 1]++] = Index(i);
  // The faces' frames, four faces at a time.
  std::vector<Frame> frame(F);
  std::vector<float> twice_area(F, 0);  // (0: no normal in floats, and no frame)
  for (std::size_t f0 = 0; f0 < F; f0 += 4) {
    F4 e[3][3];  // e[k][x]: the edges b − a, c − a, c − b (put together in registers)
    {
      float s[3][3][4];
      for (std::size_t i = 0; i < 4; ++i) {
        const auto& t = faces[std::min(f0 + i, F - 1)];
        for (int x = 0; x < 3; ++x) {
          s[0][x][i] = float(P[t[1]][x] - P[t[0]][x]);
          s[1][x][i] = float(P[t[2]][x] - P[t[0]][x]);
          s[2][x][i] = float(P[t[2]][x] - P[t[1]][x]);
        }
      }
      for (int k = 0; k < 3; ++k)
        for (int x = 0; x < 3; ++x) e[k][x] = F4{s[k][x][0], s[k][x][1], s[k][x][2], s[k][x][3]};
    }
    auto cross = [](const F4* a, const F4* b, F4* out) {
      out[0] = a[1] * b[2] - a[2] * b[1];
      out[1] = a[2] * b[0] - a[0] * b[2];
      out[2] = a[0] * b[1] - a[1] * b[0];
    };
    F4 nrm[3], u[3], w[3];  // (nrm: the normal, its length twice the area)
    cross(e[0], e[1], nrm);
    const F4 len2 = nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2], len = sqrt4(len2), inv2 = 1 / len2, inv = 1 / len;
    cross(e[1], nrm, u);
    cross(nrm, e[0], w);
    F4 h[3];
    for (int k = 0; k < 3; ++k) h[2 - k] = -len / sqrt4(e[k][0] * e[k][0] + e[k][1] * e[k][1] + e[k][2] * e[k][2]);
    for (std::size_t i = 0; i < 4 && f0 + i < F; ++i) {
      const std::size_t f = f0 + i;
      if (!(len2[i] > 0) || !(len2[i] < INFINITY) || !(h[0][i] < 0 && h[1][i] < 0 && h[2][i] < 0)) continue;
      Frame& fr = frame[f];
      for (int x = 0; x < 3; ++x) {
        fr.n[x] = nrm[x][i] * inv[i];
        fr.u[x] = u[x][i] * inv2[i];
        fr.w[x] = w[x][i] * inv2[i];
        fr.h[x] = h[x][i];
      }
      twice_area[f] = len[i];
    }
  }
  // Per face: the distances its points gave, times each corner's share, and the shares.
  constexpr std::size_t kGroups = kFitPoints / 4;
  std::vector<std::array<double, 6>> per_face(F, {0, 0, 0, 0, 0, 0});
  F4 px[kGroups], py[kGroups], pz[kGroups], best[kGroups], lowest[kGroups];
  float chosen[kFitPoints];  // per point: the nearest face's squared distance (its place in the fan: at)
  std::size_t at[kFitPoints];
  std::vector<Index> fan;
  std::vector<Vec3f> origin;  // of each fan face's frame, relative to r
  for (Index rid = 0; rid < N; ++rid) {
    if (rid % 4096 == 0) progress.check();
    if (first[rid] == first[rid + 1]) continue;
    const Index r = vertex[rid];
    fan.clear();
    origin.clear();
    for (Index k = fan_first[rid]; k < fan_first[rid + 1]; ++k)
      if (twice_area[fan_faces[k]] > 0) {
        fan.push_back(fan_faces[k]);
        origin.push_back((P[faces[fan_faces[k]][0]] - P[r]).cast<float>());
      }
    const std::size_t m = fan.size();
    if (m == 0) continue;
    // The points, relative to r, four to a group (the last filled up with NaN, in no face).
    // (Each group put together in registers: four stores read back as one stalled.)
    const Index every = (first[rid + 1] - first[rid] + Index(kFitPoints) - 1) / Index(kFitPoints);
    const std::size_t n = (first[rid + 1] - first[rid] + every - 1) / every, groups = (n + 3) / 4;
    for (std::size_t g = 0; g < groups; ++g) {
      float x[4], y[4], z[4];
      for (std::size_t j = 0; j < 4; ++j) {
        const std::size_t k = 4 * g + j;
        const Vec3d p = k < n ? Vec3d(points[members[first[rid] + k * every]].cast<double>() - P[r]) : Vec3d::Constant(NAN);
        x[j] = float(p.x());
        y[j] = float(p.y());
        z[j] = float(p.z());
      }
      px[g] = F4{x[0], x[1], x[2], x[3]};
      py[g] = F4{y[0], y[1], y[2], y[3]};
      pz[g] = F4{z[0], z[1], z[2], z[3]};
    }
    for (std::size_t k = 0; k < n; ++k) {
      chosen[k] = std::bit_cast<float>(std::bit_cast<std::int32_t>(FLT_MAX) & ~0xFF);
      at[k] = m;
    }
    // Each point's nearest face, where it projects into it: the nearest of those it projects
    // into, by the distance to the plane, unless a face it projects beyond is nearer still.
    // Beyond a face the distance to it is at least that to its plane and to the line of the
    // edge it is farthest beyond: only where this puts one nearer are they measured. Four
    // points at a time; the faces' places ride in the low 8 bits of the distances, so that the
    // least is where it is (256 faces at a time).
    const F4 zero = F4{}, none = F4{} + FLT_MAX;
    const I4 place_bits = I4{} + 0xFF;
    for (std::size_t c0 = 0; c0 < m; c0 += 256) {
      const std::size_t c1 = std::min(m, c0 + 256);
      for (std::size_t g = 0; g < groups; ++g) {
        best[g] = none;
        lowest[g] = none;
      }
      for (std::size_t i = c0; i < c1; ++i) {
        const Frame& fr = frame[fan[i]];
        const F4 n0 = zero + fr.n[0], n1 = zero + fr.n[1], n2 = zero + fr.n[2], u0 = zero + fr.u[0], u1 = zero + fr.u[1], u2 = zero + fr.u[2];
        const F4 w0 = zero + fr.w[0], w1 = zero + fr.w[1], w2 = zero + fr.w[2], h0 = zero + fr.h[0], h1 = zero + fr.h[1], h2 = zero + fr.h[2];
        const F4 ox = zero + origin[i].x(), oy = zero + origin[i].y(), oz = zero + origin[i].z();
        const I4 place = I4{} + std::int32_t(i - c0);
        for (std::size_t g = 0; g < groups; ++g) {
          const F4 qx = px[g] - ox, qy = py[g] - oy, qz = pz[g] - oz;
          const F4 d = qx * n0 + qy * n1 + qz * n2;
          const F4 b1 = qx * u0 + qy * u1 + qz * u2;
          const F4 b2 = qx * w0 + qy * w1 + qz * w2;
          const F4 b0 = 1 - b1 - b2;
          const F4 o0 = b0 * h0, o1 = b1 * h1, o2 = b2 * h2;  // (h: the heights, negated)
          const F4 out = max4(max4(o0, o1), max4(o2, zero));
          const F4 d2 = d * d;
          lowest[g] = min4(lowest[g], d2 + out * out);  // (d2 itself where p projects into it)
          const I4 in = out == zero;
          const F4 near = in ? d2 : none;
          best[g] = min4(best[g], F4((I4(near) & ~place_bits) | place));
        }
      }
      for (std::size_t k = 0; k < n; ++k) {
        const std::int32_t bits = std::bit_cast<std::int32_t>(float(best[k / 4][k % 4]));
        const float d2 = std::bit_cast<float>(bits & ~0xFF);
        if (d2 < chosen[k]) {  // (none: FLT_MAX, and so above every chosen once the bits go)
          chosen[k] = d2;
          at[k] = c0 + std::size_t(bits & 0xFF);
        }
        // Beyond a face, perhaps nearer (rare): not taken (below) unless measured farther.
        if (lowest[k / 4][k % 4] < d2) at[k] |= kBeyond;
      }
    }
    for (std::size_t k = 0; k < n; ++k) {
      if ((at[k] & ~kBeyond) >= m) continue;
      const std::size_t i = at[k] & ~kBeyond;
      const Vec3d p(px[k / 4][k % 4], py[k / 4][k % 4], pz[k / 4][k % 4]);
      const auto& t = faces[fan[i]];
      const Vec3d a = P[t[0]] - P[r];
      if (at[k] & kBeyond) {
        const double d2 = (closest_point_on_triangle(p, a, P[t[1]] - P[r], P[t[2]] - P[r]) - p).squaredNorm();
        bool nearest = true;
        for (std::size_t j = 0; j < m && nearest; ++j)
          if (j != i) {
            const auto& u = faces[fan[j]];
            nearest = (closest_point_on_triangle(p, P[u[0]] - P[r], P[u[1]] - P[r], P[u[2]] - P[r]) - p).squaredNorm() >= d2;
          }
        if (!nearest) continue;
      }
      // Its distance along the face's normal and its barycentric coordinates, from the frame.
      const Frame& fr = frame[fan[i]];
      const Vec3d q = p - a;
      const double d = q.x() * fr.n[0] + q.y() * fr.n[1] + q.z() * fr.n[2];
      const double b1 = q.x() * fr.u[0] + q.y() * fr.u[1] + q.z() * fr.u[2];
      const double b2 = q.x() * fr.w[0] + q.y() * fr.w[1] + q.z() * fr.w[2];
      const double b0 = 1 - b1 - b2;
      std::array<double, 6>& s = per_face[fan[i]];
      s[0] += b0 * d;
      s[1] += b1 * d;
      s[2] += b2 * d;
      s[3] += b0;
      s[4] += b1;
      s[5] += b2;
    }
  }
  // The steps: per vertex, Σ share · distance · normal over Σ share.
  std::vector<std::array<double, 4>> step(N, {0, 0, 0, 0});
  for (std::size_t f = 0; f < F; ++f) {
    const std::array<double, 6>& s = per_face[f];
    if (!(s[3] + s[4] + s[5] > 0)) continue;
    for (int j = 0; j < 3; ++j) {
      std::array<double, 4>& to = step[id[faces[f][j]]];
      for (int x = 0; x < 3; ++x) to[x] += s[j] * double(frame[f].n[x]);
      to[3] += s[3 + j];
    }
  }
  std::vector<char> moves(N, 0);
  for (Index r = 0; r < N; ++r) {
    std::array<double, 4>& s = step[r];
    if (!(s[3] > 0) || locked[vertex[r]]) continue;
    for (int x = 0; x < 3; ++x) s[x] *= step_size / s[3];
    moves[r] = 1;
  }
  // The faces the steps would turn too far, or degenerate: their corners stay.
  auto moved = [&](Index r) { return moves[r] ? Vec3d(P[vertex[r]] + Vec3d(step[r][0], step[r][1], step[r][2])) : P[vertex[r]]; };
  for (bool again = true; again;) {
    again = false;
    for (std::size_t f = 0; f < F; ++f) {
      const Index a = id[faces[f][0]], b = id[faces[f][1]], c = id[faces[f][2]];
      if (!(moves[a] | moves[b] | moves[c])) continue;
      const Vec3d pa = moved(a), e1 = moved(b) - pa, n1 = e1.cross(moved(c) - pa);
      const double l0 = twice_area[f], l1 = n1.norm();  // (l0: 0 where there is no frame)
      bool ok = l1 > 1e-12 * std::max(l0, e1.squaredNorm());
      const Frame& fr = frame[f];
      if (prevent_flips && l0 > 0) ok = ok && fr.n[0] * n1.x() + fr.n[1] * n1.y() + fr.n[2] * n1.z() >= 0.5 * l1;
      if (ok) continue;
      moves[a] = moves[b] = moves[c] = 0;
      again = true;
    }
  }
  for (Index r = 0; r < N; ++r)
    if (moves[r]) P[vertex[r]] = moved(r);
}

}  // namespace facet::detail
