// The `implicit` job: a scene of implicit primitives, CSG and blends, meshed by marching
// cubes (core/implicit/).

#include <algorithm>
#include <cmath>

#include "core/analysis/analyze.h"
#include "core/implicit/marching_cubes.h"
#include "server/jobs/registry.h"
#include "server/jobs/scene_json.h"

namespace facet::jobs {

namespace {

json implicit_schema() {
  return params_schema(
      "implicit",
      "Meshes an implicit scene (primitives, transforms, CSG, super-elliptic blends; inside is negative) with marching cubes: watertight where the surface stays inside the bounds, with normals from the field's gradient.",
      {{"scene", {{"type", "object"}, {"description", "The scene tree (required): nodes {\"op\": sphere|box|torus|cylinder|cone|plane|quadric|gyroid|mesh|union|intersection|difference|blend|transform, ...}."}}},
       {"bounds", bounds_param("The box to mesh; default: the scene's own box padded by 5%.")},
       {"resolution", int_param(128, 2, 8192, "Grid cells along the longest side of the bounds (cubic cells).")},
       {"isovalue", number_param(0, -1e30, 1e30, "The level meshed: the surface f = isovalue.")},
       {"gradient_step", number_param(0, 0, 1e30, "Step of the central differences for gradients and curvature, model units; 0: a tenth of the grid spacing.")},
       {"color_by", enum_param({"none", "curvature"}, "none", "Paint COLOR_0 by mean curvature (red convex, blue concave).")}});
}

// The grid of a job: its bounds (given or the scene's) and resolution.
implicit::Grid job_grid(const implicit::Node& scene, const json& p) {
  BoundingBox box;
  if (p.contains("bounds")) {
    box = bounds_of(p);
  } else {
    box = scene_bounds(scene, "/params/bounds");
  }
  return implicit::make_grid(box, p.value("resolution", 128));
}

std::vector<ParamError> check_implicit(const json& p, const JobInputs& in) {
  if (!p.contains("scene")) return {{"/params/scene", "is required"}};
  try {
    job_grid(*parse_scene(p["scene"], "/params/scene", in.scene_meshes), p);
  } catch (const ParamErrors& e) {
    return e.errors;
  }
  return {};
}

JobSize implicit_size(const json&, const json& p, const JobInputs& in) {
  const implicit::Grid g = job_grid(*parse_scene(p["scene"], "/params/scene", in.scene_meshes), p);
  return {0, g.cells()};
}

JobResult run_implicit(const JobInputs& in, const json& params, Progress& progress) {
  const implicit::NodePtr scene = parse_scene(params["scene"], "/params/scene", in.scene_meshes);
  const implicit::Grid grid = job_grid(*scene, params);
  double h = params["gradient_step"];
  if (h <= 0) h = 0.1 * grid.spacing;
  implicit::ExtractStats st;
  JobResult out;
  Mesh mesh = implicit::marching_cubes(*scene, grid, params["isovalue"].get<double>(), h, progress, &st);
  if (mesh.num_faces() == 0)
    throw Unprocessable("the surface does not cross the bounds at this resolution (nothing to mesh): check the scene, bounds and isovalue");
  progress.update("check", 1.0);
  out.report = surface_report(mesh);
  out.report.update({{"grid", grid_json(grid)},
                     {"distance_bound", scene->is_distance_bound()},
                     {"samples", st.samples},
                     {"samples_evaluated", st.samples_evaluated},
                     {"blocks_skipped", st.blocks_skipped},
                     {"blocks", st.blocks}});
  if (params["color_by"] == "curvature") {
    progress.update("curvature", 1.0);
    std::vector<double> k(mesh.num_vertices());
#pragma omp parallel for schedule(static)
    for (std::size_t v = 0; v < k.size(); ++v) k[v] = implicit::mean_curvature(*scene, mesh.positions[v].cast<double>(), h);
    const double range = std::max(symmetric_range(k, 98), 1e-12);
    mesh.colors.values.resize(k.size());
    double lo = 1e300, hi = -1e300, sum = 0;
    for (std::size_t v = 0; v < k.size(); ++v) {
      mesh.colors.values[v] = diverging_color(std::clamp(k[v] / range, -1.0, 1.0));
      lo = std::min(lo, k[v]);
      hi = std::max(hi, k[v]);
      sum += k[v];
    }
    out.report["curvature"] = {{"min", lo}, {"max", hi}, {"mean", sum / double(k.size())}, {"color_range", range}};
  }
  out.mesh = std::move(mesh);
  return out;
}

}  // namespace

void register_implicit_job(JobRegistry& registry) {
  JobType t{"implicit", "Implicit scenes (CSG, blends) meshed by marching cubes", implicit_schema(), false, run_implicit, check_implicit};
  t.size = implicit_size;
  registry.add(std::move(t));
}

}  // namespace facet::jobs
