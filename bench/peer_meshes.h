#pragma once
// Facet meshes into the peers' mesh types (OpenMesh, CGAL's Surface_mesh), for the bench
// programs that run them on the same faces.

#include <vector>

#include "core/mesh/mesh.h"

namespace facet::bench {

//! An OpenMesh mesh (TriMesh or PolyMesh kernel) with the same vertices and faces.
template <class OM>
OM to_openmesh(const Mesh& mesh) {
  OM om;
  std::vector<typename OM::VertexHandle> vh;
  vh.reserve(mesh.num_vertices());
  for (const auto& p : mesh.positions) vh.push_back(om.add_vertex(typename OM::Point(p.x(), p.y(), p.z())));
  std::vector<typename OM::VertexHandle> face;
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    face.clear();
    for (Index v : mesh.face(f)) face.push_back(vh[v]);
    om.add_face(face);  // (refuses complex edges, as OpenMesh does)
  }
  return om;
}

//! A CGAL Surface_mesh with the same vertices and faces.
template <class SM>
SM to_surface_mesh(const Mesh& mesh) {
  SM sm;
  std::vector<typename SM::Vertex_index> vh;
  vh.reserve(mesh.num_vertices());
  for (const auto& p : mesh.positions) vh.push_back(sm.add_vertex(typename SM::Point(p.x(), p.y(), p.z())));
  std::vector<typename SM::Vertex_index> face;
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    face.clear();
    for (Index v : mesh.face(f)) face.push_back(vh[v]);
    sm.add_face(face);
  }
  return sm;
}

}  // namespace facet::bench
