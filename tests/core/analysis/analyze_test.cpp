#include "core/analysis/analyze.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "core/analysis/curvature.h"
#include "core/analysis/distance.h"
#include "core/analysis/measures.h"
#include "core/io/mesh_io.h"
#include "core/mesh/mesh_ops.h"
#include "tests/test_meshes.h"

namespace facet {
namespace {

constexpr double kPi = std::numbers::pi;

AnalysisReport report_of(const Mesh& m, AnalyzeOptions o = {}) {
  Progress p;
  return analyze(m, o, p).report;
}

TEST(Analyze, IcosphereAreaAndVolumeConvergeToTheSphere) {
  const double r = 2.0, area = 4 * kPi * r * r, volume = 4.0 / 3.0 * kPi * r * r * r;
  double prev_area_err = 1e9, prev_vol_err = 1e9;
  for (int level = 1; level <= 5; ++level) {
    const auto rep = report_of(testing::icosphere(level, r));
    const double ea = std::abs(rep.area - area) / area, ev = std::abs(rep.volume - volume) / volume;
    EXPECT_LT(ea, prev_area_err) << "level " << level;
    EXPECT_LT(ev, prev_vol_err) << "level " << level;
    // Inscribed polyhedra: area and volume approach from below, error about 4x smaller per level.
    EXPECT_LT(rep.area, area);
    EXPECT_LT(rep.volume, volume);
    if (level > 1) {
      EXPECT_GT(prev_area_err / ea, 3.0);
      EXPECT_GT(prev_vol_err / ev, 3.0);
    }
    prev_area_err = ea;
    prev_vol_err = ev;
  }
  EXPECT_LT(prev_area_err, 2e-3);
  EXPECT_LT(prev_vol_err, 3e-3);
}

TEST(Analyze, TorusAreaAndVolumeConverge) {
  const double R = 3, r = 1, area = 4 * kPi * kPi * R * r, volume = 2 * kPi * kPi * R * r * r;
  double prev = 1e9;
  for (int n : {12, 24, 48, 96}) {
    const auto rep = report_of(testing::torus(R, r, 2 * n, n));
    const double e = std::abs(rep.area - area) / area + std::abs(rep.volume - volume) / volume;
    EXPECT_LT(e, prev);
    prev = e;
    EXPECT_EQ(rep.genus, 1);
    EXPECT_EQ(rep.euler, 0);
    EXPECT_TRUE(rep.closed);
  }
  EXPECT_LT(prev, 2e-3);
}

TEST(Analyze, GaussBonnetHoldsOnEveryClosedMesh) {
  std::vector<std::pair<std::string, Mesh>> meshes = {
      {"icosphere", testing::icosphere(3)}, {"uv_sphere", testing::uv_sphere(10, 16)},
      {"torus", testing::torus(2, 0.7, 30, 20)}, {"quad torus", testing::torus(2, 0.7, 30, 20, false)}};
  for (const char* f : {"kitten.off", "eight.off", "spot_triangulated.obj", "spot_quadrangulated.obj",
                        "spot_control_mesh.obj", "fandisk.obj", "TinyTorus.obj", "catmark_torus.obj",
                        "multiple_tetrahedrons.obj", "icosahedron_binary.stl", "Duck.glb"})
    meshes.emplace_back(f, io::read_mesh_file(testing::data_path(f)));
  for (const auto& [name, mesh] : meshes) {
    const auto rep = report_of(mesh);
    ASSERT_TRUE(rep.closed) << name;
    const double expected = 2 * kPi * static_cast<double>(rep.euler);
    EXPECT_NEAR(rep.total_gaussian, expected, 1e-9 * std::max(1.0, std::abs(expected))) << name;
    EXPECT_EQ(rep.euler, 2 * static_cast<long long>(rep.shells) - 2 * *rep.genus) << name;
  }
}

TEST(Analyze, GaussBonnetWithBoundary) {
  // Σ (2π − θ) inside + Σ (π − θ) on the boundary = 2πχ on open meshes too.
  for (const char* f : {"camelhead.off", "fairing-cross.off", "hole_capsule.off", "stanford-bunny.obj"}) {
    const auto rep = report_of(io::read_mesh_file(testing::data_path(f)));
    EXPECT_NEAR(rep.total_gaussian, 2 * kPi * rep.euler, 1e-8) << f;
  }
}

TEST(Analyze, MeanCurvatureOfAFineSphereIsOneOverR) {
  const double r = 1.5;
  const Mesh sphere = testing::uv_sphere(60, 120, r);
  auto worst = [&](VertexArea area) {
    const auto h = HalfedgeMesh::build(sphere);
    const Curvature k = curvature(h, area);
    double max_err = 0, sum_err = 0;
    std::size_t n = 0;
    for (double H : k.mean) {
      if (!std::isfinite(H)) continue;
      const double e = std::abs(H - 1 / r) * r;
      max_err = std::max(max_err, e);
      sum_err += e;
      ++n;
    }
    return std::pair{max_err, sum_err / double(n)};
  };
  const auto [voronoi_max, voronoi_mean] = worst(VertexArea::Voronoi);
  const auto [bary_max, bary_mean] = worst(VertexArea::Barycentric);
  EXPECT_LT(voronoi_mean, 0.01);
  EXPECT_LT(voronoi_max, 0.01);
  // The seed labs' finding: barycentric areas are worse on uneven triangles.
  EXPECT_GT(bary_max, voronoi_max);
  EXPECT_GT(bary_mean, voronoi_mean);
  // And the icosphere (even triangles): within 1% everywhere.
  const auto rep = report_of(testing::icosphere(5, r));
  EXPECT_NEAR(rep.mean.mean, 1 / r, 0.01 / r);
  EXPECT_NEAR(rep.mean.min, 1 / r, 0.01 / r);
  EXPECT_NEAR(rep.mean.max, 1 / r, 0.01 / r);
  EXPECT_NEAR(rep.gaussian.mean, 1 / (r * r), 0.01 / (r * r));
}

TEST(Analyze, NormalsPointOutwardOnASphere) {
  const auto h = HalfedgeMesh::build(testing::icosphere(3));
  const auto n = vertex_normals(h);
  for (Index v = 0; v < h.num_vertices(); ++v) EXPECT_GT(n[v].dot(h.position(v).normalized()), 0.999f);
  const auto f = face_normals(h);
  for (Index i = 0; i < h.num_faces(); ++i) EXPECT_NEAR(f[i].norm(), 1.0f, 1e-5f);
}

TEST(Analyze, ColorByCurvaturePaintsEveryVertex) {
  Progress p;
  AnalyzeOptions o;
  o.color_by = ColorBy::Mean;
  const auto r = analyze(testing::torus(2, 1.2, 30, 20), o, p);
  ASSERT_EQ(r.mesh.colors.values.size(), r.mesh.num_vertices());
  // R < 2r: the outer equator has positive mean curvature (warm), the inner one negative (cold).
  const Vec4f outer = r.mesh.colors.values[0];   // u = 0, v = 0: outer equator
  const Vec4f inner = r.mesh.colors.values[10];  // v = π: inner equator
  EXPECT_GT(outer.x(), outer.z());
  EXPECT_GT(inner.z(), inner.x());
}

TEST(Analyze, CancelledAnalysisThrows) {
  Progress p;
  p.cancel();
  EXPECT_THROW(analyze(testing::icosphere(2), {}, p), Cancelled);
}

TEST(WindingNumber, ProductOfHalfAnglesEqualsTheSumOfSolidAngles) {
  // The winding number sums the nearby triangles' solid angles as the argument of a product
  // of complex numbers with its turns counted; against the plain per-triangle atan2 sum, on
  // an open mesh (the bunny's holes) at points far off, near and very near the surface.
  const Mesh bunny = io::read_mesh_file(testing::data_path("bun_zipper.ply"));
  const auto tris = triangle_soup(bunny);
  const WindingNumber exact(tris, 1e30);  // every cluster triangle by triangle
  const WindingNumber fast(tris);
  auto by_atan2 = [&](const Vec3d& p) {
    double sum = 0;
    for (const auto& t : tris) {
      const Vec3d a = t[0] - p, b = t[1] - p, c = t[2] - p;
      const double la = a.norm(), lb = b.norm(), lc = c.norm();
      sum += 2 * std::atan2(a.dot(b.cross(c)), la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb);
    }
    return sum / (4 * std::numbers::pi);
  };
  std::vector<Vec3d> points;
  for (std::size_t f = 0; f < tris.size(); f += 997) {
    const auto& t = tris[f];
    const Vec3d centre = (t[0] + t[1] + t[2]) / 3, n = (t[1] - t[0]).cross(t[2] - t[0]).normalized();
    for (double d : {-1e-2, -1e-4, 1e-4, 1e-2, 5e-2}) points.push_back(centre + d * n);
  }
  int inside = 0;
  for (const Vec3d& p : points) {
    const double w = by_atan2(p);
    EXPECT_NEAR(exact(p), w, 1e-9);
    EXPECT_NEAR(fast(p), w, 0.1);  // first-order dipoles for far clusters: well within ½
    inside += w > 0.5;
  }
  EXPECT_GT(inside, int(points.size()) / 5);  // both sides were sampled
  EXPECT_LT(inside, int(points.size()) * 4 / 5);
}

TEST(WindingNumber, DistanceOverTheLeavesNearABoxEqualsTheFullSearch) {
  // The level set's per-block search: the leaves within a limit of a box, then each point's
  // nearest triangle among them, against brute force over every triangle.
  const Mesh bunny = io::read_mesh_file(testing::data_path("bun_zipper.ply"));
  const auto tris = triangle_soup(bunny);
  const WindingNumber w(tris);
  const double limit = 0.004;  // a few voxels of a 128³ grid
  int near = 0;
  for (std::size_t f = 0; f < tris.size(); f += 2999) {
    const Vec3d lo = tris[f][0] - Vec3d::Constant(0.003), hi = lo + Vec3d::Constant(0.006);
    std::vector<std::uint32_t> leaves;
    w.leaves_near(lo, hi, limit, leaves);
    std::size_t start = 0;
    for (int q = 0; q < 27; ++q) {
      const Vec3d p = lo + 0.003 * Vec3d(q % 3, q / 3 % 3, q / 9);
      double brute = limit;
      for (const auto& t : tris) brute = std::min(brute, (closest_point_on_triangle(p, t[0], t[1], t[2]) - p).norm());
      EXPECT_EQ(w.distance(p, limit, leaves, &start), brute);
      EXPECT_EQ(w.distance(p, limit), brute);
      near += brute < limit;
    }
  }
  EXPECT_GT(near, 300);  // most of the 648 points had a triangle within the limit
}

// SurfaceDistance stops when no triangle it has not met can be nearer; against brute force
// over every triangle, on the bunny (a grid of about two triangles per cell) and on two small
// balls far apart (a box mostly empty, where the grid is coarsened to its cell budget):
// points near the surface, off it, across the box and outside it. The nearest triangle it
// names is at that distance.
TEST(SurfaceDistance, EqualsTheFullSearch) {
  Mesh balls = testing::icosphere(3, 0.01);
  {
    const Mesh far = testing::icosphere(3, 0.01);
    const Index base = static_cast<Index>(balls.positions.size());
    for (const Vec3f& q : far.positions) balls.positions.push_back(q + Vec3f(1, 1, 1));
    for (std::size_t f = 0; f < far.num_faces(); ++f) {
      auto c = far.face(f);
      balls.add_face({c[0] + base, c[1] + base, c[2] + base});
    }
  }
  for (const Mesh& mesh : {io::read_mesh_file(testing::data_path("bun_zipper.ply")), balls}) {
    const auto tris = triangle_soup(mesh);
    const SurfaceDistance grid(mesh);
    const BoundingBox box = bounding_box(mesh);
    const Vec3d size = box.max - box.min;
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0, 1), off(-1, 1);
    std::vector<Vec3d> points;
    for (std::size_t v = 0; v < mesh.positions.size(); v += mesh.positions.size() / 150) {
      const Vec3d p = mesh.positions[v].cast<double>();
      points.push_back(p);                                                       // on it
      points.push_back(p + 1e-3 * size.norm() * Vec3d(off(rng), off(rng), off(rng)));  // near it
    }
    for (int i = 0; i < 150; ++i) points.push_back(box.min + (Vec3d(u(rng), u(rng), u(rng)) * 1.6 - Vec3d::Constant(0.3)).cwiseProduct(size));
    for (const Vec3d& p : points) {
      double brute = std::numeric_limits<double>::infinity();
      for (const auto& t : tris) brute = std::min(brute, (closest_point_on_triangle(p, t[0], t[1], t[2]) - p).norm());
      ASSERT_EQ(grid.distance(p), brute) << p.transpose();
      // And the triangle it names is one at that distance.
      const auto nearest = grid.nearest(p);
      ASSERT_LT(nearest.triangle, tris.size());
      const auto& t = tris[nearest.triangle];
      EXPECT_EQ((closest_point_on_triangle(p, t[0], t[1], t[2]) - p).norm(), brute) << p.transpose();
    }
  }
}

}  // namespace
}  // namespace facet
