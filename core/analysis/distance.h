#pragma once
// Distances between surfaces: the closest point on a triangle mesh to a query point, with a
// uniform grid over the triangles, and a sampled symmetric Hausdorff / RMS distance.

#include <vector>

#include "core/mesh/mesh.h"

namespace facet {

//! Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection §5.1.5).
Vec3d closest_point_on_triangle(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c);

class SurfaceDistance {
 public:
  //! Indexes the faces of `mesh` (polygons are fan-triangulated).
  explicit SurfaceDistance(const Mesh& mesh);
  //! Unsigned distance from p to the surface.
  double distance(const Vec3d& p) const;

 private:
  std::vector<std::array<Vec3d, 3>> tris_;
  Vec3d origin_;
  double cell_ = 1;
  std::array<int, 3> dims_{1, 1, 1};
  std::vector<std::uint32_t> cell_start_, cell_tris_;
  mutable std::vector<std::uint32_t> stamp_;  // per triangle: the query that last tested it
  mutable std::uint32_t query_ = 0;
};

struct SurfaceDeviation {
  double hausdorff = 0;  //!< max over samples of both surfaces, model units
  double rms = 0;        //!< root mean square over the same samples
};

//! Samples the vertices of each mesh (and with `dense` also edge midpoints and face
//! centroids) and measures their distance to the other surface, both ways. Not thread-safe
//! per SurfaceDistance; each call builds its own.
SurfaceDeviation surface_deviation(const Mesh& a, const Mesh& b, bool dense = true);

}  // namespace facet
