#pragma once
// The job registry: each job type registers its name, parameter schema (with defaults) and
// run function once; the CLI, the server and /v1/job-types all read it. Adding a job type
// is one file pair in server/jobs/ plus one line in register_builtin_jobs().

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/io/mesh_io.h"
#include "core/mesh/mesh.h"
#include "core/mesh/progress.h"
#include "server/jobs/schema.h"

namespace facet::jobs {

class SceneMeshes;  // server/jobs/scene_json.h

struct JobResult {
  std::optional<Mesh> mesh;  //!< the result mesh, if the job makes one
  //! Further nodes of the result scene (glTF only), drawn as translucent overlays.
  std::vector<std::pair<std::string, Mesh>> overlays;
  //! An animation's frames (glTF: one node each, shown in turn at `fps`); `mesh` then holds
  //! the last frame, which formats without animation get.
  std::vector<Mesh> frames;
  double fps = 0;
  //! Images on quads (glTF: textured nodes; the CLI also writes each as OUT.NAME.png), e.g.
  //! a level-set slice.
  struct Image {
    std::string name;
    Mesh quad;
    std::string png;
  };
  std::vector<Image> images;
  json report = json::object();
  io::WriteOptions write;    //!< how the result mesh is to be encoded
};

//! The input is valid but over a configured limit, or undecodable (422).
struct Unprocessable : InvalidInput {
  using InvalidInput::InvalidInput;
};

//! What a job would make, checked against the limits before it runs.
struct JobSize {
  std::uint64_t faces = 0;       //!< faces of the result mesh
  std::uint64_t grid_cells = 0;  //!< cells of the largest grid
};

//! The limits a job must stay within (the server's --max-faces and --max-grid-cells).
struct JobLimits {
  std::uint64_t max_faces = 50'000'000;
  std::uint64_t max_grid_cells = std::uint64_t(512) * 512 * 512;
};

//! What a job reads besides its params.
struct JobInputs {
  const Mesh* mesh = nullptr;  //!< input.mesh, decoded; null without one, and in checks (before it is read)
  bool has_mesh = false;       //!< input.mesh is given
  //! Finds the meshes that scene `mesh` nodes name; null: such nodes are refused.
  const SceneMeshes* scene_meshes = nullptr;
};

struct JobType {
  std::string name;
  std::string summary;
  json schema;              //!< JSON Schema of params, defaults included
  bool needs_mesh = true;   //!< input.mesh is required
  //! Runs the job on its inputs with params that were validated and completed with defaults.
  std::function<JobResult(const JobInputs& in, const json& params, Progress& progress)> run;
  //! Checks across parameters that a JSON Schema does not express (e.g. "one of"), given
  //! the params as sent and the inputs (no input mesh yet: only has_mesh); errors name the
  //! fields with pointers into the job document ("/params/target_ratio"), as the parsers of
  //! scenes and grids that checks share with the run give them. Optional.
  std::function<std::vector<ParamError>(const json& params, const JobInputs& in)> check = nullptr;
  //! Estimates the result's size from the input's mesh_stats (null without input) and
  //! the params, so a job over the limits is refused before it runs. Optional.
  std::function<JobSize(const json& input_stats, const json& params, const JobInputs& in)> size = nullptr;
  bool accepts_mesh = false;  //!< input.mesh is optional (levelset: a scene or the mesh)
};

//! Throws Unprocessable when `type`'s estimated size is over `limits`.
void check_job_size(const JobType& type, const json& input_stats, const json& params, const JobInputs& in, const JobLimits& limits);

class JobRegistry {
 public:
  void add(JobType type);
  const JobType* find(std::string_view name) const;
  const std::vector<JobType>& types() const { return types_; }
  //! The registry with every built-in job type.
  static const JobRegistry& builtin();

 private:
  std::vector<JobType> types_;
};

//! A parsed, validated job document: {"type", "input": {"mesh"}, "params"}.
struct JobSpec {
  const JobType* type = nullptr;
  std::optional<std::string> mesh;  //!< input.mesh: a stored mesh id, or a file path (CLI)
  json params;                      //!< with defaults applied
};

//! Parses and validates a job document; throws ParamErrors with pointers into it. Scene
//! `mesh` nodes are looked up in `scene_meshes` (refused when it is null).
JobSpec parse_job(const json& doc, const SceneMeshes* scene_meshes = nullptr, const JobRegistry& registry = JobRegistry::builtin());

//! A validated [x, y, z] parameter as a vector.
inline Vec3d vec3_of(const json& a) { return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()}; }

//! Summary figures of a mesh: counts, bounding box, attributes.
json mesh_stats(const Mesh& mesh);
//! The bounding box of mesh_stats (empty for a mesh without vertices).
BoundingBox stats_bbox(const json& stats);
//! What a job that builds a surface reports of it: triangles, vertices, watertight,
//! manifold, boundary_loops, shells, genus.
json surface_report(const Mesh& mesh);

//! Encodes a job's result (mesh and overlays) with its write options and `extras_json`.
std::string encode_result(const JobResult& result, io::Format format, const std::string& extras_json);

// Registration of the built-in types (one line each in registry.cpp).
void register_analyze_job(JobRegistry& registry);
void register_convert_job(JobRegistry& registry);
void register_decimate_job(JobRegistry& registry);
void register_subdivide_job(JobRegistry& registry);
void register_curve_job(JobRegistry& registry);
void register_implicit_job(JobRegistry& registry);
void register_levelset_job(JobRegistry& registry);
void register_fluid_job(JobRegistry& registry);

}  // namespace facet::jobs
