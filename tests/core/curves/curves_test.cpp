#include "core/curves/curves.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/analysis/analyze.h"
#include "core/mesh/errors.h"

namespace facet::curves {
namespace {

std::vector<Vec3d> random_points(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3d> p(n);
  for (auto& q : p) q = Vec3d(u(rng), u(rng), u(rng));
  return p;
}

TEST(Bezier, DeCasteljauEqualsBernsteinForEveryDegree) {
  for (std::size_t n = 2; n <= 12; ++n) {
    const auto p = random_points(n, unsigned(n));
    for (int s = 0; s <= 100; ++s) {
      const double t = s / 100.0;
      ASSERT_LT((bezier_de_casteljau(p, t) - bezier_bernstein(p, t)).norm(), 1e-12) << "n " << n << " t " << t;
    }
  }
}

TEST(Bezier, CubicAndQuarticClosedFormsAgree) {
  const auto p = random_points(5, 7);
  const std::array<Vec3d, 4> c{p[0], p[1], p[2], p[3]};
  const std::array<Vec3d, 5> q{p[0], p[1], p[2], p[3], p[4]};
  for (int s = 0; s <= 50; ++s) {
    const double t = s / 50.0;
    EXPECT_LT((bezier_cubic(c, t) - bezier_de_casteljau(std::span(p).first(4), t)).norm(), 1e-12);
    EXPECT_LT((bezier_quartic(q, t) - bezier_de_casteljau(p, t)).norm(), 1e-12);
  }
}

TEST(Bezier, InterpolatesEndsAndBasisSumsToOne) {
  const auto p = random_points(6, 3);
  EXPECT_LT((bezier_bernstein(p, 0) - p.front()).norm(), 1e-15);
  EXPECT_LT((bezier_bernstein(p, 1) - p.back()).norm(), 1e-15);
  for (int s = 0; s <= 20; ++s) {
    double sum = 0;
    for (int i = 0; i <= 5; ++i) sum += bernstein(5, i, s / 20.0);
    EXPECT_NEAR(sum, 1.0, 1e-14);
  }
}

TEST(Bezier, SubdivisionConvergesToTheCurve) {
  CurveOptions o;
  o.points = random_points(5, 11);
  o.method = Method::Subdivide;
  double previous = 0;
  for (int levels = 1; levels <= 7; ++levels) {
    o.levels = levels;
    CurveReport r;
    const Mesh m = make_curve(o, &r);
    EXPECT_EQ(r.points_out, (std::size_t(1) << levels) * 4 + 1);
    // The polygon's ends are the curve's ends.
    EXPECT_LT((m.positions.front().cast<double>() - o.points.front()).norm(), 1e-6);
    EXPECT_LT((m.positions.back().cast<double>() - o.points.back()).norm(), 1e-6);
    if (levels > 2) {
      EXPECT_NEAR(previous / r.limit_max_distance, 4.0, 0.8) << levels;
    }
    previous = r.limit_max_distance;
  }
}

TEST(Hermite, InterpolatesEndPointsAndTangents) {
  const auto p = random_points(4, 5);
  const Vec3d p0 = p[0], m0 = p[1], p1 = p[2], m1 = p[3];
  EXPECT_LT((hermite(p0, m0, p1, m1, 0) - p0).norm(), 1e-15);
  EXPECT_LT((hermite(p0, m0, p1, m1, 1) - p1).norm(), 1e-15);
  const double h = 1e-6;
  EXPECT_LT(((hermite(p0, m0, p1, m1, h) - hermite(p0, m0, p1, m1, 0)) / h - m0).norm(), 1e-5);
  EXPECT_LT(((hermite(p0, m0, p1, m1, 1) - hermite(p0, m0, p1, m1, 1 - h)) / h - m1).norm(), 1e-5);
  for (int s = 0; s <= 10; ++s) {
    const auto b = hermite_basis(s / 10.0);
    EXPECT_NEAR(b[0] + b[2], 1.0, 1e-15);
  }
}

TEST(Hermite, SplineThroughSeveralPoints) {
  CurveOptions o;
  o.kind = Kind::Hermite;
  o.points = {{0, 0, 0}, {1, 1, 0}, {2, 0, 0}};
  o.tangents = {{1, 0, 0}, {1, 0, 0}, {1, 0, 0}};
  o.samples = 21;
  CurveReport r;
  const Mesh m = make_curve(o, &r);
  ASSERT_EQ(m.positions.size(), 21u);
  EXPECT_LT((m.positions[10].cast<double>() - o.points[1]).norm(), 1e-6);  // u = 1/2 is point 1
  EXPECT_LT(r.basis_sum_max_error, 1e-14);
  ASSERT_EQ(m.polylines.size(), 1u);
  EXPECT_EQ(m.polylines[0].size(), 21u);
  // Subdividing the equivalent Bézier segments converges to the same curve.
  o.method = Method::Subdivide;
  o.levels = 6;
  make_curve(o, &r);
  EXPECT_LT(r.limit_max_distance, 1e-3);
}

TEST(BSpline, BasisSumsToOneAndUsesOnlyItsSupport) {
  for (int s = 0; s <= 100; ++s) {
    const double t = 1 + 3.0 * s / 100;
    double sum = 0;
    for (int i = -3; i <= 8; ++i) sum += bspline_basis(t - i);
    EXPECT_NEAR(sum, 1.0, 1e-14);
  }
  EXPECT_EQ(bspline_basis(2.0), 0.0);
  EXPECT_EQ(bspline_basis(-2.5), 0.0);
  EXPECT_NEAR(bspline_basis(0), 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(bspline_basis(1), 1.0 / 6.0, 1e-15);
  // A point far from t does not move the curve at t.
  auto p = random_points(8, 2);
  const Vec3d before = bspline_evaluate(p, 2.5);
  p[6] += Vec3d(10, 10, 10);  // support (4, 8)
  EXPECT_EQ((bspline_evaluate(p, 2.5) - before).norm(), 0.0);
}

TEST(BSpline, KnotInsertionConvergesFourTimesPerLevel) {
  CurveOptions o;
  o.kind = Kind::BSpline;
  o.points = random_points(7, 9);
  o.method = Method::Subdivide;
  double previous = 0;
  for (int levels = 1; levels <= 8; ++levels) {
    o.levels = levels;
    CurveReport r;
    make_curve(o, &r);
    if (levels > 1) {
      EXPECT_NEAR(previous / r.limit_max_distance, 4.0, 0.5) << levels;
    }
    previous = r.limit_max_distance;
  }
  // One step is the mask (1/8, 1/2, 3/4, 1/2, 1/8): E_0, V_1, E_1, ...
  const std::vector<Vec3d> p = {{0, 0, 0}, {8, 0, 0}, {16, 8, 0}, {24, 0, 0}};
  const auto q = bspline_refine(p);
  ASSERT_EQ(q.size(), 5u);
  EXPECT_EQ(q[0], Vec3d(4, 0, 0));
  EXPECT_EQ(q[1], Vec3d(8, 1, 0));  // (0 + 6·8 + 16)/8, (0 + 0 + 8)/8
  EXPECT_EQ(q[2], Vec3d(12, 4, 0));
}

TEST(BSpline, EvaluationSpansTheValidRange) {
  CurveOptions o;
  o.kind = Kind::BSpline;
  o.points = random_points(6, 4);
  o.samples = 50;
  CurveReport r;
  const Mesh m = make_curve(o, &r);
  EXPECT_LT((m.positions.front().cast<double>() - (o.points[0] + 4 * o.points[1] + o.points[2]) / 6).norm(), 1e-6);
  EXPECT_LT((m.positions.back().cast<double>() - (o.points[3] + 4 * o.points[4] + o.points[5]) / 6).norm(), 1e-6);
  EXPECT_LT(r.basis_sum_max_error, 1e-14);
  EXPECT_GT(r.length, 0);
}

TEST(Curves, TubeIsWatertight) {
  CurveOptions o;
  o.kind = Kind::BSpline;
  o.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {1, 1, 1}, {0, 1, 1}, {0, 0, 1}};
  o.tube_radius = 0.05;
  o.tube_segments = 12;
  CurveReport r;
  const Mesh m = make_curve(o, &r);
  Progress p;
  const auto a = analyze(m, {}, p).report;
  EXPECT_TRUE(a.closed);
  EXPECT_EQ(a.genus, 0);
  EXPECT_GT(a.volume, 0);  // outward
  // Close to π r² × length.
  EXPECT_NEAR(a.volume, std::numbers::pi * 0.05 * 0.05 * r.length, 0.05 * a.volume);
}

TEST(Curves, BadOptionsNameTheProblem) {
  CurveOptions o;
  o.points = {{0, 0, 0}};
  EXPECT_THROW(make_curve(o), InvalidInput);
  o.kind = Kind::BSpline;
  o.points = random_points(3, 1);
  EXPECT_THROW(make_curve(o), InvalidInput);
  o.kind = Kind::Hermite;
  o.tangents = random_points(2, 1);
  EXPECT_THROW(make_curve(o), InvalidInput);
  o.kind = Kind::Bezier;
  o.points[1].x() = std::nan("");
  EXPECT_THROW(make_curve(o), InvalidInput);
  o.points = random_points(3, 1);
  o.method = Method::Subdivide;
  o.levels = 16;
  o.points = random_points(200, 1);
  EXPECT_THROW(make_curve(o), InvalidInput);
}

}  // namespace
}  // namespace facet::curves
