// The `decimate` job: quadric error metric edge collapse (core/remesh/decimate.h).

#include "core/analysis/distance.h"
#include "core/mesh/mesh_ops.h"
#include "core/remesh/decimate.h"
#include "server/jobs/registry.h"

namespace facet::jobs {

namespace {

json decimate_schema() {
  const DecimateOptions d;
  return params_schema(
      "decimate",
      "Quadric error metric edge collapse (Garland–Heckbert) to a face count, a ratio or an error bound; give at least one of target_ratio, target_faces and max_error (the first reached stops it).",
      {{"target_ratio", optional_number_param(0, 1, "Fraction of the (triangulated) input faces to keep.", true)},
       {"target_faces", optional_int_param(1, 4'000'000'000LL, "Number of triangles to keep.")},
       {"max_error", optional_number_param(0, 1e30, "Largest error allowed, in model units (distance to the merged faces' planes).")},
       {"preserve_boundary", bool_param(d.preserve_boundary, "Keep boundary vertices where they are.")},
       {"placement", enum_param({"optimal", "midpoint", "endpoint"}, "optimal",
                                "Where a collapsed edge goes: the quadric's minimiser (with a search along the edge when it is singular; the output's vertices are then fitted to the input), the midpoint, or the better end.")},
       {"prevent_flips", bool_param(d.prevent_flips, "Reject collapses that turn a face by more than 60 degrees (about 80 where no other collapse is left).")},
       {"cost", enum_param({"quadric", "view"}, "quadric",
                           "Order of collapses: quadric error, or view-dependent (far from eye and dense first) so detail stays where the camera looks.")},
       {"eye", vec3_param({d.eye.x(), d.eye.y(), d.eye.z()}, "Camera position for cost view, model units.")},
       {"quadric_ellipsoids", int_param(0, 0, 100000, "Add a node with the error ellipsoids of the N vertices with the largest quadric error.")}});
}

std::vector<ParamError> check_decimate(const json& p, const JobInputs& /*in*/) {
  std::vector<ParamError> e;
  if (!p.contains("target_ratio") && !p.contains("target_faces") && !p.contains("max_error"))
    e.push_back({"/params", "give at least one of target_ratio, target_faces and max_error"});
  if (p.value("cost", "quadric") == "view" && !p.contains("eye")) e.push_back({"/params/eye", "is required with cost view"});
  return e;
}

JobResult run_decimate(const JobInputs& in, const json& params, Progress& progress) {
  DecimateOptions o;
  if (params.contains("target_ratio")) o.target_ratio = params["target_ratio"].get<double>();
  if (params.contains("target_faces")) o.target_faces = params["target_faces"].get<std::size_t>();
  if (params.contains("max_error")) o.max_error = params["max_error"].get<double>();
  o.preserve_boundary = params["preserve_boundary"];
  const std::string placement = params["placement"];
  o.placement = placement == "midpoint" ? Placement::Midpoint : placement == "endpoint" ? Placement::Endpoint : Placement::Optimal;
  o.prevent_flips = params["prevent_flips"];
  o.cost = params["cost"] == "view" ? CollapseCost::View : CollapseCost::Quadric;
  o.eye = vec3_of(params["eye"]);
  o.quadric_ellipsoids = params["quadric_ellipsoids"].get<std::size_t>();
  DecimateResult r = decimate(*in.mesh, o, progress);
  progress.update("measure", 1.0);
  const SurfaceDeviation dev = surface_deviation(*in.mesh, r.mesh, /*dense=*/false);  // vertices: an estimate
  // (The surface's box, as the deviation samples the faces' vertices: one stray vertex in no
  // face must not make the relative error look smaller.)
  const double diag = surface_bounding_box(*in.mesh).diagonal().norm();
  JobResult out;
  out.report = {{"faces_in", r.report.faces_in},
                {"faces_out", r.report.faces_out},
                {"vertices_out", r.report.vertices_out},
                {"collapses", r.report.collapses},
                {"reached_target", r.report.reached_target},
                {"max_error", r.report.max_error},
                {"mean_error", r.report.mean_error},
                {"hausdorff", dev.hausdorff},
                {"rms", dev.rms},
                {"hausdorff_relative", diag > 0 ? dev.hausdorff / diag : 0.0},
                {"bbox_diagonal", diag}};
  if (!r.ellipsoids.empty()) {
    json list = json::array();
    for (const auto& e : r.ellipsoids) list.push_back({{"center", {e.center.x(), e.center.y(), e.center.z()}}, {"error", e.error}});
    out.report["ellipsoids"] = list;
    out.overlays.emplace_back("quadric_ellipsoids", ellipsoid_mesh(r.ellipsoids));
  }
  out.mesh = std::move(r.mesh);
  return out;
}

}  // namespace

void register_decimate_job(JobRegistry& registry) {
  registry.add({"decimate", "Quadric error metric edge collapse", decimate_schema(), true, run_decimate, check_decimate});
}

}  // namespace facet::jobs
