#pragma once
// Topological invariants of a half-edge mesh.

#include <vector>

#include "core/mesh/halfedge_mesh.h"

namespace facet {

struct TopologyReport {
  std::size_t shells = 0;          //!< connected components of faces (flood fill over edges)
  std::size_t boundary_loops = 0;  //!< cycles of boundary halfedges
  long long euler = 0;             //!< V - E + F
  //! Total genus from V - E + F = 2S - 2G - L (Euler–Poincaré for surfaces with L boundary
  //! loops); exact for orientable manifolds, which the half-edge mesh always is.
  long long genus = 0;
  bool closed = false;  //!< no boundary halfedges
};

TopologyReport topology(const HalfedgeMesh& mesh);

//! Connectivity of the input the mesh was built from, where repair split vertices and edges:
//! faces that share an input vertex are one shell, an input edge with one face is a boundary
//! edge, and boundary edges that share an input vertex are one loop (as trimesh and the
//! test-mesh MANIFEST count them). Equal to topology() for manifold input.
struct InputConnectivity {
  std::size_t shells = 0;
  std::size_t boundary_edges = 0;
  std::size_t boundary_loops = 0;
};
InputConnectivity input_connectivity(const HalfedgeMesh& mesh);

//! Shell id of every face (0..shells-1), by flood fill.
std::vector<Index> face_shells(const HalfedgeMesh& mesh, std::size_t* num_shells = nullptr);

}  // namespace facet
