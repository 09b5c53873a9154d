#pragma once
// Fitting a simplified mesh's vertices to the points it came from: one step of the vertex
// fitting in Hoppe et al. 1993, "Mesh Optimization" (E_dist). Internal to decimation.

#include <array>
#include <cstddef>
#include <span>

#include "core/mesh/progress.h"
#include "core/mesh/types.h"

namespace facet::detail {

//! Points counted per vertex at most.
inline constexpr std::size_t kFitPoints = 16;

//! One step of fitting the vertices of `faces` (a manifold triangle mesh over `positions`) to
//! `points`: vertex[r] is the r-th of the faces' vertices and id[vertex[r]] = r; point i went
//! into vertex[owner[i]] (kInvalidIndex: into none). Each point is taken to the face of its
//! vertex's fan onto which it projects, where that is the fan's nearest face to it (otherwise it
//! is left out), at its distance along the face's normal; each vertex moves by `step` of the mean
//! of those distances, weighted by its barycentric share of them. Of a vertex's points every
//! `stride`-th counts, and at most kFitPoints, evenly. A step that would turn a face by more than
//! 60° (with `prevent_flips`) or degenerate it is not taken by that face's vertices; `locked`
//! vertices stay. Throws Cancelled once `progress` is cancelled.
void fit_to_points(std::span<Vec3d> positions, std::span<const std::array<Index, 3>> faces, std::span<const Index> vertex,
                   std::span<const Index> id, std::span<const char> locked, std::span<const Vec3f> points,
                   std::span<const Index> owner, std::size_t stride, double step, bool prevent_flips, const Progress& progress);

}  // namespace facet::detail
