#pragma once
// Uniform subdivision surfaces: Loop (triangles) and Catmull–Clark (any polygons).
//
// The rules are OpenSubdiv's with VTX_BOUNDARY_EDGE_ONLY and no creases: boundary edges
// (and edges with more than two faces) are infinitely sharp, so a boundary follows the
// cubic B-spline curve rules — edge points at the midpoint, vertex points (v₋ + 6v + v₊)/8 —
// and a vertex with more than two such edges stays put. The output is also ordered as
// OpenSubdiv's Far::TopologyRefiner orders a uniform refinement: children of vertices
// first, then of faces (Catmull–Clark), then of edges; child faces in parent face order,
// one per parent corner (Catmull–Clark) or three corners and the middle (Loop).
//
// Each level is derived from the one before without hashing: a parent edge splits into two
// child edges and every parent face adds its interior edges, so a level costs a few linear
// sweeps over corners and edges, with the new positions scattered from faces and edges into
// accumulators (no ordered neighbourhoods are needed for these rules).
//
// Attributes follow linearly, as OpenSubdiv's varying and FVAR_LINEAR_ALL face-varying
// interpolation: per-vertex texture coordinates and colours are averaged like positions
// under the bilinear scheme, per-corner ones within each face (seams stay sharp). Normals
// are dropped; writers recompute them. OBJ crease tags are not honoured yet.

#include <vector>

#include "core/mesh/mesh.h"
#include "core/mesh/progress.h"

namespace facet {

enum class SubdivisionScheme { Loop, CatmullClark };

struct SubdivideOptions {
  SubdivisionScheme scheme = SubdivisionScheme::CatmullClark;
  int levels = 1;  //!< 1..8
};

struct SubdivideReport {
  std::vector<std::size_t> faces_per_level;  //!< [0] the input, then one entry per level
  std::size_t vertices_out = 0;
};

//! Subdivides `mesh` `levels` times. Loop needs a triangle mesh (InvalidInput otherwise).
//! Faces with repeated vertices are dropped first; polylines are dropped.
Mesh subdivide(const Mesh& mesh, const SubdivideOptions& options, Progress& progress,
               SubdivideReport* report = nullptr);

}  // namespace facet
