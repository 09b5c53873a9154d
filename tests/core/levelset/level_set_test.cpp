#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/analysis/analyze.h"
#include "core/analysis/distance.h"
#include "core/io/mesh_io.h"
#include "core/mesh/mesh_ops.h"
#include "tests/test_meshes.h"
#include "core/levelset/level_set.h"
#include "core/mesh/errors.h"

namespace facet::levelset {
namespace {

constexpr double kPi = std::numbers::pi;

implicit::Grid cube_grid(double half, int resolution) {
  return implicit::make_grid(BoundingBox{Vec3d::Constant(-half), Vec3d::Constant(half)}, resolution);
}

LevelSet from(const implicit::NodePtr& node, const implicit::Grid& g, int band = 3) {
  LevelSet ls(g, band);
  Progress p;
  ls.set_from(*node, p);
  return ls;
}

AnalysisReport report_of(const Mesh& m) {
  Progress p;
  return analyze(m, {}, p).report;
}

Mesh mesh_of(const LevelSet& ls) {
  Progress p;
  return ls.extract(p);
}

// Mean and spread of the zero set's distance from c (its vertices).
std::pair<double, double> radius_of(const LevelSet& ls, const Vec3d& c = Vec3d::Zero()) {
  const Mesh m = mesh_of(ls);
  double sum = 0, lo = 1e30, hi = 0;
  for (const auto& p : m.positions) {
    const double r = (p.cast<double>() - c).norm();
    sum += r;
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  return {sum / double(m.positions.size()), hi - lo};
}

Vec3d centroid_of(const LevelSet& ls) {
  const Mesh m = mesh_of(ls);
  Vec3d c = Vec3d::Zero();
  for (const auto& p : m.positions) c += p.cast<double>();
  return c / double(m.positions.size());
}

TEST(LevelSet, SphereIsADistanceWithItsVolume) {
  const auto g = cube_grid(1, 64);
  for (int band : {0, 3}) {
    const LevelSet ls = from(implicit::sphere(Vec3d::Zero(), 0.5), g, band);
    EXPECT_LT(ls.gradient_error(), 0.02) << band;
    EXPECT_NEAR(ls.volume(), 4.0 / 3 * kPi * 0.125, 0.01 * 4.0 / 3 * kPi * 0.125) << band;
    const auto [r, spread] = radius_of(ls);
    EXPECT_NEAR(r, 0.5, 0.1 * g.spacing) << band;
    const AnalysisReport rep = report_of(mesh_of(ls));
    EXPECT_TRUE(rep.closed && rep.manifold);
    EXPECT_EQ(rep.genus.value_or(-1), 0);
  }
  // The narrow band holds a fraction of the blocks.
  const LevelSet narrow = from(implicit::sphere(Vec3d::Zero(), 0.5), g, 3);
  EXPECT_LT(narrow.active_blocks(), narrow.total_blocks() / 2);
}

TEST(LevelSet, DilateAndErodeMoveASphereByTheDistance) {
  const auto g = cube_grid(1, 64);
  const double h = g.spacing;
  for (int band : {0, 3}) {
    LevelSet a = from(implicit::sphere(Vec3d::Zero(), 0.5), g, band);
    Progress p;
    const auto rep = a.offset(0.2, p);
    EXPECT_LE(rep.dt, 0.45 * h + 1e-12);
    EXPECT_NEAR(radius_of(a).first, 0.7, 0.5 * h) << band;
    LevelSet b = from(implicit::sphere(Vec3d::Zero(), 0.5), g, band);
    b.offset(-0.2, p);
    EXPECT_NEAR(radius_of(b).first, 0.3, 0.5 * h) << band;
    EXPECT_LT(b.gradient_error(), 0.05) << band;
  }
}

TEST(LevelSet, NarrowBandAndDenseAgreeWithinAVoxel) {
  const auto g = cube_grid(1, 48);
  const auto scene = implicit::csg_union({implicit::sphere(Vec3d(-0.3, 0, 0), 0.4), implicit::box(Vec3d(0, -0.3, -0.3), Vec3d(0.6, 0.3, 0.3))});
  LevelSet dense = from(scene, g, 0), narrow = from(scene, g, 3);
  Progress p;
  dense.offset(0.1, p);
  narrow.offset(0.1, p);
  dense.mean_curvature_flow(20, 0, p);
  narrow.mean_curvature_flow(20, 0, p);
  double worst = 0;
  for (const auto& v : mesh_of(narrow).positions) worst = std::max(worst, std::abs(dense.sample(v.cast<double>())));
  EXPECT_LT(worst, g.spacing);
  EXPECT_NEAR(narrow.volume(), dense.volume(), 0.01 * dense.volume());
}

TEST(LevelSet, MeanCurvatureFlowShrinksASphereAtTheAnalyticRate) {
  const auto g = cube_grid(0.7, 64);
  LevelSet ls = from(implicit::sphere(Vec3d::Zero(), 0.5), g, 3);
  Progress p;
  const double t = 0.02;  // r² = r0² − 4t
  const auto rep = ls.mean_curvature_flow(0, t, p);
  EXPECT_LE(rep.dt, 0.9 * g.spacing * g.spacing / 6 + 1e-15);
  EXPECT_NEAR(radius_of(ls).first, std::sqrt(0.25 - 4 * t), 0.02 * std::sqrt(0.25 - 4 * t));
}

// A sphere with bumps: (|p| − r) plus a small high-frequency term.
class Noisy final : public implicit::Node {
 public:
  double value(const Vec3d& p) const override {
    return p.norm() - 0.5 + 0.02 * std::sin(23 * p.x()) * std::sin(19 * p.y()) * std::sin(21 * p.z());
  }
  std::string kind() const override { return "noisy"; }
};

TEST(LevelSet, MeanCurvatureFlowSmoothsANoisySphere) {
  const auto g = cube_grid(0.8, 64);
  LevelSet ls = from(std::make_shared<Noisy>(), g, 3);
  const double spread0 = radius_of(ls).second;
  Progress p;
  ls.mean_curvature_flow(0, 0.002, p);
  EXPECT_LT(radius_of(ls).second, 0.5 * spread0);
}

TEST(LevelSet, RigidRotationByAFullTurnReturnsTheShape) {
  const auto g = cube_grid(1, 64);
  const Vec3d c0(0.45, 0, 0);
  LevelSet ls = from(implicit::sphere(c0, 0.3), g, 3);
  const double v0 = ls.volume();
  Progress p;
  const Velocity v = rotation_velocity(Vec3d::Zero(), Vec3d(0, 0, 1), 360, BoundingBox{Vec3d::Constant(-1), Vec3d::Constant(1)});
  ls.advect(v.field, v.max_speed, 1.0, p);
  EXPECT_LT(std::abs(ls.volume() - v0) / v0, 0.02);
  EXPECT_LT((centroid_of(ls) - c0).norm(), g.spacing);
  EXPECT_NEAR(radius_of(ls, c0).first, 0.3, g.spacing);
}

TEST(LevelSet, ReinitializationRestoresADistanceWithoutMovingTheZeroSet) {
  // φ = (|p| − r)·(1 + 2(x + 1)²): the same zero set, a gradient far from 1.
  class Distorted final : public implicit::Node {
   public:
    double value(const Vec3d& p) const override { return (p.norm() - 0.5) * (1 + 2 * (p.x() + 1) * (p.x() + 1)); }
    std::string kind() const override { return "distorted"; }
  };
  const auto g = cube_grid(1, 64);
  LevelSet ls(g, 4);
  Progress p;
  ls.set_from(Distorted(), p);
  ls.reinitialize(30, p);
  EXPECT_LT(ls.gradient_error(), 0.05);
  EXPECT_NEAR(radius_of(ls).first, 0.5, 0.1 * g.spacing);
}

TEST(LevelSet, MorphingASphereIntoATorusEndsWithItsGenus) {
  const auto g = cube_grid(1.2, 64);
  LevelSet ls = from(implicit::sphere(Vec3d::Zero(), 0.6), g, 3);
  const auto torus = implicit::torus(Vec3d::Zero(), 0.7, 0.25, Vec3d(0, 0, 1));
  Progress p;
  ls.morph(*torus, 2.0, p);
  const AnalysisReport rep = report_of(mesh_of(ls));
  EXPECT_TRUE(rep.closed);
  EXPECT_EQ(rep.genus.value_or(-1), 1);
  EXPECT_NEAR(ls.volume(), 2 * kPi * kPi * 0.7 * 0.25 * 0.25, 0.05 * 2 * kPi * kPi * 0.7 * 0.0625);
}

TEST(LevelSet, ClosingFillsASmallHoleAndOpeningCutsAThinBridge) {
  const auto g = cube_grid(1, 64);
  const double h = g.spacing;
  Progress p;
  // A slab with a thin hole through it (genus 1): closing by more than the hole's radius fills it.
  auto slab = implicit::csg_difference({implicit::box(Vec3d(-0.7, -0.7, -0.2), Vec3d(0.7, 0.7, 0.2)),
                                        implicit::cylinder(Vec3d::Zero(), Vec3d(0, 0, 1), 2.5 * h, 0)});
  LevelSet a = from(slab, g, 3);
  EXPECT_EQ(report_of(mesh_of(a)).genus.value_or(-1), 1);
  a.offset(4 * h, p);
  a.offset(-4 * h, p);
  EXPECT_EQ(report_of(mesh_of(a)).genus.value_or(-1), 0);
  // Two balls joined by a thin rod: opening by more than its radius splits them.
  auto dumbbell = implicit::csg_union({implicit::sphere(Vec3d(-0.5, 0, 0), 0.3), implicit::sphere(Vec3d(0.5, 0, 0), 0.3),
                                       implicit::cylinder(Vec3d::Zero(), Vec3d(1, 0, 0), 2 * h, 1.0)});
  LevelSet b = from(dumbbell, g, 3);
  EXPECT_EQ(report_of(mesh_of(b)).shells, 1u);
  b.offset(-4 * h, p);
  b.offset(4 * h, p);
  EXPECT_EQ(report_of(mesh_of(b)).shells, 2u);
}

TEST(LevelSet, CsgWithASceneAndCancellation) {
  const auto g = cube_grid(1, 48);
  LevelSet ls = from(implicit::sphere(Vec3d(-0.4, 0, 0), 0.3), g, 3);
  Progress p;
  ls.csg(LevelSet::Csg::Union, *implicit::sphere(Vec3d(0.5, 0, 0), 0.3), p);
  EXPECT_EQ(report_of(mesh_of(ls)).shells, 2u);
  EXPECT_NEAR(ls.volume(), 2 * 4.0 / 3 * kPi * 0.027, 0.02 * 2 * 4.0 / 3 * kPi * 0.027);
  ls.csg(LevelSet::Csg::Difference, *implicit::sphere(Vec3d(0.5, 0, 0), 0.3), p);
  EXPECT_EQ(report_of(mesh_of(ls)).shells, 1u);
  Progress cancelled;
  cancelled.cancel();
  EXPECT_THROW(ls.offset(0.3, cancelled), Cancelled);
  // A job's share of its progress sees the job's cancellation, also where only check() runs.
  Progress job;
  SubProgress part(job, 1, 3);
  job.cancel();
  EXPECT_THROW(part.check(), Cancelled);
  EXPECT_THROW(ls.reinitialize(10, part), Cancelled);
  EXPECT_THROW(LevelSet(g, 1), InvalidInput);
}

}  // namespace
}  // namespace facet::levelset

namespace facet::levelset {
namespace {

// Brute force: the distance to the nearest triangle, and the exact winding number.
std::pair<double, double> brute_force(const std::vector<std::array<Vec3d, 3>>& tris, const Vec3d& p) {
  double best = 1e30, omega = 0;
  for (const auto& t : tris) {
    best = std::min(best, (closest_point_on_triangle(p, t[0], t[1], t[2]) - p).norm());
    const Vec3d a = t[0] - p, b = t[1] - p, c = t[2] - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    omega += 2 * std::atan2(a.dot(b.cross(c)), la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb);
  }
  return {best, omega / (4 * kPi)};
}

// A grid over the mesh's box padded by `pad` of its longest side.
implicit::Grid padded_grid(const Mesh& mesh, double pad, int resolution) {
  BoundingBox box = bounding_box(mesh);
  box.min -= Vec3d::Constant(pad * box.diagonal().maxCoeff());
  box.max += Vec3d::Constant(pad * box.diagonal().maxCoeff());
  return implicit::make_grid(box, resolution);
}

TEST(LevelSet, MeshSignedDistanceMatchesBruteForce) {
  // eight.off: closed, genus 2. Every band sample is the exact distance with the right side,
  // and every sample beyond the band is on the right side (on a closed mesh the sides spread
  // from a few winding-number evaluations per block: this checks that against every sample's own).
  const Mesh mesh = io::read_mesh_file(testing::data_path("eight.off"));
  const implicit::Grid g = padded_grid(mesh, 0.15, 48);
  LevelSet ls(g, 3);
  Progress p;
  ls.set_from_mesh(mesh, p);
  const auto triangles = triangle_soup(mesh);
  int checked = 0, inside = 0, beyond = 0;
  for (int k = 0; k < g.samples[2]; k += 3)
    for (int j = 0; j < g.samples[1]; j += 2)
      for (int i = 0; i < g.samples[0]; i += 2) {
        const double phi = ls.at(i, j, k);
        const auto [d, w] = brute_force(triangles, g.point(i, j, k));
        ASSERT_EQ(phi < 0, w > 0.5) << "winding number " << w << " at " << i << " " << j << " " << k;
        if (std::abs(phi) >= 0.99 * ls.background()) {  // outside the band: its side only
          ++beyond;
          continue;
        }
        ASSERT_NEAR(std::abs(phi), d, 1e-5 * g.spacing + 1e-6 * d) << i << " " << j << " " << k;
        ++checked;
        inside += phi < 0;
      }
  EXPECT_GT(checked, 500);
  EXPECT_GT(inside, 100);
  EXPECT_GT(beyond, 1000);
  // The zero set is the surface: genus 2 and closed.
  const AnalysisReport r = report_of(mesh_of(ls));
  EXPECT_EQ(r.genus.value_or(-1), 2);
  EXPECT_TRUE(r.closed);
}

TEST(LevelSet, BunnyWithHolesGetsAClosedInside) {
  // The scan has five holes in its base: the winding number still tells inside from outside,
  // and the zero set caps the holes.
  const Mesh bunny = io::read_mesh_file(testing::data_path("bun_zipper.ply"));
  LevelSet ls(padded_grid(bunny, 0.1, 96), 3);
  Progress p;
  ls.set_from_mesh(bunny, p);
  const AnalysisReport r = report_of(mesh_of(ls));
  EXPECT_TRUE(r.closed);
  EXPECT_EQ(r.boundary_loops, 0u);
  EXPECT_EQ(r.shells, 1u);
  // The grid's volume and the zero set's agree.
  EXPECT_NEAR(ls.volume(), r.volume, 0.03 * r.volume);
  EXPECT_GT(ls.volume(), 5e-4);  // about 7.7e-4 m³ (bun_zipper is in metres)
  // Away from the holes the sides spread from a few winding numbers per block, as on a closed
  // mesh: every sample is on the side its own winding number gives.
  const WindingNumber winding(triangle_soup(bunny));
  const implicit::Grid& g = ls.grid();
  int checked = 0;
  for (int k = 0; k < g.samples[2]; k += 2)
    for (int j = 0; j < g.samples[1]; j += 2)
      for (int i = 0; i < g.samples[0]; i += 2) {
        const double phi = ls.at(i, j, k);
        if (std::abs(phi) >= 0.99 * ls.background()) continue;  // the band, where the spreading is
        ASSERT_EQ(phi < 0, winding(g.point(i, j, k)) > 0.5) << i << " " << j << " " << k;
        ++checked;
      }
  EXPECT_GT(checked, 5000);
}

}  // namespace
}  // namespace facet::levelset

namespace facet::levelset {
namespace {

TEST(LevelSet, SliceShowsTheZeroContourWhereTheSurfaceIs) {
  // A sphere of radius 0.6 cut through its centre: the black contour is a circle of 0.6,
  // blue inside and red outside.
  const implicit::Grid g = cube_grid(1, 64);
  LevelSet ls = from(implicit::sphere({0, 0, 0}, 0.6), g);
  const LevelSet::Slice img = ls.slice(2, 0.0, 4);
  ASSERT_EQ(img.width, 64 * 4);
  ASSERT_EQ(img.height, 64 * 4);
  ASSERT_EQ(img.rgba.size(), std::size_t(img.width) * img.height * 4);
  const double px = 2.0 / img.width;
  int contour = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const std::uint8_t* c = &img.rgba[(std::size_t(y) * img.width + x) * 4];
      const double r = std::hypot(-1 + (x + 0.5) * px, 1 - (y + 0.5) * px);
      if (c[0] == 0 && c[1] == 0 && c[2] == 0) {
        ++contour;
        EXPECT_NEAR(r, 0.6, 1.5 * px + 0.01) << x << " " << y;
      } else if (r < 0.5) {
        EXPECT_GT(c[2], c[0]) << "blue inside";
      } else if (r > 0.7) {
        EXPECT_GT(c[0], c[2]) << "red outside";
      }
    }
  EXPECT_GT(contour, int(2 * kPi * 0.6 / px));  // a closed curve's worth of pixels
  // The corners: the plane z = 0 over the grid's x and y, top-left first.
  EXPECT_NEAR(img.corners[0].x(), -1, 1e-9);
  EXPECT_NEAR(img.corners[0].y(), 1, 1e-9);
  EXPECT_NEAR(img.corners[2].x(), 1, 1e-9);
  EXPECT_NEAR(img.corners[2].y(), -1, 1e-9);
  EXPECT_EQ(img.corners[0].z(), 0);
}

}  // namespace
}  // namespace facet::levelset
