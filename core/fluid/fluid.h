#pragma once
// Water with a free surface by Stam's stable fluids (operator splitting, no viscosity) on a
// staggered MAC grid, after Bridson's "Fluid Simulation for Computer Graphics":
//
//   1. the free surface φ (a narrow-band level set, levelset::LevelSet, sampled at cell
//      centres) is advected with the flow, semi-Lagrangian (trilinear resampling by
//      default; tricubic smears less but, measured on the dam breaks, costs 4× as much and
//      kept volume no better);
//   2. self-advection: each face velocity is traced back along the flow (RK2 midpoint, in
//      grid space, trilinear interpolation of the staggered components) and resampled;
//   3. external forces: gravity, forward Euler;
//   4. boundary conditions: faces on solid cells and the domain walls carry no flow;
//   5. pressure projection: the Poisson equation on the fluid cells, p = 0 at the free
//      surface placed with sub-cell accuracy (the ghost-fluid θ = φ_in / (φ_in − φ_out)),
//      solved matrix-free by conjugate gradients to a relative `tolerance`, preconditioned
//      by a multigrid V-cycle (multigrid.h; or by modified incomplete Cholesky, MIC(0)) and
//      started from the last step's pressure; after it, the discrete divergence of each
//      fluid cell equals the solver's residual;
//   6. velocities are extrapolated into the air a few cells deep (breadth-first layers of
//      averages), so the next advection finds valid values next to the surface.
//
// The step is Δt = cfl·h / (max|u| + √(5 h |g|)) (the second term bounds the speed gravity
// adds within the step; max|u| over the fluid cells, each component the larger of the
// cell's two faces), in equal substeps that end on each frame (the volume correction below
// sets a rate in one step that acts in the next, so their lengths should not alternate).
//
// Volume: semi-Lagrangian advection and reinitialisation lose a little volume each step.
// With `volume_correction` the projection aims for a divergence instead of zero: the lost
// volume ΔV = V₀ − V spread over the fluid cells as a rate ΔV / Δt, so the water grows
// back within the next step, plus 0.3 of the losses summed over the steps (Kim et al.'s
// volume control, proportional and integral), which takes back what the surface smears.

#include <array>
#include <cstdint>
#include <vector>

#include "core/fluid/multigrid.h"
#include "core/implicit/scene.h"
#include "core/levelset/level_set.h"
#include "core/mesh/mesh.h"
#include "core/mesh/progress.h"

namespace facet::fluid {

//! The pressure solve's preconditioner.
enum class Preconditioner { Multigrid, Mic0 };

struct Settings {
  BoundingBox domain;        //!< the box the water lives in; its walls are solid
  int resolution = 64;       //!< cells along the domain's longest side (cubic cells)
  Vec3d gravity{0, -9.81, 0};
  double fps = 30;
  double cfl = 2;            //!< the largest step, in cells the fastest water moves
  bool volume_correction = true;
  double tolerance = 1e-4;   //!< pressure: stop when max |residual| ≤ tolerance · max |rhs|
  int max_iterations = 1000;
  Preconditioner preconditioner = Preconditioner::Multigrid;
  int band = 4;              //!< the free surface's narrow band, voxels
  bool cubic_surface = false;  //!< resample the surface tricubic rather than trilinear (see above)
};

//! Cells per axis for a domain and resolution (the longest side gets `resolution`).
std::array<int, 3> grid_cells(const BoundingBox& domain, int resolution);

struct FrameReport {
  int frame = 0;
  double time = 0;
  double volume = 0;
  double volume_change = 0;   //!< (V − V₀) / V₀
  double max_divergence = 0;  //!< largest |∇·u − target| over the fluid cells after projection, 1/s
  int substeps = 0;
  int iterations = 0;         //!< pressure iterations, all substeps
  int max_step_iterations = 0;
  bool converged = true;      //!< every projection reached the tolerance
  int fluid_cells = 0;
  double max_speed = 0;       //!< over the faces of fluid cells
  double seconds = 0, advect_seconds = 0, project_seconds = 0, surface_seconds = 0;
};

class Simulation {
 public:
  //! Water where `water` < 0 outside `solids` (may be null), at rest.
  Simulation(const Settings& settings, const implicit::Node& water, const implicit::Node* solids, Progress& progress);

  //! Advances one frame (1 / fps) in substeps.
  FrameReport advance_frame(Progress& progress);
  //! One substep of `dt`; adds its phases' times, iterations and divergence to `report`.
  void substep(double dt, Progress& progress, FrameReport* report = nullptr);
  //! The step the CFL condition allows now.
  double stable_dt() const;

  //! The water's surface, closed against the walls and solids.
  Mesh surface(Progress& progress) const;

  double volume() const;
  double initial_volume() const { return initial_volume_; }
  const std::array<int, 3>& cells() const { return n_; }
  double spacing() const { return h_; }
  double time() const { return time_; }
  bool fluid(int i, int j, int k) const { return type_[cell(i, j, k)] == kFluid; }
  bool solid(int i, int j, int k) const { return type_[cell(i, j, k)] == kSolid; }
  //! The free surface's level set (inside negative), sampled at cell centres.
  const levelset::LevelSet& level_set() const { return phi_; }
  //! Discrete divergence of cell (i, j, k), 1/s.
  double divergence(int i, int j, int k) const;
  //! The divergence the last projection aimed for in fluid cells (volume correction), 1/s.
  double target_divergence() const { return target_ / h_; }
  //! Face velocity component `axis` of face (i, j, k) (face i sits at x = min + i·h).
  double face(int axis, int i, int j, int k) const { return u_[axis][face_index(axis, i, j, k)]; }
  //! The velocity at a point, trilinear per staggered component.
  Vec3d velocity(const Vec3d& p) const;
  //! The same at the centre of face (component a; i, j, k), from the faces around it.
  Vec3d face_velocity(int a, int i, int j, int k) const;
  //! The same at the centre of cell (i, j, k): each component the mean of its two faces.
  Vec3d centre_velocity(int i, int j, int k) const;
  //! Largest speed over the faces of fluid cells.
  double max_fluid_speed() const;
  //! Whether every velocity and φ value is finite.
  bool finite() const;

  struct Projection {
    int iterations = 0;
    double rhs = 0;       //!< max |b|, before the solve
    double residual = 0;  //!< max |b − A p| at the end = max |divergence − target|·h
    bool converged = true;
  };
  const Projection& last_projection() const { return projection_; }

 private:
  enum : std::uint8_t { kAir = 0, kFluid = 1, kSolid = 2 };
  std::size_t cell(int i, int j, int k) const { return (std::size_t(k) * n_[1] + j) * n_[0] + i; }
  std::size_t face_index(int axis, int i, int j, int k) const {
    const auto& d = fdims_[axis];
    return (std::size_t(k) * d[1] + j) * d[0] + i;
  }
  double interpolate(int axis, const Vec3d& p) const;
  //! Component `axis` at the point between faces c and c + 1 (per axis) with weights t.
  double trilinear(int axis, const int c[3], const double t[3]) const;
  //! The face (component `a`, index i, j, k) belongs to a fluid cell on either side.
  bool fluid_face(int a, int i, int j, int k) const;
  //! The CFL speed: over the fluid cells, the largest |u| whose components are each the
  //! larger magnitude of the cell's two faces on that axis.
  double max_speed_bound() const;
  void classify();
  void advect_velocity(double dt);
  void project(double dt, const Progress& progress);
  void extrapolate(int layers);

  Settings settings_;
  std::array<int, 3> n_{};
  double h_ = 0;
  double inv_h_ = 0;
  Vec3d origin_;                                  // the domain's min corner
  std::array<std::array<int, 3>, 3> fdims_{};     // face grid dims per component
  std::array<std::vector<double>, 3> u_, spare_;  // face velocities
  std::array<std::vector<std::uint8_t>, 3> wall_; // face carries no flow (solid or domain wall)
  std::vector<std::uint8_t> type_;
  std::array<int, 3> fluid_lo_{}, fluid_hi_{};     // the fluid cells' box (classify(); lo > hi: none)
  std::array<int, 3> extrapolated_lo_{}, extrapolated_hi_{};  // the cells the last extrapolation covered
  std::vector<std::uint8_t> known_, fresh_;       // extrapolate()'s flags
  std::vector<float> solid_phi_;                  // the solids' field at cell centres
  levelset::LevelSet phi_;
  double initial_volume_ = 0;
  double time_ = 0;
  double target_ = 0;                             // target divergence · h in fluid cells
  double lost_sum_ = 0;                           // the volume correction's integral: Σ (V₀ − V) over the steps
  static constexpr double kIntegralGain = 0.3;
  Projection projection_;
  std::vector<double> pressure_;                  // the last solve's p per cell (0 outside the fluid)
  double pressure_dt_ = 0;                        // and its step
  PoissonMultigrid mg_;
  struct Scratch {  // project()'s buffers
    std::vector<std::int32_t> index, slab;
    std::vector<std::array<int, 3>> cells;
    std::vector<std::array<std::int32_t, 6>> nbr;
    std::vector<double> diag, b, precon, p, r, z, s, As;
  } scratch_;
  std::vector<double> grid_diag_;                 // the fluid cells' diagonal, per cell, for mg_
};

}  // namespace facet::fluid
