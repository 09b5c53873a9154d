#include <draco/compression/decode.h>
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stb_image.h>

#include "core/analysis/analyze.h"
#include "core/io/mesh_io.h"
#include "core/io/png.h"
#include "core/mesh/mesh_ops.h"
#include "tests/test_meshes.h"

namespace facet {
namespace {

using json = nlohmann::json;
using testing::data_path;
using testing::output_path;

struct Glb {
  json doc;
  std::string bin;
};

Glb parse_glb(const std::string& bytes) {
  Glb g;
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  std::uint32_t version, total, jlen, blen;
  std::memcpy(&version, bytes.data() + 4, 4);
  std::memcpy(&total, bytes.data() + 8, 4);
  std::memcpy(&jlen, bytes.data() + 12, 4);
  EXPECT_EQ(version, 2u);
  EXPECT_EQ(total, bytes.size());
  EXPECT_EQ(bytes.substr(16, 4), "JSON");
  EXPECT_EQ(jlen % 4, 0u);
  g.doc = json::parse(bytes.substr(20, jlen));
  const std::size_t b = 20 + jlen;
  std::memcpy(&blen, bytes.data() + b, 4);
  EXPECT_EQ(bytes.substr(b + 4, 4), std::string("BIN\0", 4));
  EXPECT_EQ(blen % 4, 0u);
  EXPECT_EQ(g.doc["buffers"][0]["byteLength"].get<std::size_t>(), blen);
  g.bin = bytes.substr(b + 8, blen);
  return g;
}

// Decodes the Draco payload of every primitive and checks that the accessors state the
// decoded counts and bounds (which the Khronos validator cannot see).
void expect_draco_matches_accessors(const std::string& bytes) {
  const Glb g = parse_glb(bytes);
  const json& d = g.doc;
  ASSERT_TRUE(d.contains("extensionsRequired"));
  EXPECT_EQ(d["extensionsRequired"][0], "KHR_draco_mesh_compression");
  EXPECT_EQ(d["extensionsUsed"][0], "KHR_draco_mesh_compression");
  for (const json& prim : d["meshes"][0]["primitives"]) {
    if (prim["mode"] != 4) continue;
    const json& ext = prim["extensions"]["KHR_draco_mesh_compression"];
    const json& view = d["bufferViews"][ext["bufferView"].get<int>()];
    EXPECT_FALSE(view.contains("byteStride"));
    EXPECT_FALSE(view.contains("target"));
    draco::DecoderBuffer buf;
    buf.Init(g.bin.data() + view["byteOffset"].get<std::size_t>(), view["byteLength"].get<std::size_t>());
    draco::Decoder dec;
    auto st = dec.DecodeMeshFromBuffer(&buf);
    ASSERT_TRUE(st.ok());
    auto mesh = std::move(st).value();
    const json& idx = d["accessors"][prim["indices"].get<int>()];
    EXPECT_FALSE(idx.contains("bufferView"));
    EXPECT_EQ(idx["count"].get<std::size_t>(), 3 * mesh->num_faces());
    for (auto it = prim["attributes"].begin(); it != prim["attributes"].end(); ++it) {
      const json& acc = d["accessors"][it.value().get<int>()];
      EXPECT_FALSE(acc.contains("bufferView"));
      EXPECT_EQ(acc["count"].get<std::size_t>(), mesh->num_points()) << it.key();
      const auto* pa = mesh->GetAttributeByUniqueId(ext["attributes"][it.key()].get<std::uint32_t>());
      ASSERT_NE(pa, nullptr) << it.key();
      if (it.key() == "POSITION") {
        EXPECT_EQ(pa->attribute_type(), draco::GeometryAttribute::POSITION);
        Vec3f lo = Vec3f::Constant(INFINITY), hi = Vec3f::Constant(-INFINITY);
        for (draco::PointIndex i(0); i < mesh->num_points(); ++i) {
          Vec3f p;
          pa->ConvertValue<float>(pa->mapped_index(i), 3, p.data());
          lo = lo.cwiseMin(p);
          hi = hi.cwiseMax(p);
        }
        for (int k = 0; k < 3; ++k) {
          EXPECT_EQ(acc["min"][k].get<float>(), lo[k]);
          EXPECT_EQ(acc["max"][k].get<float>(), hi[k]);
        }
      }
    }
  }
}

// Every vertex of `a` has a vertex of `b` within `tol` (brute force; small meshes only).
double max_nearest_distance(const Mesh& a, const Mesh& b) {
  double worst = 0;
  for (const Vec3f& p : a.positions) {
    double best = INFINITY;
    for (const Vec3f& q : b.positions) best = std::min(best, double((p - q).norm()));
    worst = std::max(worst, best);
  }
  return worst;
}

TEST(Writers, ObjToDracoGlbRoundTrip) {
  const Mesh in = io::read_mesh_file(data_path("spot_triangulated.obj"));
  io::write_mesh_file(in, output_path("spot_draco.glb"));
  const std::string bytes = io::read_file(output_path("spot_draco.glb"));
  expect_draco_matches_accessors(bytes);
  const Mesh back = io::read_mesh_file(output_path("spot_draco.glb"));
  EXPECT_EQ(back.num_vertices(), in.num_vertices());
  EXPECT_EQ(back.num_faces(), in.num_faces());
  EXPECT_FALSE(back.texcoords.empty());
  EXPECT_FALSE(back.normals.empty());
  // Within the 14-bit quantization step of the largest extent.
  const BoundingBox box = bounding_box(in);
  const double step = box.diagonal().maxCoeff() / ((1 << 14) - 1);
  EXPECT_LE(max_nearest_distance(in, back), step);
  EXPECT_LE(max_nearest_distance(back, in), step);
}

TEST(Writers, DracoRespectsPositionBits) {
  const Mesh in = testing::icosphere(3);
  io::WriteOptions coarse;
  coarse.position_bits = 8;
  const std::string small = io::write_mesh(in, io::Format::Glb, coarse);
  const std::string fine = io::write_mesh(in, io::Format::Glb, {});
  EXPECT_LT(small.size(), fine.size());
  const Mesh back = io::read_mesh(small, io::Format::Glb, "coarse.glb");
  EXPECT_LE(max_nearest_distance(in, back), 2.0 / 255 * 0.5 * std::sqrt(3.0) + 1e-6);
}

TEST(Writers, PlainFormatsRoundTripExactly) {
  Mesh in = io::read_mesh_file(data_path("spot_control_mesh.obj"));  // polygons, UVs
  for (io::Format f : {io::Format::Obj, io::Format::Ply, io::Format::Off}) {
    const Mesh back = io::read_mesh(io::write_mesh(in, f), f, "rt");
    EXPECT_EQ(back.num_faces(), in.num_faces()) << io::format_name(f);
    for (std::size_t i = 0; i < in.num_faces(); ++i) ASSERT_EQ(back.face_size(i), in.face_size(i));
    Progress p;
    const auto a = analyze(in, {}, p).report, b = analyze(back, {}, p).report;
    EXPECT_EQ(a.area, b.area) << io::format_name(f);
    EXPECT_EQ(a.genus, b.genus);
    if (f == io::Format::Obj) {
      EXPECT_EQ(back.positions, in.positions);
      EXPECT_EQ(back.texcoords.values, in.texcoords.values);
      EXPECT_EQ(back.texcoords.indices, in.texcoords.indices);
    }
  }
  // STL and plain GLB triangulate; welding brings back the vertices.
  for (io::Format f : {io::Format::Stl, io::Format::Glb, io::Format::Gltf}) {
    io::WriteOptions o;
    o.draco = false;
    const Mesh back = io::read_mesh(io::write_mesh(in, f, o), f, "rt");
    EXPECT_EQ(back.num_vertices(), in.num_vertices()) << io::format_name(f);
    EXPECT_EQ(back.num_faces(), triangulate(in).num_faces());
    EXPECT_EQ(bounding_box(back).min, bounding_box(in).min);
  }
}

TEST(Writers, GlbOutputsForTheValidator) {
  // Written for tests/node/validate.mjs: plain, Draco, colours, polylines, polygons, report.
  io::WriteOptions plain;
  plain.draco = false;
  io::write_mesh_file(testing::icosphere(2), output_path("icosphere_plain.glb"), plain);
  io::write_mesh_file(io::read_mesh_file(data_path("Duck.glb")), output_path("duck_draco.glb"));
  io::write_mesh_file(io::read_mesh_file(data_path("spot_quadrangulated.obj")), output_path("spot_quads.glb"));
  io::write_mesh_file(io::read_mesh_file(data_path("teapot.obj")), output_path("teapot.glb"));
  Progress p;
  AnalyzeOptions o;
  o.color_by = ColorBy::Gaussian;
  const Mesh colored = analyze(io::read_mesh_file(data_path("kitten.off")), o, p).mesh;
  io::WriteOptions with_report;
  with_report.extras_json = R"({"facet":{"type":"analyze","report":{"genus":1}}})";
  io::write_mesh_file(colored, output_path("kitten_colors.glb"), with_report);
  io::write_mesh_file(colored, output_path("kitten_colors_plain.glb"), plain);
  Mesh lines;
  lines.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 1}};
  lines.polylines = {{0, 1, 2, 3}};
  io::write_mesh_file(lines, output_path("polyline.glb"));
  for (const char* f : {"kitten_colors.glb", "duck_draco.glb", "spot_quads.glb", "teapot.glb"})
    expect_draco_matches_accessors(io::read_file(output_path(f)));
  const Glb g = parse_glb(io::read_file(output_path("kitten_colors.glb")));
  EXPECT_EQ(g.doc["asset"]["extras"]["facet"]["report"]["genus"], 1);
  const Glb l = parse_glb(io::read_file(output_path("polyline.glb")));
  EXPECT_EQ(l.doc["meshes"][0]["primitives"][0]["mode"], 3);
  EXPECT_FALSE(l.doc.contains("extensionsUsed"));
}

TEST(Writers, AtomicWriteLeavesNoPartialFile) {
  const std::string path = output_path("not_written.glb");
  std::remove(path.c_str());
  Mesh empty;
  EXPECT_THROW(io::write_mesh_file(empty, path), InvalidInput);
  EXPECT_FALSE(std::ifstream(path).good());
  EXPECT_THROW(io::write_mesh_file(testing::tetrahedron(), output_path("x.unknown")), InvalidInput);
}

TEST(Writers, PngRoundTripsItsPixels) {
  // An image with every channel varying (alpha too), decoded again by stb_image.
  const int w = 37, h = 11;
  std::vector<std::uint8_t> rgba(std::size_t(w) * h * 4);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = &rgba[(std::size_t(y) * w + x) * 4];
      p[0] = std::uint8_t(7 * x), p[1] = std::uint8_t(23 * y), p[2] = std::uint8_t(x * y), p[3] = std::uint8_t(255 - 3 * x - y);
    }
  const std::string png = io::encode_png(rgba, w, h);
  ASSERT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  int dw = 0, dh = 0, channels = 0;
  stbi_uc* back = stbi_load_from_memory(reinterpret_cast<const stbi_uc*>(png.data()), int(png.size()), &dw, &dh, &channels, 4);
  ASSERT_NE(back, nullptr) << stbi_failure_reason();
  EXPECT_EQ(dw, w);
  EXPECT_EQ(dh, h);
  EXPECT_EQ(channels, 4);
  EXPECT_EQ(std::memcmp(back, rgba.data(), rgba.size()), 0);
  stbi_image_free(back);
  EXPECT_THROW(io::encode_png(rgba, w + 1, h), std::invalid_argument);
  EXPECT_THROW(io::encode_png({}, 0, 0), std::invalid_argument);
}

}  // namespace
}  // namespace facet
