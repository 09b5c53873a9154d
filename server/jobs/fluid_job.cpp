// The `fluid` job: water with a free surface in a box (core/fluid/), one mesh per frame in
// a GLB whose animation shows them in turn.

#include <chrono>
#include <cmath>

#include "core/fluid/fluid.h"
#include "server/jobs/registry.h"
#include "server/jobs/scene_json.h"

namespace facet::jobs {

namespace {

[[noreturn]] void bad(const std::string& pointer, const std::string& message) {
  throw ParamErrors(std::vector<ParamError>{{pointer, message}});
}

json fluid_schema() {
  const json point = {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 3}, {"maxItems", 3}};
  json min = point, max = point;
  min["default"] = {0, 0, 0};
  min["description"] = "The domain's min corner.";
  max["default"] = {1, 1, 1};
  max["description"] = "The domain's max corner.";
  return params_schema(
      "fluid",
      "Water with a free surface in a closed box: stable fluids on a staggered grid (semi-Lagrangian advection, gravity, pressure projection by multigrid-preconditioned conjugate gradients, p = 0 at the surface), the surface a level set moved with the flow; one mesh per frame and an animation that plays them.",
      {{"domain", object_param("The box the water lives in; its walls are solid.",
                               {{"min", min},
                                {"max", max},
                                {"resolution", int_param(64, 8, 1024, "Cells along the domain's longest side (cubic cells).")}})},
       {"fluid", {{"type", "object"}, {"description", "The water at the start: a scene (inside negative), as in the implicit job (required)."}}},
       {"solids", {{"type", "object"}, {"description", "Obstacles: a scene (optional); the water flows around them."}}},
       {"gravity", vec3_param({0, -9.81, 0}, "Acceleration, model units per s².")},
       {"frames", int_param(100, 1, 10000, "Frames in the result (frame 0 is the start).")},
       {"fps", number_param(30, 1, 1000, "Frames per second of simulated time.")},
       {"cfl", number_param(2, 0.1, 5, "The largest step, in cells the fastest water moves per step.")},
       {"volume_correction", bool_param(true, "Steer the projection's divergence to give back the volume advection loses.")},
       {"pressure", object_param("The pressure solve.",
                                 {{"tolerance", number_param(1e-4, 1e-12, 0.1, "Stop when the largest residual (the divergence left) is this fraction of the first.")},
                                  {"max_iterations", int_param(1000, 1, 100000, "Conjugate-gradient iterations at most per step.")},
                                  {"preconditioner", enum_param({"multigrid", "mic0"}, "multigrid", "A multigrid V-cycle (iterations stay about constant as the grid is refined) or modified incomplete Cholesky.")}})}});
}

struct Setup {
  fluid::Settings settings;
  implicit::NodePtr water, solids;
  int frames = 0;
};

Setup setup(const json& p, const SceneMeshes* meshes) {
  Setup s;
  if (!p.contains("fluid")) bad("/params/fluid", "is required: a scene of the water at the start");
  s.water = parse_scene(p["fluid"], "/params/fluid", meshes);
  if (p.contains("solids")) s.solids = parse_scene(p["solids"], "/params/solids", meshes);
  const json& d = p["domain"];
  for (const char* key : {"min", "max"})
    for (const json& x : d[key])
      if (!std::isfinite(x.get<double>())) bad(std::string("/params/domain/") + key, "must be finite numbers");
  s.settings.domain = {vec3_of(d["min"]), vec3_of(d["max"])};
  for (int a = 0; a < 3; ++a)
    if (!(s.settings.domain.max[a] > s.settings.domain.min[a])) bad("/params/domain/max", "must be above min on every axis");
  s.settings.resolution = d["resolution"].get<int>();
  const auto cells = fluid::grid_cells(s.settings.domain, s.settings.resolution);
  for (int a = 0; a < 3; ++a)
    if (cells[a] < 3)
      bad("/params/domain/resolution", "gives " + std::to_string(cells[a]) + " cells along axis " + "xyz"[a] +
                                           "; every axis needs 3 or more (raise resolution or make the box less flat)");
  s.settings.gravity = vec3_of(p["gravity"]);
  if (!s.settings.gravity.allFinite()) bad("/params/gravity", "must be finite numbers");
  s.settings.fps = p["fps"].get<double>();
  s.settings.cfl = p["cfl"].get<double>();
  s.settings.volume_correction = p["volume_correction"].get<bool>();
  s.settings.tolerance = p["pressure"]["tolerance"].get<double>();
  s.settings.max_iterations = p["pressure"]["max_iterations"].get<int>();
  s.settings.preconditioner = p["pressure"]["preconditioner"] == "mic0" ? fluid::Preconditioner::Mic0 : fluid::Preconditioner::Multigrid;
  s.frames = p["frames"].get<int>();
  return s;
}

std::vector<ParamError> check_fluid(const json& p, const JobInputs& in) {
  // Checks see the params as given; the defaults fill what they leave out.
  static const json schema = fluid_schema();
  try {
    setup(apply_defaults(schema, p), in.scene_meshes);
  } catch (const ParamErrors& e) {
    return e.errors;
  }
  return {};
}

JobSize fluid_size(const json&, const json& p, const JobInputs& in) {
  const Setup s = setup(p, in.scene_meshes);
  const auto n = fluid::grid_cells(s.settings.domain, s.settings.resolution);
  return {0, std::uint64_t(n[0]) * n[1] * n[2]};
}

json frame_json(const fluid::FrameReport& r, const Mesh& surface) {
  return {{"frame", r.frame},
          {"time", r.time},
          {"volume", r.volume},
          {"volume_change", r.volume_change},
          {"max_divergence", r.max_divergence},
          {"substeps", r.substeps},
          {"iterations", r.iterations},
          {"max_step_iterations", r.max_step_iterations},
          {"converged", r.converged},
          {"fluid_cells", r.fluid_cells},
          {"max_speed", r.max_speed},
          {"triangles", surface.num_faces()},
          {"seconds", r.seconds},
          {"advect_seconds", r.advect_seconds},
          {"project_seconds", r.project_seconds},
          {"surface_seconds", r.surface_seconds}};
}

JobResult run_fluid(const JobInputs& in, const json& params, Progress& progress) {
  const Setup s = setup(params, in.scene_meshes);
  const auto t0 = std::chrono::steady_clock::now();
  SubProgress start(progress, 0, std::size_t(s.frames));
  fluid::Simulation sim(s.settings, *s.water, s.solids.get(), start);
  JobResult out;
  out.fps = s.settings.fps;
  json frames = json::array();
  double largest_change = 0, advect = 0, project = 0, surface = 0;
  long long iterations = 0, substeps = 0;
  bool converged = true;
  for (int k = 0; k < s.frames; ++k) {
    SubProgress share(progress, std::size_t(k), std::size_t(s.frames));
    fluid::FrameReport r;
    if (k == 0) {
      r.volume = sim.volume();
    } else {
      r = sim.advance_frame(share);
      if (!sim.finite())
        throw std::runtime_error("the simulation became unstable at frame " + std::to_string(k) + " (non-finite values): lower cfl");
    }
    r.frame = k;
    const auto ts = std::chrono::steady_clock::now();
    Mesh m = sim.surface(share);
    r.surface_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
    frames.push_back(frame_json(r, m));
    largest_change = std::max(largest_change, std::abs(r.volume_change));
    advect += r.advect_seconds;
    project += r.project_seconds;
    surface += r.surface_seconds;
    iterations += r.iterations;
    substeps += r.substeps;
    converged = converged && r.converged;
    out.frames.push_back(std::move(m));
  }
  progress.update("encode", 1.0);
  const auto cells = sim.cells();
  out.report = {{"cells", cells},
                {"spacing", sim.spacing()},
                {"frames", s.frames},
                {"fps", s.settings.fps},
                {"duration", s.frames / s.settings.fps},
                {"initial_volume", sim.initial_volume()},
                {"final_volume_change", (sim.volume() - sim.initial_volume()) / sim.initial_volume()},
                {"largest_volume_change", largest_change},
                {"volume_correction", s.settings.volume_correction},
                {"substeps", substeps},
                {"iterations", iterations},
                {"converged", converged},
                {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()},
                {"advect_seconds", advect},
                {"project_seconds", project},
                {"surface_seconds", surface},
                {"per_frame", frames}};
  out.report.update(surface_report(out.frames.back()));
  out.mesh = out.frames.back();
  return out;
}

}  // namespace

void register_fluid_job(JobRegistry& registry) {
  JobType t{"fluid", "Water with a free surface: stable fluids, one mesh per frame, animated", fluid_schema(), false, run_fluid,
            check_fluid};
  t.size = fluid_size;
  registry.add(std::move(t));
}

}  // namespace facet::jobs
