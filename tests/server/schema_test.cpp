// proto/schemas/<type>.schema.json must equal the registry's schema (whose defaults come
// from the C++ options structs): regenerate with scripts/gen-schemas after a change.
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "core/mesh/errors.h"
#include "server/jobs/registry.h"
#include "server/jobs/scene_json.h"

namespace facet::jobs {
namespace {

TEST(Schemas, ProtoFilesEqualTheRegistry) {
  for (const JobType& t : JobRegistry::builtin().types()) {
    const std::string path = std::string(FACET_SOURCE_DIR) + "/proto/schemas/" + t.name + ".schema.json";
    std::ifstream f(path);
    ASSERT_TRUE(f.good()) << path << " is missing (run scripts/gen-schemas)";
    EXPECT_EQ(json::parse(f), t.schema) << path << " differs from the registry (run scripts/gen-schemas)";
  }
}

TEST(Schemas, OpenApiNamesEveryJobType) {
  std::ifstream f(std::string(FACET_SOURCE_DIR) + "/proto/openapi.json");
  const json doc = json::parse(f);
  std::set<std::string> listed;
  for (const json& alt : doc["components"]["schemas"]["JobRequest"]["oneOf"]) {
    listed.insert(alt["properties"]["type"]["const"].get<std::string>());
    EXPECT_EQ(alt["properties"]["params"]["$ref"], "schemas/" + alt["properties"]["type"]["const"].get<std::string>() + ".schema.json");
  }
  for (const JobType& t : JobRegistry::builtin().types()) EXPECT_TRUE(listed.count(t.name)) << t.name << " missing from proto/openapi.json";
}

TEST(Schemas, DefaultsValidateAndBadValuesNameTheField) {
  for (const JobType& t : JobRegistry::builtin().types()) {
    EXPECT_TRUE(validate(t.schema, apply_defaults(t.schema, json::object())).empty()) << t.name;
  }
  const JobType* convert = JobRegistry::builtin().find("convert");
  ASSERT_NE(convert, nullptr);
  auto e = validate(convert->schema, {{"position_bits", 0}, {"draco", "yes"}, {"extra", 1}}, "/params");
  ASSERT_EQ(e.size(), 3u);
  std::set<std::string> pointers;
  for (auto& x : e) pointers.insert(x.pointer);
  EXPECT_TRUE(pointers.count("/params/position_bits"));
  EXPECT_TRUE(pointers.count("/params/draco"));
  EXPECT_TRUE(pointers.count("/params/extra"));
  EXPECT_TRUE(validate(convert->schema, {{"position_bits", 12.0}}).empty());  // 12.0 is an integer
  EXPECT_FALSE(validate(convert->schema, {{"position_bits", 12.5}}).empty());
}

TEST(Schemas, ParseJobAppliesDefaults) {
  const JobSpec s = parse_job({{"type", "analyze"}, {"input", {{"mesh", "m1"}}}});
  EXPECT_EQ(s.type->name, "analyze");
  EXPECT_EQ(*s.mesh, "m1");
  EXPECT_EQ(s.params["curvature"], "voronoi");
  EXPECT_EQ(s.params["color_by"], "none");
  EXPECT_THROW(parse_job({{"type", "analyze"}, {"input", {{"mesh", 5}}}}), ParamErrors);
  EXPECT_THROW(parse_job({{"type", "analyze"}, {"input", {{"mesh", "m"}}}, {"extra", 1}}), ParamErrors);
}

// One known mesh, "m1", a unit cube's box; the mesh itself is never read by a check.
struct OneMesh final : SceneMeshes {
  mutable int reads = 0;
  Found find(const std::string& ref) const override {
    if (ref != "m1") throw InvalidInput("no mesh with id '" + ref + "'");
    return {BoundingBox{Vec3d::Zero(), Vec3d::Ones()}, [this] {
              ++reads;
              return std::make_shared<const Mesh>();
            }};
  }
};

std::string first_error(const json& doc, const SceneMeshes* meshes) {
  try {
    parse_job(doc, meshes);
  } catch (const ParamErrors& e) {
    return e.errors.at(0).pointer + ": " + e.errors.at(0).message;
  }
  return "";
}

TEST(Schemas, SceneMeshNodesAreFoundWhenTheJobIsChecked) {
  const OneMesh meshes;
  auto job = [](const json& node) {
    return json{{"type", "implicit"}, {"params", {{"scene", {{"op", "union"}, {"children", {{{"op", "sphere"}, {"radius", 1}}, node}}}}}}};
  };
  EXPECT_EQ(first_error(job({{"op", "mesh"}, {"mesh", "m1"}}), &meshes), "");
  EXPECT_EQ(meshes.reads, 0);
  EXPECT_EQ(first_error(job({{"op", "mesh"}, {"mesh", "m2"}}), &meshes), "/params/scene/children/1/mesh: no mesh with id 'm2'");
  EXPECT_EQ(first_error(job({{"op", "mesh"}}), &meshes).rfind("/params/scene/children/1/mesh: is required", 0), 0u);
  EXPECT_EQ(first_error(job({{"op", "mesh"}, {"mesh", "m1"}, {"scale", 2}}), &meshes).rfind("/params/scene/children/1/scale: unknown field", 0), 0u);
  EXPECT_EQ(first_error(job({{"op", "mesh"}, {"mesh", "m1"}}), nullptr).rfind("/params/scene/children/1/mesh: ", 0), 0u);
  // The scenes of the level-set and fluid jobs take them too.
  EXPECT_EQ(first_error({{"type", "levelset"}, {"params", {{"source", {{"op", "mesh"}, {"mesh", "m1"}}}, {"resolution", 32}}}}, &meshes), "");
  EXPECT_EQ(first_error({{"type", "fluid"}, {"params", {{"fluid", {{"op", "box"}, {"min", {0, 0, 0}}, {"max", {1, 0.5, 1}}}},
                                                       {"solids", {{"op", "mesh"}, {"mesh", "m3"}}}}}}, &meshes),
            "/params/solids/mesh: no mesh with id 'm3'");
}

}  // namespace
}  // namespace facet::jobs
