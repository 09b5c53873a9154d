#include "server/jobs/scene_json.h"

#include <cmath>
#include <set>

#include "core/mesh/errors.h"

namespace facet::jobs {

namespace {

[[noreturn]] void fail(const std::string& pointer, const std::string& message) {
  throw ParamErrors(std::vector<ParamError>{{pointer, message}});
}

struct Fields {
  const json& node;
  const std::string& pointer;
  const char* op;

  bool has(const char* key) const { return node.contains(key); }
  std::string at(const char* key) const { return pointer + "/" + key; }

  double number(const char* key, std::optional<double> def = std::nullopt) const {
    if (!has(key)) {
      if (def) return *def;
      fail(at(key), std::string("is required by ") + op);
    }
    const json& v = node[key];
    if (!v.is_number() || !std::isfinite(v.get<double>())) fail(at(key), "must be a finite number");
    return v.get<double>();
  }
  Vec3d vec3(const char* key, std::optional<Vec3d> def = std::nullopt) const {
    if (!has(key)) {
      if (def) return *def;
      fail(at(key), std::string("is required by ") + op);
    }
    return vec3_at(node[key], at(key));
  }
  static Vec3d vec3_at(const json& v, const std::string& ptr) {
    if (!v.is_array() || v.size() != 3) fail(ptr, "must be [x, y, z]");
    Vec3d out;
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) fail(ptr + "/" + std::to_string(i), "must be a finite number");
      out[i] = v[i].get<double>();
    }
    return out;
  }
  Eigen::Matrix4d matrix(const char* key) const {
    const json& v = node[key];
    Eigen::Matrix4d m;
    // [[row], [row], [row], [row]] or 16 numbers, row by row.
    if (v.is_array() && v.size() == 4 && v[0].is_array()) {
      for (int r = 0; r < 4; ++r) {
        if (!v[r].is_array() || v[r].size() != 4) fail(at(key) + "/" + std::to_string(r), "must be a row of 4 numbers");
        for (int c = 0; c < 4; ++c) {
          if (!v[r][c].is_number() || !std::isfinite(v[r][c].get<double>()))
            fail(at(key) + "/" + std::to_string(r) + "/" + std::to_string(c), "must be a finite number");
          m(r, c) = v[r][c].get<double>();
        }
      }
    } else if (v.is_array() && v.size() == 16) {
      for (int i = 0; i < 16; ++i) {
        if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) fail(at(key) + "/" + std::to_string(i), "must be a finite number");
        m(i / 4, i % 4) = v[i].get<double>();
      }
    } else {
      fail(at(key), "must be a 4×4 matrix: 4 rows of 4 numbers (or 16 numbers, row by row)");
    }
    return m;
  }
  void only(std::initializer_list<const char*> keys) const {
    std::set<std::string> known{"op"};
    for (const char* k : keys) known.insert(k);
    for (auto it = node.begin(); it != node.end(); ++it)
      if (!known.count(it.key())) {
        std::string list;
        for (const char* k : keys) list += (list.empty() ? "" : ", ") + std::string(k);
        fail(pointer + "/" + it.key(), std::string("unknown field of ") + op + " (it has " + list + ")");
      }
  }
};

std::vector<implicit::NodePtr> children(const Fields& f, std::size_t min, const SceneMeshes* meshes) {
  if (!f.has("children")) fail(f.at("children"), std::string("is required by ") + f.op);
  const json& c = f.node["children"];
  if (!c.is_array() || c.size() < min)
    fail(f.at("children"), "must be an array of at least " + std::to_string(min) + " nodes");
  std::vector<implicit::NodePtr> out;
  for (std::size_t i = 0; i < c.size(); ++i) out.push_back(parse_scene(c[i], f.at("children") + "/" + std::to_string(i), meshes));
  return out;
}

implicit::NodePtr build(const json& node, const std::string& pointer, const SceneMeshes* meshes) {
  using namespace implicit;
  if (!node.is_object()) fail(pointer, "a scene node must be an object with an \"op\"");
  if (!node.contains("op") || !node["op"].is_string()) fail(pointer + "/op", "is required (a string)");
  const std::string op = node["op"];
  const Fields f{node, pointer, op.c_str()};
  const Vec3d origin = Vec3d::Zero(), z = Vec3d(0, 0, 1);
  if (op == "sphere") {
    f.only({"center", "radius"});
    return sphere(f.vec3("center", origin), f.number("radius"));
  }
  if (op == "box") {
    f.only({"min", "max"});
    return box(f.vec3("min"), f.vec3("max"));
  }
  if (op == "torus") {
    f.only({"center", "major", "minor", "axis"});
    return torus(f.vec3("center", origin), f.number("major"), f.number("minor"), f.vec3("axis", z));
  }
  if (op == "cylinder") {
    f.only({"center", "axis", "radius", "height"});
    return cylinder(f.vec3("center", origin), f.vec3("axis", z), f.number("radius"), f.number("height", 0.0));
  }
  if (op == "cone") {
    f.only({"center", "axis", "radius", "height"});
    return cone(f.vec3("center", origin), f.vec3("axis", z), f.number("radius"), f.number("height"));
  }
  if (op == "plane") {
    f.only({"normal", "offset"});
    return plane(f.vec3("normal"), f.number("offset", 0.0));
  }
  if (op == "quadric") {
    f.only({"matrix"});
    if (!f.has("matrix")) fail(f.at("matrix"), "is required by quadric");
    return quadric(f.matrix("matrix"));
  }
  if (op == "gyroid") {
    f.only({"scale"});
    return gyroid(f.number("scale", 1.0));
  }
  if (op == "mesh") {
    f.only({"mesh"});
    if (!f.has("mesh") || !node["mesh"].is_string() || node["mesh"].get<std::string>().empty())
      fail(f.at("mesh"), "is required by mesh: the id of a stored mesh (in the CLI, a file path)");
    if (!meshes) fail(f.at("mesh"), "mesh nodes cannot be resolved here (no mesh store)");
    SceneMeshes::Found found;
    try {
      found = meshes->find(node["mesh"].get<std::string>());
    } catch (const InvalidInput& e) {
      fail(f.at("mesh"), e.what());
    }
    if (found.box.empty()) fail(f.at("mesh"), "the mesh has no faces");
    return mesh_distance(std::move(found.load), found.box);
  }
  if (op == "union") {
    f.only({"children"});
    return csg_union(children(f, 1, meshes));
  }
  if (op == "intersection") {
    f.only({"children"});
    return csg_intersection(children(f, 1, meshes));
  }
  if (op == "difference") {
    f.only({"children"});
    return csg_difference(children(f, 1, meshes));
  }
  if (op == "blend") {
    f.only({"mode", "p", "children"});
    const std::string mode = node.value("mode", "union");
    if (mode != "union" && mode != "intersection" && mode != "difference")
      fail(f.at("mode"), "must be one of union, intersection, difference");
    const BlendMode m = mode == "union" ? BlendMode::Union : mode == "intersection" ? BlendMode::Intersection : BlendMode::Difference;
    return blend(m, f.number("p", 8.0), children(f, 1, meshes));
  }
  if (op == "transform") {
    f.only({"translate", "rotate_deg", "scale", "matrix", "child"});
    if (!f.has("child")) fail(f.at("child"), "is required by transform");
    NodePtr child = parse_scene(node["child"], f.at("child"), meshes);
    Eigen::Matrix4d m;
    if (f.has("matrix")) {
      if (f.has("translate") || f.has("rotate_deg") || f.has("scale"))
        fail(f.at("matrix"), "give either matrix or translate/rotate_deg/scale, not both");
      m = f.matrix("matrix");
    } else {
      Vec3d scale = Vec3d::Ones();
      if (f.has("scale")) {
        if (node["scale"].is_number()) scale = Vec3d::Constant(f.number("scale"));
        else scale = f.vec3("scale");
      }
      m = affine_matrix(f.vec3("translate", origin), f.vec3("rotate_deg", origin), scale);
    }
    try {
      return transform(std::move(child), m);
    } catch (const InvalidInput& e) {
      fail(f.at(f.has("matrix") ? "matrix" : "scale"), e.what());
    }
  }
  fail(pointer + "/op",
       "unknown op '" + op + "' (known: sphere, box, torus, cylinder, cone, plane, quadric, gyroid, mesh, union, intersection, difference, blend, transform)");
}

}  // namespace

implicit::NodePtr parse_scene(const json& node, const std::string& pointer, const SceneMeshes* meshes) {
  try {
    return build(node, pointer, meshes);
  } catch (const ParamErrors&) {
    throw;
  } catch (const InvalidInput& e) {  // degenerate values the core refused
    fail(pointer, e.what());
  }
}

BoundingBox scene_bounds(const implicit::Node& scene, const std::string& pointer) {
  const auto b = scene.bounds();
  if (!b) fail(pointer, "the scene is unbounded (a plane, a gyroid, an infinite cylinder or a quadric that is not an ellipsoid): give bounds");
  BoundingBox out = *b;
  const double pad = 0.05 * std::max(out.diagonal().maxCoeff(), 1e-9);
  out.min -= Vec3d::Constant(pad);
  out.max += Vec3d::Constant(pad);
  return out;
}

json grid_json(const implicit::Grid& g) {
  return {{"samples", g.samples}, {"spacing", g.spacing}, {"cells", g.cells()}, {"origin", {g.origin.x(), g.origin.y(), g.origin.z()}}};
}

json bounds_param(const std::string& description) {
  const json point = {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 3}, {"maxItems", 3}};
  return object_param(description, {{"min", point}, {"max", point}});
}

BoundingBox bounds_of(const json& params) {
  const json& bounds = params["bounds"];
  if (!bounds.contains("min") || !bounds.contains("max"))
    throw ParamErrors(std::vector<ParamError>{{"/params/bounds", "needs min and max"}});
  const Vec3d lo = Fields::vec3_at(bounds["min"], "/params/bounds/min");
  const Vec3d hi = Fields::vec3_at(bounds["max"], "/params/bounds/max");
  for (int i = 0; i < 3; ++i)
    if (!(hi[i] > lo[i])) throw ParamErrors(std::vector<ParamError>{{"/params/bounds/max/" + std::to_string(i), "must exceed min"}});
  return BoundingBox{lo, hi};
}

}  // namespace facet::jobs
