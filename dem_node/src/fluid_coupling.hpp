// The fluid's forces on the grains (issue #5, docs/coupling.md). The fluid node's CELL_FIELDS of a
// window (porosity, fluid_velocity, pressure_gradient, mixture_density, viscosity) are interpolated
// to each grain's centre (trilinear between cell centres, constant beyond the outer centres) on
// every DEM step, and give:
//   drag          beta (u - v), beta from the scene's law at the grain's porosity, mixture density,
//                 viscosity and current slip (recomputed every step);
//   pressure      MODEL_B laws: static buoyancy -rho V g (rho the mixture's at the grain, so a grain
//                 crossing the water surface feels it gradually, the paper's eq. 4);
//                 MODEL_A laws: -V grad p (grad p the total pressure's gradient);
//   added mass    C_m rho V (du/dt - dv/dt), with du/dt the fluid velocity's change at the grain
//                 between two windows' fields (the convective part (u.grad)u is left out).
// The time integration (DemSystem::step) treats the drag and the added mass implicitly: a half-kick
// solves (m + C_m rho V) dv/dt = F + C_m rho V du/dt + beta (u - v) exactly for the step's frozen
// F, beta and u, v += h phi (a + k (u - v)) with k = beta / (m + C_m rho V), phi = (1 - e^(-kh))/(kh).
// It is stable for any k h (it relaxes to the terminal slip instead of overshooting it) and is the
// ordinary Verlet kick when beta = 0.
// What the fluid receives is measured, not re-evaluated: the impulse m dv - h (F + F_p) of each
// half-kick (F_p the part of the pressure force the fluid's equations carry themselves: -V grad p
// in MODEL_A, nothing in MODEL_B), summed over the window and divided by its length (fluid_force),
// so the fluid gets minus what the grains got, to round-off.
#pragma once

#include <cstdint>

#include <memory>
#include <string>
#include <vector>

#include "quicksand/closures/cell_fields.hpp"
#include "quicksand/closures/drag.hpp"
#include "particles.hpp"
#include "quicksand/fields.hpp"

namespace qs::dem {

// The drag laws are the closures library's (shared with the analyses).
using closures::DragForm;
using closures::DragInput;
using closures::DragLaw;
using closures::make_drag_law;

struct FluidSpec {
  std::string law;                    // drag law name (closures/src/drag/registry.cpp)
  double added_mass_coefficient = 0;  // C_m
  // The fluid terms are evaluated every `update_every_steps` steps (1: every step; 0: once a window,
  // at its start), and whenever grains were added.
  std::uint32_t update_every_steps = 1;
};

// The fluid at one point.
struct FluidSample {
  double porosity = 1, density = 0, viscosity = 0;
  Vec3 velocity, pressure_gradient;
};

class FluidCoupling {
 public:
  explicit FluidCoupling(const FluidSpec& spec);

  DragForm form() const { return law_->form(); }
  const DragLaw& law() const { return *law_; }
  double added_mass_coefficient() const { return cm_; }
  std::uint32_t update_every_steps() const { return every_; }
  bool has_fields() const { return cells_.has_fields(); }

  // Takes a window's CELL_FIELDS (throws PeerError with `where` when a needed field is missing or
  // does not fit the grid).
  void set_fields(const FieldSet& cells, const std::string& where);
  FluidSample sample(const Vec3& x) const {
    const closures::CellSample c = cells_.sample(x.x, x.y, x.z);
    FluidSample s;
    s.porosity = c.porosity, s.density = c.density, s.viscosity = c.viscosity;
    s.velocity = {c.velocity[0], c.velocity[1], c.velocity[2]};
    s.pressure_gradient = {c.pressure_gradient[0], c.pressure_gradient[1], c.pressure_gradient[2]};
    return s;
  }

  // Sets each grain's fluid terms (p.fluid_*) at its current position and velocity, with gravity g,
  // for half-kicks of h.
  void evaluate(Particles& p, const Vec3& g, double h) const;

 private:
  std::unique_ptr<DragLaw> law_;
  double cm_ = 0;
  std::uint32_t every_ = 1;
  bool need_grad_p_ = false;
  closures::CellFields cells_;  // the window's fields (the closures library's sampler)
};

}  // namespace qs::dem
