// Gidaspow (1994): Ergun (1952) below eps = 0.8, Wen & Yu (1966) above (SediFoam's
// ErgunWenYu). Per unit mixture volume beta_V, per grain beta = beta_V V / (1 - eps):
//   eps < 0.8:  beta_V = 150 (1 - eps)^2 mu / (eps d^2) + 1.75 (1 - eps) rho |w| / d
//   eps >= 0.8: beta_V = (3/4) Cd eps (1 - eps) rho |w| eps^-2.65 / d,
//               Cd = 24 / (eps Re0) (1 + 0.15 (eps Re0)^0.687) for eps Re0 < 1000, else 0.44.
// MODEL_A (Gidaspow's momentum equations carry -eps grad p).
#include <cmath>
#include <numbers>

#include "quicksand/closures/drag.hpp"

namespace qs::closures {
namespace {
class ErgunWenYuDrag final : public DragLaw {
 public:
  const char* name() const override { return "ergun_wen_yu"; }
  DragForm form() const override { return DragForm::model_a; }
  double beta(const DragInput& in) const override {
    const double eps = in.porosity, d = in.diameter_m, mu = in.viscosity, rho = in.fluid_density, w = in.slip_speed;
    const double v = std::numbers::pi * d * d * d / 6;
    if (eps < 0.8) return (150 * (1 - eps) * mu / (eps * d * d) + 1.75 * rho * w / d) * v;  // the (1 - eps) divided out
    const double re = eps * rho * d * w / mu;
    // Cd |w|, finite at zero slip.
    const double cd_w = re < 1000 ? 24 * mu / (eps * rho * d) * (1 + 0.15 * std::pow(re, 0.687)) : 0.44 * w;
    return 0.75 * cd_w * eps * rho * std::pow(eps, -2.65) / d * v;
  }
};
}  // namespace
std::unique_ptr<DragLaw> make_ergun_wen_yu_drag() { return std::make_unique<ErgunWenYuDrag>(); }
}  // namespace qs::closures
