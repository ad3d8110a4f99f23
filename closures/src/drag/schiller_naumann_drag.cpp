// Schiller & Naumann (1933): Cd = 24/Re0 (1 + 0.15 Re0^0.687) for Re0 <= 1000, 0.44 above;
// Re0 = rho d |w| / mu. In beta form: 3 pi mu d (1 + 0.15 Re0^0.687) below the switch
// (OpenFOAM's SphereDrag). MODEL_A.
#include <cmath>
#include <numbers>

#include "quicksand/closures/drag.hpp"
#include "single_sphere_drag.hpp"

namespace qs::closures {
namespace {
class SchillerNaumannDrag final : public DragLaw {
 public:
  const char* name() const override { return "schiller_naumann"; }
  DragForm form() const override { return DragForm::model_a; }
  double beta(const DragInput& in) const override {
    const double re = in.fluid_density * in.diameter_m * in.slip_speed / in.viscosity;
    if (re <= 1000) return 3 * std::numbers::pi * in.viscosity * in.diameter_m * (1 + 0.15 * std::pow(re, 0.687));
    return beta_from_cd_times_speed(in.fluid_density, in.diameter_m, 0.44 * in.slip_speed);
  }
};
}  // namespace
std::unique_ptr<DragLaw> make_schiller_naumann_drag() { return std::make_unique<SchillerNaumannDrag>(); }
}  // namespace qs::closures
