#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <set>

#include "core/analysis/analyze.h"
#include "core/analysis/distance.h"
#include "core/io/mesh_io.h"
#include "core/implicit/marching_cubes.h"
#include "core/implicit/scene.h"
#include "core/mesh/errors.h"
#include "core/mesh/halfedge_mesh.h"
#include "core/mesh/mesh_ops.h"
#include "tests/test_meshes.h"

namespace facet::implicit {
namespace {

constexpr double kPi = std::numbers::pi;

AnalysisReport report_of(const Mesh& m) {
  Progress p;
  return analyze(m, {}, p).report;
}

Mesh extract(const Node& n, const BoundingBox& box, int resolution, ExtractStats* stats = nullptr) {
  Progress p;
  return marching_cubes(n, make_grid(box, resolution), 0.0, 1e-4, p, stats);
}

BoundingBox padded(const Node& n, double pad) {
  BoundingBox b = *n.bounds();
  b.min -= Vec3d::Constant(pad);
  b.max += Vec3d::Constant(pad);
  return b;
}

// Edges (as sorted vertex pairs) with their face counts.
std::map<std::pair<Index, Index>, int> edge_counts(const Mesh& m) {
  std::map<std::pair<Index, Index>, int> count;
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    const auto t = m.face(f);
    for (int k = 0; k < 3; ++k) ++count[std::minmax(t[k], t[(k + 1) % 3])];
  }
  return count;
}

void expect_clean(const Mesh& m) {
  std::set<std::array<float, 3>> seen;
  for (const auto& p : m.positions) ASSERT_TRUE(seen.insert({p.x(), p.y(), p.z()}).second) << "duplicate vertex";
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    const auto t = m.face(f);
    const Vec3d a = m.positions[t[0]].cast<double>(), b = m.positions[t[1]].cast<double>(), c = m.positions[t[2]].cast<double>();
    ASSERT_GT((b - a).cross(c - a).norm(), 0.0) << "degenerate triangle " << f;
  }
}

TEST(MarchingCubes, EverySingleCellCaseIsBoundedByTheCellFaces) {
  for (int config = 0; config < 256; ++config) {
    SCOPED_TRACE(config);
    Grid g;
    g.samples = {2, 2, 2};
    float v[8];
    for (int c = 0; c < 8; ++c) v[c] = (config >> c & 1) ? -1.0f : 1.0f;
    Progress p;
    const Mesh m = marching_cubes(v, g, 0.0, p);
    EXPECT_EQ(m.num_faces(), case_triangles(config).size());
    if (config == 0 || config == 255) {
      EXPECT_EQ(m.num_faces(), 0u);
    }
    // Every edge used once is a boundary segment and must lie in one face of the cell.
    for (const auto& [e, n] : edge_counts(m)) {
      ASSERT_LE(n, 2);
      if (n == 2) continue;
      const Vec3f a = m.positions[e.first], b = m.positions[e.second];
      bool on_face = false;
      for (int axis = 0; axis < 3; ++axis)
        for (float side : {0.0f, 1.0f}) on_face |= a[axis] == side && b[axis] == side;
      ASSERT_TRUE(on_face);
    }
  }
}

TEST(MarchingCubes, EveryPairOfAdjacentCellsMatchesOnTheSharedFace) {
  // Two cells side by side along each axis, all 2^12 sign patterns: no boundary segment may
  // lie on the shared face (that would be a crack).
  for (int axis = 0; axis < 3; ++axis) {
    Grid g;
    g.samples = {2, 2, 2};
    g.samples[axis] = 3;
    for (int pattern = 0; pattern < 4096; ++pattern) {
      float v[12];
      for (int s = 0; s < 12; ++s) v[s] = (pattern >> s & 1) ? -1.0f : 1.0f;
      Progress p;
      const Mesh m = marching_cubes(v, g, 0.0, p);
      for (const auto& [e, n] : edge_counts(m)) {
        ASSERT_LE(n, 2) << "pattern " << pattern;
        if (n == 2) continue;
        const Vec3f a = m.positions[e.first], b = m.positions[e.second];
        ASSERT_FALSE(a[axis] == 1.0f && b[axis] == 1.0f) << "crack on the shared face, axis " << axis << " pattern " << pattern;
      }
    }
  }
}

TEST(MarchingCubes, RandomFieldsGiveClosedManifolds) {
  // Random signs inside an all-outside border: every ambiguity at once, and the result
  // must still be a closed 2-manifold (edges and vertices).
  std::mt19937 rng(42);
  for (int trial = 0; trial < 50; ++trial) {
    Grid g;
    g.samples = {9, 9, 9};
    std::vector<float> v(g.num_samples());
    for (int k = 0; k < 9; ++k)
      for (int j = 0; j < 9; ++j)
        for (int i = 0; i < 9; ++i) {
          const bool border = i == 0 || j == 0 || k == 0 || i == 8 || j == 8 || k == 8;
          v[(k * 9 + j) * 9 + i] = border ? 1.0f : std::uniform_real_distribution<float>(-1, 1)(rng);
        }
    Progress p;
    const Mesh m = marching_cubes(v.data(), g, 0.0, p);
    RepairReport rr;
    const HalfedgeMesh h = HalfedgeMesh::build(m, &rr);
    ASSERT_TRUE(rr.manifold_input()) << "trial " << trial;
    ASSERT_EQ(h.num_boundary_halfedges(), 0u) << "trial " << trial;
    for (const auto& [e, n] : edge_counts(m)) ASSERT_EQ(n, 2);
  }
}

TEST(MarchingCubes, SphereIsClosedWithAnalyticAreaAndVolume) {
  const auto s = sphere(Vec3d(0.1, -0.2, 0.3), 1.0);
  for (auto [res, tol] : {std::pair{64, 0.01}, std::pair{128, 0.003}}) {
    SCOPED_TRACE(res);
    const Mesh m = extract(*s, padded(*s, 0.1), res);
    const AnalysisReport r = report_of(m);
    EXPECT_TRUE(r.closed);
    EXPECT_TRUE(r.manifold);
    EXPECT_EQ(r.genus, 0);
    EXPECT_EQ(r.shells, 1u);
    EXPECT_NEAR(r.area, 4 * kPi, tol * 4 * kPi);
    EXPECT_NEAR(r.volume, 4.0 / 3.0 * kPi, tol * 4.0 / 3.0 * kPi);
    expect_clean(m);
    // Normals from the gradient point outwards.
    ASSERT_EQ(m.normals.values.size(), m.num_vertices());
    for (std::size_t v = 0; v < m.num_vertices(); ++v)
      ASSERT_GT(m.normals.values[v].dot((m.positions[v] - Vec3f(0.1f, -0.2f, 0.3f)).normalized()), 0.99f);
  }
}

TEST(MarchingCubes, TorusHasGenusOneAndAnalyticMeasures) {
  const double R = 1.0, r = 0.35;
  const auto t = torus(Vec3d::Zero(), R, r, Vec3d(1, 2, 3));
  for (auto [res, tol] : {std::pair{64, 0.01}, std::pair{128, 0.003}}) {
    SCOPED_TRACE(res);
    const Mesh m = extract(*t, padded(*t, 0.05), res);
    const AnalysisReport a = report_of(m);
    EXPECT_TRUE(a.closed);
    EXPECT_EQ(a.genus, 1);
    EXPECT_NEAR(a.area, 4 * kPi * kPi * R * r, tol * 4 * kPi * kPi * R * r);
    EXPECT_NEAR(a.volume, 2 * kPi * kPi * R * r * r, tol * 2 * kPi * kPi * R * r * r);
    expect_clean(m);
  }
}

TEST(MarchingCubes, CsgOfTwoSpheresHasTheFormulaVolume) {
  const double r = 1, d = 1.2;
  const double sphere_v = 4.0 / 3.0 * kPi, lens = kPi * (4 * r + d) * (2 * r - d) * (2 * r - d) / 12;
  const auto a = sphere(Vec3d::Zero(), r), b = sphere(Vec3d(d, 0, 0), r);
  struct Case {
    NodePtr node;
    double volume;
    long long genus;
  };
  const Case cases[] = {{csg_union({a, b}), 2 * sphere_v - lens, 0},
                        {csg_intersection({a, b}), lens, 0},
                        {csg_difference({a, b}), sphere_v - lens, 0}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.node->kind());
    const Mesh m = extract(*c.node, padded(*csg_union({a, b}), 0.1), 128);
    const AnalysisReport rep = report_of(m);
    EXPECT_TRUE(rep.closed);
    EXPECT_EQ(rep.genus, c.genus);
    EXPECT_NEAR(rep.volume, c.volume, 0.005 * c.volume);
  }
  // A box with a hole drilled through: genus 1.
  const auto drilled = csg_difference({box(Vec3d(-1, -1, -1), Vec3d(1, 1, 1)), cylinder(Vec3d::Zero(), Vec3d(0, 0, 1), 0.4, 0)});
  const AnalysisReport rep = report_of(extract(*drilled, padded(*drilled, 0.1), 64));
  EXPECT_TRUE(rep.closed);
  EXPECT_EQ(rep.genus, 1);
  // Disjoint spheres: two shells.
  EXPECT_EQ(report_of(extract(*csg_union({a, sphere(Vec3d(3, 0, 0), r)}), BoundingBox{Vec3d(-1.2, -1.2, -1.2), Vec3d(4.2, 1.2, 1.2)}, 96)).shells, 2u);
}

// The largest angle between the normals of two adjacent vertices, degrees.
double max_normal_jump(const Mesh& m) {
  double worst = 0;
  for (const auto& [e, n] : edge_counts(m)) {
    const Vec3f a = m.normals.values[e.first], b = m.normals.values[e.second];
    worst = std::max(worst, std::acos(std::clamp(double(a.dot(b)), -1.0, 1.0)) * 180 / kPi);
  }
  return worst;
}

TEST(MarchingCubes, BlendIsSmoothAndBetweenTheUnionAndItsReach) {
  const auto a = sphere(Vec3d(-0.8, 0, 0), 1), b = sphere(Vec3d(0.8, 0, 0), 1);
  const double p = 8;
  const auto blended = blend(BlendMode::Union, p, {a, b});
  const auto united = csg_union({a, b});
  const BoundingBox box = padded(*blended, 0.1);
  const Mesh mb = extract(*blended, box, 96), mu = extract(*united, box, 96);
  EXPECT_TRUE(report_of(mb).closed);
  // The plain union has a crease where the spheres meet; the blend does not.
  EXPECT_GT(max_normal_jump(mu), 30.0);
  EXPECT_LT(max_normal_jump(mb), 15.0);
  // The blended surface lies outside the union and within log(2)/p of it.
  const double h = box.diagonal().maxCoeff() / 96;
  for (const auto& v : mb.positions) {
    const double u = united->value(v.cast<double>());
    ASSERT_GE(u, -h * 0.05);
    ASSERT_LE(u, std::log(2.0) / p + h * 0.05);
  }
  EXPECT_GT(report_of(mb).volume, report_of(mu).volume);
}

TEST(Scene, TransformedQuadricEqualsTheQuadricOnTransformedPoints) {
  Eigen::Matrix4d q = Eigen::Matrix4d::Zero();
  q.diagonal() << 1 / 4.0, 1.0, 1 / 9.0, -1;  // ellipsoid with semi-axes 2, 1, 3
  const Eigen::Matrix4d m = affine_matrix(Vec3d(1, -2, 0.5), Vec3d(30, -45, 10), Vec3d(1.5, 0.7, 2));
  const auto base = quadric(q);
  const auto moved = transform(base, m);
  EXPECT_EQ(moved->kind(), "quadric");  // folded into the matrix once
  const Eigen::Matrix4d inv = m.inverse();
  for (int i = 0; i < 50; ++i) {
    const Vec3d p = Vec3d::Random() * 4;
    const Vec3d back = (inv * p.homogeneous()).head<3>();
    EXPECT_NEAR(moved->value(p), base->value(back), 1e-9 * (1 + std::abs(base->value(back))));
  }
  // Its box holds the whole transformed ellipsoid.
  const auto bounds = moved->bounds();
  ASSERT_TRUE(bounds.has_value());
  const Mesh mesh = extract(*moved, padded(*moved, 0.1), 64);
  EXPECT_TRUE(report_of(mesh).closed);
  // Transforms of transforms fold into one; similarity transforms keep distances exact.
  const auto s = transform(transform(sphere(Vec3d::Zero(), 1), affine_matrix(Vec3d(1, 0, 0), Vec3d::Zero(), Vec3d::Ones())),
                           affine_matrix(Vec3d::Zero(), Vec3d(0, 0, 90), Vec3d::Constant(2)));
  EXPECT_EQ(s->kind(), "transform(sphere)");
  EXPECT_NEAR(s->value(Vec3d(0, 2, 0)), -2.0, 1e-12);  // centre moved to (0, 2, 0), radius 2
  EXPECT_NEAR(s->value(Vec3d(0, 5, 0)), 1.0, 1e-12);
  EXPECT_TRUE(s->is_distance_bound());
}

TEST(Scene, PrimitivesAreExactDistances) {
  const auto b = box(Vec3d(-1, -1, -1), Vec3d(1, 1, 1));
  EXPECT_NEAR(b->value(Vec3d(2, 0, 0)), 1, 1e-12);
  EXPECT_NEAR(b->value(Vec3d(2, 2, 0)), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(b->value(Vec3d(0.5, 0, 0)), -0.5, 1e-12);
  const auto c = cylinder(Vec3d::Zero(), Vec3d(0, 0, 1), 1, 2);
  EXPECT_NEAR(c->value(Vec3d(0, 0, 3)), 2, 1e-12);
  EXPECT_NEAR(c->value(Vec3d(3, 0, 0)), 2, 1e-12);
  const auto k = cone(Vec3d::Zero(), Vec3d(0, 0, 1), 1, 1);
  EXPECT_NEAR(k->value(Vec3d(0, 0, 2)), 1, 1e-12);      // above the apex
  EXPECT_NEAR(k->value(Vec3d(0, 0, -0.5)), 0.5, 1e-12);  // below the base
  EXPECT_LT(k->value(Vec3d(0, 0, 0.3)), 0);
  const auto pl = plane(Vec3d(0, 0, 2), 2);  // z ≤ 1
  EXPECT_NEAR(pl->value(Vec3d(5, 5, 3)), 2, 1e-12);
  // Mean curvature of a sphere of radius 2 is 1/2; the box's bounds are its own.
  EXPECT_NEAR(mean_curvature(*sphere(Vec3d::Zero(), 2), Vec3d(2, 0, 0), 1e-3), 0.5, 1e-4);
  EXPECT_NEAR(mean_curvature(*csg_union({sphere(Vec3d::Zero(), 2), box(Vec3d(5, 5, 5), Vec3d(6, 6, 6))}), Vec3d(0, 2, 0), 1e-3), 0.5, 1e-3);
  EXPECT_THROW(sphere(Vec3d::Zero(), -1), InvalidInput);
  EXPECT_THROW(box(Vec3d::Zero(), Vec3d(1, 0, 1)), InvalidInput);
  EXPECT_THROW(transform(sphere(Vec3d::Zero(), 1), Eigen::Matrix4d::Zero()), InvalidInput);
  EXPECT_THROW(blend(BlendMode::Union, 0, {b}), InvalidInput);
}

TEST(MarchingCubes, GyroidInteriorEdgesHaveTwoFaces) {
  const auto g = gyroid(1.0);
  const BoundingBox box{Vec3d::Constant(-2 * kPi), Vec3d::Constant(2 * kPi)};
  const Mesh m = extract(*g, box, 128);
  ASSERT_GT(m.num_faces(), 100000u);
  const double eps = 1e-4;
  auto on_boundary = [&](const Vec3f& p) {
    for (int a = 0; a < 3; ++a)
      if (std::abs(std::abs(p[a]) - 2 * kPi) < eps) return true;
    return false;
  };
  std::size_t boundary = 0;
  for (const auto& [e, n] : edge_counts(m)) {
    ASSERT_LE(n, 2);
    if (n == 1) {
      ++boundary;
      ASSERT_TRUE(on_boundary(m.positions[e.first]) && on_boundary(m.positions[e.second]));
    }
  }
  EXPECT_GT(boundary, 0u);
  RepairReport rr;
  HalfedgeMesh::build(m, &rr);
  EXPECT_TRUE(rr.manifold_input());
}

TEST(MarchingCubes, SkippingEmptySpaceSamplesLittleAndChangesNothing) {
  // An exact distance, and bounds from CSG, a blend and a rotation of them.
  const auto blob = blend(BlendMode::Union, 6, {sphere(Vec3d(-0.6, 0, 0), 1), sphere(Vec3d(0.8, 0, 0), 0.8)});
  const auto drill = transform(cylinder(Vec3d::Zero(), Vec3d(0, 0, 1), 0.3, 0), affine_matrix(Vec3d::Zero(), Vec3d(90, 0, 0), Vec3d::Ones()));
  const struct {
    NodePtr node;
    double evaluated;  // at most this part of the samples
  } cases[] = {{sphere(Vec3d::Zero(), 1), 0.15},
               {torus(Vec3d::Zero(), 1, 0.35, Vec3d(0, 0, 1)), 0.1},
               {csg_difference({blob, drill}), 0.2}};
  for (const auto& c : cases) {
    const Node& s = *c.node;
    const Grid g = make_grid(padded(s, 0.2), 128);
    ExtractStats st;
    Progress p;
    const Mesh skipped = marching_cubes(s, g, 0.0, 1e-4, p, &st, false);
    EXPECT_GT(st.blocks_skipped, st.blocks / 2);
    EXPECT_LT(double(st.samples_evaluated), c.evaluated * double(st.samples));
    // Dense sampling gives the same mesh.
    std::vector<float> dense(g.num_samples());
    for (int k = 0; k < g.samples[2]; ++k)
      for (int j = 0; j < g.samples[1]; ++j)
        for (int i = 0; i < g.samples[0]; ++i)
          dense[(std::size_t(k) * g.samples[1] + j) * g.samples[0] + i] = float(s.value(g.point(i, j, k)));
    const Mesh full = marching_cubes(dense.data(), g, 0.0, p);
    ASSERT_EQ(full.num_vertices(), skipped.num_vertices());
    EXPECT_EQ(full.corners, skipped.corners);
    EXPECT_EQ(full.positions, skipped.positions);
    EXPECT_GT(full.num_faces(), 1000u);
  }
  // A field without a distance bound is sampled everywhere.
  Eigen::Matrix4d q = Eigen::Matrix4d::Identity();
  q(3, 3) = -1;
  ExtractStats st;
  Progress p;
  marching_cubes(*quadric(q), make_grid(BoundingBox{Vec3d::Constant(-1.2), Vec3d::Constant(1.2)}, 64), 0.0, 1e-4, p, &st, false);
  EXPECT_EQ(st.samples_evaluated, st.samples);
}

TEST(MarchingCubes, GridAndCancellation) {
  const Grid g = make_grid(BoundingBox{Vec3d(0, 0, 0), Vec3d(2, 1, 0.5)}, 20);
  EXPECT_EQ(g.samples[0], 21);
  EXPECT_EQ(g.samples[1], 11);
  EXPECT_EQ(g.samples[2], 6);
  EXPECT_DOUBLE_EQ(g.spacing, 0.1);
  Progress p;
  p.cancel();
  EXPECT_THROW(marching_cubes(*sphere(Vec3d::Zero(), 1), make_grid(BoundingBox{Vec3d::Constant(-2), Vec3d::Constant(2)}, 16), 0, 1e-4, p), Cancelled);
}

// A mesh node over a mesh held in memory.
NodePtr mesh_node(const Mesh& mesh) {
  auto shared = std::make_shared<const Mesh>(mesh);
  return mesh_distance([shared] { return shared; }, bounding_box(mesh));
}

TEST(Implicit, MeshNodeIsTheSignedExactDistance) {
  // An icosphere: inside is |p| < 1 (up to the facets), and |f| is the distance to the
  // triangles as the uniform-grid search of SurfaceDistance finds it.
  const Mesh ball = testing::icosphere(3, 1.0);
  const NodePtr f = mesh_node(ball);
  EXPECT_TRUE(f->is_distance_bound());
  const SurfaceDistance brute(ball);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2.5, 2.5);
  int inside = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3d p(u(rng), u(rng), u(rng));
    const double v = f->value(p);
    ASSERT_NEAR(std::abs(v), brute.distance(p), 1e-12);
    if (std::abs(p.norm() - 1) > 0.02) {
      ASSERT_EQ(v < 0, p.norm() < 1) << p.transpose();
      inside += v < 0;
    }
  }
  EXPECT_GT(inside, 50);
}

TEST(Implicit, MeshNodeMeshesLikeItsMeshAndTakesPartInCsg) {
  // eight.off (closed, genus 2) marched from its own signed distance keeps its genus and
  // volume; a union with a separate sphere adds a shell and the sphere's volume.
  const Mesh eight = io::read_mesh_file(testing::data_path("eight.off"));
  const AnalysisReport in = report_of(eight);
  const NodePtr f = mesh_node(eight);
  const BoundingBox box = bounding_box(eight);
  const double pad = 0.1 * box.diagonal().maxCoeff();
  ExtractStats st;
  const AnalysisReport out = report_of(extract(*f, padded(*f, pad), 64, &st));
  EXPECT_TRUE(out.closed);
  EXPECT_EQ(out.genus.value_or(-1), 2);
  EXPECT_NEAR(out.volume, in.volume, 0.02 * in.volume);
  EXPECT_GT(st.blocks_skipped, 0u);  // a distance bound: empty space is skipped

  const double r = 0.2 * box.diagonal().maxCoeff();
  const Vec3d c = box.max + Vec3d::Constant(2 * r);
  const NodePtr both = csg_union({f, sphere(c, r)});
  const AnalysisReport u = report_of(extract(*both, padded(*both, pad), 96));
  EXPECT_EQ(u.shells, 2u);
  EXPECT_TRUE(u.closed);
  EXPECT_NEAR(u.volume, in.volume + 4.0 / 3 * kPi * r * r * r, 0.03 * u.volume);
}

}  // namespace
}  // namespace facet::implicit
