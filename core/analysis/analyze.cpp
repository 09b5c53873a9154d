#include "core/analysis/analyze.h"

#include <algorithm>
#include <cmath>

#include "core/analysis/measures.h"
#include "core/analysis/topology.h"
#include "core/mesh/halfedge_mesh.h"

namespace facet {

namespace {
Stats stats_of(const std::vector<double>& values) {
  Stats s;
  double sum = 0;
  s.min = std::numeric_limits<double>::infinity();
  s.max = -s.min;
  for (double x : values) {
    if (!std::isfinite(x)) continue;
    s.min = std::min(s.min, x);
    s.max = std::max(s.max, x);
    sum += x;
    ++s.count;
  }
  if (s.count == 0) return Stats{};
  s.mean = sum / static_cast<double>(s.count);
  return s;
}
}  // namespace

double symmetric_range(const std::vector<double>& values, int percent) {
  std::vector<double> mags;
  mags.reserve(values.size());
  for (double x : values)
    if (std::isfinite(x)) mags.push_back(std::abs(x));
  if (mags.empty()) return 0;
  auto nth = mags.begin() + static_cast<std::ptrdiff_t>((mags.size() - 1) * percent / 100);
  std::nth_element(mags.begin(), nth, mags.end());
  return *nth;
}

Vec4f diverging_color(double t) {
  t = std::clamp(t, -1.0, 1.0);
  // Blue (0.23, 0.30, 0.75) - white - red (0.70, 0.02, 0.15), after Moreland's cool-warm map.
  const Eigen::Vector3d cold(0.23, 0.30, 0.75), mid(0.87, 0.87, 0.87), warm(0.70, 0.02, 0.15);
  const Eigen::Vector3d c = t < 0 ? Eigen::Vector3d(mid + (cold - mid) * (-t))
                                  : Eigen::Vector3d(mid + (warm - mid) * t);
  return {static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z()), 1.0f};
}

AnalysisResult analyze(const Mesh& mesh, const AnalyzeOptions& options, Progress& progress) {
  progress.update("build", 0.0);
  RepairReport repair;
  const HalfedgeMesh hm = HalfedgeMesh::build(mesh, &repair);
  progress.update("measure", 0.3);

  AnalysisResult result;
  AnalysisReport& r = result.report;
  r.input_vertices = mesh.num_vertices();
  r.input_faces = mesh.num_faces();
  r.vertices = hm.num_vertices();
  r.edges = hm.num_edges();
  r.faces = hm.num_faces();
  r.area = surface_area(hm);
  r.volume = signed_volume(hm);
  for (const Vec3f& p : hm.positions()) r.bbox.add(p.cast<double>());

  const TopologyReport topo = topology(hm);
  const InputConnectivity input = input_connectivity(hm);
  r.shells = input.shells;
  r.boundary_edges = input.boundary_edges;
  r.boundary_loops = input.boundary_loops;
  r.euler = topo.euler;
  r.non_manifold_edges = repair.non_manifold_edges;
  r.non_manifold_vertices = repair.non_manifold_vertices;
  r.inconsistent_edges = repair.inconsistent_edges;
  r.unreferenced_vertices = repair.unreferenced_vertices;
  r.manifold = repair.manifold_input();
  r.closed = r.manifold && topo.closed;
  if (r.manifold) r.genus = topo.genus;
  r.degenerate_faces = repair.degenerate_faces;
  const auto fn = face_normals(hm);
  for (const Vec3f& n : fn)
    if (n.isZero()) ++r.degenerate_faces;
  progress.update("curvature", 0.6);

  const Curvature k = curvature(hm, options.curvature);
  r.gaussian = stats_of(k.gaussian);
  r.mean = stats_of(k.mean);
  r.total_gaussian = k.total_angle_defect;

  result.mesh = mesh;
  if (options.color_by != ColorBy::None) {
    const auto& values = options.color_by == ColorBy::Gaussian ? k.gaussian : k.mean;
    const double range = symmetric_range(values, 95);
    Attribute<Vec4f> colors;
    colors.values.assign(mesh.num_vertices(), diverging_color(0));
    for (Index v = 0; v < hm.num_vertices(); ++v) {
      const double x = values[v];
      colors.values[hm.vertex_origin(v)] =
          diverging_color(std::isfinite(x) && range > 0 ? x / range : 0.0);
    }
    result.mesh.colors = std::move(colors);
  }
  progress.update("done", 1.0);
  return result;
}

}  // namespace facet
