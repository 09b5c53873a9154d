#include "core/mesh/halfedge_mesh.h"

#include <gtest/gtest.h>

#include "core/analysis/topology.h"
#include "tests/test_meshes.h"

namespace facet {
namespace {

// The invariants every half-edge mesh must satisfy, however it was repaired.
void expect_consistent(const HalfedgeMesh& m) {
  for (Index h = 0; h < m.num_halfedges(); ++h) {
    ASSERT_NE(m.twin(h), h);
    ASSERT_EQ(m.twin(m.twin(h)), h);
    ASSERT_EQ(m.next(m.prev(h)), h);
    ASSERT_EQ(m.prev(m.next(h)), h);
    ASSERT_EQ(m.from(m.next(h)), m.to(h)) << "halfedge " << h;
    ASSERT_FALSE(m.is_boundary(h) && m.is_boundary(m.twin(h)));
    if (!m.is_boundary(h)) {
      ASSERT_EQ(m.face(m.next(h)), m.face(h));
    }
  }
  for (Index v = 0; v < m.num_vertices(); ++v) {
    const Index h = m.vertex_halfedge(v);
    ASSERT_EQ(m.from(h), v);
    // One fan per vertex: rotating from the stored halfedge visits every outgoing halfedge.
    std::size_t count = 0;
    Index g = h;
    do {
      ASSERT_EQ(m.from(g), v);
      g = m.rotate(g);
      ++count;
      ASSERT_LE(count, m.num_halfedges());
    } while (g != h);
  }
  std::vector<std::size_t> degree(m.num_vertices(), 0);
  for (Index h = 0; h < m.num_halfedges(); ++h) ++degree[m.from(h)];
  for (Index v = 0; v < m.num_vertices(); ++v) {
    std::size_t count = 0;
    Index g = m.vertex_halfedge(v);
    do {
      g = m.rotate(g);
      ++count;
    } while (g != m.vertex_halfedge(v));
    EXPECT_EQ(count, degree[v]) << "vertex " << v << " has more than one fan";
  }
}

TEST(HalfedgeMesh, TetrahedronIsClosed) {
  RepairReport r;
  const auto m = HalfedgeMesh::build(testing::tetrahedron(), &r);
  EXPECT_EQ(m.num_vertices(), 4u);
  EXPECT_EQ(m.num_edges(), 6u);
  EXPECT_EQ(m.num_faces(), 4u);
  EXPECT_EQ(m.num_boundary_halfedges(), 0u);
  EXPECT_TRUE(r.manifold_input());
  expect_consistent(m);
  const auto t = topology(m);
  EXPECT_EQ(t.euler, 2);
  EXPECT_EQ(t.genus, 0);
  EXPECT_TRUE(t.closed);
}

TEST(HalfedgeMesh, OpenFanHasOneBoundaryLoop) {
  Mesh fan;
  fan.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}};
  fan.add_face({0, 1, 2});
  fan.add_face({0, 2, 3});
  fan.add_face({0, 3, 4});
  const auto m = HalfedgeMesh::build(fan);
  expect_consistent(m);
  EXPECT_EQ(m.num_boundary_halfedges(), 5u);
  EXPECT_TRUE(m.is_boundary_vertex(0));
  const auto t = topology(m);
  EXPECT_EQ(t.boundary_loops, 1u);
  EXPECT_EQ(t.euler, 1);  // a disk
  EXPECT_EQ(t.genus, 0);
}

TEST(HalfedgeMesh, QuadsAndPentagonsKeepTheirSizes) {
  Mesh m = testing::torus(3, 1, 8, 6, /*triangles=*/false);
  m.positions.push_back({9, 9, 9});
  const auto h = HalfedgeMesh::build(m);
  expect_consistent(h);
  EXPECT_FALSE(h.is_triangle_mesh());
  for (Index f = 0; f < h.num_faces(); ++f) EXPECT_EQ(h.face_size(f), 4u);
  EXPECT_EQ(topology(h).genus, 1);
}

TEST(HalfedgeMesh, NonManifoldEdgeIsCut) {
  // Three triangles on one edge (0,1).
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  m.add_face({0, 1, 2});
  m.add_face({1, 0, 3});
  m.add_face({1, 0, 4});
  RepairReport r;
  const auto h = HalfedgeMesh::build(m, &r);
  expect_consistent(h);
  EXPECT_EQ(r.non_manifold_edges, 1u);
  EXPECT_FALSE(r.manifold_input());
  EXPECT_GT(r.vertices_added, 0u);
  EXPECT_EQ(h.num_faces(), 3u);
  const auto c = input_connectivity(h);
  EXPECT_EQ(c.shells, 1u);
  EXPECT_EQ(c.boundary_edges, 6u);
}

TEST(HalfedgeMesh, PinchedVertexIsSplit) {
  // Two tetrahedra sharing vertex 0 only.
  Mesh m = testing::tetrahedron();
  const Index base = 4;
  m.positions.push_back({3, 1, 1});
  m.positions.push_back({3, 3, 1});
  m.positions.push_back({3, 1, 3});
  for (auto f : std::vector<std::array<Index, 3>>{{0, base, base + 1}, {0, base + 1, base + 2}, {0, base + 2, base}, {base, base + 2, base + 1}})
    m.add_face({f[0], f[1], f[2]});
  RepairReport r;
  const auto h = HalfedgeMesh::build(m, &r);
  expect_consistent(h);
  EXPECT_EQ(r.non_manifold_vertices, 1u);
  EXPECT_EQ(r.vertices_added, 1u);
  EXPECT_EQ(h.num_vertices(), 8u);
  EXPECT_EQ(h.vertex_origin(7), 0u);
  EXPECT_EQ(topology(h).shells, 2u);        // two closed surfaces once split
  EXPECT_EQ(input_connectivity(h).shells, 1u);  // one piece as given
  EXPECT_TRUE(topology(h).closed);
}

TEST(HalfedgeMesh, InconsistentOrientationIsCut) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  m.add_face({0, 1, 2});
  m.add_face({1, 2, 3});  // runs along edge 1-2 in the same direction as the first face
  RepairReport r;
  const auto h = HalfedgeMesh::build(m, &r);
  expect_consistent(h);
  EXPECT_EQ(r.inconsistent_edges, 1u);
  EXPECT_EQ(h.num_boundary_halfedges(), 6u);
}

TEST(HalfedgeMesh, DegenerateFacesAndUnreferencedVerticesAreDropped) {
  Mesh m = testing::tetrahedron();
  m.positions.push_back({5, 5, 5});  // unreferenced
  m.add_face({0, 0, 1});             // repeated vertex
  RepairReport r;
  const auto h = HalfedgeMesh::build(m, &r);
  expect_consistent(h);
  EXPECT_EQ(r.degenerate_faces, 1u);
  EXPECT_EQ(r.unreferenced_vertices, 1u);
  EXPECT_EQ(h.num_faces(), 4u);
  EXPECT_EQ(h.num_vertices(), 4u);
  EXPECT_TRUE(r.manifold_input());
}

TEST(HalfedgeMesh, ClosedTriangleMeshFitsIn48BytesPerTriangle) {
  const auto h = HalfedgeMesh::build(testing::icosphere(5));
  const double per_triangle = double(h.memory_bytes()) / double(h.num_faces());
  EXPECT_LE(per_triangle, 48.0);
  EXPECT_GT(per_triangle, 24.0);  // at least the two halfedge arrays
}

TEST(HalfedgeMesh, PropertiesAreNamedArrays) {
  auto h = HalfedgeMesh::build(testing::tetrahedron());
  auto& w = h.vertex_property<double>("weight", 1.5);
  ASSERT_EQ(w.size(), 4u);
  w[2] = 7;
  EXPECT_EQ(h.vertex_property<double>("weight")[2], 7);
  EXPECT_TRUE(h.has_vertex_property("weight"));
  EXPECT_EQ(h.face_property<int>("label", 3).size(), 4u);
}

TEST(HalfedgeMesh, EveryTestMeshBuildsConsistently) {
  for (const auto& m : {testing::icosphere(2), testing::uv_sphere(8, 12), testing::torus(2, 0.5, 12, 8)})
    expect_consistent(HalfedgeMesh::build(m));
}

}  // namespace
}  // namespace facet
