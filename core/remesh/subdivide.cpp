#include "core/remesh/subdivide.h"

#include <array>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <unordered_map>

#include "core/mesh/errors.h"
#include "core/mesh/mesh_ops.h"

namespace facet {
namespace {

// OpenSubdiv's SHARPNESS_INFINITE: tags at or above it never decay.
constexpr float kInfinitelySharp = 10.0f;

// The sharpness a tag has one level down (OpenSubdiv's uniform creasing method).
inline float decrement(float s) { return s >= kInfinitelySharp ? kInfinitelySharp : s > 1 ? s - 1 : 0.0f; }

// One level of the refinement: faces, their edges, and edge valences. Faces are given by
// `offsets` unless every face has `face_size` corners (after one level, always).
struct Level {
  std::size_t num_vertices = 0;
  std::size_t face_size = 0;
  std::vector<Index> offsets;         // F+1 when face_size == 0
  std::vector<Index> fverts;          // the vertex of each corner
  std::vector<Index> fedges;          // per corner: the edge to the next corner
  std::vector<Index> everts;          // two per edge, in the order it was first met
  std::vector<std::uint8_t> enfaces;  // faces per edge, saturating at 255
  // Sharpness tags, per edge and per vertex, while any is left (else both empty).
  std::vector<float> esharp, vsharp;

  std::size_t num_faces() const {
    return face_size ? fverts.size() / face_size : offsets.size() - 1;
  }
  std::size_t num_edges() const { return enfaces.size(); }
  Index begin(std::size_t f) const { return face_size ? Index(f * face_size) : offsets[f]; }
  Index end(std::size_t f) const { return face_size ? Index((f + 1) * face_size) : offsets[f + 1]; }
  bool creased() const { return !esharp.empty(); }
  // An edge with other than two faces is infinitely sharp (boundary or non-manifold).
  float edge_sharpness(Index e) const {
    return enfaces[e] != 2 ? kInfinitelySharp : esharp.empty() ? 0.0f : esharp[e];
  }
  // Drops the tags once all have decayed, so the rest runs the untagged rules.
  void drop_spent_tags() {
    auto zero = [](float x) { return x <= 0; };
    if (std::all_of(esharp.begin(), esharp.end(), zero) && std::all_of(vsharp.begin(), vsharp.end(), zero)) {
      esharp.clear();
      vsharp.clear();
    }
  }
};

// Edges in order of first appearance over the corners, through an open-addressing table.
void build_edges(Level& level) {
  const std::size_t C = level.fverts.size();
  std::size_t cap = 16;
  while (cap < 2 * C) cap <<= 1;
  constexpr std::uint64_t kEmpty = ~std::uint64_t(0);
  std::vector<std::uint64_t> keys(cap, kEmpty);
  std::vector<Index> slots(cap);
  level.fedges.resize(C);
  level.everts.clear();
  level.enfaces.clear();
  level.everts.reserve(C);
  level.enfaces.reserve(C / 2 + 1);
  for (std::size_t f = 0; f < level.num_faces(); ++f) {
    const Index b = level.begin(f), e = level.end(f);
    for (Index c = b; c < e; ++c) {
      const Index u = level.fverts[c], v = level.fverts[c + 1 == e ? b : c + 1];
      const std::uint64_t key = (std::uint64_t(std::min(u, v)) << 32) | std::max(u, v);
      std::size_t s = std::size_t((key * 0x9E3779B97F4A7C15ull) >> 20) & (cap - 1);
      while (keys[s] != kEmpty && keys[s] != key) s = (s + 1) & (cap - 1);
      if (keys[s] == kEmpty) {
        keys[s] = key;
        slots[s] = Index(level.enfaces.size());
        level.everts.push_back(u);
        level.everts.push_back(v);
        level.enfaces.push_back(0);
      }
      const Index edge = slots[s];
      level.fedges[c] = edge;
      if (level.enfaces[edge] < 255) ++level.enfaces[edge];
    }
  }
}

// Level 0's tags from the mesh; tags on pairs of vertices that are not an edge are ignored
// (as OpenSubdiv's factory does, with a warning there).
void apply_tags(const Mesh& mesh, Level& level) {
  if (mesh.edge_sharpness.empty() && mesh.vertex_sharpness.empty()) return;
  level.esharp.assign(level.num_edges(), 0.0f);
  level.vsharp.assign(level.num_vertices, 0.0f);
  std::unordered_map<std::uint64_t, Index> edge_of;
  edge_of.reserve(level.num_edges());
  for (std::size_t e = 0; e < level.num_edges(); ++e) {
    const Index u = level.everts[2 * e], v = level.everts[2 * e + 1];
    edge_of[(std::uint64_t(std::min(u, v)) << 32) | std::max(u, v)] = Index(e);
  }
  for (const auto& t : mesh.edge_sharpness) {
    auto it = edge_of.find((std::uint64_t(std::min(t.a, t.b)) << 32) | std::max(t.a, t.b));
    if (it != edge_of.end()) level.esharp[it->second] = std::min(t.sharpness, kInfinitelySharp);
  }
  for (const auto& t : mesh.vertex_sharpness) level.vsharp[t.v] = std::min(t.sharpness, kInfinitelySharp);
  level.drop_spent_tags();
}

// Per-vertex sums over incident edges that the vertex rules need: all neighbours, those
// across sharp edges (sharpness > 0) and, with tags, those across edges still sharp one
// level down, and the sharpness of the edges that turn smooth there (for the blend).
struct VertexSums {
  std::vector<Vec3d> all;    // other ends of all edges (Catmull–Clark adds the face points)
  std::vector<Vec3d> sharp;  // other ends of the sharp edges
  std::vector<std::uint32_t> valence, sharp_valence;
  std::vector<Vec3d> child_sharp;  // with tags only
  std::vector<std::uint32_t> child_sharp_valence, transitions;
  std::vector<float> transition_sharpness;
};

VertexSums vertex_sums(const Level& L, const std::vector<Vec3d>& P) {
  VertexSums s;
  const std::size_t V = L.num_vertices;
  const bool tags = L.creased();
  s.all.assign(V, Vec3d::Zero());
  s.sharp.assign(V, Vec3d::Zero());
  s.valence.assign(V, 0);
  s.sharp_valence.assign(V, 0);
  if (tags) {
    s.child_sharp.assign(V, Vec3d::Zero());
    s.child_sharp_valence.assign(V, 0);
    s.transitions.assign(V, 0);
    s.transition_sharpness.assign(V, 0.0f);
  }
  for (std::size_t e = 0; e < L.num_edges(); ++e) {
    const Index a = L.everts[2 * e], b = L.everts[2 * e + 1];
    s.all[a] += P[b];
    s.all[b] += P[a];
    ++s.valence[a];
    ++s.valence[b];
    const float sharpness = L.edge_sharpness(Index(e));
    if (sharpness <= 0) continue;
    s.sharp[a] += P[b];
    s.sharp[b] += P[a];
    ++s.sharp_valence[a];
    ++s.sharp_valence[b];
    if (!tags) continue;
    if (decrement(sharpness) > 0) {
      s.child_sharp[a] += P[b];
      s.child_sharp[b] += P[a];
      ++s.child_sharp_valence[a];
      ++s.child_sharp_valence[b];
    } else {
      s.transition_sharpness[a] += sharpness;
      s.transition_sharpness[b] += sharpness;
      ++s.transitions[a];
      ++s.transitions[b];
    }
  }
  return s;
}

enum class Rule { Smooth, Crease, Corner };

// OpenSubdiv's rule: a sharp vertex is a corner; else by its sharp edges: none or one
// (a dart) smooth, two a crease, more a corner.
inline Rule vertex_rule(float vertex_sharpness, std::uint32_t sharp_edges) {
  if (vertex_sharpness > 0 || sharp_edges > 2) return Rule::Corner;
  return sharp_edges == 2 ? Rule::Crease : Rule::Smooth;
}

// The new position of vertex v: the scheme's `smooth()` point, the crease rule
// (v₋ + 6v + v₊)/8 or the corner rule (v stays). Where the rule one level down differs
// (a semi-sharp tag decays), the two are blended by the mean sharpness of what decays,
// as OpenSubdiv does.
template <class Smooth>
Vec3d vertex_point(const Level& L, const VertexSums& s, Index v, const Vec3d& p, Smooth smooth) {
  if (s.valence[v] == 0) return p;
  const float vs = L.creased() ? L.vsharp[v] : 0.0f;
  const Rule parent = vertex_rule(vs, s.sharp_valence[v]);
  if (parent == Rule::Smooth) return smooth();
  const Vec3d sharp_point = parent == Rule::Crease ? Vec3d((6.0 * p + s.sharp[v]) / 8.0) : p;
  if (!L.creased()) return sharp_point;  // boundaries never decay
  const float child_vs = decrement(vs);
  const Rule child = vertex_rule(child_vs, s.child_sharp_valence[v]);
  if (child == parent) return sharp_point;
  const Vec3d child_point = child == Rule::Smooth   ? smooth()
                            : child == Rule::Crease ? Vec3d((6.0 * p + s.child_sharp[v]) / 8.0)
                                                    : p;
  double sum = s.transition_sharpness[v];
  unsigned count = s.transitions[v];
  if (vs > 0 && child_vs <= 0) {
    sum += vs;
    ++count;
  }
  const double w = count ? std::min(1.0, sum / count) : 0.0;
  return w * sharp_point + (1.0 - w) * child_point;
}

// An edge point: the scheme's smooth point, the midpoint when sharp (sharpness ≥ 1), and a
// blend of the two for 0 < sharpness < 1.
inline Vec3d edge_point(const Level& L, Index e, const Vec3d& a, const Vec3d& b, const Vec3d& smooth) {
  const float s = L.edge_sharpness(e);
  if (s <= 0) return smooth;
  if (s >= 1) return 0.5 * (a + b);
  return s * (0.5 * (a + b)) + (1.0 - s) * smooth;
}

// Catmull–Clark positions: vertices [0, V), face points [V, V+F), edge points [V+F, V+F+E).
void catmark_points(const Level& L, const std::vector<Vec3d>& P, std::vector<Vec3d>& Q, const Progress& progress) {
  const std::size_t V = L.num_vertices, F = L.num_faces(), E = L.num_edges();
  Q.assign(V + F + E, Vec3d::Zero());
  Vec3d* fp = Q.data() + V;
  Vec3d* ep = fp + F;
  VertexSums s = vertex_sums(L, P);
  for (std::size_t f = 0; f < F; ++f) {
    if ((f & 0xFFFF) == 0) progress.check();  // cancellation within a fraction of a second
    const Index b = L.begin(f), e = L.end(f);
    Vec3d c = Vec3d::Zero();
    for (Index k = b; k < e; ++k) c += P[L.fverts[k]];
    c /= double(e - b);
    fp[f] = c;
    for (Index k = b; k < e; ++k) {
      ep[L.fedges[k]] += c;
      s.all[L.fverts[k]] += c;
    }
  }
  for (std::size_t e = 0; e < E; ++e) {
    const Vec3d& a = P[L.everts[2 * e]];
    const Vec3d& b = P[L.everts[2 * e + 1]];
    ep[e] = edge_point(L, Index(e), a, b, 0.25 * (a + b + ep[e]));
  }
  for (std::size_t v = 0; v < V; ++v) {
    // Smooth: (n−2)/n v + Σ neighbours / n² + Σ face points / n².
    Q[v] = vertex_point(L, s, Index(v), P[v], [&] {
      const double n = s.valence[v];
      return Vec3d(((n - 2.0) * P[v] + s.all[v] / n) / n);
    });
  }
}

// Loop's vertex rule: (1 − nβ) v + β Σ neighbours, β = (5/8 − (3/8 + cos(2π/n)/4)²) / n,
// or the crease and corner rules at sharp vertices.
Vec3d loop_vertex_point(const Level& L, const VertexSums& s, Index v, const Vec3d& p) {
  return vertex_point(L, s, v, p, [&] {
    const double n = s.valence[v];
    const double t = 0.375 + 0.25 * std::cos(2.0 * std::numbers::pi / n);
    const double beta = (0.625 - t * t) / n;
    return Vec3d((1.0 - n * beta) * p + beta * s.all[v]);
  });
}

// Sums of the vertices opposite each edge over its triangles (Loop's edge rule).
void add_opposite_vertices(const Level& L, const std::vector<Vec3d>& P, Vec3d* opposite) {
  for (std::size_t f = 0; f < L.num_faces(); ++f) {
    const Index* c = L.fverts.data() + 3 * f;
    const Index* e = L.fedges.data() + 3 * f;
    opposite[e[0]] += P[c[2]];
    opposite[e[1]] += P[c[0]];
    opposite[e[2]] += P[c[1]];
  }
}

// Loop's edge rule: 3/8 (a + b) + 1/8 (the two opposite vertices); sharp edges: the midpoint.
inline Vec3d loop_edge_point(const Level& L, const std::vector<Vec3d>& P, Index e, const Vec3d& opposite) {
  const Vec3d& a = P[L.everts[2 * e]];
  const Vec3d& b = P[L.everts[2 * e + 1]];
  return edge_point(L, e, a, b, 0.375 * (a + b) + 0.125 * opposite);
}

// Loop positions: vertices [0, V), edge points [V, V+E).
void loop_points(const Level& L, const std::vector<Vec3d>& P, std::vector<Vec3d>& Q, const Progress& progress) {
  const std::size_t V = L.num_vertices, E = L.num_edges();
  Q.assign(V + E, Vec3d::Zero());
  Vec3d* ep = Q.data() + V;
  const VertexSums s = vertex_sums(L, P);
  add_opposite_vertices(L, P, ep);
  for (std::size_t e = 0; e < E; ++e) ep[e] = loop_edge_point(L, P, Index(e), ep[e]);
  progress.check();
  for (std::size_t v = 0; v < V; ++v) Q[v] = loop_vertex_point(L, s, Index(v), P[v]);
}

// Child faces in OpenSubdiv's orientation, for vertex and edge indices alike. The quad of
// parent corner i runs (vertex, next edge, face, previous edge), rotated so the parent
// vertex is its corner i (quads; other polygons are not rotated); Loop's corner triangle k runs (vertex, next edge, previous
// edge) rotated so the vertex is its corner k, and the middle triangle starts at edge 1.
inline void put_quad(Index* q, unsigned i, Index vertex, Index next, Index centre, Index prev) {
  const unsigned r = i & 3u;
  q[r] = vertex;
  q[(r + 1) & 3u] = next;
  q[(r + 2) & 3u] = centre;
  q[(r + 3) & 3u] = prev;
}
inline void put_corner_triangle(Index* t, int k, Index vertex, Index next, Index prev) {
  t[k] = vertex;
  t[(k + 1) % 3] = next;
  t[(k + 2) % 3] = prev;
}
inline void put_middle_triangle(Index* t, Index m0, Index m1, Index m2) {
  t[0] = m1;
  t[1] = m2;
  t[2] = m0;
}

// The child edge of parent edge e at its end v.
inline Index half_edge(const Level& L, Index e, Index v, Index base) {
  return base + 2 * e + (L.everts[2 * e] == v ? 0 : 1);
}

// Child edges of a parent edge (a, b): (mid, a) and (mid, b), as OpenSubdiv orients them,
// keeping its face count; tags decay by one level on the halves and at the vertices.
void split_edges(const Level& L, Level& out, Index mid_base, Index half_base) {
  const std::size_t E = L.num_edges();
  if (L.creased()) {
    out.esharp.assign(out.num_edges(), 0.0f);
    out.vsharp.assign(out.num_vertices, 0.0f);
    for (std::size_t v = 0; v < L.num_vertices; ++v) out.vsharp[v] = decrement(L.vsharp[v]);
  }
  for (std::size_t e = 0; e < E; ++e) {
    const Index m = mid_base + Index(e);
    Index* ev = out.everts.data() + 2 * (half_base + 2 * e);
    ev[0] = m;
    ev[1] = L.everts[2 * e];
    ev[2] = m;
    ev[3] = L.everts[2 * e + 1];
    out.enfaces[half_base + 2 * e] = out.enfaces[half_base + 2 * e + 1] = L.enfaces[e];
    if (L.creased()) out.esharp[half_base + 2 * e] = out.esharp[half_base + 2 * e + 1] = decrement(L.esharp[e]);
  }
  out.drop_spent_tags();
}

// The next level's topology. Child edges: those inside parent faces first, then the two
// halves of every parent edge. `with_edges` false builds the faces only (the last level).
Level catmark_topology(const Level& L, bool with_edges, const Progress& progress) {
  const std::size_t V = L.num_vertices, F = L.num_faces(), E = L.num_edges();
  const std::size_t C = L.fverts.size();
  Level out;
  out.num_vertices = V + F + E;
  out.face_size = 4;
  out.fverts.resize(4 * C);
  const Index fp0 = Index(V), ep0 = Index(V + F);
  const Index half_base = Index(C);  // interior edges [0, C), halves [C, C + 2E)
  if (with_edges) {
    out.fedges.resize(4 * C);
    out.everts.resize(2 * (C + 2 * E));
    out.enfaces.resize(C + 2 * E);
    split_edges(L, out, ep0, half_base);
  }
  for (std::size_t f = 0; f < F; ++f) {
    if ((f & 0xFFFF) == 0) progress.check();  // cancellation within a fraction of a second
    const Index b = L.begin(f), e = L.end(f);
    for (Index c = b; c < e; ++c) {
      const Index cp = c == b ? e - 1 : c - 1;
      const Index v = L.fverts[c];
      put_quad(out.fverts.data() + 4 * std::size_t(c), e - b == 4 ? c - b : 0, v, ep0 + L.fedges[c],
               fp0 + Index(f), ep0 + L.fedges[cp]);
      if (!with_edges) continue;
      put_quad(out.fedges.data() + 4 * std::size_t(c), e - b == 4 ? c - b : 0,
               half_edge(L, L.fedges[c], v, half_base), c, cp,
               half_edge(L, L.fedges[cp], v, half_base));
      out.everts[2 * c] = fp0 + Index(f);
      out.everts[2 * c + 1] = ep0 + L.fedges[c];
      out.enfaces[c] = 2;
    }
  }
  return out;
}

Level loop_topology(const Level& L, bool with_edges, const Progress& progress) {
  const std::size_t V = L.num_vertices, F = L.num_faces(), E = L.num_edges();
  Level out;
  out.num_vertices = V + E;
  out.face_size = 3;
  out.fverts.resize(12 * F);
  const Index ep0 = Index(V);
  const Index half_base = Index(3 * F);  // interior edges [0, 3F), halves [3F, 3F + 2E)
  if (with_edges) {
    out.fedges.resize(12 * F);
    out.everts.resize(2 * (3 * F + 2 * E));
    out.enfaces.resize(3 * F + 2 * E);
    split_edges(L, out, ep0, half_base);
  }
  for (std::size_t f = 0; f < F; ++f) {
    if ((f & 0xFFFF) == 0) progress.check();  // cancellation within a fraction of a second
    const Index* c = L.fverts.data() + 3 * f;
    const Index* pe = L.fedges.data() + 3 * f;
    const Index m[3] = {ep0 + pe[0], ep0 + pe[1], ep0 + pe[2]};
    Index* t = out.fverts.data() + 12 * f;
    for (int k = 0; k < 3; ++k) put_corner_triangle(t + 3 * k, k, c[k], m[k], m[(k + 2) % 3]);
    put_middle_triangle(t + 9, m[0], m[1], m[2]);
    if (!with_edges) continue;
    // Interior edge k, of corner triangle k, joins m_k and m_{k−1}.
    const Index i0 = Index(3 * f);
    Index* te = out.fedges.data() + 12 * f;
    for (int k = 0; k < 3; ++k) {
      const int kp = (k + 2) % 3;
      put_corner_triangle(te + 3 * k, k, half_edge(L, pe[k], c[k], half_base), i0 + Index(k),
                          half_edge(L, pe[kp], c[k], half_base));
      out.everts[2 * (i0 + k)] = m[k];
      out.everts[2 * (i0 + k) + 1] = m[kp];
      out.enfaces[i0 + k] = 2;
    }
    put_middle_triangle(te + 9, i0 + 1, i0 + 2, i0);
  }
  return out;
}

// Per-vertex ("varying") attributes: vertex copies, face centres, edge midpoints, in the
// order of the child vertices.
template <class T>
std::vector<T> refine_varying(const Level& L, const std::vector<T>& values, bool catmark) {
  const std::size_t V = L.num_vertices, F = L.num_faces(), E = L.num_edges();
  std::vector<T> out(values);
  out.reserve(V + (catmark ? F : 0) + E);
  if (catmark) {
    for (std::size_t f = 0; f < F; ++f) {
      const Index b = L.begin(f), e = L.end(f);
      T c = T::Zero();
      for (Index k = b; k < e; ++k) c += values[L.fverts[k]];
      out.push_back(c / float(e - b));
    }
  }
  for (std::size_t e = 0; e < E; ++e)
    out.push_back(0.5f * (values[L.everts[2 * e]] + values[L.everts[2 * e + 1]]));
  return out;
}

// Per-corner ("face-varying") attributes, linear within each face. The parent values are
// kept (the corner at a parent vertex reuses its value), then one edge midpoint per parent
// corner and one centre per parent face are appended.
template <class T>
void refine_face_varying(const Level& L, Attribute<T>& a, bool catmark) {
  const std::size_t F = L.num_faces(), C = L.fverts.size();
  const Index n0 = Index(a.values.size());
  const Index mid0 = n0, centre0 = Index(n0 + C);
  a.values.reserve(n0 + C + (catmark ? F : 0));
  for (std::size_t f = 0; f < F; ++f) {
    const Index b = L.begin(f), e = L.end(f);
    for (Index c = b; c < e; ++c)
      a.values.push_back(0.5f * (a.values[a.indices[c]] + a.values[a.indices[c + 1 == e ? b : c + 1]]));
  }
  if (catmark) {
    for (std::size_t f = 0; f < F; ++f) {
      const Index b = L.begin(f), e = L.end(f);
      T c = T::Zero();
      for (Index k = b; k < e; ++k) c += a.values[a.indices[k]];
      a.values.push_back(c / float(e - b));
    }
  }
  std::vector<Index> idx(4 * C);  // four child corners per parent corner, both schemes
  for (std::size_t f = 0; f < F; ++f) {
    const Index b = L.begin(f), e = L.end(f);
    if (catmark) {
      for (Index c = b; c < e; ++c) {
        const Index cp = c == b ? e - 1 : c - 1;
        put_quad(idx.data() + 4 * std::size_t(c), e - b == 4 ? c - b : 0, a.indices[c], mid0 + c,
                 centre0 + Index(f), mid0 + cp);
      }
    } else {
      Index* t = idx.data() + 12 * f;
      for (Index k = 0; k < 3; ++k)
        put_corner_triangle(t + 3 * k, int(k), a.indices[b + k], mid0 + b + k, mid0 + b + (k + 2) % 3);
      put_middle_triangle(t + 9, mid0 + b, mid0 + b + 1, mid0 + b + 2);
    }
  }
  a.indices = std::move(idx);
}

template <class T>
void refine_attribute(const Level& L, Attribute<T>& a, bool catmark) {
  if (a.empty()) return;
  if (a.per_corner())
    refine_face_varying(L, a, catmark);
  else
    a.values = refine_varying(L, a.values, catmark);
}

}  // namespace

Mesh subdivide(const Mesh& mesh, const SubdivideOptions& options, Progress& progress,
               SubdivideReport* report) {
  mesh.validate();
  if (options.levels < 1 || options.levels > 8)
    throw InvalidInput("levels must be between 1 and 8, got " + std::to_string(options.levels));
  const bool catmark = options.scheme == SubdivisionScheme::CatmullClark;

  // Level 0: the input faces without repeated vertices; per-corner attributes follow.
  Level level;
  level.num_vertices = mesh.num_vertices();
  level.offsets.push_back(0);
  std::vector<Index> kept_corners;
  kept_corners.reserve(mesh.num_corners());
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const auto face = mesh.face(f);
    bool repeated = false;
    for (std::size_t i = 0; i < face.size() && !repeated; ++i)
      for (std::size_t j = i + 1; j < face.size(); ++j) repeated |= face[i] == face[j];
    if (repeated) continue;
    if (!catmark && face.size() != 3)
      throw InvalidInput("Loop subdivision needs a triangle mesh; face " + std::to_string(f) +
                         " has " + std::to_string(face.size()) +
                         " corners (use catmull_clark, or triangulate first)");
    for (std::size_t i = 0; i < face.size(); ++i) {
      level.fverts.push_back(face[i]);
      kept_corners.push_back(mesh.face_offsets[f] + Index(i));
    }
    level.offsets.push_back(Index(level.fverts.size()));
  }
  if (level.fverts.empty()) throw InvalidInput("the mesh has no faces to subdivide");
  build_edges(level);
  apply_tags(mesh, level);

  Mesh out;
  auto corner_attribute = [&](const auto& src, auto& dst) {
    dst.values = src.values;
    if (src.per_corner()) {
      dst.indices.resize(kept_corners.size());
      for (std::size_t c = 0; c < kept_corners.size(); ++c) dst.indices[c] = src.indices[kept_corners[c]];
    }
  };
  corner_attribute(mesh.texcoords, out.texcoords);
  corner_attribute(mesh.colors, out.colors);

  std::vector<Vec3d> P(mesh.num_vertices()), Q;
  for (std::size_t v = 0; v < P.size(); ++v) P[v] = mesh.positions[v].cast<double>();

  if (report) {
    report->faces_per_level.assign(1, level.num_faces());
  }
  const double levels = options.levels;
  for (int l = 0; l < options.levels; ++l) {
    const std::string stage = "subdivide level " + std::to_string(l + 1);
    progress.update(stage, l / levels);
    if (catmark)
      catmark_points(level, P, Q, progress);
    else
      loop_points(level, P, Q, progress);
    progress.update(stage, (l + 0.4) / levels);
    refine_attribute(level, out.texcoords, catmark);
    refine_attribute(level, out.colors, catmark);
    progress.update(stage, (l + 0.6) / levels);
    const bool last = l + 1 == options.levels;
    level = catmark ? catmark_topology(level, !last, progress) : loop_topology(level, !last, progress);
    P.swap(Q);
    if (report) report->faces_per_level.push_back(level.num_faces());
  }
  progress.update("subdivide", 1.0);

  out.positions.resize(P.size());
  for (std::size_t v = 0; v < P.size(); ++v) out.positions[v] = P[v].cast<float>();
  const std::size_t F = level.num_faces();
  out.face_offsets.resize(F + 1);
  for (std::size_t f = 0; f <= F; ++f) out.face_offsets[f] = Index(f * level.face_size);
  out.corners = std::move(level.fverts);
  if (report) report->vertices_out = out.num_vertices();
  return out;
}

}  // namespace facet

namespace facet {
namespace {

// The three rules of view-adaptive refinement, in clip space.
class ViewRules {
 public:
  enum Verdict { Refine, OutsideFrustum, BackFacing, SmallOnScreen };

  ViewRules(const AdaptiveOptions& o) : eye_(o.camera.eye), w_(o.width), h_(o.height), max_area_(o.max_pixel_area) {
    const Camera& c = o.camera;
    const Vec3d f = (c.target - c.eye).normalized();
    const Vec3d s = f.cross(c.up).normalized();
    const Vec3d u = s.cross(f);
    Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
    view.block<1, 3>(0, 0) = s.transpose();
    view.block<1, 3>(1, 0) = u.transpose();
    view.block<1, 3>(2, 0) = -f.transpose();
    view(0, 3) = -s.dot(c.eye);
    view(1, 3) = -u.dot(c.eye);
    view(2, 3) = f.dot(c.eye);
    const double t = 1.0 / std::tan(0.5 * c.fov_deg * std::numbers::pi / 180.0);
    Eigen::Matrix4d proj = Eigen::Matrix4d::Zero();
    proj(0, 0) = t / c.aspect;
    proj(1, 1) = t;
    proj(2, 2) = -(c.far + c.near) / (c.far - c.near);
    proj(2, 3) = -2.0 * c.far * c.near / (c.far - c.near);
    proj(3, 2) = -1.0;
    clip_ = proj * view;
  }

  Verdict classify(const Vec3d& a, const Vec3d& b, const Vec3d& c) const {
    const Eigen::Vector4d p[3] = {clip_ * a.homogeneous(), clip_ * b.homogeneous(), clip_ * c.homogeneous()};
    // Outside when all three corners are beyond the same clip plane.
    for (int axis = 0; axis < 3; ++axis) {
      bool below = true, above = true;
      for (const auto& q : p) {
        below &= q[axis] < -q[3];
        above &= q[axis] > q[3];
      }
      if (below || above) return OutsideFrustum;
    }
    if ((b - a).cross(c - a).dot(eye_ - a) <= 0) return BackFacing;
    // A triangle that crosses the eye plane covers an unbounded area: refine it.
    if (p[0][3] <= 0 || p[1][3] <= 0 || p[2][3] <= 0) return Refine;
    Eigen::Vector2d s[3];
    for (int i = 0; i < 3; ++i)
      s[i] = {(p[i][0] / p[i][3] + 1) * 0.5 * w_, (p[i][1] / p[i][3] + 1) * 0.5 * h_};
    const Eigen::Vector2d u = s[1] - s[0], v = s[2] - s[0];
    const double area = 0.5 * std::abs(u.x() * v.y() - u.y() * v.x());
    return area > max_area_ ? Refine : SmallOnScreen;
  }

 private:
  Eigen::Matrix4d clip_;
  Vec3d eye_;
  double w_, h_, max_area_;
};

void check_adaptive_options(const AdaptiveOptions& o) {
  const Camera& c = o.camera;
  if (!c.eye.allFinite() || !c.target.allFinite() || !c.up.allFinite())
    throw InvalidInput("camera: eye, target and up must be finite");
  if ((c.target - c.eye).norm() <= 0) throw InvalidInput("camera: eye and target must differ");
  if ((c.target - c.eye).normalized().cross(c.up).norm() < 1e-9)
    throw InvalidInput("camera: up must not be parallel to the view direction");
  if (!(c.fov_deg > 0 && c.fov_deg < 180)) throw InvalidInput("camera: fov_deg must be in (0, 180)");
  if (!(c.aspect > 0)) throw InvalidInput("camera: aspect must be positive");
  if (!(c.near > 0 && c.far > c.near)) throw InvalidInput("camera: need 0 < near < far");
  if (o.width < 1 || o.height < 1) throw InvalidInput("viewport: width and height must be positive");
  if (!(o.max_pixel_area >= 0)) throw InvalidInput("max_pixel_area must be non-negative");
  if (o.levels < 1 || o.levels > 8)
    throw InvalidInput("levels must be between 1 and 8, got " + std::to_string(o.levels));
}

// Linear attribute data carried through the levels: per-vertex values, or one value per
// corner (expanded, so a child corner is the mean of two parent corners of its face).
template <class T>
struct Carried {
  bool per_corner = false;
  std::vector<T> values;
  void start(const Attribute<T>& a, const std::vector<Index>& corners_of) {
    per_corner = a.per_corner();
    if (a.empty()) return;
    if (!per_corner) {
      values = a.values;
      return;
    }
    values.resize(corners_of.size());
    for (std::size_t c = 0; c < corners_of.size(); ++c) values[c] = a.values[a.indices[corners_of[c]]];
  }
  // `vertex_pairs` / `corner_pairs`: the two parents of each new vertex / of every corner.
  void step(const std::vector<std::array<Index, 2>>& vertex_pairs,
            const std::vector<std::array<Index, 2>>& corner_pairs) {
    if (values.empty()) return;
    if (per_corner) {
      std::vector<T> next(corner_pairs.size());
      for (std::size_t c = 0; c < next.size(); ++c)
        next[c] = 0.5f * (values[corner_pairs[c][0]] + values[corner_pairs[c][1]]);
      values = std::move(next);
    } else {
      for (const auto& [a, b] : vertex_pairs) values.push_back(0.5f * (values[a] + values[b]));
    }
  }
  void finish(Attribute<T>& a) const {
    a.clear();
    if (values.empty()) return;
    a.values = values;
    if (per_corner) {
      a.indices.resize(values.size());
      for (std::size_t c = 0; c < values.size(); ++c) a.indices[c] = Index(c);
    }
  }
};

}  // namespace

Mesh adaptive_subdivide(const Mesh& input, const AdaptiveOptions& options, Progress& progress,
                        AdaptiveReport* report) {
  input.validate();
  check_adaptive_options(options);
  const Mesh mesh = triangulate(input);

  // Triangles without repeated vertices, with the input corner of each corner.
  std::vector<Index> tris, corners_of;
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const auto t = mesh.face(f);
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    for (int k = 0; k < 3; ++k) {
      tris.push_back(t[k]);
      corners_of.push_back(mesh.face_offsets[f] + Index(k));
    }
  }
  if (tris.empty()) throw InvalidInput("the mesh has no faces to subdivide");
  Carried<Vec2f> uv;
  Carried<Vec4f> rgba;
  uv.start(mesh.texcoords, corners_of);
  rgba.start(mesh.colors, corners_of);

  std::vector<Vec3d> P(mesh.num_vertices());
  for (std::size_t v = 0; v < P.size(); ++v) P[v] = mesh.positions[v].cast<double>();
  AdaptiveReport r;
  r.faces_per_level.push_back(tris.size() / 3);
  const ViewRules rules(options);

  for (int l = 0; l < options.levels; ++l) {
    const std::string stage = "adaptive level " + std::to_string(l + 1);
    progress.update(stage, double(l) / options.levels);
    Level L;
    L.num_vertices = P.size();
    L.face_size = 3;
    L.fverts = std::move(tris);
    build_edges(L);
    const std::size_t F = L.num_faces(), E = L.num_edges(), V = L.num_vertices;

    // The rules mark faces; their edges are split.
    std::vector<std::uint8_t> split(E, 0);
    for (std::size_t f = 0; f < F; ++f) {
      const Index* c = L.fverts.data() + 3 * f;
      switch (rules.classify(P[c[0]], P[c[1]], P[c[2]])) {
        case ViewRules::Refine:
          for (int k = 0; k < 3; ++k) split[L.fedges[3 * f + k]] = 1;
          break;
        case ViewRules::OutsideFrustum: ++r.culled_frustum; break;
        case ViewRules::BackFacing: ++r.culled_backface; break;
        case ViewRules::SmallOnScreen: ++r.culled_area; break;
      }
    }
    // Closure: a face with two split edges gets its third split too, which may spread. (The
    // faces of each edge, all of them: an edge may have more than two where the input is not
    // a manifold, and a face left with two split edges would have no point on its third.)
    std::vector<Index> edge_start(E + 1, 0), edge_faces(L.fverts.size());
    for (std::size_t c = 0; c < L.fverts.size(); ++c) ++edge_start[L.fedges[c] + 1];
    for (std::size_t e = 0; e < E; ++e) edge_start[e + 1] += edge_start[e];
    {
      std::vector<Index> at(edge_start.begin(), edge_start.end() - 1);
      for (std::size_t c = 0; c < L.fverts.size(); ++c) edge_faces[at[L.fedges[c]]++] = Index(c / 3);
    }
    auto split_count = [&](std::size_t f) {
      return split[L.fedges[3 * f]] + split[L.fedges[3 * f + 1]] + split[L.fedges[3 * f + 2]];
    };
    std::vector<Index> work;
    for (std::size_t f = 0; f < F; ++f)
      if (split_count(f) == 2) work.push_back(Index(f));
    while (!work.empty()) {
      const Index f = work.back();
      work.pop_back();
      if (split_count(f) != 2) continue;
      for (int k = 0; k < 3; ++k) {
        const Index e = L.fedges[3 * f + k];
        if (split[e]) continue;
        split[e] = 1;
        for (Index i = edge_start[e]; i < edge_start[e + 1]; ++i)
          if (edge_faces[i] != f) work.push_back(edge_faces[i]);
      }
    }
    progress.check();

    // New points: Loop's edge rule on split edges; Loop's vertex rule where every face
    // around a vertex is split 1→4.
    std::vector<Index> edge_vertex(E, kInvalidIndex);
    std::vector<std::array<Index, 2>> vertex_pairs;
    std::vector<Vec3d> opposite(E, Vec3d::Zero());
    add_opposite_vertices(L, P, opposite.data());
    std::vector<Vec3d> Q = P;
    for (std::size_t e = 0; e < E; ++e) {
      if (!split[e]) continue;
      edge_vertex[e] = Index(Q.size());
      Q.push_back(loop_edge_point(L, P, Index(e), opposite[e]));
      vertex_pairs.push_back({L.everts[2 * e], L.everts[2 * e + 1]});
    }
    std::vector<std::uint8_t> border(V, 0);
    for (std::size_t f = 0; f < F; ++f)
      if (split_count(f) != 3)
        for (int k = 0; k < 3; ++k) border[L.fverts[3 * f + k]] = 1;
    const VertexSums sums = vertex_sums(L, P);
    for (std::size_t v = 0; v < V; ++v)
      if (!border[v] && sums.valence[v] > 0) Q[v] = loop_vertex_point(L, sums, Index(v), P[v]);

    // New faces, with the two parent corners of each corner for the attributes.
    std::vector<std::array<Index, 2>> corner_pairs;
    tris.clear();
    tris.reserve(4 * L.fverts.size());
    auto emit = [&](Index v, Index ca, Index cb) {
      tris.push_back(v);
      corner_pairs.push_back({ca, cb});
    };
    for (std::size_t f = 0; f < F; ++f) {
      const Index b = Index(3 * f);
      const Index* c = L.fverts.data() + b;
      const Index* fe = L.fedges.data() + b;
      const int n = split_count(f);
      if (n == 0) {
        for (int k = 0; k < 3; ++k) emit(c[k], b + k, b + k);
      } else if (n == 1) {
        // Bisect: edge k (v_k → v_{k+1}) split at m.
        int k = 0;
        while (!split[fe[k]]) ++k;
        const Index k1 = (k + 1) % 3, k2 = (k + 2) % 3;
        const Index m = edge_vertex[fe[k]];
        emit(c[k], b + k, b + k), emit(m, b + k, b + k1), emit(c[k2], b + k2, b + k2);
        emit(m, b + k, b + k1), emit(c[k1], b + k1, b + k1), emit(c[k2], b + k2, b + k2);
        ++r.bisected;
      } else {
        const Index m[3] = {edge_vertex[fe[0]], edge_vertex[fe[1]], edge_vertex[fe[2]]};
        for (Index k = 0; k < 3; ++k) {
          const Index kn = (k + 1) % 3, kp = (k + 2) % 3;
          emit(c[k], b + k, b + k), emit(m[k], b + k, b + kn), emit(m[kp], b + kp, b + k);
        }
        emit(m[0], b, b + 1), emit(m[1], b + 1, b + 2), emit(m[2], b + 2, b);
        ++r.refined;
      }
    }
    uv.step(vertex_pairs, corner_pairs);
    rgba.step(vertex_pairs, corner_pairs);
    P = std::move(Q);
    r.faces_per_level.push_back(tris.size() / 3);
  }
  progress.update("adaptive", 1.0);

  Mesh out;
  out.positions.resize(P.size());
  for (std::size_t v = 0; v < P.size(); ++v) out.positions[v] = P[v].cast<float>();
  out.corners = std::move(tris);
  out.face_offsets.resize(out.corners.size() / 3 + 1);
  for (std::size_t f = 0; f < out.face_offsets.size(); ++f) out.face_offsets[f] = Index(3 * f);
  uv.finish(out.texcoords);
  rgba.finish(out.colors);
  if (report) *report = r;
  return out;
}

}  // namespace facet
