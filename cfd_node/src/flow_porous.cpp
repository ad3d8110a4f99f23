// FlowSolver's porous zones (flow_solver.hpp): their fixed porosity and their momentum sink, the
// Ergun and Darcy laws on the interstitial slip u - v_s.
#include <cmath>

#include "flow_solver.hpp"

namespace qs::cfd {

void FlowSolver::apply_zone_porosity(std::vector<double>& eps) const {
  for (const auto& z : s_.zones)
    for (std::size_t c : z.cells) eps[c] = z.porosity;
}

void FlowSolver::update_zone_exchange() {
  std::fill(zone_k_.begin(), zone_k_.end(), 0.0);
  std::fill(zone_force_.begin(), zone_force_.end(), 0.0);
  if (s_.zones.empty()) return;
  std::vector<double> uc;
  cell_velocity(uc);
  for (const auto& z : s_.zones) {
    for (std::size_t c : z.cells) {
      const double eps = eps_[c];
      double slip2 = 0;
      for (int d = 0; d < 3; ++d) slip2 += (uc[3 * c + d] - z.solid_velocity[d]) * (uc[3 * c + d] - z.solid_velocity[d]);
      // The law in MODEL_B form (-grad p = K_B (u - v_s) in a uniform bed); MODEL_A's K is eps K_B,
      // because there the fluid's pressure term is -eps grad p (the two forms of the pressure term, docs/cfd.md §2).
      double kb;
      if (z.law.kind == PorousLaw::Kind::ergun) {
        const double d = z.law.diameter_m * z.law.sphericity;
        kb = 150 * mu_[c] * (1 - eps) * (1 - eps) / (eps * eps * d * d) +
             1.75 * rho_[c] * (1 - eps) * std::sqrt(slip2) / (eps * d);
      } else {
        kb = mu_[c] * eps / z.law.permeability_m2;
      }
      zone_k_[c] = s_.form == Form::model_a ? eps * kb : kb;
      // MODEL_B: the fluid also carries the reaction to the skeleton's buoyancy, (1 - eps) rho g.
      if (s_.form == Form::model_b)
        for (int d = 0; d < 3; ++d) zone_force_[3 * c + d] = (1 - eps) * rho_[c] * s_.gravity[d];
    }
  }
}

}  // namespace qs::cfd
