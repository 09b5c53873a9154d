#pragma once
// Whole-mesh operations that readers, writers and jobs share.

#include <vector>

#include "core/mesh/mesh.h"

namespace facet {

//! Bounding box of the vertices (of all of them, referenced or not).
BoundingBox bounding_box(const Mesh& mesh);
//! Bounding box of the vertices that faces use: the surface's, without vertices in no face.
BoundingBox surface_bounding_box(const Mesh& mesh);

//! Newell normal of face f: its direction is the face normal, its length twice the area of a
//! planar polygon.
Vec3d newell_normal(const Mesh& mesh, std::size_t f);

//! Splits every face of more than three corners into triangles by ear clipping in the plane
//! of its Newell normal (a fan where no ear is found). Per-corner attributes follow.
Mesh triangulate(const Mesh& mesh);

//! Makes every attribute per vertex, splitting a vertex wherever its corners disagree (as
//! glTF, PLY and STL need). `vertex_origin`, if given, receives the input vertex of each output
//! vertex.
Mesh to_per_vertex(const Mesh& mesh, std::vector<Index>* vertex_origin = nullptr);

//! Merges vertices with exactly equal positions (-0 equals +0). Per-vertex attributes become
//! per-corner so no value is lost. Returns the number of vertices removed.
std::size_t weld_exact(Mesh& mesh);

}  // namespace facet
