#include "server/jobs/registry.h"

namespace facet::jobs {

void JobRegistry::add(JobType type) { types_.push_back(std::move(type)); }

const JobType* JobRegistry::find(std::string_view name) const {
  for (const JobType& t : types_)
    if (t.name == name) return &t;
  return nullptr;
}

const JobRegistry& JobRegistry::builtin() {
  static const JobRegistry registry = [] {
    JobRegistry r;
    register_analyze_job(r);
    register_convert_job(r);
    register_decimate_job(r);
    register_subdivide_job(r);
    register_curve_job(r);
    register_implicit_job(r);
    register_levelset_job(r);
    register_fluid_job(r);
    return r;
  }();
  return registry;
}

JobSpec parse_job(const json& doc, const SceneMeshes* scene_meshes, const JobRegistry& registry) {
  if (!doc.is_object()) throw ParamErrors(std::vector<ParamError>{{"", "a job must be a JSON object"}});
  std::vector<ParamError> errors;
  for (auto it = doc.begin(); it != doc.end(); ++it)
    if (it.key() != "type" && it.key() != "input" && it.key() != "params")
      errors.push_back({"/" + it.key(), "unknown field (a job has type, input and params)"});
  if (!doc.contains("type") || !doc["type"].is_string()) {
    errors.push_back({"/type", "is required and must be a string"});
    throw ParamErrors(errors);
  }
  JobSpec spec;
  spec.type = registry.find(doc["type"].get<std::string>());
  if (!spec.type) {
    std::string known;
    for (const auto& t : registry.types()) known += (known.empty() ? "" : ", ") + t.name;
    errors.push_back({"/type", "unknown job type '" + doc["type"].get<std::string>() + "' (known: " + known + ")"});
    throw ParamErrors(errors);
  }
  if (doc.contains("input")) {
    const json& in = doc["input"];
    if (!in.is_object()) {
      errors.push_back({"/input", "must be an object"});
    } else {
      for (auto it = in.begin(); it != in.end(); ++it)
        if (it.key() != "mesh") errors.push_back({"/input/" + it.key(), "unknown field (input has mesh)"});
      if (in.contains("mesh")) {
        if (in["mesh"].is_string() && !in["mesh"].get<std::string>().empty()) spec.mesh = in["mesh"].get<std::string>();
        else errors.push_back({"/input/mesh", "must be a non-empty string"});
      }
    }
  }
  if (spec.type->needs_mesh && !spec.mesh && errors.empty())
    errors.push_back({"/input/mesh", "is required by job type " + spec.type->name});
  const json params = doc.value("params", json::object());
  auto perr = validate(spec.type->schema, params, "/params");
  errors.insert(errors.end(), perr.begin(), perr.end());
  if (errors.empty() && spec.type->check)
    for (ParamError& e : spec.type->check(params, JobInputs{nullptr, spec.mesh.has_value(), scene_meshes})) errors.push_back(std::move(e));
  if (!errors.empty()) throw ParamErrors(errors);
  spec.params = apply_defaults(spec.type->schema, params);
  return spec;
}

}  // namespace facet::jobs

namespace facet::jobs {

void check_job_size(const JobType& type, const json& input_stats, const json& params, const JobInputs& in, const JobLimits& limits) {
  if (!type.size) return;
  const JobSize s = type.size(input_stats, params, in);
  if (s.faces > limits.max_faces)
    throw Unprocessable("the " + type.name + " job would make " + std::to_string(s.faces) + " faces, over the limit of " +
                        std::to_string(limits.max_faces) + " (raise it with --max-faces or FACET_MAX_FACES)");
  if (s.grid_cells > limits.max_grid_cells)
    throw Unprocessable("the " + type.name + " job would use a grid of " + std::to_string(s.grid_cells) +
                        " cells, over the limit of " + std::to_string(limits.max_grid_cells) +
                        " (raise it with --max-grid-cells or FACET_MAX_GRID_CELLS)");
}

}  // namespace facet::jobs
