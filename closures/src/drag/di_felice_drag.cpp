// Di Felice (1994), as the paper writes it (Zhao & Shan 2013, eqs 1-3, after Tsuji et al.):
//   F = (1/8) Cd rho pi d^2 (u - v) |u - v| eps^(1 - chi),  Cd = (0.63 + 4.8 / sqrt(Re))^2,
//   chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2),  Re = eps rho d |u - v| / mu.
// This is the MODEL_B form (CFDEM's DiFeliceDrag with modelType B), used with
// static buoyancy. di_felice_a is the MODEL_A variant, eps^(2 - chi).
#include <cmath>

#include "quicksand/closures/drag.hpp"
#include "single_sphere_drag.hpp"

namespace qs::closures {

double dallavalle_cd_speed(double rho, double d, double mu, double speed, double eps_re);

// Di Felice's exponent; chi -> 3.7 as Re -> 0.
double di_felice_chi(double re) {
  if (!(re > 0)) return 3.7;
  const double x = 1.5 - std::log10(re);
  return 3.7 - 0.65 * std::exp(-x * x / 2);
}

double di_felice_beta(const DragInput& in, double exponent_offset) {
  const double re = in.porosity * in.fluid_density * in.diameter_m * in.slip_speed / in.viscosity;
  const double chi = di_felice_chi(re);
  const double cd_speed = dallavalle_cd_speed(in.fluid_density, in.diameter_m, in.viscosity, in.slip_speed, in.porosity);
  return beta_from_cd_times_speed(in.fluid_density, in.diameter_m, cd_speed) * std::pow(in.porosity, exponent_offset - chi);
}

namespace {
class DiFeliceDrag final : public DragLaw {
 public:
  const char* name() const override { return "di_felice"; }
  DragForm form() const override { return DragForm::model_b; }
  double beta(const DragInput& in) const override { return di_felice_beta(in, 1.0); }
};
}  // namespace
std::unique_ptr<DragLaw> make_di_felice_drag() { return std::make_unique<DiFeliceDrag>(); }
}  // namespace qs::closures
