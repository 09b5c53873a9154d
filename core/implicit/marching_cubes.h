#pragma once
// Marching cubes (Lorensen and Cline 1987) with a case table built here from first
// principles, and extraction that skips empty space.
//
// The table is derived, not copied: in each of the 256 sign configurations every cube face
// gets the segments that separate its inside corners (value < iso) from its outside ones,
// an ambiguous face (inside corners on a diagonal) always keeping its inside corners
// connected; the segments, oriented with the inside on their left as seen from outside the
// cube, chain into closed loops, and each loop is fanned into triangles facing outside.
// Since a face's segments depend only on that face's four signs, neighbouring cubes agree
// on their shared face, so the surface is closed and 2-manifold wherever it does not leave
// the grid. Each crossed grid edge gets one vertex, shared by the cubes around it, placed by
// linear interpolation of the isovalue.
//
// Extraction goes a layer of cells at a time, as in Flying Edges: signs first, a row's cells
// visited only between its first and last sign change, eight cells to a machine word.
//
// Sampling a scene: where its field is a distance bound (scene.h), the grid is cut into
// blocks of 4³ cells and a block whose centre is farther from the surface than its half
// diagonal is never sampled: it cannot hold the surface. Within the other blocks, a sample's
// bound also skips the samples after it along the row that it proves far from the surface.
// Cost then follows the surface area, not the volume, and the mesh is the one dense
// sampling gives. Samples are evaluated on all cores (OpenMP tasks), a layer ahead of the
// extraction, which runs beside them.

#include <array>
#include <cstdint>
#include <vector>

#include "core/implicit/scene.h"
#include "core/mesh/mesh.h"
#include "core/mesh/progress.h"

namespace facet::implicit {

//! A regular grid of samples: `samples` per axis, `spacing` apart, from `origin`.
struct Grid {
  Vec3d origin = Vec3d::Zero();
  double spacing = 1;
  std::array<int, 3> samples{2, 2, 2};
  std::uint64_t cells() const {
    return std::uint64_t(samples[0] - 1) * std::uint64_t(samples[1] - 1) * std::uint64_t(samples[2] - 1);
  }
  std::uint64_t num_samples() const { return std::uint64_t(samples[0]) * samples[1] * samples[2]; }
  Vec3d point(int i, int j, int k) const { return origin + spacing * Vec3d(i, j, k); }
};

//! The grid over `bounds` with `resolution` cells along its longest side (cubic cells).
Grid make_grid(const BoundingBox& bounds, int resolution);

//! The derived case table: for each configuration (bit c set when corner c is inside;
//! corner c sits at (c & 1, c >> 1 & 1, c >> 2 & 1)), triangles as triples of cube edge ids.
const std::vector<std::array<std::uint8_t, 3>>& case_triangles(int configuration);
//! The two corners of cube edge e (0–3 along x, 4–7 along y, 8–11 along z).
std::array<int, 2> edge_corners(int e);

struct ExtractStats {
  std::uint64_t samples = 0;            //!< grid samples
  std::uint64_t samples_evaluated = 0;  //!< of them, evaluated (the rest lie in skipped blocks, or a
                                        //!< sample before them on the row proved them far from the surface)
  std::uint64_t blocks = 0, blocks_skipped = 0;
};

//! Extracts the isosurface from dense samples (x fastest, then y, then z). No normals.
Mesh marching_cubes(const float* values, const Grid& grid, double iso, Progress& progress);

//! Samples `field` over `grid` (skipping empty blocks when it is a distance bound) and
//! extracts its isosurface, with normals from the field's gradient (central differences of
//! `gradient_step` where it has no analytic one) unless `normals` is false.
Mesh marching_cubes(const Node& field, const Grid& grid, double iso, double gradient_step, Progress& progress,
                    ExtractStats* stats = nullptr, bool normals = true);

}  // namespace facet::implicit
