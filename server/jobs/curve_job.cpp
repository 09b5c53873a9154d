// The `curve` job: Bézier, Hermite and B-spline curves as polylines or tubes (core/curves/curves.h).

#include <cmath>

#include "core/curves/curves.h"
#include "server/jobs/registry.h"

namespace facet::jobs {

namespace {

json curve_schema() {
  const curves::CurveOptions d;
  return params_schema(
      "curve",
      "A Bézier curve of any degree, a cubic Hermite spline or a uniform cubic B-spline, evaluated from its basis functions or refined by subdivision (de Casteljau, knot insertion); a LINE_STRIP polyline, or a capped tube mesh when tube_radius > 0.",
      {{"kind", enum_param({"bezier", "hermite", "bspline"}, "bezier",
                           "bezier: degree = points − 1; hermite: a cubic segment between consecutive points with the given tangents; bspline: uniform cubic, needs 4 or more points.")},
       {"points", points_param(2, "Control points [[x, y, z], ...] (required).")},
       {"tangents", points_param(2, "Hermite: one tangent per point.")},
       {"method", enum_param({"evaluate", "subdivide"}, "evaluate",
                             "evaluate: `samples` points from the basis functions; subdivide: the control polygon refined `levels` times.")},
       {"samples", int_param(d.samples, 2, 10'000'000, "Points along the whole curve (method evaluate).")},
       {"levels", int_param(d.levels, 0, 16, "Refinement steps (method subdivide).")},
       {"tube_radius", number_param(d.tube_radius, 0, 1e30, "When > 0, a tube of this radius around the curve instead of a polyline.")},
       {"tube_segments", int_param(d.tube_segments, 3, 256, "Vertices around the tube.")}});
}

std::vector<ParamError> check_curve(const json& p, const JobInputs& /*in*/) {
  std::vector<ParamError> e;
  if (!p.contains("points")) e.push_back({"/params/points", "is required"});
  const std::string kind = p.value("kind", "bezier");
  if (kind == "hermite") {
    if (!p.contains("tangents")) e.push_back({"/params/tangents", "is required by kind hermite"});
    else if (p.contains("points") && p["tangents"].size() != p["points"].size())
      e.push_back({"/params/tangents", "needs one tangent per point (" + std::to_string(p["points"].size()) + ")"});
  }
  if (kind == "bspline" && p.contains("points") && p["points"].size() < 4)
    e.push_back({"/params/points", "a cubic B-spline needs at least 4 points"});
  if (kind == "bezier" && p.contains("points") && p["points"].size() > 256)
    e.push_back({"/params/points", "a Bezier curve takes at most 256 points (degree 255)"});
  return e;
}

JobResult run_curve(const JobInputs& /*in*/, const json& params, Progress& progress) {
  curves::CurveOptions o;
  const std::string kind = params["kind"];
  o.kind = kind == "hermite" ? curves::Kind::Hermite : kind == "bspline" ? curves::Kind::BSpline : curves::Kind::Bezier;
  for (const json& p : params["points"]) o.points.push_back(vec3_of(p));
  if (params.contains("tangents"))
    for (const json& t : params["tangents"]) o.tangents.push_back(vec3_of(t));
  o.method = params["method"] == "subdivide" ? curves::Method::Subdivide : curves::Method::Evaluate;
  o.samples = params["samples"];
  o.levels = params["levels"];
  o.tube_radius = params["tube_radius"];
  o.tube_segments = params["tube_segments"];
  progress.update("curve", 0.0);
  curves::CurveReport r;
  JobResult out;
  out.mesh = curves::make_curve(o, &r);
  progress.update("curve", 1.0);
  out.report = {{"kind", kind},
                {"method", params["method"]},
                {"points_in", o.points.size()},
                {"points_out", r.points_out},
                {"length", r.length},
                {"basis_sum_max_error", r.basis_sum_max_error},
                {"tube", o.tube_radius > 0}};
  if (o.kind == curves::Kind::Bezier && o.method == curves::Method::Evaluate)
    out.report["casteljau_max_difference"] = r.casteljau_max_difference;
  if (o.method == curves::Method::Subdivide) out.report["limit_max_distance"] = r.limit_max_distance;
  return out;
}

JobSize curve_size(const json&, const json& p, const JobInputs& /*in*/) {
  const double n = p.contains("points") ? double(p["points"].size()) : 0;
  const double points = p["method"] == "subdivide" ? n * std::ldexp(1.0, p["levels"].get<int>()) : p["samples"].get<double>();
  const double faces = p["tube_radius"].get<double>() > 0 ? points * p["tube_segments"].get<double>() : 0;
  return {static_cast<std::uint64_t>(std::min(faces, 1e18)), 0};
}

}  // namespace

void register_curve_job(JobRegistry& registry) {
  JobType t{"curve", "Bézier, Hermite and B-spline curves", curve_schema(), false, run_curve, check_curve};
  t.size = curve_size;
  registry.add(std::move(t));
}

}  // namespace facet::jobs
