// The CLI as a user runs it: exit codes, one-line errors, no partial output, and the
// MANIFEST topology of every test mesh through `facet info --json`.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <atomic>
#include <unistd.h>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/io/mesh_io.h"
#include "core/mesh/mesh_ops.h"
#include "tests/test_meshes.h"

namespace facet {
namespace {

using json = nlohmann::json;
using testing::data_path;
using testing::output_path;

struct CliRun {
  int status = -1;
  std::string out, err;
};

CliRun run(const std::string& args) {
  static std::atomic<int> counter{0};
  const std::string err_file = output_path("stderr-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + ".txt");
  const std::string cmd = std::string(FACET_EXE) + " " + args + " 2>" + err_file;
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  {
    std::ifstream e(err_file);
    r.err.assign(std::istreambuf_iterator<char>(e), {});
  }
  std::filesystem::remove(err_file);
  return r;
}

std::string write_temp(const std::string& name, const std::string& bytes) {
  const std::string path = output_path(name);
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

void expect_bad(const CliRun& r, const std::string& part) {
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(part), std::string::npos) << r.err;
}

TEST(Cli, InfoReportsTheManifestTopologyOfEveryTestMesh) {
  std::ifstream f(data_path("expected_topology.json"));
  const json expected = json::parse(f);
  for (auto it = expected.begin(); it != expected.end(); ++it) {
    if (it.key()[0] == '_') continue;
    const CliRun r = run("info " + data_path(it.key()) + " --json");
    ASSERT_EQ(r.status, 0) << it.key() << ": " << r.err;
    const json record = json::parse(r.out);
    EXPECT_EQ(record["status"], "succeeded");
    EXPECT_EQ(record["type"], "analyze");
    const json& report = record["result"]["report"];
    for (auto e = it.value().begin(); e != it.value().end(); ++e)
      EXPECT_EQ(report[e.key()], e.value()) << it.key() << " " << e.key();
    // Closed manifold meshes: Euler characteristic from the genus, per shell.
    if (report["closed"] == true) {
      EXPECT_EQ(report["euler"].get<long long>(), 2 * report["shells"].get<long long>() - 2 * report["genus"].get<long long>()) << it.key();
    }
  }
}

TEST(Cli, ConvertWritesEveryFormatAndRunTakesAJob) {
  for (const char* ext : {"glb", "gltf", "obj", "ply", "off", "stl"}) {
    const std::string out = output_path(std::string("converted.") + ext);
    std::filesystem::remove(out);
    const CliRun r = run("convert " + data_path("fandisk.obj") + " " + out + " --quiet");
    ASSERT_EQ(r.status, 0) << r.err;
    const CliRun back = run("info " + out + " --json");
    ASSERT_EQ(back.status, 0) << back.err;
    const json rep = json::parse(back.out)["result"]["report"];
    EXPECT_EQ(rep["vertices"], 6475) << ext;
    EXPECT_EQ(rep["faces"], 12946) << ext;
    EXPECT_EQ(rep["closed"], true) << ext;
  }
  const CliRun nodraco = run("convert " + data_path("Box_Draco.glb") + " " + output_path("box_plain.glb") + " --no-draco --json");
  ASSERT_EQ(nodraco.status, 0) << nodraco.err;
  EXPECT_EQ(json::parse(nodraco.out)["result"]["report"]["draco"], false);

  const std::string job = write_temp("job.json", json{{"type", "analyze"}, {"input", {{"mesh", data_path("kitten.off")}}},
                                                     {"params", {{"color_by", "mean"}}}}.dump());
  const CliRun r = run("run " + job + " -o " + output_path("kitten_mean.glb") + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const json record = json::parse(r.out);
  EXPECT_EQ(record["result"]["report"]["genus"], 1);
  EXPECT_EQ(record["params"]["curvature"], "voronoi");  // the default, filled in
  EXPECT_GT(record["result"]["bytes"].get<int>(), 1000);
}

TEST(Cli, BadInputExitsTwoWithOneLineAndWritesNothing) {
  const std::string out = output_path("must_not_exist.glb");
  std::filesystem::remove(out);
  const std::string good_ply = [] {
    std::ifstream f(data_path("cube_quads.ply"));
    return std::string(std::istreambuf_iterator<char>(f), {});
  }();
  std::string bin_ply = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  bin_ply += std::string(20, '\0');
  struct Case {
    std::string name, bytes, part;
  };
  const std::vector<Case> cases = {
      {"truncated.ply", bin_ply, "truncated.ply: byte"},
      {"truncated.stl", std::string(84, '\0').replace(80, 4, "\x05\0\0\0", 4) + std::string(60, '\x01'), "truncated.stl"},
      {"huge.ply", "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n", "1000000000000"},
      {"range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "range.obj:4"},
      {"nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n", "nan.obj:2"},
      {"empty.obj", "", "empty"},
      {"random.bin", std::string("\x13\x37\xfe\x01\x99\x42garbage\x00\x01", 16), "random.bin"},
  };
  for (const Case& c : cases) {
    const std::string in = write_temp(c.name, c.bytes);
    expect_bad(run("convert " + in + " " + out), c.part);
    expect_bad(run("info " + in), c.part);
    EXPECT_FALSE(std::filesystem::exists(out)) << c.name;
  }
  for (const auto& entry : std::filesystem::directory_iterator(FACET_TEST_OUTPUT_DIR))
    EXPECT_EQ(entry.path().string().find("must_not_exist.glb.tmp-"), std::string::npos) << "temporary file left: " << entry.path();
  (void)good_ply;
}

TEST(Cli, Decimate) {
  const std::string out = output_path("bunny_10.glb");
  const CliRun r = run("decimate " + data_path("stanford-bunny.obj") + " " + out + " --ratio 0.1 --json --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  const json rep = json::parse(r.out)["result"]["report"];
  EXPECT_NEAR(rep["faces_out"].get<double>(), 6945, 70);
  const CliRun info = run("info " + out + " --json");
  ASSERT_EQ(info.status, 0);
  EXPECT_EQ(json::parse(info.out)["result"]["report"]["faces"], rep["faces_out"]);
  const CliRun faces = run("decimate " + data_path("kitten.off") + " " + output_path("kitten_500.obj") + " --faces 500 --preserve-boundary --json");
  ASSERT_EQ(faces.status, 0) << faces.err;
  EXPECT_LE(json::parse(faces.out)["result"]["report"]["faces_out"].get<int>(), 500);
  const std::string ell = output_path("kitten_view_ellipsoids.glb");
  const CliRun view = run("decimate " + data_path("kitten.off") + " " + ell + " --ratio 0.2 --cost view --eye 0,0,100 --ellipsoids 8 --json");
  ASSERT_EQ(view.status, 0) << view.err;
  EXPECT_EQ(json::parse(view.out)["result"]["report"]["ellipsoids"].size(), 8u);
  EXPECT_EQ(json::parse(view.out)["params"]["cost"], "view");
  expect_bad(run("decimate " + data_path("kitten.off") + " " + ell + " --ratio 0.2 --cost view"), "/params/eye: is required");
  expect_bad(run("decimate " + data_path("kitten.off") + " " + ell + " --ratio 0.2 --eye 1,2"), "--eye needs X,Y,Z");
  expect_bad(run("decimate " + data_path("kitten.off") + " " + output_path("k.glb")), "--ratio");
  expect_bad(run("decimate " + data_path("kitten.off") + " " + output_path("k.glb") + " --ratio 2"), "/params/target_ratio");
  expect_bad(run("decimate " + data_path("kitten.off") + " " + output_path("k.glb") + " --faces x"), "--faces needs a number");
  // A closed mesh with a vertex in no face at the low corner of its box (the decimation crashed
  // on it): decimated, and its relative error taken against the surface's box, not the stray
  // vertex's.
  Mesh stray = testing::icosphere(2);
  stray.positions.push_back(Vec3f(-10, -10, -10));
  const std::string stray_in = output_path("sphere_with_stray_vertex.obj");
  io::write_mesh_file(stray, stray_in);
  const CliRun s = run("decimate " + stray_in + " " + output_path("sphere_half.glb") + " --ratio 0.5 --json --quiet");
  ASSERT_EQ(s.status, 0) << s.err;
  const json srep = json::parse(s.out)["result"]["report"];
  EXPECT_NEAR(srep["bbox_diagonal"].get<double>(), surface_bounding_box(testing::icosphere(2)).diagonal().norm(), 1e-6);
  EXPECT_NEAR(srep["hausdorff_relative"].get<double>(), srep["hausdorff"].get<double>() / srep["bbox_diagonal"].get<double>(), 1e-12);
}

TEST(Cli, SubdivideEverySchemeIntoValidGlb) {
  const std::string cc = output_path("spot_cc3.glb");
  CliRun r = run("subdivide " + data_path("spot_control_mesh.obj") + " " + cc + " --scheme catmull-clark --levels 3 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  json rep = json::parse(r.out)["result"]["report"];
  EXPECT_EQ(rep["faces_per_level"], json({180, 732, 2928, 11712}));
  const CliRun info = run("info " + cc + " --json");
  EXPECT_EQ(json::parse(info.out)["result"]["report"]["genus"], 0);
  EXPECT_EQ(json::parse(info.out)["result"]["report"]["closed"], true);
  r = run("subdivide " + data_path("kitten.off") + " " + output_path("kitten_loop2.glb") + " --scheme loop --levels 2 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["result"]["report"]["faces_per_level"][2], 80000);
  r = run("subdivide " + data_path("kitten.off") + " " + output_path("kitten_adaptive.glb") +
          " --scheme adaptive --levels 2 --eye 0,40,200 --target 0,40,0 --up 0,1,0 --fov 40 --aspect 1 --viewport 640x640 --max-pixel-area 8 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  rep = json::parse(r.out)["result"]["report"];
  EXPECT_GT(rep["faces_culled"]["backface"].get<int>(), 0);
  EXPECT_GT(rep["faces_refined"].get<int>(), 0);
  EXPECT_EQ(json::parse(r.out)["params"]["camera"]["fov_deg"], 40.0);
  expect_bad(run("subdivide " + data_path("kitten.off") + " " + output_path("k.glb")), "--scheme");
  expect_bad(run("subdivide " + data_path("catmark_cube.obj") + " " + output_path("k.glb") + " --scheme loop"), "triangle mesh");
  expect_bad(run("subdivide " + data_path("kitten.off") + " " + output_path("k.glb") + " --scheme loop --levels 9"), "/params/levels");
  expect_bad(run("subdivide " + data_path("kitten.off") + " " + output_path("k.glb") + " --scheme loop --levels 8"), "over the limit");
  expect_bad(run("subdivide " + data_path("kitten.off") + " " + output_path("k.glb") + " --scheme adaptive --viewport 10"), "--viewport needs WxH");
  EXPECT_FALSE(std::filesystem::exists(output_path("k.glb")));
}

TEST(Cli, CurvesAsPolylinesAndTubes) {
  const std::string spec = write_temp("bezier.json", R"({"kind": "bezier", "points": [[0,0,0],[1,2,0],[3,2,0],[4,0,1]], "samples": 101})");
  CliRun r = run("curve " + spec + " " + output_path("bezier_line.glb") + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  json rep = json::parse(r.out)["result"]["report"];
  EXPECT_EQ(rep["points_out"], 101);
  EXPECT_LT(rep["casteljau_max_difference"].get<double>(), 1e-12);
  EXPECT_LT(rep["basis_sum_max_error"].get<double>(), 1e-12);
  // The whole job document works too, through `curve` and `run`.
  const std::string job = write_temp("hermite_job.json", R"({"type": "curve", "params": {"kind": "hermite",
      "points": [[0,0,0],[1,1,0],[2,0,0]], "tangents": [[1,0,0],[1,0,0],[1,0,0]], "tube_radius": 0.1}})");
  r = run("run " + job + " -o " + output_path("hermite_tube.glb") + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["result"]["report"]["tube"], true);
  const CliRun info = run("info " + output_path("hermite_tube.glb") + " --json");
  EXPECT_EQ(json::parse(info.out)["result"]["report"]["closed"], true);
  const std::string bs = write_temp("bspline.json", R"({"kind": "bspline", "method": "subdivide", "levels": 5, "points": [[0,0,0],[1,0,0],[1,1,0],[1,1,1],[0,1,1]]})");
  r = run("curve " + bs + " " + output_path("bspline_line.gltf") + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_GT(json::parse(r.out)["result"]["report"]["limit_max_distance"].get<double>(), 0);
  expect_bad(run("curve " + write_temp("h.json", R"({"kind": "hermite", "points": [[0,0,0],[1,1,0]]})") + " " + output_path("c.glb")),
             "/params/tangents: is required");
  expect_bad(run("curve " + write_temp("b.json", R"({"kind": "bspline", "points": [[0,0,0],[1,1,0],[2,0,0]]})") + " " + output_path("c.glb")),
             "at least 4 points");
  expect_bad(run("curve " + write_temp("p.json", R"({"points": [[0,0],[1,1,0]]})") + " " + output_path("c.glb")), "/params/points/0");
  expect_bad(run("curve " + write_temp("n.json", R"({"kind": "bezier"})") + " " + output_path("c.glb")), "/params/points: is required");
  EXPECT_FALSE(std::filesystem::exists(output_path("c.glb")));
}

TEST(Cli, ImplicitScenesIntoWatertightGlb) {
  const std::string scene = write_temp("scene.json", R"({"op": "difference", "children": [
      {"op": "blend", "mode": "union", "p": 6, "children": [
        {"op": "sphere", "center": [-0.6, 0, 0], "radius": 1}, {"op": "sphere", "center": [0.8, 0, 0], "radius": 0.8}]},
      {"op": "transform", "rotate_deg": [90, 0, 0], "child": {"op": "cylinder", "radius": 0.3}}]})");
  CliRun r = run("implicit " + scene + " " + output_path("implicit_scene.glb") + " --resolution 96 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  json rep = json::parse(r.out)["result"]["report"];
  EXPECT_EQ(rep["watertight"], true);
  EXPECT_EQ(rep["genus"], 1);  // the cylinder drills one hole
  EXPECT_GT(rep["blocks_skipped"].get<int>(), 0);
  EXPECT_EQ(rep["grid"]["samples"][0], 97);
  // Params with color_by, and the whole job through `run`.
  const std::string job = write_temp("torus_job.json", R"({"type": "implicit", "params": {"resolution": 48, "color_by": "curvature",
      "scene": {"op": "torus", "major": 1, "minor": 0.8}}})");
  r = run("run " + job + " -o " + output_path("implicit_torus_curvature.glb") + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  rep = json::parse(r.out)["result"]["report"];
  EXPECT_EQ(rep["genus"], 1);
  EXPECT_GT(rep["curvature"]["max"].get<double>(), 0);  // the outer rim is convex,
  EXPECT_LT(rep["curvature"]["min"].get<double>(), 0);  // and a fat torus is concave on average at the hole
  EXPECT_NE(json::parse(r.out)["result"]["stats"]["attributes"].dump().find("color"), std::string::npos);
  expect_bad(run("implicit " + write_temp("bad_scene.json", R"({"op": "union", "children": [{"op": "sphere", "radius": 1}, {"op": "cube"}]})") + " " + output_path("i.glb")),
             "/params/scene/children/1/op: unknown op 'cube'");
  expect_bad(run("implicit " + write_temp("bad_radius.json", R"({"op": "sphere", "radius": "big"})") + " " + output_path("i.glb")),
             "/params/scene/radius: must be a finite number");
  expect_bad(run("implicit " + write_temp("unbounded.json", R"({"op": "plane", "normal": [0, 0, 1]})") + " " + output_path("i.glb")),
             "/params/bounds: the scene is unbounded");
  expect_bad(run("implicit " + write_temp("big.json", R"({"op": "sphere", "radius": 1})") + " " + output_path("i.glb") + " --resolution 8000"),
             "over the limit");
  EXPECT_FALSE(std::filesystem::exists(output_path("i.glb")));
}

TEST(Cli, SceneMeshNodesReadMeshFilesBesideTheScene) {
  // A scene file names a mesh by a path relative to its own folder: eight.off (genus 2),
  // scaled by 2, comes out closed with its genus and 8 times the volume.
  const std::string dir = output_path("scene_mesh");
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(data_path("eight.off"), dir + "/eight.off", std::filesystem::copy_options::overwrite_existing);
  const CliRun in = run("info " + data_path("eight.off") + " --json");
  ASSERT_EQ(in.status, 0) << in.err;
  const double volume = json::parse(in.out)["result"]["report"]["volume"];
  {
    std::ofstream(dir + "/scene.json") << R"({"op": "transform", "scale": 2, "child": {"op": "mesh", "mesh": "eight.off"}})";
  }
  CliRun r = run("implicit " + dir + "/scene.json " + output_path("scene_mesh.glb") + " --resolution 64 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const json rep = json::parse(r.out)["result"]["report"];
  EXPECT_EQ(rep["watertight"], true);
  EXPECT_EQ(rep["genus"], 2);
  EXPECT_EQ(rep["distance_bound"], true);
  const CliRun out = run("info " + output_path("scene_mesh.glb") + " --json");
  ASSERT_EQ(out.status, 0) << out.err;
  EXPECT_NEAR(json::parse(out.out)["result"]["report"]["volume"].get<double>(), 8 * volume, 0.03 * 8 * volume);
  // A level set morphs from a ball toward the mesh and takes its genus.
  const std::string morph = write_temp("morph_to_mesh.json", R"({"type": "levelset", "params": {"source": {"op": "sphere", "radius": 0.5},
      "bounds": {"min": [-1.3, -1.3, -1.3], "max": [1.3, 1.3, 1.3]}, "resolution": 48,
      "operations": [{"op": "morph", "time": 3, "target": {"op": "mesh", "mesh": ")" + data_path("eight.off") + R"("}}]}})");
  r = run("run " + morph + " -o " + output_path("morph_to_mesh.glb") + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["result"]["report"]["genus"], 2);
  EXPECT_NEAR(json::parse(r.out)["result"]["report"]["volume"].get<double>(), volume, 0.05 * volume);
  expect_bad(run("implicit " + write_temp("no_mesh.json", R"({"op": "mesh", "mesh": "nowhere.obj"})") + " " + output_path("i.glb")),
             "/params/scene/mesh: no mesh file 'nowhere.obj'");
  EXPECT_FALSE(std::filesystem::exists(output_path("i.glb")));
}

// The JSON chunk of a GLB file.
json glb_json(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0) return nullptr;
  std::uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 12, 4);
  return json::parse(bytes.substr(20, length));
}

TEST(Cli, LevelsetOperationsOnASceneGrid) {
  // A slab with a thin hole: closing fills it; the report has one entry per operation.
  const std::string spec = write_temp("levelset.json", R"({"source": {"op": "difference", "children": [
      {"op": "box", "min": [-0.7, -0.7, -0.2], "max": [0.7, 0.7, 0.2]},
      {"op": "cylinder", "axis": [0, 0, 1], "radius": 0.05}]},
    "operations": [{"op": "close", "distance": 0.12}, {"op": "reinitialize", "iterations": 10}],
    "slice": {"axis": "z", "position": 0}})");
  CliRun r = run("levelset " + spec + " " + output_path("levelset_closed.glb") + " --resolution 64 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const json rep = json::parse(r.out)["result"]["report"];
  // The slice: a PNG beside the GLB, and the same image on a textured quad inside it.
  std::ifstream png(output_path("levelset_closed.slice.png"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(png)), {});
  ASSERT_GT(bytes.size(), 33u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(bytes.substr(12, 4), "IHDR");
  const auto be32 = [&](std::size_t at) {
    return std::uint32_t((unsigned char)bytes[at]) << 24 | std::uint32_t((unsigned char)bytes[at + 1]) << 16 |
           std::uint32_t((unsigned char)bytes[at + 2]) << 8 | std::uint32_t((unsigned char)bytes[at + 3]);
  };
  EXPECT_EQ(be32(16), rep["slice"]["width"].get<std::uint32_t>());
  EXPECT_EQ(be32(20), rep["slice"]["height"].get<std::uint32_t>());
  const json doc = glb_json(output_path("levelset_closed.glb"));
  ASSERT_EQ(doc["images"].size(), 1u);
  EXPECT_EQ(doc["images"][0]["mimeType"], "image/png");
  EXPECT_EQ(doc["bufferViews"][doc["images"][0]["bufferView"].get<int>()]["byteLength"], bytes.size());
  EXPECT_EQ(rep["genus"], 0);
  EXPECT_EQ(rep["watertight"], true);
  EXPECT_EQ(rep["operations"].size(), 3u);
  EXPECT_LT(rep["active_blocks"].get<int>(), rep["total_blocks"].get<int>());
  expect_bad(run("levelset " + write_temp("bad_levelset.json", R"({"source": {"op": "sphere", "radius": 1}, "operations": [{"op": "advect", "time": 1}]})") +
                 " " + output_path("l.glb")),
             "/params/operations/0/velocity: is required");
  EXPECT_FALSE(std::filesystem::exists(output_path("l.glb")));
}

TEST(Cli, FluidExamplesPlayAsOneMeshPerFrame) {
  // Every shipped scene, short and coarse: finite reports, one node and mesh per frame, an
  // animation whose keys fall on the frames' times, and the last frame as the static mesh.
  const int frames = 12;
  for (const char* name : {"dam-break", "drop", "obstacle"}) {
    SCOPED_TRACE(name);
    const std::string out = output_path(std::string("fluid_") + name + ".glb");
    CliRun r = run("fluid " + std::string(FACET_SOURCE_DIR) + "/examples/fluid/" + name + ".json " + out +
                   " --frames " + std::to_string(frames) + " --resolution 24 --json --quiet");
    ASSERT_EQ(r.status, 0) << r.err;
    const json rep = json::parse(r.out)["result"]["report"];
    ASSERT_EQ(rep["per_frame"].size(), std::size_t(frames));
    for (const json& f : rep["per_frame"])
      for (const char* key : {"volume", "max_divergence", "max_speed", "time"}) ASSERT_TRUE(f[key].is_number()) << f.dump();  // NaN dumps as null
    EXPECT_EQ(rep["converged"], true);
    EXPECT_LT(std::abs(rep["largest_volume_change"].get<double>()), 0.05);
    const json doc = glb_json(out);
    ASSERT_TRUE(doc.is_object());
    ASSERT_EQ(doc["nodes"].size(), std::size_t(frames));
    ASSERT_EQ(doc["meshes"].size(), std::size_t(frames));
    for (int k = 0; k < frames; ++k) EXPECT_EQ(doc["nodes"][k]["extras"]["facet"]["frame"], k);
    ASSERT_EQ(doc["animations"].size(), 1u);
    const json& anim = doc["animations"][0];
    ASSERT_EQ(anim["channels"].size(), std::size_t(frames));
    const double fps = rep["fps"];
    for (int k = 0; k < frames; ++k) {
      const json& sampler = anim["samplers"][anim["channels"][k]["sampler"].get<int>()];
      EXPECT_EQ(sampler["interpolation"], "STEP");
      EXPECT_EQ(anim["channels"][k]["target"]["path"], "scale");
      EXPECT_NEAR(doc["accessors"][sampler["input"].get<int>()]["max"][0].get<double>(), frames / fps, 1e-5);
    }
    CliRun info = run("info " + out + " --json");
    ASSERT_EQ(info.status, 0) << info.err;
    // (stats count every face of the file; the analysis leaves out faces that Draco's
    // quantization made degenerate)
    EXPECT_EQ(json::parse(info.out)["result"]["stats"]["faces"], rep["per_frame"].back()["triangles"]);
  }
  expect_bad(run("fluid " + write_temp("bad_fluid.json", R"({"domain": {"max": [1, 0.05, 1], "resolution": 16}, "fluid": {"op": "sphere", "radius": 0.3}})") +
                 " " + output_path("f.glb")),
             "/params/domain/resolution");
  EXPECT_FALSE(std::filesystem::exists(output_path("f.glb")));
}

TEST(Cli, UsageAndJobErrors) {
  expect_bad(run("frobnicate"), "unknown command");
  expect_bad(run("info"), "info needs");
  expect_bad(run("convert a.obj"), "convert needs");
  expect_bad(run("convert " + data_path("fandisk.obj") + " out.xyz"), "unknown output format");
  expect_bad(run("convert " + data_path("fandisk.obj") + " " + output_path("x.glb") + " --position-bits 40"), "/params/position_bits");
  expect_bad(run("info /nonexistent/mesh.obj"), "cannot open");
  const std::string bad_json = write_temp("bad.json", "{\"type\": \"analyze\",");
  expect_bad(run("run " + bad_json), "bad.json: invalid JSON");
  const std::string bad_param = write_temp("bad_param.json", json{{"type", "analyze"}, {"input", {{"mesh", data_path("kitten.off")}}}, {"params", {{"curvature", "gauss"}, {"colour", 1}}}}.dump());
  const CliRun r = run("run " + bad_param);
  expect_bad(r, "/params/curvature: must be one of voronoi, barycentric");
  EXPECT_NE(r.err.find("/params/colour: unknown parameter"), std::string::npos);
  const std::string bad_type = write_temp("bad_type.json", R"({"type": "smooth"})");
  expect_bad(run("run " + bad_type), "unknown job type 'smooth'");
  const std::string no_mesh = write_temp("no_mesh.json", R"({"type": "analyze"})");
  expect_bad(run("run " + no_mesh), "/input/mesh: is required");
  EXPECT_EQ(run("--help").status, 0);
  expect_bad(run("frobnicate --help"), "unknown command 'frobnicate'");
  // Each command's own help: its usage lines, and the parameters of the job it runs.
  const CliRun help = run("decimate --help");
  EXPECT_EQ(help.status, 0) << help.err;
  EXPECT_NE(help.out.find("facet decimate IN OUT (--ratio R"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("quadric_ellipsoids"), std::string::npos) << help.out;
  EXPECT_EQ(help.out.find("facet subdivide"), std::string::npos) << help.out;
  for (const char* cmd : {"run", "info", "convert", "subdivide", "curve", "implicit", "levelset", "fluid", "job-types"}) {
    const CliRun h = run(std::string(cmd) + " -h");
    EXPECT_EQ(h.status, 0) << cmd << ": " << h.err;
    EXPECT_NE(h.out.find(std::string("facet ") + cmd), std::string::npos) << cmd << ": " << h.out;
  }
}

}  // namespace
}  // namespace facet
