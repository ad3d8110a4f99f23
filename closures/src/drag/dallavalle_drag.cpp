// Dallavalle (1948): Cd = (0.63 + 4.8 / sqrt(Re0))^2, Re0 = rho d |w| / mu (Di
// Felice's single-particle drag). Expanded, Cd |w| = 0.3969 |w| + 6.048 sqrt(|w| mu / (rho d)) +
// 23.04 mu / (rho d): finite at zero slip, where it is 0.96 of Stokes. MODEL_A.
#include <cmath>

#include "quicksand/closures/drag.hpp"
#include "single_sphere_drag.hpp"

namespace qs::closures {

// Cd(Re) |w| for Re = rho d eps_re |w| / mu (eps_re = 1: Dallavalle; eps: Di Felice).
double dallavalle_cd_speed(double rho, double d, double mu, double speed, double eps_re) {
  return 0.3969 * speed + 6.048 * std::sqrt(speed * mu / (rho * d * eps_re)) + 23.04 * mu / (rho * d * eps_re);
}

namespace {
class DallavalleDrag final : public DragLaw {
 public:
  const char* name() const override { return "dallavalle"; }
  DragForm form() const override { return DragForm::model_a; }
  double beta(const DragInput& in) const override {
    return beta_from_cd_times_speed(in.fluid_density, in.diameter_m,
                                    dallavalle_cd_speed(in.fluid_density, in.diameter_m, in.viscosity, in.slip_speed, 1.0));
  }
};
}  // namespace
std::unique_ptr<DragLaw> make_dallavalle_drag() { return std::make_unique<DallavalleDrag>(); }
}  // namespace qs::closures
