#pragma once
// Mesh: the polygon mesh that readers produce, jobs exchange and writers consume.
//
// Vertices are the topological vertices (positions welded where a format splits them).
// Faces are polygons of three or more corners, stored as offsets into one corner array.
// Attributes (normals, texture coordinates, colours) are either per vertex or per corner
// ("face-varying", as in OBJ and OpenSubdiv), so UV seams and hard edges survive without
// splitting the topology.

#include <span>
#include <string>
#include <vector>

#include "core/mesh/types.h"

namespace facet {

//! One attribute: values, and optionally one index into values per face corner.
template <class T>
struct Attribute {
  std::vector<T> values;
  std::vector<Index> indices;  //!< per-corner indices into values; empty: one value per vertex

  bool empty() const { return values.empty(); }
  bool per_corner() const { return !indices.empty(); }
  void clear() {
    values.clear();
    indices.clear();
  }
  //! The value at corner `c` of a face whose vertex is `v`.
  const T& at(Index c, Index v) const { return per_corner() ? values[indices[c]] : values[v]; }
};

//! Sharpness tags for subdivision, with OpenSubdiv's meaning: an edge or vertex of sharpness
//! s stays creased for s levels (fractional values blend), and s ≥ 10 is infinitely sharp.
struct EdgeSharpness {
  Index a, b;  //!< the edge's vertices (either order)
  float sharpness;
};
struct VertexSharpness {
  Index v;
  float sharpness;
};

struct Mesh {
  std::vector<Vec3f> positions;
  std::vector<Index> face_offsets{0};  //!< size F+1: face f spans corners [f], [f+1])
  std::vector<Index> corners;          //!< vertex index of each face corner
  Attribute<Vec3f> normals;
  Attribute<Vec2f> texcoords;
  Attribute<Vec4f> colors;  //!< linear RGBA in 0..1
  std::vector<std::vector<Index>> polylines;  //!< line strips over positions (curves)
  std::vector<EdgeSharpness> edge_sharpness;      //!< crease tags (OBJ `t crease`)
  std::vector<VertexSharpness> vertex_sharpness;  //!< corner tags (OBJ `t corner`)

  std::size_t num_vertices() const { return positions.size(); }
  std::size_t num_faces() const { return face_offsets.size() - 1; }
  std::size_t num_corners() const { return corners.size(); }
  std::size_t face_size(std::size_t f) const { return face_offsets[f + 1] - face_offsets[f]; }
  std::span<const Index> face(std::size_t f) const {
    return {corners.data() + face_offsets[f], face_size(f)};
  }
  //! Appends a face; returns its index.
  Index add_face(std::span<const Index> vertices);
  Index add_face(std::initializer_list<Index> vertices) {
    return add_face(std::span<const Index>(vertices.begin(), vertices.size()));
  }
  bool is_triangle_mesh() const { return corners.size() == 3 * num_faces(); }
  bool empty() const { return positions.empty(); }

  //! Checks sizes and index ranges; throws InvalidInput naming `what` and the first problem.
  void validate(const std::string& what = "mesh") const;
};

}  // namespace facet
