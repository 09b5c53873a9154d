#pragma once
// A geometric multigrid V-cycle for the pressure Poisson equation on a cell grid, the
// preconditioner of the fluid's conjugate-gradient solve (McAdams, Sifakis and Teran, "A
// parallel multigrid Poisson solver for fluids simulation on large grids", 2010).
//
// Cells are unknowns (water), Dirichlet (air: p = 0) or Neumann (solids; the domain's walls
// are Neumann too). Level 0 is the simulation's grid with its own diagonal (the ghost-fluid
// weights at the free surface) and couplings of −1 between unknown neighbours. Each coarser
// level halves the grid: a coarse cell is Dirichlet if any of its children is, else an
// unknown if any child is, else Neumann, with the 7-point stencil of its neighbours.
// Prolongation is trilinear (cell-centred weights ¾ and ¼ per axis, clamped at the walls),
// restriction its transpose scaled by ½ (the stencil's h² grows by 4, the children's sum by
// 8). The smoother is red-black Gauss–Seidel, the post-smoothing sweeps in the reverse
// colour order of the pre-smoothing ones, so the V-cycle is a symmetric linear operator, as
// conjugate gradients needs. Cost per cycle is linear in the cells, and the iterations the
// preconditioned solve needs stay about constant as the grid is refined.

#include <array>
#include <cstdint>
#include <vector>

namespace facet::fluid {

class PoissonMultigrid {
 public:
  enum : std::uint8_t { kDirichlet = 0, kUnknown = 1, kNeumann = 2 };

  //! Level 0: `n` cells (x fastest), their types and, for unknowns, the diagonal; builds
  //! the coarser levels (storage is reused while `n` stays the same).
  void reset(const std::array<int, 3>& n, const std::vector<std::uint8_t>& type, const std::vector<double>& diag);
  //! Level 0's right-hand side b, one value per cell (only unknowns' values are read).
  std::vector<double>& rhs() { return levels_.at(0).b; }
  //! solution() = M⁻¹ rhs(): one V-cycle from zero.
  void apply() { cycle(0); }
  //! Level 0's x after apply(), one value per cell (0 except at unknowns).
  const std::vector<double>& solution() const { return levels_.at(0).x; }
  std::size_t levels() const { return levels_.size(); }

  int smoothing_sweeps = 2;  //!< red-black pairs before and after the coarse correction
  int coarse_sweeps = 20;    //!< on the coarsest level, in each direction

 private:
  struct Row {  // the unknowns of row (j, k) lie in [i0, i1]
    int j, k, i0, i1;
  };
  struct Level {
    std::array<int, 3> n{};
    std::vector<std::uint8_t> type;
    std::vector<double> diag, x, b, r;
    std::vector<Row> rows;  // the rows holding unknowns: every loop runs over these alone
    std::size_t size() const { return std::size_t(n[0]) * n[1] * n[2]; }
    std::size_t index(int i, int j, int k) const { return (std::size_t(k) * n[1] + j) * n[0] + i; }
  };
  static double neighbour_sum(const Level& l, std::size_t q, int i, int j, int k);
  void smooth(Level& l, int colour);
  void residual(Level& l);
  void restrict_to(const Level& fine, Level& coarse);
  void prolong_to(const Level& coarse, Level& fine);
  void cycle(std::size_t level);
  static void find_rows(Level& l);

  std::vector<Level> levels_;
};

}  // namespace facet::fluid
