#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/analysis/analyze.h"
#include "core/io/mesh_io.h"
#include "core/mesh/mesh_ops.h"
#include "tests/test_meshes.h"

namespace facet {
namespace {

using testing::data_path;

TEST(Readers, SniffFormats) {
  EXPECT_EQ(io::sniff_format("ply\nformat ascii 1.0\n"), io::Format::Ply);
  EXPECT_EQ(io::sniff_format("COFF\n1 0 0\n"), io::Format::Off);
  EXPECT_EQ(io::sniff_format("OFF BINARY\n"), io::Format::Off);
  EXPECT_EQ(io::sniff_format("# comment\nv 0 0 0\n"), io::Format::Obj);
  EXPECT_EQ(io::sniff_format("glTF\x02\0\0\0"), io::Format::Glb);
  EXPECT_EQ(io::sniff_format(" {\"asset\":{}}"), io::Format::Gltf);
  EXPECT_EQ(io::sniff_format("solid x\n facet normal 0 0 1\n"), io::Format::Stl);
  EXPECT_EQ(io::sniff_format("\x01\x02\x03 random"), io::Format::Unknown);
}

TEST(Readers, ObjKeepsPolygonsAndCornerAttributes) {
  const Mesh m = io::read_mesh_file(data_path("spot_control_mesh.obj"));
  EXPECT_EQ(m.num_vertices(), 188u);
  EXPECT_EQ(m.num_faces(), 180u);
  std::map<std::size_t, int> sizes;
  for (std::size_t f = 0; f < m.num_faces(); ++f) ++sizes[m.face_size(f)];
  EXPECT_EQ(sizes[3], 4);
  EXPECT_EQ(sizes[4], 160);
  EXPECT_EQ(sizes[5], 16);
  const Mesh cube = io::read_mesh_file(data_path("catmark_cube.obj"));
  EXPECT_EQ(cube.num_vertices(), 8u);
  EXPECT_TRUE(cube.texcoords.per_corner());
  EXPECT_EQ(cube.texcoords.values.size(), 14u);
  EXPECT_TRUE(cube.normals.per_corner());
}

TEST(Readers, ObjNegativeIndicesAndLines) {
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nl 1 2 3\ng group\ns off\nusemtl m\nt crease 2/1/0 1 2 4.0\n";
  const Mesh m = io::read_mesh(obj, io::Format::Obj, "neg.obj");
  ASSERT_EQ(m.num_faces(), 1u);
  EXPECT_EQ(m.corners, (std::vector<Index>{0, 1, 2}));
  ASSERT_EQ(m.polylines.size(), 1u);
  EXPECT_EQ(m.polylines[0].size(), 3u);
}

TEST(Readers, ObjCreaseAndCornerTagsRoundTrip) {
  const Mesh m = io::read_mesh_file(data_path("creased_cube.obj"));
  ASSERT_EQ(m.edge_sharpness.size(), 6u);
  EXPECT_EQ(m.edge_sharpness[2].a, 3u);
  EXPECT_EQ(m.edge_sharpness[2].b, 2u);
  EXPECT_FLOAT_EQ(m.edge_sharpness[2].sharpness, 0.5f);
  ASSERT_EQ(m.vertex_sharpness.size(), 2u);
  EXPECT_EQ(m.vertex_sharpness[0].v, 6u);
  EXPECT_FLOAT_EQ(m.vertex_sharpness[0].sharpness, 1.7f);
  const Mesh back = io::read_mesh(io::write_mesh(m, io::Format::Obj), io::Format::Obj, "back.obj");
  ASSERT_EQ(back.edge_sharpness.size(), 6u);
  EXPECT_FLOAT_EQ(back.edge_sharpness[5].sharpness, 3.3f);
  EXPECT_EQ(back.vertex_sharpness[1].v, 7u);
  // Other tags are skipped.
  const Mesh other = io::read_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nt interpolateboundary 1/0/0 2\nt hole 1/0/0 0\n", io::Format::Obj, "t.obj");
  EXPECT_TRUE(other.edge_sharpness.empty());
}

TEST(Readers, BunnyObjAndPlyGiveIdenticalAnalysis) {
  const Mesh a = io::read_mesh_file(data_path("stanford-bunny.obj"));
  const Mesh b = io::read_mesh_file(data_path("bun_zipper.ply"));
  // The OBJ copy prints fewer digits than the PLY: same topology, positions within 1e-6.
  ASSERT_EQ(a.num_vertices(), b.num_vertices());
  ASSERT_EQ(a.corners, b.corners);
  for (std::size_t i = 0; i < a.num_vertices(); ++i) ASSERT_LT((a.positions[i] - b.positions[i]).norm(), 1e-6f) << i;
  Progress p;
  const auto ra = analyze(a, {}, p).report, rb = analyze(b, {}, p).report;
  EXPECT_EQ(ra.vertices, rb.vertices);
  EXPECT_EQ(ra.edges, rb.edges);
  EXPECT_EQ(ra.faces, rb.faces);
  EXPECT_EQ(ra.shells, rb.shells);
  EXPECT_EQ(ra.boundary_loops, rb.boundary_loops);
  EXPECT_EQ(ra.boundary_edges, rb.boundary_edges);
  EXPECT_EQ(ra.genus, rb.genus);
  EXPECT_EQ(ra.unreferenced_vertices, rb.unreferenced_vertices);
  EXPECT_NEAR(ra.area, rb.area, 1e-5 * rb.area);
  EXPECT_NEAR(ra.volume, rb.volume, 1e-4 * rb.volume);
  EXPECT_NEAR(ra.total_gaussian, rb.total_gaussian, 1e-9);
}

TEST(Readers, StlAsciiAndBinaryWeldToTwelveVertices) {
  const Mesh a = io::read_mesh_file(data_path("icosahedron_ascii.stl"));
  const Mesh b = io::read_mesh_file(data_path("icosahedron_binary.stl"));
  EXPECT_EQ(a.num_vertices(), 12u);
  EXPECT_EQ(b.num_vertices(), 12u);
  EXPECT_EQ(a.num_faces(), 20u);
  EXPECT_EQ(b.num_faces(), 20u);
  io::ReadOptions raw;
  raw.weld = false;
  EXPECT_EQ(io::read_mesh(io::read_file(data_path("icosahedron_binary.stl")), io::Format::Stl, "x.stl", raw).num_vertices(), 60u);
}

TEST(Readers, OffVariants) {
  const Mesh bin = io::read_mesh_file(data_path("fairing-cross.off"));  // pmp binary OFF
  EXPECT_EQ(bin.num_vertices(), 4983u);
  EXPECT_EQ(bin.num_faces(), 9762u);
  const Mesh coff = io::read_mesh_file(data_path("cube_vc.off"));
  EXPECT_EQ(coff.num_vertices(), 26u);
  ASSERT_EQ(coff.colors.values.size(), 26u);
  EXPECT_FLOAT_EQ(coff.colors.values[4].y(), 11.0f / 255.0f);
  // Geomview's big-endian binary OFF with per-face colour counts.
  std::string g = "OFF BINARY\n";
  auto be32 = [&](std::uint32_t x) { for (int s = 24; s >= 0; s -= 8) g.push_back(char((x >> s) & 0xff)); };
  auto bef = [&](float f) { std::uint32_t u; std::memcpy(&u, &f, 4); be32(u); };
  be32(3); be32(1); be32(0);
  for (float f : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) bef(f);
  be32(3); be32(0); be32(1); be32(2); be32(0);
  const Mesh geo = io::read_mesh(g, io::Format::Off, "geomview.off");
  EXPECT_EQ(geo.num_vertices(), 3u);
  EXPECT_EQ(geo.corners, (std::vector<Index>{0, 1, 2}));
}

TEST(Readers, PlyBinaryBigEndianAndStrips) {
  std::string p = "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
                  "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                  "element tristrips 1\nproperty list int int vertex_indices\nend_header\n";
  auto be = [&](const void* src, int n) { for (int i = n - 1; i >= 0; --i) p.push_back(static_cast<const char*>(src)[i]); };
  const double xyz[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  for (auto& v : xyz) {
    for (double c : v) be(&c, 8);
    p += "\xff\x80";
    p.push_back('\0');
  }
  const std::int32_t strip[] = {5, 0, 1, 2, 3, -1};
  for (std::int32_t x : strip) be(&x, 4);
  const Mesh m = io::read_mesh(p, io::Format::Unknown, "strip.ply");
  ASSERT_EQ(m.num_faces(), 2u);
  EXPECT_EQ(m.corners, (std::vector<Index>{0, 1, 2, 2, 1, 3}));
  ASSERT_EQ(m.colors.values.size(), 4u);
  EXPECT_FLOAT_EQ(m.colors.values[0].x(), 1.0f);
}

TEST(Readers, GlbDracoAndPlainBoxAgree) {
  const Mesh plain = io::read_mesh_file(data_path("Box.glb"));
  const Mesh draco = io::read_mesh_file(data_path("Box_Draco.glb"));
  EXPECT_EQ(plain.num_vertices(), 8u);
  EXPECT_EQ(draco.num_vertices(), 8u);
  EXPECT_EQ(plain.num_faces(), 12u);
  EXPECT_EQ(draco.num_faces(), 12u);
  const BoundingBox a = bounding_box(plain), b = bounding_box(draco);
  EXPECT_NEAR((a.min - b.min).norm(), 0, 1e-3);
  EXPECT_NEAR((a.max - b.max).norm(), 0, 1e-3);
  EXPECT_TRUE(plain.normals.per_corner());  // split normals kept per corner after welding
}

TEST(Readers, DuckHasUvsAndNormals) {
  const Mesh duck = io::read_mesh_file(data_path("Duck.glb"));
  EXPECT_EQ(duck.num_vertices(), 2108u);
  EXPECT_EQ(duck.num_faces(), 4212u);
  EXPECT_FALSE(duck.texcoords.empty());
  EXPECT_FALSE(duck.normals.empty());
}

}  // namespace
}  // namespace facet
