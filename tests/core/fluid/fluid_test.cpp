#include <gtest/gtest.h>

#include <cmath>

#include "core/fluid/fluid.h"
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
