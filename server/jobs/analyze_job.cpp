// The `analyze` job: measures, topology and curvature (core/analysis/analyze.h).

#include "core/analysis/analyze.h"
#include "server/jobs/registry.h"

namespace facet::jobs {

namespace {

const char* to_string(VertexArea a) { return a == VertexArea::Voronoi ? "voronoi" : "barycentric"; }
const char* to_string(ColorBy c) {
  return c == ColorBy::None ? "none" : c == ColorBy::Gaussian ? "gaussian" : "mean";
}

json analyze_schema() {
  const AnalyzeOptions d;
  return params_schema(
      "analyze", "Counts, area, volume, topology (shells, boundary loops, genus) and curvature of a mesh.",
      {{"curvature", enum_param({"voronoi", "barycentric"}, to_string(d.curvature),
                                "Vertex area for the pointwise curvatures: mixed Voronoi (Meyer et al. 2003) or a third of each triangle.")},
       {"color_by", enum_param({"none", "gaussian", "mean"}, to_string(d.color_by),
                               "Paint COLOR_0 on the result mesh by this curvature (diverging map, symmetric range).")}});
}

json stats_json(const Stats& s) { return {{"min", s.min}, {"max", s.max}, {"mean", s.mean}, {"vertices", s.count}}; }

json report_json(const AnalysisReport& r, const AnalyzeOptions& o) {
  json j = {{"vertices", r.vertices},
            {"edges", r.edges},
            {"faces", r.faces},
            {"area", r.area},
            {"volume", r.volume},
            {"shells", r.shells},
            {"boundary_edges", r.boundary_edges},
            {"boundary_loops", r.boundary_loops},
            {"genus", r.genus ? json(*r.genus) : json(nullptr)},
            {"euler", r.euler},
            {"manifold", r.manifold},
            {"closed", r.closed},
            {"non_manifold_edges", r.non_manifold_edges},
            {"non_manifold_vertices", r.non_manifold_vertices},
            {"inconsistent_edges", r.inconsistent_edges},
            {"degenerate_faces", r.degenerate_faces},
            {"unreferenced_vertices", r.unreferenced_vertices},
            {"input", {{"vertices", r.input_vertices}, {"faces", r.input_faces}}},
            {"curvature",
             {{"area", to_string(o.curvature)},
              {"gaussian", stats_json(r.gaussian)},
              {"mean", stats_json(r.mean)},
              {"total_gaussian", r.total_gaussian}}}};
  if (!r.bbox.empty())
    j["bbox"] = {{"min", {r.bbox.min.x(), r.bbox.min.y(), r.bbox.min.z()}}, {"max", {r.bbox.max.x(), r.bbox.max.y(), r.bbox.max.z()}}};
  return j;
}

JobResult run_analyze(const JobInputs& in, const json& params, Progress& progress) {
  AnalyzeOptions o;
  o.curvature = params["curvature"] == "barycentric" ? VertexArea::Barycentric : VertexArea::Voronoi;
  const std::string c = params["color_by"];
  o.color_by = c == "gaussian" ? ColorBy::Gaussian : c == "mean" ? ColorBy::Mean : ColorBy::None;
  AnalysisResult r = analyze(*in.mesh, o, progress);
  JobResult out;
  out.report = report_json(r.report, o);
  out.mesh = std::move(r.mesh);
  return out;
}

}  // namespace

void register_analyze_job(JobRegistry& registry) {
  registry.add({"analyze", "Measures, topology and curvature of a mesh", analyze_schema(), true, run_analyze});
}

}  // namespace facet::jobs
