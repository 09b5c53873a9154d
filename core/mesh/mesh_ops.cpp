#include "core/mesh/mesh_ops.h"

#include <bit>
#include <cstring>
#include <unordered_map>

namespace facet {

BoundingBox bounding_box(const Mesh& mesh) {
  BoundingBox box;
  for (const Vec3f& p : mesh.positions) box.add(p.cast<double>());
  return box;
}

BoundingBox surface_bounding_box(const Mesh& mesh) {
  BoundingBox box;
  for (Index v : mesh.corners) box.add(mesh.positions[v].cast<double>());
  return box;
}

Vec3d newell_normal(const Mesh& mesh, std::size_t f) {
  auto face = mesh.face(f);
  Vec3d n = Vec3d::Zero();
  for (std::size_t i = 0; i < face.size(); ++i) {
    const Vec3d a = mesh.positions[face[i]].cast<double>();
    const Vec3d b = mesh.positions[face[(i + 1) % face.size()]].cast<double>();
    n += a.cross(b);
  }
  return n;
}

namespace {

// Ear clipping of one polygon; appends corner positions (0..n-1) of triangles to `out`.
void ear_clip(const Mesh& mesh, std::size_t f, std::vector<Index>& out) {
  auto face = mesh.face(f);
  const std::size_t n = face.size();
  Vec3d normal = newell_normal(mesh, f);
  auto fan = [&] {
    for (Index i = 1; i + 1 < n; ++i) out.insert(out.end(), {0, i, static_cast<Index>(i + 1)});
  };
  if (n == 3 || normal.norm() == 0.0) return fan();
  normal.normalize();
  // Project to 2D.
  Vec3d u = normal.unitOrthogonal(), w = normal.cross(u);
  std::vector<Eigen::Vector2d> p(n);
  for (std::size_t i = 0; i < n; ++i) {
    Vec3d q = mesh.positions[face[i]].cast<double>();
    p[i] = {q.dot(u), q.dot(w)};
  }
  auto cross2 = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
    return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
  };
  std::vector<Index> ring(n);
  for (std::size_t i = 0; i < n; ++i) ring[i] = static_cast<Index>(i);
  std::size_t guard = 0;
  while (ring.size() > 3 && guard < 2 * n * n) {
    bool clipped = false;
    for (std::size_t k = 0; k < ring.size(); ++k, ++guard) {
      Index a = ring[(k + ring.size() - 1) % ring.size()], b = ring[k], c = ring[(k + 1) % ring.size()];
      if (cross2(p[a], p[b], p[c]) <= 0) continue;  // reflex or flat corner
      bool inside = false;
      for (Index q : ring) {
        if (q == a || q == b || q == c) continue;
        if (cross2(p[a], p[b], p[q]) >= 0 && cross2(p[b], p[c], p[q]) >= 0 &&
            cross2(p[c], p[a], p[q]) >= 0) {
          inside = true;
          break;
        }
      }
      if (inside) continue;
      out.insert(out.end(), {a, b, c});
      ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(k));
      clipped = true;
      break;
    }
    if (!clipped) break;
  }
  if (ring.size() == 3) {
    out.insert(out.end(), {ring[0], ring[1], ring[2]});
  } else {  // not simple in projection: fan over what is left
    for (std::size_t i = 1; i + 1 < ring.size(); ++i) out.insert(out.end(), {ring[0], ring[i], ring[i + 1]});
  }
}

template <class T>
void remap_corner_attribute(const Attribute<T>& in, Attribute<T>& out,
                            const std::vector<Index>& corner_source) {
  out.values = in.values;
  if (!in.per_corner()) return;
  out.indices.resize(corner_source.size());
  for (std::size_t c = 0; c < corner_source.size(); ++c) out.indices[c] = in.indices[corner_source[c]];
}

}  // namespace

Mesh triangulate(const Mesh& mesh) {
  if (mesh.is_triangle_mesh()) return mesh;
  Mesh out;
  out.positions = mesh.positions;
  out.polylines = mesh.polylines;
  std::vector<Index> corner_source;  // input corner of each output corner
  corner_source.reserve(mesh.corners.size() * 2);
  out.corners.reserve(mesh.corners.size() * 2);
  std::vector<Index> local;
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    local.clear();
    ear_clip(mesh, f, local);
    const Index base = mesh.face_offsets[f];
    for (std::size_t t = 0; t < local.size(); t += 3) {
      for (int k = 0; k < 3; ++k) {
        corner_source.push_back(base + local[t + k]);
        out.corners.push_back(mesh.corners[base + local[t + k]]);
      }
      out.face_offsets.push_back(static_cast<Index>(out.corners.size()));
    }
  }
  remap_corner_attribute(mesh.normals, out.normals, corner_source);
  remap_corner_attribute(mesh.texcoords, out.texcoords, corner_source);
  remap_corner_attribute(mesh.colors, out.colors, corner_source);
  return out;
}

namespace {
struct KeyHash {
  std::size_t operator()(const std::array<Index, 4>& k) const {
    std::uint64_t h = 1469598103934665603ull;
    for (Index x : k) h = (h ^ x) * 1099511628211ull;
    return static_cast<std::size_t>(h);
  }
};
}  // namespace

Mesh to_per_vertex(const Mesh& mesh, std::vector<Index>* vertex_origin) {
  const bool any_corner =
      mesh.normals.per_corner() || mesh.texcoords.per_corner() || mesh.colors.per_corner();
  if (!any_corner) {
    if (vertex_origin) {
      vertex_origin->resize(mesh.num_vertices());
      for (std::size_t i = 0; i < mesh.num_vertices(); ++i) (*vertex_origin)[i] = static_cast<Index>(i);
    }
    return mesh;
  }
  Mesh out;
  out.face_offsets = mesh.face_offsets;
  out.corners.resize(mesh.corners.size());
  std::unordered_map<std::array<Index, 4>, Index, KeyHash> map;
  map.reserve(mesh.corners.size());
  std::vector<Index> origin;
  std::vector<std::array<Index, 3>> attr;  // attribute value index per new vertex
  auto idx = [](const auto& a, Index c, Index v) -> Index {
    if (a.empty()) return kInvalidIndex;
    return a.per_corner() ? a.indices[c] : v;
  };
  for (std::size_t c = 0; c < mesh.corners.size(); ++c) {
    const Index v = mesh.corners[c];
    std::array<Index, 4> key{v, idx(mesh.normals, c, v), idx(mesh.texcoords, c, v),
                             idx(mesh.colors, c, v)};
    auto [it, inserted] = map.try_emplace(key, static_cast<Index>(origin.size()));
    if (inserted) {
      origin.push_back(v);
      attr.push_back({key[1], key[2], key[3]});
    }
    out.corners[c] = it->second;
  }
  // Unreferenced input vertices are kept (at the end), so nothing is lost.
  std::vector<bool> used(mesh.num_vertices(), false);
  for (Index v : mesh.corners) used[v] = true;
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v)
    if (!used[v]) {
      origin.push_back(static_cast<Index>(v));
      const Index vi = static_cast<Index>(v);
      attr.push_back({mesh.normals.per_corner() || mesh.normals.empty() ? kInvalidIndex : vi,
                      mesh.texcoords.per_corner() || mesh.texcoords.empty() ? kInvalidIndex : vi,
                      mesh.colors.per_corner() || mesh.colors.empty() ? kInvalidIndex : vi});
    }
  // Remap polylines to the first copy of each vertex.
  std::vector<Index> first_copy(mesh.num_vertices(), kInvalidIndex);
  for (std::size_t i = origin.size(); i-- > 0;) first_copy[origin[i]] = static_cast<Index>(i);
  for (const auto& line : mesh.polylines) {
    auto& l = out.polylines.emplace_back();
    for (Index v : line) l.push_back(first_copy[v]);
  }
  out.positions.resize(origin.size());
  for (std::size_t i = 0; i < origin.size(); ++i) out.positions[i] = mesh.positions[origin[i]];
  auto fill = [&](const auto& in, auto& o, int slot) {
    if (in.empty()) return;
    o.values.resize(origin.size());
    for (std::size_t i = 0; i < origin.size(); ++i) {
      Index a = attr[i][slot];
      o.values[i] = a == kInvalidIndex ? std::decay_t<decltype(in.values[0])>::Zero() : in.values[a];
    }
  };
  fill(mesh.normals, out.normals, 0);
  fill(mesh.texcoords, out.texcoords, 1);
  fill(mesh.colors, out.colors, 2);
  if (vertex_origin) *vertex_origin = std::move(origin);
  return out;
}

std::size_t weld_exact(Mesh& mesh) {
  struct PosHash {
    std::size_t operator()(const std::array<std::uint32_t, 3>& k) const {
      std::uint64_t h = 1469598103934665603ull;
      for (auto x : k) h = (h ^ x) * 1099511628211ull;
      return static_cast<std::size_t>(h);
    }
  };
  std::unordered_map<std::array<std::uint32_t, 3>, Index, PosHash> map;
  map.reserve(mesh.num_vertices());
  std::vector<Index> remap(mesh.num_vertices());
  std::vector<Vec3f> positions;
  for (std::size_t i = 0; i < mesh.num_vertices(); ++i) {
    std::array<std::uint32_t, 3> key;
    for (int k = 0; k < 3; ++k) {
      float x = mesh.positions[i][k];
      if (x == 0.0f) x = 0.0f;  // -0 == +0
      key[k] = std::bit_cast<std::uint32_t>(x);
    }
    auto [it, inserted] = map.try_emplace(key, static_cast<Index>(positions.size()));
    if (inserted) positions.push_back(mesh.positions[i]);
    remap[i] = it->second;
  }
  const std::size_t removed = mesh.num_vertices() - positions.size();
  if (removed == 0) return 0;
  auto to_corner = [&](auto& a) {
    if (a.empty() || a.per_corner()) return;
    a.indices.assign(mesh.corners.begin(), mesh.corners.end());
  };
  to_corner(mesh.normals);
  to_corner(mesh.texcoords);
  to_corner(mesh.colors);
  for (Index& v : mesh.corners) v = remap[v];
  for (auto& line : mesh.polylines)
    for (Index& v : line) v = remap[v];
  mesh.positions = std::move(positions);
  return removed;
}

}  // namespace facet
