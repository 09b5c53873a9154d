#pragma once
// analyze(): the measures, topology, repair counts and curvature of a mesh in one report,
// as pmp's analyze() and trimesh's properties give them.

#include <optional>
#include <vector>

#include "core/analysis/curvature.h"
#include "core/mesh/mesh.h"
#include "core/mesh/progress.h"

namespace facet {

enum class ColorBy { None, Gaussian, Mean };

struct AnalyzeOptions {
  VertexArea curvature = VertexArea::Voronoi;  //!< vertex area for the curvature values
  ColorBy color_by = ColorBy::None;            //!< paint COLOR_0 by this curvature
};

struct Stats {
  double min = 0, max = 0, mean = 0;
  std::size_t count = 0;  //!< interior vertices the statistics are over
};

struct AnalysisReport {
  std::size_t vertices = 0, edges = 0, faces = 0;  //!< of the repaired half-edge mesh
  std::size_t input_vertices = 0, input_faces = 0;
  double area = 0;    //!< squared model units
  double volume = 0;  //!< signed, cubed model units; meaningful when closed
  BoundingBox bbox;
  //! Shells, boundary edges and loops of the input's connectivity (input_connectivity()).
  std::size_t shells = 0, boundary_edges = 0, boundary_loops = 0;
  long long euler = 0;                 //!< V − E + F of the repaired mesh
  std::optional<long long> genus;      //!< for manifold input only
  bool manifold = false;  //!< the input needed no repair of edges or vertices
  bool closed = false;    //!< manifold and without boundary
  std::size_t non_manifold_edges = 0, non_manifold_vertices = 0, inconsistent_edges = 0;
  std::size_t degenerate_faces = 0;  //!< faces with a repeated vertex (dropped) or zero area
  std::size_t unreferenced_vertices = 0;
  Stats gaussian, mean;                //!< pointwise curvature over interior vertices
  double total_gaussian = 0;           //!< Σ angle defect, radians (= 2πχ)
};

struct AnalysisResult {
  Mesh mesh;  //!< the input, with COLOR_0 when color_by asks for it
  AnalysisReport report;
};

AnalysisResult analyze(const Mesh& mesh, const AnalyzeOptions& options, Progress& progress);

//! Diverging colour map (blue, white, red) for t in [-1, 1]; linear RGBA.
Vec4f diverging_color(double t);

//! The `percent`-th percentile of |x| over the finite values: a symmetric range for
//! diverging_color that a few spikes do not wash out. 0 when there are none.
double symmetric_range(const std::vector<double>& values, int percent);

}  // namespace facet
