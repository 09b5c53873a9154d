// The `subdivide` job: Loop, Catmull–Clark and view-adaptive subdivision (core/remesh/subdivide.h).

#include <cmath>

#include "core/remesh/subdivide.h"
#include "server/jobs/registry.h"

namespace facet::jobs {

namespace {

json subdivide_schema() {
  const AdaptiveOptions a;
  const Camera& c = a.camera;
  return params_schema(
      "subdivide",
      "Uniform Loop (triangles) or Catmull–Clark (any polygons) subdivision with OpenSubdiv's rules and vertex order, or view-adaptive subdivision that refines only what the camera sees in detail (crack-free).",
      {{"scheme", enum_param({"loop", "catmull_clark", "adaptive"}, "catmull_clark",
                             "loop: triangle meshes; catmull_clark: any polygons, all quads after one level; adaptive: Loop rules where the camera's frustum, back-face and screen-area tests ask for it.")},
       {"levels", int_param(1, 1, 8, "Subdivision levels (each multiplies the faces by about 4).")},
       {"camera", object_param("The camera for scheme adaptive (OpenGL lookAt and perspective).",
                               {{"eye", vec3_param({c.eye.x(), c.eye.y(), c.eye.z()}, "Camera position, model units.")},
                                {"target", vec3_param({c.target.x(), c.target.y(), c.target.z()}, "The point looked at.")},
                                {"up", vec3_param({c.up.x(), c.up.y(), c.up.z()}, "Up direction.")},
                                {"fov_deg", number_param(c.fov_deg, 0.01, 179.99, "Vertical field of view, degrees.")},
                                {"aspect", number_param(c.aspect, 1e-6, 1e6, "Width over height of the view.")},
                                {"near", number_param(c.near, 1e-12, 1e30, "Near clip distance.")},
                                {"far", number_param(c.far, 1e-12, 1e30, "Far clip distance.")}})},
       {"viewport", {{"type", "array"}, {"items", {{"type", "integer"}, {"minimum", 1}, {"maximum", 65536}}}, {"minItems", 2},
                     {"maxItems", 2}, {"default", {a.width, a.height}}, {"description", "Viewport [width, height] in pixels."}}},
       {"max_pixel_area", number_param(a.max_pixel_area, 0, 1e12, "Adaptive: faces covering at most this many pixels are not refined.")}});
}

std::vector<ParamError> check_subdivide(const json& p, const JobInputs& /*in*/) {
  std::vector<ParamError> e;
  if (p.contains("camera")) {
    const json& c = p["camera"];
    if (c.contains("near") && c.contains("far") && c["far"].get<double>() <= c["near"].get<double>())
      e.push_back({"/params/camera/far", "must be greater than near"});
  }
  return e;
}

JobSize subdivide_size(const json& stats, const json& p, const JobInputs& /*in*/) {
  const double faces = stats.value("faces", 0.0), triangles = stats.value("triangles", 0.0);
  const double corners = triangles + 2 * faces;  // Σ (n − 2) + 2 per face
  const int levels = p["levels"];
  const std::string scheme = p["scheme"];
  const double out = scheme == "catmull_clark" ? corners * std::pow(4.0, levels - 1)
                     : scheme == "loop"        ? faces * std::pow(4.0, levels)
                                               : triangles * std::pow(4.0, levels);  // adaptive: at most
  return {static_cast<std::uint64_t>(std::min(out, 1e18)), 0};
}

JobResult run_subdivide(const JobInputs& in, const json& params, Progress& progress) {
  const std::string scheme = params["scheme"];
  JobResult out;
  if (scheme == "adaptive") {
    AdaptiveOptions o;
    const json& c = params["camera"];
    o.camera.eye = vec3_of(c["eye"]);
    o.camera.target = vec3_of(c["target"]);
    o.camera.up = vec3_of(c["up"]);
    o.camera.fov_deg = c["fov_deg"];
    o.camera.aspect = c["aspect"];
    o.camera.near = c["near"];
    o.camera.far = c["far"];
    o.width = params["viewport"][0];
    o.height = params["viewport"][1];
    o.max_pixel_area = params["max_pixel_area"];
    o.levels = params["levels"];
    AdaptiveReport r;
    out.mesh = adaptive_subdivide(*in.mesh, o, progress, &r);
    out.report = {{"scheme", scheme},
                  {"faces_per_level", r.faces_per_level},
                  {"faces_culled", {{"frustum", r.culled_frustum}, {"backface", r.culled_backface}, {"screen_area", r.culled_area}}},
                  {"faces_refined", r.refined},
                  {"faces_bisected", r.bisected},
                  {"vertices_out", out.mesh->num_vertices()}};
    return out;
  }
  SubdivideOptions o;
  o.scheme = scheme == "loop" ? SubdivisionScheme::Loop : SubdivisionScheme::CatmullClark;
  o.levels = params["levels"];
  SubdivideReport r;
  out.mesh = subdivide(*in.mesh, o, progress, &r);
  out.report = {{"scheme", scheme},
                {"faces_per_level", r.faces_per_level},
                {"faces_culled", {{"frustum", 0}, {"backface", 0}, {"screen_area", 0}}},
                {"vertices_out", r.vertices_out}};
  return out;
}

}  // namespace

void register_subdivide_job(JobRegistry& registry) {
  JobType t{"subdivide", "Loop, Catmull–Clark or view-adaptive subdivision", subdivide_schema(), true, run_subdivide, check_subdivide};
  t.size = subdivide_size;
  registry.add(std::move(t));
}

}  // namespace facet::jobs
