// The pressure equation of the projection: a symmetric positive definite 7-point system
//   sum_f a_f (p_c - p_nb) + a_diag_c p_c = b_c
// on the cells (a_f >= 0 per interior face, a_diag from pressure boundaries), solved by a
// preconditioned conjugate gradient. The sparsity pattern is built once; the values are updated
// in place each step. The preconditioner (Eigen's incomplete Cholesky, or Jacobi) is factorised
// at `refactor()` and reused while the matrix drifts little from the one it was built for: CG
// with a slightly stale preconditioner still converges to the current matrix's solution, only in
// a few more iterations. The caller decides when to refactor (cfd_node does it at each window's
// start, so a restored state gives the same bits).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "grid.hpp"

namespace qs::cfd {

enum class Preconditioner { dic, incomplete_cholesky, jacobi };

struct PressureSolveStats {
  std::uint32_t iterations = 0;
  double residual = 0;  // ||b - A x|| / ||b|| at the end (0 when b = 0)
  bool converged = false;
  bool refactored = false;
};

class PressureSolver {
 public:
  PressureSolver(const Grid& grid, Preconditioner pc, double tolerance, std::uint32_t max_iterations);
  ~PressureSolver();
  PressureSolver(const PressureSolver&) = delete;
  PressureSolver& operator=(const PressureSolver&) = delete;

  // Coefficients of the faces normal to d (one per face of the d-face array: boundary faces are
  // ignored) and the extra diagonal of each cell (pressure boundaries, the reference pin).
  std::vector<double>& face_coefficient(int d) { return a_[d]; }
  std::vector<double>& extra_diagonal() { return diag_extra_; }

  // Writes the coefficients into the matrix. Call after changing them, before solve().
  void assemble();
  // Builds the preconditioner from the current matrix at the next solve.
  void refactor() { need_factor_ = true; }
  // Solves A x = b starting from x (warm start). The preconditioner is rebuilt first when asked, or
  // when the matrix's diagonal moved more than 10% from the one it was built for, or when the last
  // solve took more than twice the iterations of the first one after the last factorisation.
  // `scale` (> 0) replaces ||b|| in the stopping rule ||r|| <= tolerance * scale: an incremental
  // projection solves for a small change, and its tolerance refers to the whole pressure's system.
  PressureSolveStats solve(const std::vector<double>& b, std::vector<double>& x, double scale = 0);

  // y = A x (for residual checks in tests).
  void multiply(const std::vector<double>& x, std::vector<double>& y) const;

 private:
  struct Impl;
  Grid grid_;
  Preconditioner pc_;
  double tol_;
  std::uint32_t max_it_;
  std::array<std::vector<double>, 3> a_;
  std::vector<double> diag_extra_, diag_, diag_at_factor_;
  bool need_factor_ = true;
  std::uint32_t iterations_after_factor_ = 0, last_iterations_ = 0;
  std::unique_ptr<Impl> impl_;
  std::vector<double> dic_inv_;  // DIC: the inverse of the modified diagonal
  std::vector<double> dic_l_;    // DIC: the lower couplings (-x, -y, -z) per cell
  mutable std::vector<double> dic_work_;
  void dic_apply(const double* r, double* z) const;
};

}  // namespace qs::cfd
