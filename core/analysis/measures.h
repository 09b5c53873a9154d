#pragma once
// Measures of a surface: area, enclosed volume, normals.

#include <vector>

#include "core/mesh/halfedge_mesh.h"
#include "core/mesh/mesh.h"

namespace facet {

//! Total area, in squared model units; polygons are measured by their Newell vector.
double surface_area(const HalfedgeMesh& mesh);

//! Signed enclosed volume, in cubed model units, by the divergence theorem over fan
//! triangles: positive for a closed mesh with outward (counter-clockwise) faces. Only
//! meaningful for closed meshes.
double signed_volume(const HalfedgeMesh& mesh);

//! Unit face normals (Newell); a zero vector for faces of zero area.
std::vector<Vec3f> face_normals(const HalfedgeMesh& mesh);

//! Unit vertex normals, angle-weighted over the incident faces (Thürmer and Wüthrich).
std::vector<Vec3f> vertex_normals(const HalfedgeMesh& mesh);

//! Per-vertex normals of a polygon Mesh (angle-weighted), for writers that need NORMAL.
//! Vertices of no face get +Z so every normal is unit length.
std::vector<Vec3f> vertex_normals(const Mesh& mesh);

}  // namespace facet
