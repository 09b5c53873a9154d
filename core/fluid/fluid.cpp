#include "core/fluid/fluid.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>

#include "core/implicit/marching_cubes.h"
#include "core/mesh/errors.h"

namespace facet::fluid {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double spacing_of(const BoundingBox& domain, int resolution) {
  return (domain.max - domain.min).maxCoeff() / resolution;
}

implicit::Grid centre_grid(const BoundingBox& domain, int resolution) {
  implicit::Grid g;
  g.spacing = spacing_of(domain, resolution);
  g.origin = domain.min + Vec3d::Constant(0.5 * g.spacing);
  g.samples = grid_cells(domain, resolution);
  return g;
}


}  // namespace

std::array<int, 3> grid_cells(const BoundingBox& domain, int resolution) {
  const Vec3d size = domain.max - domain.min;
  const double h = size.maxCoeff() / resolution;
  std::array<int, 3> n{};
  for (int d = 0; d < 3; ++d) n[d] = std::max(1, int(std::lround(size[d] / h)));
  return n;
}

Simulation::Simulation(const Settings& settings, const implicit::Node& water, const implicit::Node* solids,
                       Progress& progress)
    : settings_(settings),
      n_(grid_cells(settings.domain, settings.resolution)),
      h_(spacing_of(settings.domain, settings.resolution)),
      inv_h_(1 / h_),
      origin_(settings.domain.min),
      phi_(centre_grid(settings.domain, settings.resolution), settings.band) {
  for (int d = 0; d < 3; ++d)
    if (n_[d] < 3) throw InvalidInput("the domain must be at least 3 cells deep on every axis");
  if (!(settings.fps > 0) || !(settings.cfl > 0) || !(settings.tolerance > 0) || settings.max_iterations < 1)
    throw InvalidInput("fps, cfl, tolerance and max_iterations must be positive");
  const std::size_t cells = std::size_t(n_[0]) * n_[1] * n_[2];
  type_.assign(cells, kAir);
  solid_phi_.assign(cells, 1e30f);
  for (int a = 0; a < 3; ++a) {
    fdims_[a] = n_;
    fdims_[a][a] += 1;
    u_[a].assign(std::size_t(fdims_[a][0]) * fdims_[a][1] * fdims_[a][2], 0.0);
    wall_[a].assign(u_[a].size(), 0);
  }
  if (solids) {
    const long nk = n_[2];
#pragma omp parallel for schedule(static)
    for (long k = 0; k < nk; ++k)
      for (int j = 0; j < n_[1]; ++j)
        for (int i = 0; i < n_[0]; ++i) {
          const double s = solids->value(origin_ + h_ * Vec3d(i + 0.5, j + 0.5, double(k) + 0.5));
          solid_phi_[cell(i, j, int(k))] = float(s);
          if (s < 0) type_[cell(i, j, int(k))] = kSolid;
        }
  }
  // Faces on the domain walls or touching a solid cell carry no flow.
  for (int a = 0; a < 3; ++a) {
    const auto& d = fdims_[a];
    for (int k = 0; k < d[2]; ++k)
      for (int j = 0; j < d[1]; ++j)
        for (int i = 0; i < d[0]; ++i) {
          int c[3] = {i, j, k};
          bool wall = c[a] == 0 || c[a] == n_[a];
          if (!wall) {
            int lo[3] = {i, j, k};
            lo[a] -= 1;
            wall = type_[cell(lo[0], lo[1], lo[2])] == kSolid || type_[cell(i, j, k)] == kSolid;
          }
          wall_[a][face_index(a, i, j, k)] = wall;
        }
  }
  // The water, less whatever the solids take.
  class WaterOutsideSolids final : public implicit::Node {
   public:
    WaterOutsideSolids(const implicit::Node& w, const implicit::Node* s) : w_(w), s_(s) {}
    double value(const Vec3d& p) const override { return s_ ? std::max(w_.value(p), -s_->value(p)) : w_.value(p); }
    bool is_distance_bound() const override { return w_.is_distance_bound() && (!s_ || s_->is_distance_bound()); }
    std::optional<BoundingBox> bounds() const override { return w_.bounds(); }
    std::string kind() const override { return "water"; }

   private:
    const implicit::Node& w_;
    const implicit::Node* s_;
  };
  phi_.set_from(WaterOutsideSolids(water, solids), progress);
  classify();
  extrapolated_lo_ = n_;  // nothing extrapolated yet: every face is at rest
  extrapolated_hi_ = {-1, -1, -1};
  initial_volume_ = volume();
  if (initial_volume_ <= 0) throw InvalidInput("there is no water inside the domain (outside the solids)");
}

// ---------------------------------------------------------------- sampling

namespace {
// Per grid axis, the trilinear stencil's lower sample and weight for a coordinate `x` (in
// samples) over `n` samples, clamped to the grid.
struct Tap {
  int c;
  double t;
};
inline Tap tap(double x, int n) {
  x = std::clamp(x, 0.0, double(n - 1));
  const int c = std::min(int(x), n - 2);
  return {c, x - c};
}
}  // namespace

double Simulation::trilinear(int axis, const int c[3], const double t[3]) const {
  const auto& d = fdims_[axis];
  const std::vector<double>& u = u_[axis];
  const std::size_t sx = 1, sy = std::size_t(d[0]), sz = std::size_t(d[0]) * d[1];
  const std::size_t b = face_index(axis, c[0], c[1], c[2]);
  const double x00 = u[b] + t[0] * (u[b + sx] - u[b]);
  const double x10 = u[b + sy] + t[0] * (u[b + sy + sx] - u[b + sy]);
  const double x01 = u[b + sz] + t[0] * (u[b + sz + sx] - u[b + sz]);
  const double x11 = u[b + sz + sy] + t[0] * (u[b + sz + sy + sx] - u[b + sz + sy]);
  const double y0 = x00 + t[1] * (x10 - x00), y1 = x01 + t[1] * (x11 - x01);
  return y0 + t[2] * (y1 - y0);
}

double Simulation::interpolate(int axis, const Vec3d& p) const {
  const auto& d = fdims_[axis];
  const Vec3d g = (p - origin_) * inv_h_;
  int c[3];
  double t[3];
  for (int e = 0; e < 3; ++e) {
    const Tap s = tap(g[e] - (e == axis ? 0.0 : 0.5), d[e]);
    c[e] = s.c;
    t[e] = s.t;
  }
  return trilinear(axis, c, t);
}

Vec3d Simulation::velocity(const Vec3d& p) const {
  // The three staggered components share their stencils: along each axis, a component
  // samples either the faces (its own axis) or the cell centres (the others).
  const Vec3d g = (p - origin_) * inv_h_;
  Tap at_face[3], at_centre[3];
  for (int e = 0; e < 3; ++e) {
    at_face[e] = tap(g[e], n_[e] + 1);
    at_centre[e] = tap(g[e] - 0.5, n_[e]);
  }
  Vec3d v;
  for (int a = 0; a < 3; ++a) {
    int c[3];
    double t[3];
    for (int e = 0; e < 3; ++e) {
      const Tap& s = e == a ? at_face[e] : at_centre[e];
      c[e] = s.c;
      t[e] = s.t;
    }
    v[a] = trilinear(a, c, t);
  }
  return v;
}

Vec3d Simulation::centre_velocity(int i, int j, int k) const {
  return {0.5 * (face(0, i, j, k) + face(0, i + 1, j, k)), 0.5 * (face(1, i, j, k) + face(1, i, j + 1, k)),
          0.5 * (face(2, i, j, k) + face(2, i, j, k + 1))};
}

Vec3d Simulation::face_velocity(int a, int i, int j, int k) const {
  // Its own component, and each other one as the mean of the four faces around (exactly what
  // trilinear interpolation gives there, with the same clamping at the walls).
  Vec3d v;
  const int c[3] = {i, j, k};
  for (int b = 0; b < 3; ++b) {
    if (b == a) {
      v[b] = u_[a][face_index(a, i, j, k)];
      continue;
    }
    double s = 0;
    for (int da = -1; da <= 0; ++da)
      for (int db = 0; db <= 1; ++db) {
        int q[3] = {c[0], c[1], c[2]};
        q[a] = std::clamp(q[a] + da, 0, n_[a] - 1);
        q[b] += db;
        s += u_[b][face_index(b, q[0], q[1], q[2])];
      }
    v[b] = 0.25 * s;
  }
  return v;
}

double Simulation::divergence(int i, int j, int k) const {
  return (u_[0][face_index(0, i + 1, j, k)] - u_[0][face_index(0, i, j, k)] + u_[1][face_index(1, i, j + 1, k)] -
          u_[1][face_index(1, i, j, k)] + u_[2][face_index(2, i, j, k + 1)] - u_[2][face_index(2, i, j, k)]) /
         h_;
}

double Simulation::volume() const {
  // A one-cell smeared Heaviside of −φ over the cells that are not solid.
  double v = 0;
  const long nk = n_[2];
#pragma omp parallel for reduction(+ : v) schedule(static)
  for (long k = 0; k < nk; ++k)
    for (int j = 0; j < n_[1]; ++j)
      for (int i = 0; i < n_[0]; ++i)
        if (type_[cell(i, j, int(k))] != kSolid) v += std::clamp(0.5 - phi_.at(i, j, int(k)) / h_, 0.0, 1.0);
  return v * h_ * h_ * h_;
}

double Simulation::max_fluid_speed() const {
  double most = 0;
  for (int k = 0; k < n_[2]; ++k)
    for (int j = 0; j < n_[1]; ++j)
      for (int i = 0; i < n_[0]; ++i)
        if (type_[cell(i, j, k)] == kFluid) {
          most = std::max(most, centre_velocity(i, j, k).norm());
        }
  return most;
}

bool Simulation::finite() const {
  for (const auto& u : u_)
    for (double x : u)
      if (!std::isfinite(x)) return false;
  for (int k = 0; k < n_[2]; ++k)
    for (int j = 0; j < n_[1]; ++j)
      for (int i = 0; i < n_[0]; ++i)
        if (!std::isfinite(phi_.at(i, j, k))) return false;
  return true;
}

double Simulation::max_speed_bound() const {
  double most = 0;
  const long nk = n_[2];
#pragma omp parallel for reduction(max : most) schedule(static)
  for (long k = 0; k < nk; ++k)
    for (int j = 0; j < n_[1]; ++j)
      for (int i = 0; i < n_[0]; ++i) {
        if (type_[cell(i, j, int(k))] != kFluid) continue;
        double s = 0;
        for (int a = 0; a < 3; ++a) {
          int hi[3] = {i, j, int(k)};
          hi[a] += 1;
          const double c = std::max(std::abs(face(a, i, j, int(k))), std::abs(face(a, hi[0], hi[1], hi[2])));
          s += c * c;
        }
        most = std::max(most, s);
      }
  return std::sqrt(most);
}

double Simulation::stable_dt() const {
  const double speed = max_speed_bound() + std::sqrt(5 * h_ * settings_.gravity.norm());
  return speed > 0 ? settings_.cfl * h_ / speed : 1e30;
}

// ---------------------------------------------------------------- the step

void Simulation::classify() {
  const long nk = n_[2];
  int lo0 = n_[0], lo1 = n_[1], lo2 = n_[2], hi0 = -1, hi1 = -1, hi2 = -1;
#pragma omp parallel for schedule(static) reduction(min : lo0, lo1, lo2) reduction(max : hi0, hi1, hi2)
  for (long k = 0; k < nk; ++k)
    for (int j = 0; j < n_[1]; ++j)
      for (int i = 0; i < n_[0]; ++i) {
        std::uint8_t& t = type_[cell(i, j, int(k))];
        if (t == kSolid) continue;
        t = phi_.at(i, j, int(k)) < 0 ? kFluid : kAir;
        if (t == kFluid) {
          lo0 = std::min(lo0, i), lo1 = std::min(lo1, j), lo2 = std::min(lo2, int(k));
          hi0 = std::max(hi0, i), hi1 = std::max(hi1, j), hi2 = std::max(hi2, int(k));
        }
      }
  fluid_lo_ = {lo0, lo1, lo2};
  fluid_hi_ = {hi0, hi1, hi2};
}

bool Simulation::fluid_face(int a, int i, int j, int k) const {
  int lo[3] = {i, j, k};
  lo[a] -= 1;
  const bool hi_fluid = (a == 0 ? i : a == 1 ? j : k) < n_[a] && type_[cell(i, j, k)] == kFluid;
  return hi_fluid || (lo[a] >= 0 && type_[cell(lo[0], lo[1], lo[2])] == kFluid);
}

void Simulation::advect_velocity(double dt) {
  // Only the faces of fluid cells: the projection reads and writes those alone, and the
  // extrapolation after it gives every other face its value again. Gravity (forward Euler)
  // is added to the same faces, and faces that carry no flow are set to rest.
  const Vec3d g = settings_.gravity * dt;
  for (int a = 0; a < 3; ++a) {
    const auto d = fdims_[a];
    const std::vector<std::uint8_t>& wall = wall_[a];
    spare_[a].resize(u_[a].size());
    const long nk = d[2];
#pragma omp parallel for schedule(dynamic, 1)
    for (long k = 0; k < nk; ++k)
      for (int j = 0; j < d[1]; ++j)
        for (int i = 0; i < d[0]; ++i) {
          const std::size_t f = face_index(a, i, j, int(k));
          if (!fluid_face(a, i, j, int(k))) {
            spare_[a][f] = u_[a][f];
            continue;
          }
          if (wall[f]) {
            spare_[a][f] = 0;
            continue;
          }
          Vec3d x = origin_ + h_ * Vec3d(i + 0.5, j + 0.5, double(k) + 0.5);
          x[a] -= 0.5 * h_;
          const Vec3d mid = x - 0.5 * dt * face_velocity(a, i, j, int(k));
          spare_[a][f] = interpolate(a, x - dt * velocity(mid)) + g[a];
        }
  }
  std::swap(u_, spare_);
}

void Simulation::project(double dt, const Progress& progress) {
  // Fluid cells in lexicographic order (the order MIC(0) factors in), with their fluid
  // neighbours (−x, +x, −y, +y, −z, +z; −1 where not fluid) and diagonals.
  // (Counted per slab of k, then numbered in parallel from each slab's offset.)
  // (The buffers are members, kept from step to step: allocating them afresh cost more in
  // page faults than some of the work done in them.)
  std::vector<std::int32_t>& index = scratch_.index;
  std::vector<std::int32_t>& slab = scratch_.slab;
  index.assign(type_.size(), -1);
  slab.assign(std::size_t(n_[2]) + 1, 0);
  const long nz = n_[2];
#pragma omp parallel for schedule(static)
  for (long k = 0; k < nz; ++k) {
    std::int32_t c = 0;
    for (int j = 0; j < n_[1]; ++j)
      for (int i = 0; i < n_[0]; ++i) c += type_[cell(i, j, int(k))] == kFluid;
    slab[std::size_t(k) + 1] = c;
  }
  for (long k = 0; k < nz; ++k) slab[std::size_t(k) + 1] += slab[std::size_t(k)];
  std::vector<std::array<int, 3>>& cells = scratch_.cells;
  cells.resize(std::size_t(slab.back()));
#pragma omp parallel for schedule(static)
  for (long k = 0; k < nz; ++k) {
    std::int32_t q = slab[std::size_t(k)];
    for (int j = 0; j < n_[1]; ++j)
      for (int i = 0; i < n_[0]; ++i)
        if (type_[cell(i, j, int(k))] == kFluid) {
          index[cell(i, j, int(k))] = q;
          cells[std::size_t(q++)] = {i, j, int(k)};
        }
  }
  const long m = long(cells.size());
  projection_ = {};
  if (m == 0) return;
  std::vector<std::array<std::int32_t, 6>>& nbr = scratch_.nbr;
  std::vector<double>&diag = scratch_.diag, &b = scratch_.b;
  nbr.resize(cells.size());
  diag.resize(cells.size());
  b.resize(cells.size());
  // Per face of a fluid cell towards air: 1/θ, the ghost-fluid weight (p = 0 at θ·h).
  auto ghost = [&](int i, int j, int k, int ni, int nj, int nk) {
    const double in = phi_.at(i, j, k), out = phi_.at(ni, nj, nk);
    const double theta = out > in ? std::clamp(in / (in - out), 0.05, 1.0) : 1.0;
    return 1.0 / theta;
  };
#pragma omp parallel for schedule(static)
  for (long q = 0; q < m; ++q) {
    const auto [i, j, k] = cells[std::size_t(q)];
    double dsum = 0;
    for (int dir = 0; dir < 6; ++dir) {
      const int a = dir / 2, s = dir % 2;  // s = 1: the + side
      int c[3] = {i, j, k};
      int f[3] = {i, j, k};
      c[a] += s ? 1 : -1;
      f[a] += s;
      nbr[std::size_t(q)][dir] = -1;
      if (wall_[a][face_index(a, f[0], f[1], f[2])]) continue;
      const std::uint8_t t = type_[cell(c[0], c[1], c[2])];
      if (t == kFluid) {
        nbr[std::size_t(q)][dir] = index[cell(c[0], c[1], c[2])];
        dsum += 1;
      } else {
        dsum += ghost(i, j, k, c[0], c[1], c[2]);
      }
    }
    diag[std::size_t(q)] = dsum;
    b[std::size_t(q)] = target_ - divergence(i, j, k) * h_;
  }
  // The preconditioner: a multigrid V-cycle over the whole grid, or MIC(0) over the fluid
  // cells in their lexicographic order.
  const bool multigrid = settings_.preconditioner == Preconditioner::Multigrid;
  if (multigrid) {
    grid_diag_.assign(type_.size(), 0.0);
    for (long q = 0; q < m; ++q) {
      const auto [i, j, k] = cells[std::size_t(q)];
      grid_diag_[cell(i, j, k)] = diag[std::size_t(q)];
    }
    mg_.reset(n_, type_, grid_diag_);  // kAir, kFluid, kSolid are its Dirichlet, unknown, Neumann
  }
  // MIC(0) (Bridson's tuning: τ = 0.97, σ = 0.25). The couplings are −1 between fluid cells.
  std::vector<double>& precon = scratch_.precon;
  precon.resize(multigrid ? 0 : cells.size());
  constexpr double tau = 0.97, sigma = 0.25;
  for (long q = 0; q < m && !multigrid; ++q) {
    const auto& nb = nbr[std::size_t(q)];
    double e = diag[std::size_t(q)];
    for (int a = 0; a < 3; ++a) {
      const std::int32_t lo = nb[2 * a];
      if (lo < 0) continue;
      const double p = precon[std::size_t(lo)];
      // The lower neighbour's couplings along the two other axes, on their + side.
      int others = 0;
      for (int o = 0; o < 3; ++o)
        if (o != a && nbr[std::size_t(lo)][2 * o + 1] >= 0) ++others;
      e -= p * p * (1 + tau * others);
    }
    if (e < sigma * diag[std::size_t(q)]) e = diag[std::size_t(q)];
    precon[std::size_t(q)] = e > 0 ? 1 / std::sqrt(e) : 0;
  }
  auto apply_precon = [&](const std::vector<double>& r, std::vector<double>& z) {
    if (multigrid) {
      std::vector<double>& rhs = mg_.rhs();
#pragma omp parallel for schedule(static)
      for (long q = 0; q < m; ++q) {
        const auto [i, j, k] = cells[std::size_t(q)];
        rhs[cell(i, j, k)] = r[std::size_t(q)];
      }
      mg_.apply();
      const std::vector<double>& x = mg_.solution();
#pragma omp parallel for schedule(static)
      for (long q = 0; q < m; ++q) {
        const auto [i, j, k] = cells[std::size_t(q)];
        z[std::size_t(q)] = x[cell(i, j, k)];
      }
      return;
    }
    for (long q = 0; q < m; ++q) {
      double t = r[std::size_t(q)];
      for (int a = 0; a < 3; ++a)
        if (const std::int32_t lo = nbr[std::size_t(q)][2 * a]; lo >= 0) t += precon[std::size_t(lo)] * z[std::size_t(lo)];
      z[std::size_t(q)] = t * precon[std::size_t(q)];
    }
    for (long q = m - 1; q >= 0; --q) {
      double up = 0;
      for (int a = 0; a < 3; ++a)
        if (const std::int32_t hi = nbr[std::size_t(q)][2 * a + 1]; hi >= 0) up += z[std::size_t(hi)];
      z[std::size_t(q)] = (z[std::size_t(q)] + precon[std::size_t(q)] * up) * precon[std::size_t(q)];
    }
  };
  auto apply_a = [&](const std::vector<double>& x, std::vector<double>& y) {
#pragma omp parallel for schedule(static)
    for (long q = 0; q < m; ++q) {
      double v = diag[std::size_t(q)] * x[std::size_t(q)];
      for (std::int32_t n : nbr[std::size_t(q)])
        if (n >= 0) v -= x[std::size_t(n)];
      y[std::size_t(q)] = v;
    }
  };
  auto dot = [&](const std::vector<double>& x, const std::vector<double>& y) {
    double s = 0;
#pragma omp parallel for reduction(+ : s) schedule(static)
    for (long q = 0; q < m; ++q) s += x[std::size_t(q)] * y[std::size_t(q)];
    return s;
  };
  auto max_abs = [&](const std::vector<double>& x) {
    double s = 0;
#pragma omp parallel for reduction(max : s) schedule(static)
    for (long q = 0; q < m; ++q) s = std::max(s, std::abs(x[std::size_t(q)]));
    return s;
  };
  // Preconditioned conjugate gradients, from the last step's pressure (scaled to this step's
  // Δt; cells that just filled start at 0): the field changes little from step to step.
  std::vector<double>&p = scratch_.p, &r = scratch_.r, &z = scratch_.z, &s = scratch_.s, &As = scratch_.As;
  p.assign(cells.size(), 0.0);
  r = b;
  z.resize(cells.size());
  s.resize(cells.size());
  As.resize(cells.size());
  projection_.rhs = max_abs(b);
  const double goal = settings_.tolerance * projection_.rhs;
  if (pressure_dt_ > 0) {
    const double scale = dt / pressure_dt_;
#pragma omp parallel for schedule(static)
    for (long q = 0; q < m; ++q) {
      const auto [i, j, k] = cells[std::size_t(q)];
      p[std::size_t(q)] = scale * pressure_[cell(i, j, k)];
    }
    apply_a(p, As);
#pragma omp parallel for schedule(static)
    for (long q = 0; q < m; ++q) r[std::size_t(q)] = b[std::size_t(q)] - As[std::size_t(q)];
  }
  double residual = max_abs(r);
  if (residual > goal) {
    apply_precon(r, z);
    s = z;
    double rho = dot(z, r);
    for (int it = 0; it < settings_.max_iterations && residual > goal; ++it) {
      if (it % 8 == 7) progress.check();
      apply_a(s, As);
      const double alpha = rho / dot(s, As);
#pragma omp parallel for schedule(static)
      for (long q = 0; q < m; ++q) {
        p[std::size_t(q)] += alpha * s[std::size_t(q)];
        r[std::size_t(q)] -= alpha * As[std::size_t(q)];
      }
      residual = max_abs(r);
      projection_.iterations = it + 1;
      if (residual <= goal) break;
      apply_precon(r, z);
      const double rho_new = dot(z, r);
      const double beta = rho_new / rho;
      rho = rho_new;
#pragma omp parallel for schedule(static)
      for (long q = 0; q < m; ++q) s[std::size_t(q)] = z[std::size_t(q)] + beta * s[std::size_t(q)];
    }
  }
  projection_.residual = residual;
  projection_.converged = residual <= goal;
  pressure_.resize(type_.size());
  std::fill(pressure_.begin(), pressure_.end(), 0.0);
#pragma omp parallel for schedule(static)
  for (long q = 0; q < m; ++q) {
    const auto [i, j, k] = cells[std::size_t(q)];
    pressure_[cell(i, j, k)] = p[std::size_t(q)];
  }
  pressure_dt_ = dt;
  // The update u −= ∇p over the faces of fluid cells (p scaled by Δt / (ρ h): no constants).
  for (int a = 0; a < 3; ++a) {
    const auto d = fdims_[a];
    std::vector<double>& u = u_[a];
    const long nk = d[2];
#pragma omp parallel for schedule(static)
    for (long k = 0; k < nk; ++k)
      for (int j = 0; j < d[1]; ++j)
        for (int i = 0; i < d[0]; ++i) {
          const std::size_t f = face_index(a, i, j, int(k));
          if (wall_[a][f]) continue;
          int lo[3] = {i, j, int(k)};
          lo[a] -= 1;
          const std::int32_t ql = index[cell(lo[0], lo[1], lo[2])], qh = index[cell(i, j, int(k))];
          if (ql < 0 && qh < 0) continue;
          if (ql >= 0 && qh >= 0) {
            u[f] -= p[std::size_t(qh)] - p[std::size_t(ql)];
          } else if (ql >= 0) {  // fluid below, air above: ghost p_air = p (1 − 1/θ)
            u[f] += p[std::size_t(ql)] * ghost(lo[0], lo[1], lo[2], i, j, int(k));
          } else {
            u[f] -= p[std::size_t(qh)] * ghost(i, j, int(k), lo[0], lo[1], lo[2]);
          }
        }
  }
}

void Simulation::extrapolate(int layers) {
  // Known: faces of fluid cells. Each layer gives the unknown faces next to known ones the
  // average of those; faces beyond the last layer are set to rest. A layer reads only faces
  // known before it and writes only faces that were not, so its faces run in parallel.
  // The work stays in the box of the fluid cells grown by the layers: outside it every face
  // is at rest already (no step writes there), but for the part of the last step's box the
  // water has left, which is set to rest here.
  std::array<int, 3> lo{}, hi{}, cover_lo{}, cover_hi{};
  for (int e = 0; e < 3; ++e) {
    lo[e] = std::max(0, fluid_lo_[e] - layers - 1);
    hi[e] = std::min(n_[e] - 1, fluid_hi_[e] + layers + 1);
    if (fluid_lo_[e] > fluid_hi_[e]) lo[e] = n_[e], hi[e] = -1;  // no fluid
    cover_lo[e] = std::min(lo[e], extrapolated_lo_[e]);
    cover_hi[e] = std::max(hi[e], extrapolated_hi_[e]);
  }
  for (int a = 0; a < 3; ++a) {
    std::vector<double>& u = u_[a];
    const std::vector<std::uint8_t>& wall = wall_[a];
    // The region's faces on this axis: its cells' faces, one more at the high end of axis a.
    int r0[3], r1[3];
    for (int e = 0; e < 3; ++e) r0[e] = lo[e], r1[e] = hi[e] + (e == a);
    const int rx = r1[0] - r0[0] + 1, ry = r1[1] - r0[1] + 1, rz = r1[2] - r0[2] + 1;
    if (rx > 0 && ry > 0 && rz > 0) {
      auto local = [&](int i, int j, int k) { return (std::size_t(k - r0[2]) * ry + (j - r0[1])) * rx + (i - r0[0]); };
      std::vector<std::uint8_t>& known = known_, &fresh = fresh_;
      known.assign(std::size_t(rx) * ry * rz, 0);
      fresh.assign(known.size(), 0);
#pragma omp parallel for schedule(static)
      for (long k = r0[2]; k <= r1[2]; ++k)
        for (int j = r0[1]; j <= r1[1]; ++j)
          for (int i = r0[0]; i <= r1[0]; ++i)
            known[local(i, j, int(k))] = fluid_face(a, i, j, int(k)) || wall[face_index(a, i, j, int(k))];
      // (Raw pointers and offsets in locals: the flag stores could alias anything else.)
      double* const uu = u.data();
      const std::uint8_t* const ww = wall.data();
      std::uint8_t* const kn = known.data();
      std::uint8_t* const fr = fresh.data();
      const std::size_t gy = std::size_t(fdims_[a][0]), gz = gy * std::size_t(fdims_[a][1]);
      const std::size_t ly = std::size_t(rx), lz = ly * std::size_t(ry);
      const int x0 = r0[0], x1 = r0[0] + rx - 1, y0 = r0[1], y1 = r0[1] + ry - 1, z0 = r0[2], z1 = r0[2] + rz - 1;
      for (int layer = 0; layer < layers; ++layer) {
        long added = 0;
#pragma omp parallel for reduction(+ : added) schedule(static)
        for (long k = z0; k <= z1; ++k)
          for (int j = y0; j <= y1; ++j) {
            const std::size_t g0 = face_index(a, x0, j, int(k)), l0 = (std::size_t(k - z0) * ry + std::size_t(j - y0)) * ly;
            for (int i = x0; i <= x1; ++i) {
              const std::size_t l = l0 + std::size_t(i - x0), g = g0 + std::size_t(i - x0);
              if (kn[l]) continue;
              double sum = 0;
              int count = 0;
              auto take = [&](std::size_t lo, std::size_t go) {
                if (kn[lo] && !ww[go]) {
                  sum += uu[go];
                  ++count;
                }
              };
              if (i > x0) take(l - 1, g - 1);
              if (i < x1) take(l + 1, g + 1);
              if (j > y0) take(l - ly, g - gy);
              if (j < y1) take(l + ly, g + gy);
              if (k > z0) take(l - lz, g - gz);
              if (k < z1) take(l + lz, g + gz);
              if (count) {
                uu[g] = sum / count;
                fr[l] = 1;
                ++added;
              }
            }
          }
        if (added == 0) break;
#pragma omp parallel for schedule(static)
        for (long l = 0; l < long(known.size()); ++l)
          if (fresh[std::size_t(l)]) {
            known[std::size_t(l)] = 1;
            fresh[std::size_t(l)] = 0;
          }
      }
#pragma omp parallel for schedule(static)
      for (long k = r0[2]; k <= r1[2]; ++k)
        for (int j = r0[1]; j <= r1[1]; ++j)
          for (int i = r0[0]; i <= r1[0]; ++i)
            if (!known[local(i, j, int(k))]) u[face_index(a, i, j, int(k))] = 0;
    }
    // Faces of the last box outside this one: at rest.
    int c0[3], c1[3];
    for (int e = 0; e < 3; ++e) c0[e] = cover_lo[e], c1[e] = cover_hi[e] + (e == a);
#pragma omp parallel for schedule(static)
    for (long k = c0[2]; k <= c1[2]; ++k)
      for (int j = c0[1]; j <= c1[1]; ++j)
        for (int i = c0[0]; i <= c1[0]; ++i) {
          const bool inside = i >= r0[0] && i <= r1[0] && j >= r0[1] && j <= r1[1] && k >= r0[2] && k <= r1[2];
          if (!inside) u[face_index(a, i, j, int(k))] = 0;
        }
  }
  extrapolated_lo_ = lo;
  extrapolated_hi_ = hi;
}

void Simulation::substep(double dt, Progress& progress, FrameReport* report) {
  using clock = std::chrono::steady_clock;
  FrameReport unused;
  FrameReport& r = report ? *report : unused;
  // 1. The free surface moves with the flow of the step's start.
  const auto t0 = clock::now();
  // (The backtrace's first stage starts at the samples, the cell centres, where the velocity
  // is the mean of each axis's two faces: what trilinear interpolation gives there, cheaper.)
  const std::function<Vec3d(int, int, int)> at_centre = [this](int i, int j, int k) {
    if (i >= n_[0] || j >= n_[1] || k >= n_[2]) return velocity(origin_ + h_ * Vec3d(i + 0.5, j + 0.5, k + 0.5));
    return centre_velocity(i, j, k);
  };
  phi_.advect_step([this](const Vec3d& p) { return velocity(p); }, max_speed_bound(), dt, progress, settings_.cubic_surface,
                   &at_centre);
  classify();
  r.surface_seconds += seconds_since(t0);
  // 2. Self-advection, 3. gravity, 4. walls.
  progress.check();
  const auto t1 = clock::now();
  advect_velocity(dt);
  r.advect_seconds += seconds_since(t1);
  // 5. Projection, toward the divergence that restores the volume lost so far.
  const auto t2 = clock::now();
  target_ = 0;
  if (settings_.volume_correction) {
    // A proportional-integral controller (after Kim et al. 2007): the loss now, to restore
    // within the next step, plus a share of the losses summed over the steps, which the
    // divergence does not quite give back (part of it is smeared away at the surface).
    const auto fluid_cells = std::count(type_.begin(), type_.end(), kFluid);
    const double lost = initial_volume_ - volume();
    // (Clamped, so a loss the water cannot make good does not wind the integral up: the
    // integral's share of a step stays within 1% of the volume.)
    const double wind = 0.01 * initial_volume_ / kIntegralGain;
    lost_sum_ = std::clamp(lost_sum_ + lost, -wind, wind);
    const double tau = dt;
    if (fluid_cells) target_ = (lost + kIntegralGain * lost_sum_) / (tau * double(fluid_cells) * h_ * h_);
  }
  progress.check();
  project(dt, progress);
  r.project_seconds += seconds_since(t2);
  // 6. Velocities into the air, as deep as the next step can reach.
  const auto t3 = clock::now();
  extrapolate(int(std::ceil(settings_.cfl)) + 2);
  r.advect_seconds += seconds_since(t3);
  time_ += dt;
  r.substeps += 1;
  r.iterations += projection_.iterations;
  r.max_step_iterations = std::max(r.max_step_iterations, projection_.iterations);
  r.converged = r.converged && projection_.converged;
  r.max_divergence = std::max(r.max_divergence, projection_.residual / h_);
}

FrameReport Simulation::advance_frame(Progress& progress) {
  FrameReport r;
  const auto t0 = std::chrono::steady_clock::now();
  const double frame_dt = 1 / settings_.fps;
  double left = frame_dt;
  while (left > 1e-9 * frame_dt) {
    progress.update("simulate", 1 - left / frame_dt);
    // What is left of the frame in equal steps, none longer than the stable one: steps of
    // one length in turn (the volume correction aims at a rate over this step that acts in
    // the next one), with no sliver of a step at the frame's end.
    const double dt = left / std::max(1.0, std::ceil(left / stable_dt() - 1e-9));
    substep(dt, progress, &r);
    left -= dt;
  }
  r.time = time_;
  r.volume = volume();
  r.volume_change = (r.volume - initial_volume_) / initial_volume_;
  r.fluid_cells = int(std::count(type_.begin(), type_.end(), kFluid));
  r.max_speed = max_fluid_speed();
  r.seconds = seconds_since(t0);
  return r;
}

// ---------------------------------------------------------------- output

Mesh Simulation::surface(Progress& progress) const {
  // φ at the cell centres with a ring of cells around the domain, the water cut by the
  // solids; outside the walls the value mirrors the last cell's, so a surface that meets a
  // wall closes on it (the zero crossing falls half a cell out, on the wall).
  implicit::Grid g;
  g.spacing = h_;
  g.origin = origin_ - Vec3d::Constant(0.5 * h_);
  g.samples = {n_[0] + 2, n_[1] + 2, n_[2] + 2};
  std::vector<float> values(g.num_samples());
  const float tiny = float(1e-3 * h_);
  const long nk = g.samples[2];
#pragma omp parallel for schedule(static)
  for (long k = 0; k < nk; ++k)
    for (int j = 0; j < g.samples[1]; ++j)
      for (int i = 0; i < g.samples[0]; ++i) {
        const int c[3] = {std::clamp(i - 1, 0, n_[0] - 1), std::clamp(j - 1, 0, n_[1] - 1), std::clamp(int(k) - 1, 0, n_[2] - 1)};
        float v = std::max(phi_.at(c[0], c[1], c[2]), -solid_phi_[cell(c[0], c[1], c[2])]);
        const bool outside = i == 0 || j == 0 || k == 0 || i == g.samples[0] - 1 || j == g.samples[1] - 1 || k == g.samples[2] - 1;
        if (outside) v = std::max(std::abs(v), tiny);
        values[(std::size_t(k) * g.samples[1] + j) * g.samples[0] + i] = v;
      }
  return implicit::marching_cubes(values.data(), g, 0.0, progress);
}

}  // namespace facet::fluid
