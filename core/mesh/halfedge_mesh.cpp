#include "core/mesh/halfedge_mesh.h"

#include <algorithm>

#include "core/mesh/errors.h"

namespace facet {

HalfedgeMesh HalfedgeMesh::build(const Mesh& mesh, RepairReport* report_out) {
  mesh.validate();
  RepairReport report;
  HalfedgeMesh hm;

  // 1. Keep faces with at least three distinct vertices.
  std::vector<Index> kept_faces;
  kept_faces.reserve(mesh.num_faces());
  bool all_triangles = true;
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    auto face = mesh.face(f);
    bool ok = face.size() >= 3;
    for (std::size_t i = 0; ok && i < face.size(); ++i)
      for (std::size_t j = i + 1; j < face.size(); ++j)
        if (face[i] == face[j]) {
          ok = false;
          break;
        }
    if (!ok) {
      ++report.degenerate_faces;
      continue;
    }
    kept_faces.push_back(static_cast<Index>(f));
    all_triangles = all_triangles && face.size() == 3;
  }
  if (mesh.corners.size() > std::size_t(kInvalidIndex) / 2)
    throw InvalidInput("mesh: too many corners for 32-bit halfedge indices");

  // 2. Compact the referenced vertices.
  std::vector<Index> new_index(mesh.num_vertices(), kInvalidIndex);
  std::vector<Index> origin;
  origin.reserve(mesh.num_vertices());
  std::size_t num_corners = 0;
  for (Index f : kept_faces) {
    num_corners += mesh.face_size(f);
    for (Index v : mesh.face(f))
      if (new_index[v] == kInvalidIndex) {
        new_index[v] = static_cast<Index>(origin.size());
        origin.push_back(v);
      }
  }
  report.unreferenced_vertices = mesh.num_vertices() - origin.size();

  // 3. Corner halfedges.
  hm.num_corners_ = num_corners;
  hm.num_faces_ = kept_faces.size();
  hm.from_.reserve(num_corners + num_corners / 16 + 16);
  hm.from_.resize(num_corners);
  if (!all_triangles) {
    hm.face_offsets_.reserve(kept_faces.size() + 1);
    hm.face_offsets_.push_back(0);
    hm.face_of_.resize(num_corners);
  }
  {
    Index c = 0;
    for (std::size_t k = 0; k < kept_faces.size(); ++k) {
      for (Index v : mesh.face(kept_faces[k])) {
        hm.from_[c] = new_index[v];
        if (!all_triangles) hm.face_of_[c] = static_cast<Index>(k);
        ++c;
      }
      if (!all_triangles) hm.face_offsets_.push_back(c);
    }
  }
  if (kept_faces.size() != mesh.num_faces()) hm.face_origin_ = kept_faces;
  new_index = {};

  const std::size_t V = origin.size();
  const Index C = static_cast<Index>(num_corners);

  // 4. Pair corner halfedges. Bucket each halfedge by the smaller endpoint, then group each
  //    bucket by the larger one: a group is one undirected edge with all its faces.
  hm.twin_.assign(C, kInvalidIndex);
  std::vector<bool> on_cut_edge(V, false);  // endpoint of an edge that was cut
  {
    std::vector<Index> start(V + 1, 0);
    auto lo = [&](Index h) { return std::min(hm.from_[h], hm.from_[hm.next(h)]); };
    auto hi = [&](Index h) { return std::max(hm.from_[h], hm.from_[hm.next(h)]); };
    for (Index h = 0; h < C; ++h) ++start[lo(h) + 1];
    for (std::size_t v = 0; v < V; ++v) start[v + 1] += start[v];
    std::vector<Index> bucket(C);
    {
      std::vector<Index> fill(start.begin(), start.end() - 1);
      for (Index h = 0; h < C; ++h) bucket[fill[lo(h)]++] = h;
    }
    std::vector<Index> forward, backward;
    for (std::size_t v = 0; v < V; ++v) {
      Index* b = bucket.data() + start[v];
      Index* e = bucket.data() + start[v + 1];
      std::sort(b, e, [&](Index x, Index y) {
        const Index hx = hi(x), hy = hi(y);
        return hx != hy ? hx < hy : x < y;
      });
      for (Index* g = b; g != e;) {
        Index* ge = g;
        const Index other = hi(*g);
        while (ge != e && hi(*ge) == other) ++ge;
        const std::size_t n = static_cast<std::size_t>(ge - g);
        forward.clear();
        backward.clear();
        for (Index* k = g; k != ge; ++k) (hm.from_[*k] == v ? forward : backward).push_back(*k);
        if (n > 2) {
          ++report.non_manifold_edges;
        } else if (n == 2 && forward.size() != 1) {
          ++report.inconsistent_edges;
        }
        if (n > 2 || (n == 2 && forward.size() != 1)) on_cut_edge[v] = on_cut_edge[other] = true;
        // Pair only an edge with exactly two faces of opposite orientation; every other
        // edge is cut into boundary edges (a manifold edge cannot hold more).
        if (n == 2 && forward.size() == 1) {
          hm.twin_[forward[0]] = backward[0];
          hm.twin_[backward[0]] = forward[0];
        }
        g = ge;
      }
    }
  }

  // 5. A boundary halfedge opposite every unpaired corner. Its `from` is set by the fan walk.
  for (Index h = 0; h < C; ++h)
    if (hm.twin_[h] == kInvalidIndex) {
      const Index b = static_cast<Index>(hm.from_.size());
      hm.from_.push_back(kInvalidIndex);
      hm.twin_.push_back(h);
      hm.twin_[h] = b;
    }
  const std::size_t H = hm.from_.size();
  hm.boundary_next_.assign(H - C, kInvalidIndex);
  hm.boundary_prev_.assign(H - C, kInvalidIndex);

  // 6. Split vertices into fans. Around a vertex, rotate(h) = twin(prev(h)) steps to the next
  //    outgoing halfedge; the reverse step is next(twin(h)). A fan ends at a boundary halfedge.
  hm.positions_.resize(V);
  for (std::size_t v = 0; v < V; ++v) hm.positions_[v] = mesh.positions[origin[v]];
  hm.vertex_halfedge_.assign(V, kInvalidIndex);
  std::vector<bool> visited(C, false);
  std::vector<bool> split_counted(V, false);
  for (Index h0 = 0; h0 < C; ++h0) {
    if (visited[h0]) continue;
    Index v = hm.from_[h0];
    // Walk back to the start of the fan (or all the way round).
    Index start = h0;
    for (;;) {
      const Index t = hm.twin_[start];
      if (t >= C) break;
      const Index p = hm.next(t);
      if (p == h0) break;
      start = p;
    }
    if (hm.vertex_halfedge_[v] != kInvalidIndex) {  // a second fan: a copy of the vertex
      // Counted as a non-manifold (pinched) vertex only when the pinch is not merely the
      // result of cutting an edge at it.
      if (!split_counted[v]) {
        split_counted[v] = true;
        if (!on_cut_edge[v]) ++report.non_manifold_vertices;
      }
      ++report.vertices_added;
      const Index copy = static_cast<Index>(hm.positions_.size());
      hm.positions_.push_back(hm.positions_[v]);
      origin.push_back(origin[v]);
      split_counted.push_back(true);
      hm.vertex_halfedge_.push_back(kInvalidIndex);
      v = copy;
    }
    // Walk forward, claiming the corners of the fan.
    Index h = start;
    Index vh = start;
    for (;;) {
      visited[h] = true;
      hm.from_[h] = v;
      const Index r = hm.twin_[hm.prev(h)];
      if (r >= C) {  // the fan ends at an outgoing boundary halfedge
        hm.from_[r] = v;
        vh = r;
        break;
      }
      if (r == start) break;
      h = r;
    }
    hm.vertex_halfedge_[v] = vh;
  }
  // 7. Link the boundary loops: after the split a vertex has at most one outgoing boundary
  //    halfedge, so the successor of a boundary halfedge is the one leaving its end vertex.
  for (Index b = C; b < H; ++b) {
    const Index end = hm.from_[hm.twin_[b]];
    const Index n = hm.vertex_halfedge_[end];
    hm.boundary_next_[b - C] = n;
    hm.boundary_prev_[n - C] = b;
  }
  bool identity = origin.size() == mesh.num_vertices();
  for (std::size_t v = 0; identity && v < origin.size(); ++v) identity = origin[v] == v;
  if (!identity) hm.vertex_origin_ = std::move(origin);
  if (report_out) *report_out = report;
  return hm;
}

std::size_t HalfedgeMesh::memory_bytes() const {
  auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  return bytes(positions_) + bytes(vertex_halfedge_) + bytes(vertex_origin_) + bytes(from_) +
         bytes(twin_) + bytes(boundary_next_) + bytes(boundary_prev_) + bytes(face_offsets_) +
         bytes(face_of_) + bytes(face_origin_);
}

}  // namespace facet
