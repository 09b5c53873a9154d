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
  find_rows(l0);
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
    find_rows(c);
  }
  // Between resets x and r are non-zero at unknowns alone (the loops write nothing else).
  for (Level& l : levels_) {
    std::fill(l.x.begin(), l.x.end(), 0.0);
    std::fill(l.r.begin(), l.r.end(), 0.0);
  }
}

void PoissonMultigrid::find_rows(Level& l) {
  l.rows.clear();
  for (int k = 0; k < l.n[2]; ++k)
    for (int j = 0; j < l.n[1]; ++j) {
      const std::uint8_t* t = &l.type[l.index(0, j, k)];
      int i0 = 0, i1 = l.n[0] - 1;
      while (i0 <= i1 && t[i0] != kUnknown) ++i0;
      while (i1 >= i0 && t[i1] != kUnknown) --i1;
      if (i0 <= i1) l.rows.push_back({j, k, i0, i1});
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

// Small levels run on one thread: there a parallel loop costs more than it saves.
constexpr long kParallelRows = 256;

void PoissonMultigrid::smooth(Level& l, int colour) {
  const long rows = long(l.rows.size());
#pragma omp parallel for schedule(static) if (rows >= kParallelRows)
  for (long r = 0; r < rows; ++r) {
    const Row& w = l.rows[std::size_t(r)];
    int i = w.i0;
    if (((i + w.j + w.k + colour) & 1) != 0) ++i;
    for (; i <= w.i1; i += 2) {
      const std::size_t q = l.index(i, w.j, w.k);
      if (l.type[q] != kUnknown) continue;
      l.x[q] = (l.b[q] + neighbour_sum(l, q, i, w.j, w.k)) / l.diag[q];
    }
  }
}

void PoissonMultigrid::residual(Level& l) {
  const long rows = long(l.rows.size());
#pragma omp parallel for schedule(static) if (rows >= kParallelRows)
  for (long r = 0; r < rows; ++r) {
    const Row& w = l.rows[std::size_t(r)];
    for (int i = w.i0; i <= w.i1; ++i) {
      const std::size_t q = l.index(i, w.j, w.k);
      if (l.type[q] == kUnknown) l.r[q] = l.b[q] - l.diag[q] * l.x[q] + neighbour_sum(l, q, i, w.j, w.k);
    }
  }
}

namespace {
// The fine cells coarse cell c gathers from along one axis (from f0, up to four) and their
// weights (the transpose of taps).
struct Gather {
  int f0, count;
  double w[4];
};
inline Gather gather(int c, int nf, int nc) {
  Gather g{std::max(0, 2 * c - 1), 0, {}};
  for (int f = g.f0; f <= std::min(nf - 1, 2 * c + 2); ++f) g.w[g.count++] = weight(f, c, nc);
  return g;
}
}  // namespace

void PoissonMultigrid::restrict_to(const Level& f, Level& c) {
  const long rows = long(c.rows.size());
  const std::size_t sy = std::size_t(f.n[0]);
#pragma omp parallel for schedule(static) if (rows >= kParallelRows)
  for (long r = 0; r < rows; ++r) {
    const Row& w = c.rows[std::size_t(r)];
    const Gather gz = gather(w.k, f.n[2], c.n[2]), gy = gather(w.j, f.n[1], c.n[1]);
    for (int i = w.i0; i <= w.i1; ++i) {
      const std::size_t q = c.index(i, w.j, w.k);
      if (c.type[q] != kUnknown) continue;
      const Gather gx = gather(i, f.n[0], c.n[0]);
      double s = 0;
      for (int z = 0; z < gz.count; ++z) {
        const double* rz = &f.r[f.index(gx.f0, gy.f0, gz.f0 + z)];
        double sy_sum = 0;
        for (int y = 0; y < gy.count; ++y) {
          const double* ry = rz + std::size_t(y) * sy;
          double sx = 0;
          for (int x = 0; x < gx.count; ++x) sx += gx.w[x] * ry[x];
          sy_sum += gy.w[y] * sx;
        }
        s += gz.w[z] * sy_sum;
      }
      c.b[q] = 0.5 * s;
    }
  }
}

void PoissonMultigrid::prolong_to(const Level& c, Level& f) {
  const long rows = long(f.rows.size());
#pragma omp parallel for schedule(static) if (rows >= kParallelRows)
  for (long r = 0; r < rows; ++r) {
    const Row& w = f.rows[std::size_t(r)];
    const Taps tz = taps(w.k, c.n[2]), ty = taps(w.j, c.n[1]);
    for (int i = w.i0; i <= w.i1; ++i) {
      const std::size_t q = f.index(i, w.j, w.k);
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

void PoissonMultigrid::cycle(std::size_t li) {
  Level& l = levels_[li];
  for (const Row& w : l.rows) std::fill(&l.x[l.index(w.i0, w.j, w.k)], &l.x[l.index(w.i1, w.j, w.k)] + 1, 0.0);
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
