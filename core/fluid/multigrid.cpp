#include "core/fluid/multigrid.h"

#include <algorithm>

namespace facet::fluid {

namespace {

// Cell-centred trilinear weights along one axis: fine cell f takes ¾ of its parent f/2 and
// ¼ of the parent's neighbour on f's side, or all of its parent at a wall.
struct Taps {
  int c[2];
  double w[2];
};
inline Taps taps(int f, int nc) {
  const int parent = f / 2, other = (f & 1) ? parent + 1 : parent - 1;
  if (other < 0 || other >= nc) return {{parent, parent}, {1.0, 0.0}};
  return {{parent, other}, {0.75, 0.25}};
}
// The weight coarse cell c gets from fine cell f (the transpose of taps).
inline double weight(int f, int c, int nc) {
  const Taps t = taps(f, nc);
  return (t.c[0] == c ? t.w[0] : 0.0) + (t.c[1] == c ? t.w[1] : 0.0);
}

}  // namespace

void PoissonMultigrid::reset(const std::array<int, 3>& n, const std::vector<std::uint8_t>& type, const std::vector<double>& diag) {
  if (levels_.empty() || levels_[0].n != n) {
    levels_.clear();
    std::array<int, 3> dims = n;
    for (;;) {
      Level l;
      l.n = dims;
      const std::size_t cells = l.size();
      l.type.resize(cells);
      l.diag.resize(cells);
      l.x.resize(cells);
      l.b.resize(cells);
      l.r.resize(cells);
      levels_.push_back(std::move(l));
      // Coarsen while every axis keeps two cells and the level is worth a cycle.
      if (*std::min_element(dims.begin(), dims.end()) < 4 || cells <= 512) break;
      for (int& d : dims) d = (d + 1) / 2;
    }
  }
  Level& l0 = levels_[0];
  l0.type = type;
  l0.diag = diag;
  for (std::size_t li = 1; li < levels_.size(); ++li) {
    const Level& f = levels_[li - 1];
    Level& c = levels_[li];
    const long nk = c.n[2];
#pragma omp parallel for schedule(static)
    for (long k = 0; k < nk; ++k)
      for (int j = 0; j < c.n[1]; ++j)
        for (int i = 0; i < c.n[0]; ++i) {
          bool dirichlet = false, unknown = false;
          for (int dk = 0; dk < 2; ++dk)
            for (int dj = 0; dj < 2; ++dj)
              for (int di = 0; di < 2; ++di) {
                const int x = 2 * i + di, y = 2 * j + dj, z = 2 * int(k) + dk;
                if (x >= f.n[0] || y >= f.n[1] || z >= f.n[2]) continue;
                const std::uint8_t t = f.type[f.index(x, y, z)];
                dirichlet |= t == kDirichlet;
                unknown |= t == kUnknown;
              }
          c.type[c.index(i, j, int(k))] = dirichlet ? kDirichlet : unknown ? kUnknown : kNeumann;
        }
#pragma omp parallel for schedule(static)
    for (long k = 0; k < nk; ++k)
      for (int j = 0; j < c.n[1]; ++j)
        for (int i = 0; i < c.n[0]; ++i) {
          const std::size_t q = c.index(i, j, int(k));
          if (c.type[q] != kUnknown) continue;
          // The 7-point stencil: every neighbour inside the domain that is not Neumann.
          const int at[3] = {i, j, int(k)};
          double d = 0;
          for (int a = 0; a < 3; ++a)
            for (int s = -1; s <= 1; s += 2) {
              int p[3] = {at[0], at[1], at[2]};
              p[a] += s;
              if (p[a] < 0 || p[a] >= c.n[a]) continue;
              if (c.type[c.index(p[0], p[1], p[2])] != kNeumann) d += 1;
            }
          c.diag[q] = d;
        }
  }
}

// Σ x over the six neighbours of cell q = (i, j, k) inside the grid. Only unknowns hold a
// non-zero x, so the neighbours need no type test.
inline double PoissonMultigrid::neighbour_sum(const Level& l, std::size_t q, int i, int j, int k) {
  const std::size_t sy = std::size_t(l.n[0]), sz = sy * std::size_t(l.n[1]);
  double s = 0;
  if (i > 0) s += l.x[q - 1];
  if (i + 1 < l.n[0]) s += l.x[q + 1];
  if (j > 0) s += l.x[q - sy];
  if (j + 1 < l.n[1]) s += l.x[q + sy];
  if (k > 0) s += l.x[q - sz];
  if (k + 1 < l.n[2]) s += l.x[q + sz];
  return s;
}

void PoissonMultigrid::smooth(Level& l, int colour) {
  const int nx = l.n[0], ny = l.n[1], nz = l.n[2];
#pragma omp parallel for schedule(static)
  for (long k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = (j + int(k) + colour) & 1; i < nx; i += 2) {
        const std::size_t q = l.index(i, j, int(k));
        if (l.type[q] != kUnknown) continue;
        l.x[q] = (l.b[q] + neighbour_sum(l, q, i, j, int(k))) / l.diag[q];
      }
}

void PoissonMultigrid::residual(Level& l) {
  const int nx = l.n[0], ny = l.n[1], nz = l.n[2];
#pragma omp parallel for schedule(static)
  for (long k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const std::size_t q = l.index(i, j, int(k));
        if (l.type[q] != kUnknown) {
          l.r[q] = 0;
          continue;
        }
        l.r[q] = l.b[q] - l.diag[q] * l.x[q] + neighbour_sum(l, q, i, j, int(k));
      }
}

void PoissonMultigrid::restrict_to(const Level& f, Level& c) {
  const long nk = c.n[2];
#pragma omp parallel for schedule(static)
  for (long k = 0; k < nk; ++k)
    for (int j = 0; j < c.n[1]; ++j)
      for (int i = 0; i < c.n[0]; ++i) {
        const std::size_t q = c.index(i, j, int(k));
        if (c.type[q] != kUnknown) {
          c.b[q] = 0;
          continue;
        }
        double s = 0;
        for (int z = std::max(0, 2 * int(k) - 1); z <= std::min(f.n[2] - 1, 2 * int(k) + 2); ++z) {
          const double wz = weight(z, int(k), c.n[2]);
          if (wz == 0) continue;
          for (int y = std::max(0, 2 * j - 1); y <= std::min(f.n[1] - 1, 2 * j + 2); ++y) {
            const double wy = wz * weight(y, j, c.n[1]);
            if (wy == 0) continue;
            for (int x = std::max(0, 2 * i - 1); x <= std::min(f.n[0] - 1, 2 * i + 2); ++x) {
              const double w = wy * weight(x, i, c.n[0]);
              if (w != 0) s += w * f.r[f.index(x, y, z)];
            }
          }
        }
        c.b[q] = 0.5 * s;
      }
}

void PoissonMultigrid::prolong_to(const Level& c, Level& f) {
  const long nk = f.n[2];
#pragma omp parallel for schedule(static)
  for (long k = 0; k < nk; ++k) {
    const Taps tz = taps(int(k), c.n[2]);
    for (int j = 0; j < f.n[1]; ++j) {
      const Taps ty = taps(j, c.n[1]);
      for (int i = 0; i < f.n[0]; ++i) {
        const std::size_t q = f.index(i, j, int(k));
        if (f.type[q] != kUnknown) continue;
        const Taps tx = taps(i, c.n[0]);
        double s = 0;
        for (int a = 0; a < 2; ++a)
          for (int b = 0; b < 2; ++b)
            for (int e = 0; e < 2; ++e) s += tz.w[a] * ty.w[b] * tx.w[e] * c.x[c.index(tx.c[e], ty.c[b], tz.c[a])];
        f.x[q] += s;
      }
    }
  }
}

void PoissonMultigrid::cycle(std::size_t li) {
  Level& l = levels_[li];
  std::fill(l.x.begin(), l.x.end(), 0.0);
  if (li + 1 == levels_.size()) {
    for (int s = 0; s < coarse_sweeps; ++s) {
      smooth(l, 0);
      smooth(l, 1);
    }
    for (int s = 0; s < coarse_sweeps; ++s) {
      smooth(l, 1);
      smooth(l, 0);
    }
    return;
  }
  for (int s = 0; s < smoothing_sweeps; ++s) {
    smooth(l, 0);
    smooth(l, 1);
  }
  residual(l);
  restrict_to(l, levels_[li + 1]);
  cycle(li + 1);
  prolong_to(levels_[li + 1], l);
  for (int s = 0; s < smoothing_sweeps; ++s) {
    smooth(l, 1);
    smooth(l, 0);
  }
}

}  // namespace facet::fluid
