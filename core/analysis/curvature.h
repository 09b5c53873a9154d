#pragma once
// Discrete curvatures of a surface (Meyer, Desbrun, Schröder and Barr 2003, "Discrete
// differential-geometry operators for triangulated 2-manifolds").
//
// Gaussian curvature is the angle defect over the vertex area; mean curvature is half the
// length of the cotangent Laplacian of the position, signed by the vertex normal (positive
// on a sphere with outward faces). Polygons are treated as fans of triangles. The vertex
// area is either barycentric (a third of each incident triangle) or mixed Voronoi (the
// Voronoi region, with Meyer's fallback for obtuse triangles).

#include <vector>

#include "core/mesh/halfedge_mesh.h"

namespace facet {

enum class VertexArea { Voronoi, Barycentric };

struct Curvature {
  std::vector<double> area;          //!< vertex area, squared model units
  std::vector<double> angle_defect;  //!< 2π − Σθ inside, π − Σθ on the boundary (radians)
  std::vector<double> gaussian;      //!< angle defect / area, 1/units²; NaN on the boundary
  std::vector<double> mean;          //!< signed mean curvature, 1/units; NaN on the boundary
  //! Σ angle_defect: equals 2πχ for every mesh (discrete Gauss–Bonnet).
  double total_angle_defect = 0;
};

Curvature curvature(const HalfedgeMesh& mesh, VertexArea area);

}  // namespace facet
