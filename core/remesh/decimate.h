#pragma once
// Mesh decimation by quadric error metric edge collapse.
//
// Garland and Heckbert 1997, "Surface Simplification Using Quadric Error Metrics": each
// face contributes the quadric of its plane p = [n, −n·v] to its vertices; an edge costs the
// quadric error of the point it collapses to, which is the minimiser of the summed quadric
// (the 3×3 system) when that is well conditioned, else the cheapest of five points sampled
// along the edge (its midpoint where the quadric is flat along it). Boundary edges get
// constraint quadrics (the plane through the edge, perpendicular to its face) so outlines
// stay in place.
//
// The cheapest collapses go first, in passes: within a pass, in cost order and no two next
// to each other (but those that cost nothing); the edges of each kept vertex are costed
// again after its collapse and join the order between passes. This is the order of one
// collapse at a time, up to collapses that a pass leaves for the next.
//
// With the optimal placement the output's vertices are then fitted to the input, one step of
// Hoppe et al. 1993 ("Mesh Optimization"): each moves toward the input vertices that project
// into its faces, by 0.4 of their mean distance along the faces' normals weighted by its
// barycentric share (a vertex at its quadric's minimum stands at the planes' crossing, and on
// a curved part the faces between such vertices cut through the surface). Over the bench's
// scans this takes 6-10% off the RMS distance to the input.
//
// Collapses keep the mesh manifold (the link condition), never flip a face (the new normal
// must stay within 60° of the old one when prevent_flips, about 80° once nothing else can
// collapse short of the target), and never create a degenerate or duplicate face. Texture
// coordinates and colours follow: per-vertex values are interpolated along the edge; where
// they are per corner, a vertex on a seam (whose corners disagree) stays where it is, so
// seams behave as boundaries and textures do not tear. Normals are dropped (writers
// recompute them).
//
// Errors are distances in model units: the square root of a vertex's quadric error, which
// is the root of the summed squared distances to the planes of the faces merged into it,
// so it bounds the distance to each of those planes.

#include <optional>

#include "core/mesh/mesh.h"
#include "core/mesh/progress.h"

namespace facet {

enum class Placement { Optimal, Midpoint, Endpoint };
//! Which collapses go first: the cheapest by quadric error, or by the view-dependent
//! heuristic of the seed labs: priority = −(distance to the eye) / (largest such distance)
//! + (mean edge length at the vertex) / (largest such length), so vertices far from the
//! camera and in dense regions go first and detail stays where the camera looks.
enum class CollapseCost { Quadric, View };

struct DecimateOptions {
  std::optional<double> target_ratio;      //!< faces to keep, as a fraction of the input (0, 1]
  std::optional<std::size_t> target_faces; //!< faces to keep (triangles)
  std::optional<double> max_error;         //!< stop before an error above this, model units
  bool preserve_boundary = false;          //!< boundary vertices never move (locked)
  Placement placement = Placement::Optimal;
  bool prevent_flips = true;               //!< reject collapses that turn a face by more than 60° (80° when stuck)
  CollapseCost cost = CollapseCost::Quadric;
  Vec3d eye = Vec3d::Zero();               //!< camera position for CollapseCost::View, model units
  std::size_t quadric_ellipsoids = 0;      //!< return the N vertices with the largest error and their ellipsoids
  double boundary_weight = 10;             //!< weight of the boundary constraint planes
};

struct DecimateReport {
  std::size_t faces_in = 0;   //!< triangles after triangulating the input
  std::size_t faces_out = 0;
  std::size_t vertices_out = 0;
  std::size_t collapses = 0;
  double max_error = 0;   //!< largest collapse error, model units
  double mean_error = 0;  //!< mean collapse error, model units
  bool reached_target = false;
};

//! The error quadric of an output vertex as an ellipsoid {x : (x − c)ᵀ A (x − c) = s²}: the
//! Cholesky factor A = L Lᵀ (regularised where A is singular) gives the axes.
struct ErrorEllipsoid {
  Vec3d center;
  Eigen::Matrix3d axes;  //!< columns: the semi-axes, model units
  double error = 0;      //!< quadric error at the vertex, model units
};

struct DecimateResult {
  Mesh mesh;
  DecimateReport report;
  std::vector<ErrorEllipsoid> ellipsoids;  //!< largest error first, quadric_ellipsoids of them
};

//! Triangle mesh of ellipsoids (each a UV sphere of `segments` around, mapped by its axes),
//! for showing them beside the decimated mesh.
Mesh ellipsoid_mesh(const std::vector<ErrorEllipsoid>& ellipsoids, int segments = 12);

//! Decimates `mesh` (polygons are triangulated first) until the first of target_faces,
//! target_ratio or max_error stops it. Throws InvalidInput when none is given.
DecimateResult decimate(const Mesh& mesh, const DecimateOptions& options, Progress& progress);

}  // namespace facet
