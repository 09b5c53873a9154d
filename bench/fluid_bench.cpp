// The fluid solver's cost: per-step time split into advection (velocity self-advection and
// extrapolation), pressure projection and surface tracking, solver iterations per step and
// cells·steps per second, for the dam break in a unit cube (water [0,0.4]×[0,0.6]×[0,1]) at
// 32³, 64³ and 128³; and the goal's run, 100 frames at 30 fps at 64³; the projection's growth
// with the grid for both preconditioners; and the volume drift with and without the
// correction. No peer library: no grid water solver is packaged in Debian (Mantaflow,
// Houdini and the like are not).
//
// Prints markdown tables (scripts/bench puts them in bench/RESULTS.md).
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "core/fluid/fluid.h"

using namespace facet;

namespace {

struct Row {
  int resolution = 0, frames = 0;
  long long cells = 0;
  fluid::FrameReport total;
  double wall = 0, largest_change = 0;
};

Row run(int resolution, int frames, fluid::Preconditioner pre = fluid::Preconditioner::Multigrid, bool correct = true, bool mesh = true,
        double cfl = fluid::Settings{}.cfl) {
  fluid::Settings s;
  s.cfl = cfl;
  s.domain = {Vec3d::Zero(), Vec3d::Ones()};
  s.resolution = resolution;
  s.preconditioner = pre;
  s.volume_correction = correct;
  Progress p;
  const auto water = implicit::box({0, 0, 0}, {0.4, 0.6, 1});
  const auto t0 = std::chrono::steady_clock::now();
  fluid::Simulation sim(s, *water, nullptr, p);
  Row r;
  r.resolution = resolution;
  r.frames = frames;
  r.cells = (long long)resolution * resolution * resolution;
  for (int f = 1; f < frames; ++f) {
    const fluid::FrameReport fr = sim.advance_frame(p);
    if (mesh) sim.surface(p);  // each frame is meshed, as the job does
    r.total.substeps += fr.substeps;
    r.total.iterations += fr.iterations;
    r.total.advect_seconds += fr.advect_seconds;
    r.total.project_seconds += fr.project_seconds;
    r.total.surface_seconds += fr.surface_seconds;
    r.largest_change = std::max(r.largest_change, std::abs(fr.volume_change));
  }
  r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const int big_frames = argc > 1 ? std::atoi(argv[1]) : 4;
  // Every row at the default cfl, and the goal's run again at cfl 1.
  const double cfl = fluid::Settings{}.cfl;
  std::printf("| grid | cfl | frames | steps | advection ms/step | projection ms/step | surface ms/step | CG iterations/step | cells·steps/s | wall s (with meshing) | largest volume change |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  struct Case {
    int res, frames;
    double cfl;
  };
  for (const auto [res, frames, c] : {Case{32, 100, cfl}, Case{64, 100, cfl}, Case{64, 100, 1.0}, Case{128, big_frames, cfl}}) {
    const Row r = run(res, frames, fluid::Preconditioner::Multigrid, true, true, c);
    const double steps = std::max(1, r.total.substeps);
    const double busy = r.total.advect_seconds + r.total.project_seconds + r.total.surface_seconds;
    std::printf("| %d³ | %g | %d | %d | %.1f | %.1f | %.1f | %.1f | %.3g | %.1f | %.2f%% |\n", res, c, frames, r.total.substeps,
                1e3 * r.total.advect_seconds / steps, 1e3 * r.total.project_seconds / steps, 1e3 * r.total.surface_seconds / steps,
                r.total.iterations / steps, double(r.cells) * steps / busy, r.wall, 100 * r.largest_change);
    std::fflush(stdout);
  }
  // The projection's growth with the grid, over the same simulated time (the first frames).
  std::printf("\n| grid | preconditioner | steps | CG iterations/step | projection ms/step | projection µs per cell·step |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (const int res : {32, 64, 128})
    for (const auto pre : {fluid::Preconditioner::Multigrid, fluid::Preconditioner::Mic0}) {
      const Row r = run(res, 4, pre, true, false);
      const double steps = std::max(1, r.total.substeps);
      std::printf("| %d³ | %s | %d | %.1f | %.1f | %.3f |\n", res, pre == fluid::Preconditioner::Multigrid ? "multigrid" : "MIC(0)",
                  r.total.substeps, r.total.iterations / steps, 1e3 * r.total.project_seconds / steps,
                  1e6 * r.total.project_seconds / steps / double(r.cells));
      std::fflush(stdout);
    }
  // Volume drift with and without the correction.
  std::printf("\n| grid | frames | largest volume change, corrected | uncorrected |\n|---|---|---|---|\n");
  for (const int res : {32, 64}) {
    const Row with = run(res, 100, fluid::Preconditioner::Multigrid, true, false);
    const Row without = run(res, 100, fluid::Preconditioner::Multigrid, false, false);
    std::printf("| %d³ | 100 | %.2f%% | %.2f%% |\n", res, 100 * with.largest_change, 100 * without.largest_change);
    std::fflush(stdout);
  }
}
