#include "core/mesh/mesh_ops.h"

#include <gtest/gtest.h>

#include "core/mesh/errors.h"
#include "tests/test_meshes.h"

namespace facet {
namespace {

TEST(MeshOps, TriangulateKeepsAreaOfConcavePolygon) {
  // An L-shaped hexagon (concave): area 3.
  Mesh m;
  m.positions = {{0, 0, 0}, {2, 0, 0}, {2, 1, 0}, {1, 1, 0}, {1, 2, 0}, {0, 2, 0}};
  m.add_face({0, 1, 2, 3, 4, 5});
  const Mesh t = triangulate(m);
  ASSERT_EQ(t.num_faces(), 4u);
  double area = 0;
  for (std::size_t f = 0; f < t.num_faces(); ++f) {
    const Vec3d n = newell_normal(t, f);
    EXPECT_GT(n.z(), 0) << "triangle " << f << " flipped";
    area += 0.5 * n.norm();
  }
  EXPECT_NEAR(area, 3.0, 1e-12);
}

TEST(MeshOps, SurfaceBoundingBoxLeavesOutVerticesInNoFace) {
  Mesh m = testing::tetrahedron();
  m.positions.push_back(Vec3f(10, -20, 30));
  const BoundingBox all = bounding_box(m), surface = surface_bounding_box(m);
  EXPECT_EQ(all.max.z(), 30);
  EXPECT_EQ(surface.min, Vec3d(-1, -1, -1));
  EXPECT_EQ(surface.max, Vec3d(1, 1, 1));
  EXPECT_TRUE(surface_bounding_box(Mesh{}).empty());
}

TEST(MeshOps, ToPerVertexSplitsOnlyAtSeams) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  m.add_face({0, 1, 2});
  m.add_face({0, 2, 3});
  m.texcoords.values = {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0.5f, 0.5f}};
  m.texcoords.indices = {0, 1, 2, 4, 2, 3};  // vertex 0 has two UVs
  std::vector<Index> origin;
  const Mesh p = to_per_vertex(m, &origin);
  EXPECT_EQ(p.num_vertices(), 5u);
  EXPECT_FALSE(p.texcoords.per_corner());
  for (std::size_t c = 0; c < m.corners.size(); ++c) {
    EXPECT_EQ(origin[p.corners[c]], m.corners[c]);
    EXPECT_EQ(p.texcoords.values[p.corners[c]], m.texcoords.values[m.texcoords.indices[c]]);
  }
}

TEST(MeshOps, WeldMergesEqualPositionsOnly) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-0.0f, 0, 0}, {1, 0, 0}, {0, 0, 1}};
  m.add_face({0, 1, 2});
  m.add_face({3, 5, 4});
  m.normals.values.assign(6, Vec3f(0, 0, 1));
  EXPECT_EQ(weld_exact(m), 2u);
  EXPECT_EQ(m.num_vertices(), 4u);
  EXPECT_TRUE(m.normals.per_corner());
  EXPECT_NO_THROW(m.validate());
}

TEST(MeshOps, ValidateRejectsBadIndices) {
  Mesh m = testing::tetrahedron();
  m.corners[3] = 99;
  EXPECT_THROW(m.validate(), InvalidInput);
  Mesh n = testing::tetrahedron();
  n.positions[0].x() = std::nanf("");
  EXPECT_THROW(n.validate(), InvalidInput);
}

}  // namespace
}  // namespace facet
