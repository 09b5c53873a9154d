// Malformed files give InvalidInput naming the file and where, never a crash or a huge
// allocation.
#include <gtest/gtest.h>

#include <random>

#include "core/io/mesh_io.h"
#include "core/mesh/errors.h"
#include "tests/test_meshes.h"

namespace facet {
namespace {

using testing::data_path;

std::string error_of(std::string_view bytes, io::Format f, const std::string& name) {
  try {
    io::read_mesh(bytes, f, name);
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

void expect_error(std::string_view bytes, io::Format f, const std::string& name, const std::string& part) {
  const std::string msg = error_of(bytes, f, name);
  ASSERT_FALSE(msg.empty()) << name << " was accepted";
  EXPECT_NE(msg.find(name), std::string::npos) << msg;
  EXPECT_NE(msg.find(part), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << "not one line: " << msg;
}

TEST(BadInput, TruncatedBinaryPly) {
  const std::string good = io::write_mesh(testing::icosphere(1), io::Format::Ply);
  for (std::size_t cut : {good.size() - 1, good.size() - 20, good.size() / 2})
    expect_error(good.substr(0, cut), io::Format::Ply, "cut.ply", "byte");
}

TEST(BadInput, TruncatedBinaryStl) {
  const std::string good = io::read_file(data_path("icosahedron_binary.stl"));
  expect_error(good.substr(0, good.size() - 7), io::Format::Stl, "cut.stl", "triangles");
  expect_error(good.substr(0, 90), io::Format::Stl, "short.stl", "byte");
}

TEST(BadInput, PlyHeaderClaimingATrillionVertices) {
  const std::string p = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\n"
                        "property float y\nproperty float z\nend_header\n\x01\x02\x03\x04";
  expect_error(p, io::Format::Ply, "huge.ply", "1000000000000");
  const std::string a = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                        "element face 4000000000\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  expect_error(a, io::Format::Ply, "faces.ply", "4000000000");
}

TEST(BadInput, OffHeaderClaimingTooMuch) {
  expect_error("OFF\n900000000 900000000 0\n0 0 0\n", io::Format::Off, "huge.off", "900000000");
  const char bin[] = "OFF BINARY\n\xff\xff\xff\x0f\x01\0\0\0\0\0\0\0";
  expect_error(std::string(bin, sizeof bin - 1), io::Format::Off, "huge_bin.off", "do not fit");
}

TEST(BadInput, ObjBadSharpnessTags) {
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  expect_error(tri + "t crease 2/1/0 0 9 1.0\n", io::Format::Obj, "c.obj", "crease tag on edge (0, 9)");
  expect_error(tri + "t crease 2/1/0 0 1 -1\n", io::Format::Obj, "c.obj", "c.obj:5: sharpness must be");
  expect_error(tri + "t crease 1/1/0 0 1.0\n", io::Format::Obj, "c.obj", "needs 2/1/0");
  expect_error(tri + "t corner 1/1/0 0\n", io::Format::Obj, "c.obj", "missing sharpness");
  expect_error(tri + "t corner 1/1/0 7 2\n", io::Format::Obj, "c.obj", "corner tag on vertex 7");
}

TEST(BadInput, ObjFaceIndexOutOfRange) {
  expect_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", io::Format::Obj, "range.obj", "range.obj:4");
  expect_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", io::Format::Obj, "neg.obj", "out of range");
  expect_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", io::Format::Obj, "zero.obj", "out of range");
  expect_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/7\n", io::Format::Obj, "uv.obj", "texture coordinate index");
}

TEST(BadInput, NanCoordinates) {
  expect_error("v 0 nan 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", io::Format::Obj, "nan.obj", "nan.obj:1");
  expect_error("v 0 1e39 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", io::Format::Obj, "big.obj", "float");
  expect_error("OFF\n3 1 0\n0 0 inf\n1 0 0\n0 1 0\n3 0 1 2\n", io::Format::Off, "inf.off", "inf.off:3");
  std::string stl = io::read_file(data_path("icosahedron_binary.stl"));
  const float nan = std::nanf("");
  std::memcpy(stl.data() + 84 + 12, &nan, 4);
  expect_error(stl, io::Format::Stl, "nan.stl", "non-finite");
  std::string ply = io::write_mesh(testing::tetrahedron(), io::Format::Ply);
  std::memcpy(ply.data() + ply.find("end_header\n") + 11, &nan, 4);
  expect_error(ply, io::Format::Ply, "nan.ply", "non-finite");
}

TEST(BadInput, EmptyAndRandomFiles) {
  for (io::Format f : {io::Format::Unknown, io::Format::Obj, io::Format::Ply, io::Format::Stl, io::Format::Off, io::Format::Glb, io::Format::Gltf})
    expect_error("", f, "empty.mesh", "empty");
  std::mt19937 rng(42);
  for (int trial = 0; trial < 20; ++trial) {
    std::string junk(1 + rng() % 4096, '\0');
    for (char& c : junk) c = static_cast<char>(rng());
    const std::string msg = error_of(junk, io::Format::Unknown, "random.bin");
    EXPECT_FALSE(msg.empty());
    // Forced through every reader, random bytes must still fail cleanly.
    for (io::Format f : {io::Format::Obj, io::Format::Ply, io::Format::Stl, io::Format::Off, io::Format::Glb, io::Format::Gltf})
      EXPECT_FALSE(error_of(junk, f, "random.bin").empty()) << io::format_name(f);
  }
}

TEST(BadInput, CorruptGlb) {
  std::string glb = io::write_mesh(testing::icosphere(1), io::Format::Glb);
  expect_error(glb.substr(0, glb.size() / 2), io::Format::Glb, "cut.glb", "cut.glb");
  std::string flipped = glb;
  for (std::size_t i = flipped.size() - 40; i < flipped.size(); ++i) flipped[i] = static_cast<char>(~flipped[i]);
  // Either a clean error or a mesh; never a crash.
  (void)error_of(flipped, io::Format::Glb, "flipped.glb");
  io::WriteOptions plain;
  plain.draco = false;
  std::string p = io::write_mesh(testing::icosphere(1), io::Format::Gltf, plain);
  const auto at = p.find("\"count\":");
  ASSERT_NE(at, std::string::npos);
  p.replace(at, 8, "\"count\":99999999,\"x\":");
  expect_error(p, io::Format::Gltf, "count.gltf", "count.gltf");
}

TEST(BadInput, GltfExternalFilesAreRefusedFromMemory) {
  const std::string g = R"({"asset":{"version":"2.0"},"buffers":[{"uri":"/etc/passwd","byteLength":12}],
    "bufferViews":[{"buffer":0,"byteLength":12}],"accessors":[{"bufferView":0,"componentType":5126,"count":1,"type":"VEC3"}],
    "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}]})";
  expect_error(g, io::Format::Gltf, "ext.gltf", "ext.gltf");
}

}  // namespace
}  // namespace facet
