#include "core/analysis/topology.h"

#include <algorithm>
#include <unordered_map>

#include "core/mesh/union_find.h"

namespace facet {

std::vector<Index> face_shells(const HalfedgeMesh& m, std::size_t* num_shells) {
  std::vector<Index> shell(m.num_faces(), kInvalidIndex);
  std::vector<Index> stack;
  Index count = 0;
  for (Index seed = 0; seed < m.num_faces(); ++seed) {
    if (shell[seed] != kInvalidIndex) continue;
    shell[seed] = count;
    stack.push_back(seed);
    while (!stack.empty()) {
      const Index f = stack.back();
      stack.pop_back();
      const Index h0 = m.face_halfedge(f);
      Index h = h0;
      do {
        const Index g = m.face(m.twin(h));
        if (g != kInvalidIndex && shell[g] == kInvalidIndex) {
          shell[g] = count;
          stack.push_back(g);
        }
        h = m.next(h);
      } while (h != h0);
    }
    ++count;
  }
  if (num_shells) *num_shells = count;
  return shell;
}

TopologyReport topology(const HalfedgeMesh& m) {
  TopologyReport r;
  face_shells(m, &r.shells);
  std::vector<bool> seen(m.num_boundary_halfedges(), false);
  const Index C = static_cast<Index>(m.num_corners());
  for (Index b = C; b < m.num_halfedges(); ++b) {
    if (seen[b - C]) continue;
    ++r.boundary_loops;
    for (Index h = b; !seen[h - C]; h = m.next(h)) seen[h - C] = true;
  }
  r.closed = m.num_boundary_halfedges() == 0;
  r.euler = static_cast<long long>(m.num_vertices()) - static_cast<long long>(m.num_edges()) +
            static_cast<long long>(m.num_faces());
  r.genus = (2 * static_cast<long long>(r.shells) - static_cast<long long>(r.boundary_loops) -
             r.euler) / 2;
  return r;
}

InputConnectivity input_connectivity(const HalfedgeMesh& m) {
  InputConnectivity r;
  Index max_origin = 0;
  for (Index v = 0; v < m.num_vertices(); ++v) max_origin = std::max(max_origin, m.vertex_origin(v));
  const std::size_t n = m.num_vertices() == 0 ? 0 : max_origin + 1;
  // Shells: faces joined through shared input vertices.
  UnionFind faces(n);
  for (Index f = 0; f < m.num_faces(); ++f) {
    const Index h0 = m.face_halfedge(f);
    for (Index h = m.next(h0); h != h0; h = m.next(h)) faces.unite(m.vertex_origin(m.from(h0)), m.vertex_origin(m.from(h)));
  }
  std::vector<bool> used(n, false), root(n, false);
  for (Index v = 0; v < m.num_vertices(); ++v) used[m.vertex_origin(v)] = true;
  for (Index v = 0; v < n; ++v)
    if (used[v] && !root[faces.find(v)]) {
      root[faces.find(v)] = true;
      ++r.shells;
    }
  // Boundary edges: input edges with exactly one face. Such an edge's one corner halfedge
  // has a boundary twin (a corner twin would be a second face on the same input edge), so
  // only the input edges of those halfedges are counted, over every corner: on a closed
  // mesh there are none, and counting them all in a hash map was most of analyze's time.
  auto key = [&](Index h) {
    Index a = m.vertex_origin(m.from(h)), b = m.vertex_origin(m.to(h));
    if (a > b) std::swap(a, b);
    return (std::uint64_t(a) << 32) | b;
  };
  std::unordered_map<std::uint64_t, Index> count;
  for (Index h = 0; h < m.num_corners(); ++h)
    if (m.is_boundary(m.twin(h))) count.emplace(key(h), 0);
  if (!count.empty())
    for (Index h = 0; h < m.num_corners(); ++h)
      if (const auto it = count.find(key(h)); it != count.end()) ++it->second;
  UnionFind loops(n);
  std::vector<bool> on_boundary(n, false);
  for (const auto& [k, c] : count) {
    if (c != 1) continue;
    ++r.boundary_edges;
    const Index a = static_cast<Index>(k >> 32), b = static_cast<Index>(k & 0xffffffffu);
    loops.unite(a, b);
    on_boundary[a] = on_boundary[b] = true;
  }
  std::fill(root.begin(), root.end(), false);
  for (Index v = 0; v < n; ++v)
    if (on_boundary[v] && !root[loops.find(v)]) {
      root[loops.find(v)] = true;
      ++r.boundary_loops;
    }
  return r;
}

}  // namespace facet
