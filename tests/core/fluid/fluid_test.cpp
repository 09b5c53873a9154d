#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/fluid/fluid.h"
#include "core/fluid/multigrid.h"
#include "core/mesh/errors.h"
#include "core/mesh/mesh_ops.h"

namespace facet::fluid {
namespace {

Settings unit_box(int resolution) {
  Settings s;
  s.domain = {Vec3d::Zero(), Vec3d::Ones()};
  s.resolution = resolution;
  return s;
}

// The classic dam break: a column of water against one wall of a closed unit box.
implicit::NodePtr dam() { return implicit::box({0, 0, 0}, {0.4, 0.6, 1}); }

double max_fluid_divergence_error(const Simulation& sim) {
  double most = 0;
  const auto n = sim.cells();
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i)
        if (sim.fluid(i, j, k)) most = std::max(most, std::abs(sim.divergence(i, j, k) - sim.target_divergence()));
  return most;
}

TEST(Fluid, ProjectionLeavesDivergenceUnderTheTolerance) {
  Settings s = unit_box(20);
  s.tolerance = 1e-6;
  Progress p;
  Simulation sim(s, *dam(), nullptr, p);
  for (int step = 0; step < 12; ++step) {
    sim.substep(sim.stable_dt(), p);
    const auto& proj = sim.last_projection();
    ASSERT_TRUE(proj.converged) << "step " << step;
    ASSERT_GT(proj.rhs, 0);
    // The divergence measured on the updated faces, not the solver's own residual.
    EXPECT_LE(max_fluid_divergence_error(sim) * sim.spacing(), s.tolerance * proj.rhs * 1.001 + 1e-12) << "step " << step;
    EXPECT_GT(proj.iterations, 0);
  }
}

TEST(Fluid, StillPoolStaysStill) {
  Settings s = unit_box(16);
  Progress p;
  const double depth = 0.43;  // not on a cell boundary: the ghost-fluid surface sits mid-cell
  Simulation sim(s, *implicit::box({-1, -1, -1}, {2, depth, 2}), nullptr, p);
  const double v0 = sim.volume();
  for (int f = 0; f < 50; ++f) sim.advance_frame(p);
  EXPECT_LT(sim.max_fluid_speed(), 1e-3 * std::sqrt(9.81 * depth));
  EXPECT_NEAR(sim.volume(), v0, 1e-3 * v0);
  EXPECT_TRUE(sim.finite());
}

TEST(Fluid, NoFlowThroughWallsOrSolids) {
  Settings s = unit_box(20);
  Progress p;
  const auto obstacle = implicit::sphere({0.7, 0.15, 0.5}, 0.15);
  Simulation sim(s, *dam(), obstacle.get(), p);
  for (int f = 0; f < 10; ++f) sim.advance_frame(p);
  const auto n = sim.cells();
  int solid_faces = 0;
  for (int a = 0; a < 3; ++a) {
    std::array<int, 3> d = n;
    d[a] += 1;
    for (int k = 0; k < d[2]; ++k)
      for (int j = 0; j < d[1]; ++j)
        for (int i = 0; i < d[0]; ++i) {
          const int c[3] = {i, j, k};
          if (c[a] == 0 || c[a] == n[a]) {
            ASSERT_EQ(sim.face(a, i, j, k), 0.0) << "wall face " << a << " " << i << " " << j << " " << k;
            continue;
          }
          int lo[3] = {i, j, k};
          lo[a] -= 1;
          if (sim.solid(i, j, k) || sim.solid(lo[0], lo[1], lo[2])) {
            ASSERT_EQ(sim.face(a, i, j, k), 0.0);
            ++solid_faces;
          }
        }
  }
  EXPECT_GT(solid_faces, 50);
  EXPECT_GT(sim.max_fluid_speed(), 0.5);  // the water did move
  EXPECT_TRUE(sim.finite());
}

// A 12 × 10 × 9 grid of water with an air pocket, a solid block, and ghost-fluid weights
// on the diagonal where water meets air.
struct PoissonCase {
  std::array<int, 3> n{12, 10, 9};
  std::vector<std::uint8_t> type;
  std::vector<double> diag;
  std::size_t at(int i, int j, int k) const { return (std::size_t(k) * n[1] + j) * n[0] + i; }
  PoissonCase() {
    type.assign(std::size_t(n[0]) * n[1] * n[2], PoissonMultigrid::kUnknown);
    for (int k = 0; k < n[2]; ++k)
      for (int j = 0; j < n[1]; ++j)
        for (int i = 0; i < n[0]; ++i) {
          if (j >= 7 || (i < 3 && k < 3)) type[at(i, j, k)] = PoissonMultigrid::kDirichlet;
          if (i >= 8 && j < 3 && k >= 5) type[at(i, j, k)] = PoissonMultigrid::kNeumann;
        }
    diag.assign(type.size(), 0);
    for (int k = 0; k < n[2]; ++k)
      for (int j = 0; j < n[1]; ++j)
        for (int i = 0; i < n[0]; ++i) {
          if (type[at(i, j, k)] != PoissonMultigrid::kUnknown) continue;
          const int c[3] = {i, j, k};
          for (int a = 0; a < 3; ++a)
            for (int s = -1; s <= 1; s += 2) {
              int q[3] = {c[0], c[1], c[2]};
              q[a] += s;
              if (q[a] < 0 || q[a] >= n[a]) continue;
              const auto t = type[at(q[0], q[1], q[2])];
              diag[at(i, j, k)] += t == PoissonMultigrid::kUnknown ? 1 : t == PoissonMultigrid::kDirichlet ? 1.0 / 0.3 : 0;
            }
        }
  }
  // y = A x over the unknowns.
  std::vector<double> apply(const std::vector<double>& x) const {
    std::vector<double> y(x.size(), 0);
    for (int k = 0; k < n[2]; ++k)
      for (int j = 0; j < n[1]; ++j)
        for (int i = 0; i < n[0]; ++i) {
          if (type[at(i, j, k)] != PoissonMultigrid::kUnknown) continue;
          double v = diag[at(i, j, k)] * x[at(i, j, k)];
          const int c[3] = {i, j, k};
          for (int a = 0; a < 3; ++a)
            for (int s = -1; s <= 1; s += 2) {
              int q[3] = {c[0], c[1], c[2]};
              q[a] += s;
              if (q[a] >= 0 && q[a] < n[a] && type[at(q[0], q[1], q[2])] == PoissonMultigrid::kUnknown) v -= x[at(q[0], q[1], q[2])];
            }
          y[at(i, j, k)] = v;
        }
    return y;
  }
  std::vector<double> random(std::mt19937& rng) const {
    std::normal_distribution<double> g;
    std::vector<double> v(type.size(), 0);
    for (std::size_t q = 0; q < v.size(); ++q)
      if (type[q] == PoissonMultigrid::kUnknown) v[q] = g(rng);
    return v;
  }
};

double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

TEST(Multigrid, VCycleIsSymmetricPositiveAndReducesTheError) {
  // Conjugate gradients needs a symmetric positive definite preconditioner.
  const PoissonCase pc;
  PoissonMultigrid mg;
  mg.reset(pc.n, pc.type, pc.diag);
  EXPECT_GE(mg.levels(), 2u);
  std::mt19937 rng(3);
  auto precondition = [&](const std::vector<double>& b) {
    mg.rhs() = b;
    mg.apply();
    return mg.solution();
  };
  for (int t = 0; t < 5; ++t) {
    const auto x = pc.random(rng), y = pc.random(rng);
    const auto mx = precondition(x), my = precondition(y);
    EXPECT_NEAR(dot(y, mx), dot(x, my), 1e-10 * std::sqrt(dot(x, x) * dot(y, y)));
    EXPECT_GT(dot(x, mx), 0);
  }
  // As a solver, each cycle (x ← x + M⁻¹(b − A x)) cuts the error's energy norm by a factor.
  const auto exact = pc.random(rng);
  const auto b = pc.apply(exact);
  std::vector<double> x(b.size(), 0);
  auto energy_error = [&] {
    std::vector<double> e(x.size());
    for (std::size_t q = 0; q < e.size(); ++q) e[q] = x[q] - exact[q];
    return std::sqrt(dot(e, pc.apply(e)));
  };
  double before = energy_error();
  for (int it = 0; it < 6; ++it) {
    auto r = pc.apply(x);
    for (std::size_t q = 0; q < r.size(); ++q) r[q] = b[q] - r[q];
    const auto dx = precondition(r);
    for (std::size_t q = 0; q < x.size(); ++q) x[q] += dx[q];
    const double after = energy_error();
    EXPECT_LT(after, 0.5 * before) << "cycle " << it;
    before = after;
  }
}

TEST(Fluid, MultigridIterationsStayFlatAsTheGridIsRefined) {
  // The same dam break at three resolutions: the multigrid-preconditioned solve needs about
  // as many iterations at 48³ as at 16³, where MIC(0)'s count grows with the grid; both
  // preconditioners reach the same projected flow.
  int most[3] = {0, 0, 0};
  const int res[3] = {16, 32, 48};
  for (int r = 0; r < 3; ++r) {
    Progress p;
    Simulation sim(unit_box(res[r]), *dam(), nullptr, p);
    for (int f = 0; f < 4; ++f) most[r] = std::max(most[r], sim.advance_frame(p).max_step_iterations);
  }
  std::printf("multigrid: most iterations per step %d, %d, %d at 16, 32, 48 cells\n", most[0], most[1], most[2]);
  EXPECT_LE(most[2], most[0] + 4);
  int mic[2] = {0, 0};
  double speed[2] = {0, 0};
  for (int q = 0; q < 2; ++q) {
    Settings s = unit_box(32);
    s.preconditioner = q ? Preconditioner::Mic0 : Preconditioner::Multigrid;
    s.tolerance = 1e-7;
    Progress p;
    Simulation sim(s, *dam(), nullptr, p);
    for (int f = 0; f < 4; ++f) {
      const FrameReport fr = sim.advance_frame(p);
      mic[q] = std::max(mic[q], fr.max_step_iterations);
      speed[q] = fr.max_speed;
    }
  }
  EXPECT_NEAR(speed[0], speed[1], 1e-3 * speed[1]);
  EXPECT_LT(mic[0], mic[1]);  // multigrid needs fewer iterations than MIC(0) already at 32³
}

TEST(Fluid, FaceVelocityIsTheInterpolatedVelocityAtTheFace) {
  // The advection's shortcut at face centres agrees with trilinear interpolation there,
  // walls included.
  Progress p;
  Simulation sim(unit_box(12), *dam(), nullptr, p);
  for (int step = 0; step < 5; ++step) sim.substep(sim.stable_dt(), p);
  const auto n = sim.cells();
  const double h = sim.spacing();
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < n[2] + (a == 2); ++k)
      for (int j = 0; j < n[1] + (a == 1); ++j)
        for (int i = 0; i < n[0] + (a == 0); ++i) {
          Vec3d x = h * Vec3d(i + 0.5, j + 0.5, k + 0.5);
          x[a] -= 0.5 * h;
          ASSERT_LT((sim.face_velocity(a, i, j, k) - sim.velocity(x)).norm(), 1e-12) << a << " " << i << " " << j << " " << k;
        }
}

TEST(Fluid, DamBreakConservesVolumeWithCorrection) {
  // The shipped example's tank (examples/fluid/dam-break.json), 48 × 24 × 12 cells.
  double drift[2] = {0, 0};
  for (int correct = 0; correct < 2; ++correct) {
    Settings s;
    s.domain = {Vec3d::Zero(), Vec3d(2, 1, 0.5)};
    s.resolution = 48;
    s.volume_correction = correct;
    Progress p;
    Simulation sim(s, *implicit::box({0, 0, 0}, {0.5, 0.6, 0.5}), nullptr, p);
    for (int f = 0; f < 99; ++f) {
      const FrameReport r = sim.advance_frame(p);
      ASSERT_TRUE(std::isfinite(r.volume));
      drift[correct] = std::max(drift[correct], std::abs(r.volume_change));
    }
    EXPECT_TRUE(sim.finite());
  }
  RecordProperty("drift_without_correction", std::to_string(drift[0]));
  RecordProperty("drift_with_correction", std::to_string(drift[1]));
  std::printf("dam break, 100 frames at 48 x 24 x 12 cells: largest volume drift %.4f without correction, %.4f with\n", drift[0], drift[1]);
  EXPECT_LT(drift[1], 0.01);
  EXPECT_GT(drift[0], drift[1]);
}

TEST(Fluid, SurfaceIsClosedAgainstTheWalls) {
  Settings s = unit_box(16);
  Progress p;
  Simulation sim(s, *dam(), nullptr, p);
  const Mesh m = sim.surface(p);
  ASSERT_GT(m.num_faces(), 0u);
  // The column's box: its bounds are the water's, to half a cell.
  BoundingBox b = bounding_box(m);
  EXPECT_NEAR(b.min.x(), 0, 0.5 / 16);
  EXPECT_NEAR(b.max.x(), 0.4, 0.5 / 16);
  EXPECT_NEAR(b.max.y(), 0.6, 0.5 / 16);
}

TEST(Fluid, RefusesADomainWithoutWater) {
  Progress p;
  EXPECT_THROW(Simulation(unit_box(8), *implicit::sphere({5, 5, 5}, 1), nullptr, p), InvalidInput);
}

}  // namespace
}  // namespace facet::fluid
