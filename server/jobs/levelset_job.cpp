// The `levelset` job: a signed distance grid from a scene, a list of level-set operations
// (core/levelset/), and its zero level set as a mesh.

#include <chrono>
#include <cmath>

#include "core/io/png.h"
#include "core/levelset/level_set.h"
#include "core/mesh/mesh_ops.h"
#include "server/jobs/registry.h"
#include "server/jobs/scene_json.h"

namespace facet::jobs {

namespace {

using levelset::LevelSet;

[[noreturn]] void bad(const std::string& pointer, const std::string& message) {
  throw ParamErrors(std::vector<ParamError>{{pointer, message}});
}

const char* const kOps = "dilate, erode, open, close, smooth, advect, morph, reinitialize, union, intersection, difference";

json levelset_schema() {
  return params_schema(
      "levelset",
      "A signed distance grid of a scene (narrow band or dense), changed by level-set operations in turn (offsets, morphology, mean curvature flow, advection, morphing, reinitialisation, CSG), meshed at its zero level set.",
      {{"source", {{"type", "object"}, {"description", "The scene whose signed distance starts the grid (a scene tree as in the implicit job); without it, the input mesh's signed distance (exact, inside by the generalised winding number, so small holes are capped). One of the two is required."}}},
       {"bounds", bounds_param("The grid's box; default: the source's box padded by 15% and by the operations' outward motion.")},
       {"resolution", int_param(128, 8, 2048, "Voxels along the longest side of the bounds (cubic voxels).")},
       {"voxel_size", optional_number_param(0, 1e30, "Voxel size in model units; overrides resolution.", true)},
       {"narrow_band", int_param(3, 0, 8, "Half-width of the narrow band in voxels (2..8), or 0 for a dense grid.")},
       {"slice", {{"type", "object"},
                  {"properties", {{"axis", {{"type", "string"}, {"enum", {"x", "y", "z"}}, {"description", "The axis the plane is normal to."}}},
                                  {"position", {{"type", "number"}, {"description", "The plane's coordinate on that axis; default: the grid's middle."}}}}},
                  {"required", {"axis"}},
                  {"additionalProperties", false},
                  {"description", "An image of φ on an axis plane after the operations (diverging colours, the zero contour in black): a textured quad in the GLB; the CLI also writes OUT.slice.png."}}},
       {"operations", {{"type", "array"}, {"items", {{"type", "object"}}}, {"default", json::array()},
                       {"description", std::string("Applied in order; each {\"op\": ...}: ") + kOps +
                                           ". dilate/erode/open/close {distance}; smooth {iterations | time}; advect {velocity: {constant: [x,y,z]} | {rotation: {center, axis, degrees_per_time}} | {swirl: {center, axis, strength, radius}}, time}; morph {target: scene, time}; reinitialize {iterations}; union/intersection/difference {scene}."}}}});
}

// One operation, parsed and checked.
struct Op {
  std::string op;
  double distance = 0, time = 0;
  int iterations = 0;
  implicit::NodePtr scene;  // morph target, CSG operand
  json velocity;            // advect
};

double positive(const json& o, const char* key, const std::string& at, bool required = true, double def = 0) {
  if (!o.contains(key)) {
    if (required) bad(at + "/" + key, "is required");
    return def;
  }
  if (!o[key].is_number() || !std::isfinite(o[key].get<double>()) || !(o[key].get<double>() > 0))
    bad(at + "/" + key, "must be a number > 0");
  return o[key].get<double>();
}

double number_at(const json& o, const char* key, const std::string& at, double def) {
  if (!o.contains(key)) return def;
  if (!o[key].is_number() || !std::isfinite(o[key].get<double>())) bad(at + "/" + key, "must be a finite number");
  return o[key].get<double>();
}

Vec3d vec3_at(const json& o, const char* key, const std::string& at, const Vec3d& def) {
  if (!o.contains(key)) return def;
  const json& v = o[key];
  if (!v.is_array() || v.size() != 3 || !std::all_of(v.begin(), v.end(), [](const json& x) { return x.is_number() && std::isfinite(x.get<double>()); }))
    bad(at + "/" + key, "must be [x, y, z] (finite numbers)");
  return vec3_of(v);
}

levelset::Velocity velocity_of(const json& v, const std::string& at, const BoundingBox& domain) {
  if (!v.is_object() || v.size() != 1) bad(at, "must be {constant: [x,y,z]}, {rotation: {...}} or {swirl: {...}}");
  const std::string kind = v.begin().key();
  const json& p = v.begin().value();
  const std::string here = at + "/" + kind;
  if (kind == "constant") {
    const json wrap = {{"v", p}};
    return levelset::constant_velocity(vec3_at(wrap, "v", here, Vec3d::Zero()));
  }
  if (!p.is_object()) bad(here, "must be an object");
  if (kind == "rotation")
    return levelset::rotation_velocity(vec3_at(p, "center", here, Vec3d::Zero()), vec3_at(p, "axis", here, Vec3d(0, 0, 1)),
                                       number_at(p, "degrees_per_time", here, 360),
                                       domain);
  if (kind == "swirl")
    return levelset::swirl_velocity(vec3_at(p, "center", here, Vec3d::Zero()), vec3_at(p, "axis", here, Vec3d(0, 0, 1)),
                                    number_at(p, "strength", here, 1),
                                    positive(p, "radius", here, false, 0.5));
  bad(at, "unknown velocity '" + kind + "': constant, rotation or swirl");
}

std::vector<Op> parse_ops(const json& list, const std::string& base, const SceneMeshes* meshes) {
  std::vector<Op> ops;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string at = base + "/" + std::to_string(i);
    const json& o = list[i];
    if (!o.contains("op") || !o["op"].is_string()) bad(at + "/op", std::string("is required: one of ") + kOps);
    Op op;
    op.op = o["op"];
    if (op.op == "dilate" || op.op == "erode" || op.op == "open" || op.op == "close") {
      op.distance = positive(o, "distance", at);
    } else if (op.op == "smooth") {
      if (o.contains("iterations")) {
        if (!o["iterations"].is_number_integer() || o["iterations"].get<long long>() < 1 || o["iterations"].get<long long>() > 100000)
          bad(at + "/iterations", "must be an integer in 1..100000");
        op.iterations = o["iterations"].get<int>();
      } else {
        op.time = positive(o, "time", at);
      }
    } else if (op.op == "advect") {
      op.time = positive(o, "time", at);
      if (!o.contains("velocity")) bad(at + "/velocity", "is required");
      op.velocity = o["velocity"];
      velocity_of(op.velocity, at + "/velocity", BoundingBox{Vec3d::Zero(), Vec3d::Ones()});  // checks it
    } else if (op.op == "morph") {
      op.time = positive(o, "time", at);
      if (!o.contains("target")) bad(at + "/target", "is required (a scene)");
      op.scene = parse_scene(o["target"], at + "/target", meshes);
    } else if (op.op == "reinitialize") {
      op.iterations = 20;
      if (o.contains("iterations")) {
        if (!o["iterations"].is_number_integer() || o["iterations"].get<long long>() < 1 || o["iterations"].get<long long>() > 10000)
          bad(at + "/iterations", "must be an integer in 1..10000");
        op.iterations = o["iterations"].get<int>();
      }
    } else if (op.op == "union" || op.op == "intersection" || op.op == "difference") {
      if (!o.contains("scene")) bad(at + "/scene", "is required");
      op.scene = parse_scene(o["scene"], at + "/scene", meshes);
    } else {
      bad(at + "/op", "unknown operation '" + op.op + "': one of " + kOps);
    }
    ops.push_back(std::move(op));
  }
  return ops;
}

struct Setup {
  implicit::NodePtr source;  // null: the input mesh
  std::vector<Op> ops;
  implicit::Grid grid;
  int slice_axis = 0;         // with `slice`: the plane, checked to lie in the grid
  double slice_position = 0;
};

// Everything a job needs before it runs; ParamErrors (pointers under /params) otherwise.
// `input_box`: the input mesh's box, when the job has one (null in checks, which run before
// it is read: then `has_input` says whether it will come).
Setup setup(const json& p, bool has_input, const SceneMeshes* meshes, const BoundingBox* input_box = nullptr) {
  if (p.contains("source") && has_input)
    bad("/params/source", "give either a source scene or an input mesh, not both");
  if (!p.contains("source") && !has_input)
    bad("/params/source", "is required: a scene, unless the job has an input mesh (input.mesh) to take distances to");
  Setup s;
  if (p.contains("source")) s.source = parse_scene(p["source"], "/params/source", meshes);
  s.ops = parse_ops(p.value("operations", json::array()), "/params/operations", meshes);
  BoundingBox box;
  if (p.contains("bounds")) {
    box = bounds_of(p);
  } else if (has_input && !input_box) {
    box = {Vec3d::Zero(), Vec3d::Ones()};  // a check: the mesh's box is not known yet
  } else {
    const auto own = input_box ? std::optional<BoundingBox>(*input_box) : s.source->bounds();
    if (!own || own->empty()) bad("/params/bounds", "the source is unbounded (a plane, a gyroid, ...) or empty: give bounds");
    double grow = 0;
    for (const Op& op : s.ops)
      if (op.op == "dilate" || op.op == "close") grow += op.distance;
    box = *own;
    const double pad = 0.15 * (box.max - box.min).maxCoeff() + grow;
    box.min -= Vec3d::Constant(pad);
    box.max += Vec3d::Constant(pad);
  }
  int resolution = p.value("resolution", 128);
  if (p.contains("voxel_size")) {
    const double n = std::ceil((box.max - box.min).maxCoeff() / p["voxel_size"].get<double>());
    if (!(n >= 8 && n <= 2048)) bad("/params/voxel_size", "gives " + std::to_string(n) + " voxels along the longest side; it must be 8..2048");
    resolution = int(n);
  }
  s.grid = implicit::make_grid(box, resolution);
  if (p.contains("slice")) {
    const json& sl = p["slice"];
    s.slice_axis = sl.value("axis", std::string("x"))[0] - 'x';
    const double lo = s.grid.origin[s.slice_axis], hi = lo + (s.grid.samples[s.slice_axis] - 1) * s.grid.spacing;
    s.slice_position = sl.value("position", 0.5 * (lo + hi));
    // (A check with an input mesh has no grid yet: the run checks again.)
    if (!(s.slice_position >= lo && s.slice_position <= hi) && !(has_input && !input_box))
      bad("/params/slice/position", "must lie in the grid: " + std::to_string(lo) + " to " + std::to_string(hi) + " on that axis");
  }
  const int band = p.value("narrow_band", 3);
  if (band == 1) bad("/params/narrow_band", "must be 0 (dense) or 2..8");
  return s;
}

std::vector<ParamError> check_levelset(const json& p, const JobInputs& in) {
  try {
    setup(p, in.has_mesh, in.scene_meshes);
  } catch (const ParamErrors& e) {
    return e.errors;
  }
  return {};
}

JobSize levelset_size(const json& input_stats, const json& p, const JobInputs& in) {
  if (input_stats.is_null()) return {0, setup(p, false, in.scene_meshes).grid.cells()};
  // The grid over the input's box, from its stats (an empty mesh has none).
  const BoundingBox box = stats_bbox(input_stats);
  return {0, setup(p, true, in.scene_meshes, &box).grid.cells()};
}

JobResult run_levelset(const JobInputs& in, const json& params, Progress& progress) {
  const BoundingBox input_box = in.mesh ? bounding_box(*in.mesh) : BoundingBox{};
  Setup s = setup(params, in.mesh != nullptr, in.scene_meshes, in.mesh ? &input_box : nullptr);
  LevelSet ls(s.grid, params["narrow_band"].get<int>());
  const std::size_t parts = s.ops.size() + 2;
  json steps = json::array();
  auto timed = [&](const std::string& name, std::size_t index, auto&& body) {
    const auto t0 = std::chrono::steady_clock::now();
    SubProgress share(progress, index, parts);
    const LevelSet::StepReport r = body(share);
    json entry = {{"op", name}, {"dt", r.dt}, {"steps", r.steps}, {"volume", ls.volume()}, {"gradient_error", ls.gradient_error()},
                  {"active_voxels", ls.active_voxels()},
                  {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
    steps.push_back(std::move(entry));
  };
  timed("source", 0, [&](Progress& p) {
    if (s.source) ls.set_from(*s.source, p);
    else ls.set_from_mesh(*in.mesh, p);
    return LevelSet::StepReport{};
  });
  const BoundingBox domain{s.grid.origin, s.grid.point(s.grid.samples[0] - 1, s.grid.samples[1] - 1, s.grid.samples[2] - 1)};
  for (std::size_t i = 0; i < s.ops.size(); ++i) {
    const Op& op = s.ops[i];
    timed(op.op, i + 1, [&](Progress& p) -> LevelSet::StepReport {
      if (op.op == "dilate") return ls.offset(op.distance, p);
      if (op.op == "erode") return ls.offset(-op.distance, p);
      if (op.op == "open" || op.op == "close") {
        const double sign = op.op == "close" ? 1 : -1;
        LevelSet::StepReport r = ls.offset(sign * op.distance, p);
        r.steps += ls.offset(-sign * op.distance, p).steps;
        return r;
      }
      if (op.op == "smooth") return ls.mean_curvature_flow(op.iterations, op.time, p);
      if (op.op == "advect") {
        const levelset::Velocity v = velocity_of(op.velocity, "/params/operations/" + std::to_string(i) + "/velocity", domain);
        return ls.advect(v.field, v.max_speed, op.time, p);
      }
      if (op.op == "morph") return ls.morph(*op.scene, op.time, p);
      if (op.op == "reinitialize") return ls.reinitialize(op.iterations, p);
      ls.csg(op.op == "union" ? LevelSet::Csg::Union : op.op == "intersection" ? LevelSet::Csg::Intersection : LevelSet::Csg::Difference,
             *op.scene, p);
      return {};
    });
  }
  JobResult out;
  if (params.contains("slice")) {
    const int axis = s.slice_axis;
    const double position = s.slice_position;
    const int scale = std::max(1, 512 / std::max(s.grid.samples[(axis + 1) % 3], s.grid.samples[(axis + 2) % 3]));
    const LevelSet::Slice img = ls.slice(axis, position, scale);
    JobResult::Image image{"slice", {}, io::encode_png(img.rgba, img.width, img.height)};
    // A quad over the plane; image (0, 0) is its top-left corner.
    const Vec2f uv[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (int c = 0; c < 4; ++c) {
      image.quad.positions.push_back(img.corners[std::size_t(c)].cast<float>());
      image.quad.texcoords.values.push_back(uv[c]);
    }
    image.quad.add_face({0, 3, 2});
    image.quad.add_face({0, 2, 1});
    out.images.push_back(std::move(image));
    out.report["slice"] = {{"axis", params["slice"]["axis"]}, {"position", position}, {"width", img.width}, {"height", img.height}, {"range", img.range}};
  }
  SubProgress last(progress, parts - 1, parts);
  implicit::ExtractStats st;
  Mesh mesh = ls.extract(last, &st);
  if (mesh.num_faces() == 0) throw Unprocessable("the level set is empty after the operations (nothing to mesh): check the source, bounds and distances");
  progress.update("check", 1.0);
  out.report.update(surface_report(mesh));
  out.report.update({{"grid", grid_json(s.grid)},
                     {"narrow_band", ls.band()},
                     {"active_blocks", ls.active_blocks()},
                     {"total_blocks", ls.total_blocks()},
                     {"memory_bytes", ls.memory_bytes()},
                     {"operations", steps},
                     {"volume", ls.volume()},
                     {"gradient_error", ls.gradient_error()}});
  out.mesh = std::move(mesh);
  return out;
}

}  // namespace

void register_levelset_job(JobRegistry& registry) {
  JobType t{"levelset", "Level sets: offsets, morphology, curvature flow, advection, morphing", levelset_schema(), false, run_levelset,
            check_levelset};
  t.size = levelset_size;
  t.accepts_mesh = true;
  registry.add(std::move(t));
}

}  // namespace facet::jobs
