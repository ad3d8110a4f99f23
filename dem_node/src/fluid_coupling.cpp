#include "fluid_coupling.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "quicksand/error.hpp"

namespace qs::dem {

FluidCoupling::FluidCoupling(const FluidSpec& spec)
    : law_(make_drag_law(spec.law)), cm_(spec.added_mass_coefficient), every_(spec.update_every_steps) {
  if (!law_) throw std::invalid_argument("unknown drag law " + spec.law);
  need_grad_p_ = law_->form() == DragForm::model_a;
}

void FluidCoupling::set_fields(const FieldSet& cells, const std::string& where) {
  cells_.set(cells, need_grad_p_, law_->name(), where);
}

void FluidCoupling::evaluate(Particles& p, const Vec3& g, double h) const {
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!cells_.has_fields()) {
      p.fluid_u[i] = {}, p.fluid_beta[i] = 0, p.fluid_f[i] = {}, p.fluid_fp[i] = {};
      p.fluid_inv_me[i] = p.inv_mass[i], p.fluid_phi[i] = 1.0;
      continue;
    }
    const FluidSample s = sample(p.x[i]);
    const double r = p.radius[i];
    const double vol = 4.0 / 3.0 * std::numbers::pi * r * r * r;
    DragInput in;
    in.diameter_m = 2 * r;
    in.porosity = s.porosity;
    in.fluid_density = s.density;
    in.viscosity = s.viscosity;
    in.slip_speed = norm(s.velocity - p.v[i]);
    const double beta = law_->beta(in);
    const double madd = cm_ * s.density * vol;
    const double inv_me = 1.0 / (p.mass[i] + madd);
    // phi = (1 - e^-x)/x of the half-kick: its series below x = 1e-4 (the first term left out,
    // x^4/120, is below 1e-18: under an ulp), expm1 above.
    const double x = beta * inv_me * h;
    p.fluid_u[i] = s.velocity;
    p.fluid_beta[i] = beta;
    p.fluid_inv_me[i] = inv_me;
    p.fluid_phi[i] = x < 1e-4 ? 1 - x * (0.5 - x * (1.0 / 6 - x * (1.0 / 24))) : -std::expm1(-x) / x;
    if (need_grad_p_) {
      p.fluid_fp[i] = s.pressure_gradient * (-vol);
      p.fluid_f[i] = p.fluid_fp[i];
    } else {
      p.fluid_fp[i] = {};
      p.fluid_f[i] = g * (-s.density * vol);
    }
    p.fluid_f[i] += p.fluid_a[i] * madd;
  }
}

}  // namespace qs::dem
