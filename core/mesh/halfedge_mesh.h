#pragma once
// HalfedgeMesh: a compact, static half-edge structure built from a polygon Mesh.
//
// Layout. Halfedges 0..C-1 are the face corners in face order: halfedge h leaves the
// vertex of corner h and runs along its face to the next corner. Halfedges C..H-1 are the
// boundary halfedges (face() == kInvalidIndex), one opposite every corner halfedge that has
// no partner, so every halfedge has a twin and boundaries are first-class: a vertex on the
// boundary stores its outgoing boundary halfedge, and next() walks a boundary loop.
// For triangle meshes, the face of a corner and its successor are implicit (h / 3), which
// makes a closed triangle mesh cost 8 bytes per halfedge plus 16 per vertex (about 32 bytes
// per triangle including float positions); the birth maps are stored only where they are
// not the identity.
//
// Building repairs what a half-edge mesh cannot hold, by splitting: an edge with more than
// two faces, or two faces that run along it in the same direction (inconsistent
// orientation), is cut into boundary edges; a vertex whose faces form several fans (a
// pinched vertex, also produced by cutting edges) gets one copy per fan. Faces with fewer
// than three distinct vertices are dropped, and so are unreferenced vertices. The counts
// come back in RepairReport, and vertex_origin() / face_origin() map every element back to
// the input one.

#include <any>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/mesh/mesh.h"

namespace facet {

struct RepairReport {
  std::size_t non_manifold_edges = 0;     //!< input edges with more than two faces
  std::size_t inconsistent_edges = 0;     //!< input edges whose two faces disagree on orientation
  std::size_t non_manifold_vertices = 0;  //!< pinched input vertices (several fans, no cut edge)
  std::size_t vertices_added = 0;         //!< copies made to split non-manifold vertices
  std::size_t degenerate_faces = 0;       //!< faces dropped: fewer than three distinct vertices
  std::size_t unreferenced_vertices = 0;  //!< vertices dropped: in no (kept) face
  bool manifold_input() const {
    return non_manifold_edges == 0 && inconsistent_edges == 0 && non_manifold_vertices == 0;
  }
};

class HalfedgeMesh {
 public:
  //! Builds the structure from `mesh`, repairing as described above.
  static HalfedgeMesh build(const Mesh& mesh, RepairReport* report = nullptr);

  std::size_t num_vertices() const { return positions_.size(); }
  std::size_t num_faces() const { return num_faces_; }
  std::size_t num_halfedges() const { return from_.size(); }
  std::size_t num_corners() const { return num_corners_; }
  std::size_t num_edges() const { return from_.size() / 2; }
  std::size_t num_boundary_halfedges() const { return from_.size() - num_corners_; }
  bool is_triangle_mesh() const { return face_offsets_.empty(); }

  // Vertices.
  const Vec3f& position(Index v) const { return positions_[v]; }
  const std::vector<Vec3f>& positions() const { return positions_; }
  //! An outgoing halfedge; the boundary one when the vertex is on the boundary.
  Index vertex_halfedge(Index v) const { return vertex_halfedge_[v]; }
  bool is_boundary_vertex(Index v) const { return is_boundary(vertex_halfedge_[v]); }
  //! The input vertex each vertex came from (the "birth" map).
  Index vertex_origin(Index v) const { return vertex_origin_.empty() ? v : vertex_origin_[v]; }

  // Halfedges.
  bool is_boundary(Index h) const { return h >= num_corners_; }
  Index from(Index h) const { return from_[h]; }
  Index to(Index h) const { return from_[twin_[h]]; }
  Index twin(Index h) const { return twin_[h]; }
  Index next(Index h) const {
    if (h >= num_corners_) return boundary_next_[h - num_corners_];
    if (face_offsets_.empty()) return h % 3 == 2 ? h - 2 : h + 1;
    const Index f = face_of_[h];
    return h + 1 == face_offsets_[f + 1] ? face_offsets_[f] : h + 1;
  }
  Index prev(Index h) const {
    if (h >= num_corners_) return boundary_prev_[h - num_corners_];
    if (face_offsets_.empty()) return h % 3 == 0 ? h + 2 : h - 1;
    const Index f = face_of_[h];
    return h == face_offsets_[f] ? face_offsets_[f + 1] - 1 : h - 1;
  }
  Index face(Index h) const {
    if (h >= num_corners_) return kInvalidIndex;
    return face_offsets_.empty() ? h / 3 : face_of_[h];
  }
  //! Next outgoing halfedge around from(h), counter-clockwise; works across the boundary.
  Index rotate(Index h) const { return twin(prev(h)); }

  // Faces.
  Index face_halfedge(Index f) const { return face_offsets_.empty() ? 3 * f : face_offsets_[f]; }
  std::size_t face_size(Index f) const {
    return face_offsets_.empty() ? 3 : face_offsets_[f + 1] - face_offsets_[f];
  }
  //! The input face each face came from.
  Index face_origin(Index f) const { return face_origin_.empty() ? f : face_origin_[f]; }

  //! Bytes held by the structure (excluding properties).
  std::size_t memory_bytes() const;

  //! Per-element properties: a named array with one value per vertex, face or halfedge,
  //! created on first use.
  template <class T>
  std::vector<T>& vertex_property(const std::string& name, const T& init = T()) {
    return property<T>(vertex_props_, name, num_vertices(), init);
  }
  template <class T>
  std::vector<T>& face_property(const std::string& name, const T& init = T()) {
    return property<T>(face_props_, name, num_faces(), init);
  }
  template <class T>
  std::vector<T>& halfedge_property(const std::string& name, const T& init = T()) {
    return property<T>(halfedge_props_, name, num_halfedges(), init);
  }
  bool has_vertex_property(const std::string& name) const { return vertex_props_.count(name) > 0; }

 private:
  using PropertyMap = std::map<std::string, std::shared_ptr<std::any>>;
  template <class T>
  static std::vector<T>& property(PropertyMap& map, const std::string& name, std::size_t n,
                                  const T& init) {
    auto& slot = map[name];
    if (!slot) slot = std::make_shared<std::any>(std::vector<T>(n, init));
    return std::any_cast<std::vector<T>&>(*slot);
  }

  std::vector<Vec3f> positions_;
  std::vector<Index> vertex_halfedge_;
  std::vector<Index> vertex_origin_;  // empty: identity
  std::vector<Index> from_;   // H
  std::vector<Index> twin_;   // H
  std::vector<Index> boundary_next_, boundary_prev_;  // H - C
  std::vector<Index> face_offsets_;  // F+1, empty for triangle meshes
  std::vector<Index> face_of_;       // C, empty for triangle meshes
  std::vector<Index> face_origin_;   // F, empty: identity
  std::size_t num_corners_ = 0;
  std::size_t num_faces_ = 0;
  PropertyMap vertex_props_, face_props_, halfedge_props_;
};

}  // namespace facet
