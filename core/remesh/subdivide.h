#pragma once
// Uniform subdivision surfaces: Loop (triangles) and Catmull–Clark (any polygons).
//
// The rules are OpenSubdiv's with VTX_BOUNDARY_EDGE_ONLY and the uniform creasing method:
// boundary edges (and edges with more than two faces) are infinitely sharp, so a boundary
// follows the cubic B-spline curve rules — edge points at the midpoint, vertex points
// (v₋ + 6v + v₊)/8 — and a vertex with more than two sharp edges stays put. Sharpness tags
// (Mesh::edge_sharpness and vertex_sharpness, from OBJ `t crease` / `t corner`) are
// semi-sharp: a tag of sharpness s applies the sharp rule for s levels, decaying by one per
// level, with fractional values blending the sharp and smooth rules and a vertex whose rule
// changes between levels blended by the mean sharpness of what decays. The output is also ordered as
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
// are dropped; writers recompute them.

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

//! A pinhole camera, as OpenGL's lookAt and perspective: `fov_deg` is the vertical field of
//! view, `aspect` width over height, `near`/`far` the clip distances.
struct Camera {
  Vec3d eye = Vec3d(0, 0, 5), target = Vec3d::Zero(), up = Vec3d(0, 1, 0);
  double fov_deg = 45, aspect = 16.0 / 9.0, near = 0.01, far = 1000;
};

//! View-adaptive subdivision (the seed labs' three rules): at each level a triangle is
//! refined only when it is inside the view frustum, faces the camera, and covers more
//! than `max_pixel_area` pixels of the `width` × `height` viewport.
struct AdaptiveOptions {
  Camera camera;
  int width = 1920, height = 1080;
  double max_pixel_area = 64;
  int levels = 3;  //!< 1..8
};

struct AdaptiveReport {
  std::vector<std::size_t> faces_per_level;  //!< [0] the (triangulated) input, then per level
  std::size_t refined = 0;       //!< faces split 1→4 (marked, or promoted for conformity)
  std::size_t bisected = 0;      //!< faces split 1→2 where they meet a refined face
  std::size_t culled_frustum = 0, culled_backface = 0, culled_area = 0;  //!< per rule, over levels
};

//! Refines where the camera sees detail. The output is conforming (red–green refinement: a
//! face with two or three split edges is split 1→4, one with a single split edge 1→2), so
//! it is crack-free, and manifold and watertight when the input is. New edge points take
//! Loop's edge rule and a vertex whose faces were all split 1→4 takes Loop's vertex rule, so
//! where the whole neighbourhood is refined the result is Loop subdivision; vertices at the
//! border of the refined region stay put. Polygons are triangulated first; attributes are
//! interpolated linearly (per corner where they are per corner). Sharpness tags are not used.
Mesh adaptive_subdivide(const Mesh& mesh, const AdaptiveOptions& options, Progress& progress,
                        AdaptiveReport* report = nullptr);

//! Subdivides `mesh` `levels` times. Loop needs a triangle mesh (InvalidInput otherwise).
//! Faces with repeated vertices are dropped first; polylines are dropped.
Mesh subdivide(const Mesh& mesh, const SubdivideOptions& options, Progress& progress,
               SubdivideReport* report = nullptr);

}  // namespace facet
