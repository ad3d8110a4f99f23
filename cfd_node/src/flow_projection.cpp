// FlowSolver's projection (flow_solver.hpp): the pressure equation's right-hand side and
// reference, its solution, the velocity correction, the continuity residual, and the balanced
// pressure a run starts from.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "flow_solver.hpp"
#include "quicksand/error.hpp"

namespace qs::cfd {

double FlowSolver::face_avg(const std::vector<double>& cellv, int d, const Int3& f) const {
  const Grid& g = s_.grid;
  if (f[d] == 0) return cellv[g.cell(f)];
  if (f[d] == g.n[d]) return cellv[g.cell(shifted(f, d, -1))];
  return 0.5 * (cellv[g.cell(f)] + cellv[g.cell(shifted(f, d, -1))]);
}

double FlowSolver::divergence(std::size_t /*c*/, const std::array<std::size_t, 6>& f,
                              const std::array<std::vector<double>, 3>& v) const {
  // div(eps v) of a cell with the face porosities epsf_, 1/s.
  double div = 0;
  for (int d = 0; d < 3; ++d) {
    const std::size_t lo = f[2 * d], hi = f[2 * d + 1];
    div += (epsf_[d][hi] * v[d][hi] - epsf_[d][lo] * v[d][lo]) * inv_h_[d];
  }
  return div;
}

void FlowSolver::pin_reference() {
  // No pressure boundary: the pressure is fixed up to a constant. A diagonal term at cell 0 pins
  // it without changing the solution of a compatible system (summing the rows gives p_0 = 0).
  if (has_pressure_bc_) return;
  const Grid& g = s_.grid;
  double sum = 0;
  for (int d = 0; d < 3; ++d)
    if (g.n[d] > 1) sum += pressure_.face_coefficient(d)[g.face(d, shifted({0, 0, 0}, d, 1))];
  pressure_.extra_diagonal()[0] += sum > 0 ? sum : 1.0;
}

// The pressure that balances the body forces of the current state (gravity with the mixture's
// density, porous zones, the particle exchange) with the fluid at rest: one projection of those
// forces for the whole pressure. The incremental steps then start from a balanced state, so still
// water stays still from the first step on (an unbalanced start would seed a flow that the
// viscous predictor and the projection split differently).
void FlowSolver::initialize_pressure() {
  const Grid& g = s_.grid;
  const Int3 n = g.n;
  const double dt = 1.0;  // the balanced pressure does not depend on it
  update_zone_exchange();
  deposit_to_faces(cell_force_);
  std::vector<double>& diag_extra = pressure_.extra_diagonal();
  std::fill(diag_extra.begin(), diag_extra.end(), 0.0);
  std::fill(rhs_.begin(), rhs_.end(), 0.0);
  std::array<std::vector<double>, 3> us;
  for (int d = 0; d < 3; ++d) {
    us[d].assign(g.faces(d), 0.0);
    face_average_all(eps_, d, epsf_[d]);
    std::vector<double>& a = pressure_.face_coefficient(d);
    const double h2 = g.h[d] * g.h[d];
    g.for_each_face(d, [&](const Int3& f, std::size_t ix) {
      a[ix] = 0;
      if (!face_active(d, f)) return;
      const double ef = epsf_[d][ix], rf = face_avg(rho_, d, f);
      const double kz = face_avg(zone_k_, d, f);
      const double dc = 1.0 / (ef * rf / dt + face_avg(cell_k_, d, f) + kz);
      const bool lo_in = f[d] > 0, hi_in = f[d] < n[d];
      const std::size_t cl = lo_in ? g.cell(shifted(f, d, -1)) : g.cell(f), ch = hi_in ? g.cell(f) : cl;
      const double ez = 0.5 * (zone_force_[3 * cl + d] + zone_force_[3 * ch + d]);
      us[d][ix] = dc * (face_force_[d][ix] + ez + ef * rf * s_.gravity[d]);
      const double cf = s_.form == Form::model_a ? ef : 1.0;
      if (lo_in && hi_in) {
        a[ix] = ef * cf * dc / h2;
      } else {
        const Int3 c = lo_in ? shifted(f, d, -1) : f;
        const double ab = 2 * ef * cf * dc / h2;
        diag_extra[g.cell(c)] += ab;
        rhs_[g.cell(c)] += ab * s_.bc[side_index(d, lo_in)].pressure_pa;  // a face at the high end (lo_in) is the high side's
      }
    });
  }
  for_each_cell([&](std::size_t ic, const std::array<std::size_t, 6>& f) { rhs_[ic] -= divergence(ic, f, us); });
  pin_reference();
  pressure_.assemble();
  pressure_.refactor();
  const PressureSolveStats ps = pressure_.solve(rhs_, p_);
  pressure_.refactor();
  if (!ps.converged)
    throw RunError("cfd_node", fmt::format("the initial pressure did not converge: residual {:.3g} after {} iterations", ps.residual, ps.iterations),
                   "the balanced pressure is solved to solver.tolerance", "raise solver.max_iterations");
}

// The projection: the pressure change phi from div(eps c D grad phi) = div(eps u*) + d(eps)/dt
// (the coefficients from predict()), then u = u* - D c grad phi and p += phi.
void FlowSolver::project(double dt, const std::vector<double>& eps_next, StepStats& st) {
  const Grid& g = s_.grid;
  const Int3 n = g.n;
  const std::size_t nc = g.cells();
  // Right-hand side: -div(eps u*) - (eps^{n+1} - eps^n) / dt.
  for_each_cell([&](std::size_t ic, const std::array<std::size_t, 6>& f) {
    rhs_[ic] += -divergence(ic, f, ustar_) - (eps_next[ic] - eps_[ic]) / dt;
  });
  pin_reference();
  pressure_.assemble();
  std::fill(phi_.begin(), phi_.end(), 0.0);
  // The tolerance refers to the whole pressure's right-hand side, b + A p^n (what a
  // non-incremental projection would solve), not to the small change.
  pressure_.multiply(p_, scratch_);
  double full2 = 0;
  for (std::size_t c = 0; c < nc; ++c) full2 += (rhs_[c] + scratch_[c]) * (rhs_[c] + scratch_[c]);
  const PressureSolveStats ps = pressure_.solve(rhs_, phi_, std::sqrt(full2));
  st.pressure_iterations = ps.iterations;
  st.pressure_residual = ps.residual;
  st.refactored = ps.refactored;
  if (!ps.converged)
    throw RunError("cfd_node",
                   fmt::format("the pressure solver did not converge: residual {:.3g} after {} iterations (tolerance {:.3g})",
                               ps.residual, ps.iterations, s_.tolerance),
                   "every fluid step solves the pressure equation to solver.tolerance",
                   "raise solver.max_iterations, loosen solver.tolerance, or shorten the step (time_step.max_courant)");

  // Correction with the pressure change phi (zero on pressure boundaries), then p += phi.
  for (int d = 0; d < 3; ++d) {
    g.for_each_face(d, [&](const Int3& f, std::size_t ix) {
      if (!face_active(d, f)) {
        u_[d][ix] = ustar_[d][ix];
        return;
      }
      const double cf = s_.form == Form::model_a ? epsf_[d][ix] : 1.0;
      double grad;
      if (f[d] == 0)
        grad = phi_[g.cell(f)] * (2 * inv_h_[d]);
      else if (f[d] == n[d])
        grad = -phi_[g.cell(shifted(f, d, -1))] * (2 * inv_h_[d]);
      else
        grad = (phi_[g.cell(f)] - phi_[g.cell(shifted(f, d, -1))]) * inv_h_[d];
      u_[d][ix] = ustar_[d][ix] - dcoef_[d][ix] * cf * grad;
    });
  }
  for (std::size_t c = 0; c < nc; ++c) p_[c] += phi_[c];
}

// max |div(eps u) + (eps_next - eps) / dt| over the cells, 1/s: the continuity residual of the step.
double FlowSolver::continuity_residual(double dt, const std::vector<double>& eps_next) const {
  double dmax = 0;
  for_each_cell([&](std::size_t ic, const std::array<std::size_t, 6>& f) {
    dmax = std::max(dmax, std::abs(divergence(ic, f, u_) + (eps_next[ic] - eps_[ic]) / dt));
  });
  return dmax;
}

}  // namespace qs::cfd
