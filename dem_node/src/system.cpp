// DemSystem (system.hpp): construction, adding grains, the fluid coupling's hooks and the stats.
// The other parts are in files of their own: system_neighbors.cpp (cell binning, spatial sort,
// list build), system_contacts.cpp (the contact loop and its force evaluation),
// system_integrator.cpp (velocity Verlet), system_sensors.cpp (wall sensors) and system_state.cpp
// (save and restore).
#include "system.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "fluid_coupling.hpp"
#include "system_internal.hpp"
#include "quicksand/closures/hertz.hpp"

namespace qs::dem {

namespace {

PairParams derive_pair(const MaterialSpec& a, const MaterialSpec& b, const NormalModel& normal,
                       const PairOverride* o) {
  PairParams p;
  p.e_star = closures::hertz_effective_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio);
  p.g_star = 1.0 / (2 * (2 - a.poisson_ratio) * (1 + a.poisson_ratio) / a.youngs_modulus +
                    2 * (2 - b.poisson_ratio) * (1 + b.poisson_ratio) / b.youngs_modulus);
  p.restitution = std::min(a.restitution, b.restitution);
  p.friction = std::min(a.friction, b.friction);
  p.rolling_friction = std::min(a.rolling_friction, b.rolling_friction);
  if (o) {
    if (o->has_restitution) p.restitution = o->restitution;
    if (o->has_friction) p.friction = o->friction;
    if (o->has_rolling) p.rolling_friction = o->rolling_friction;
  }
  p.damping_c = normal.damping_constant(p.restitution);
  p.mindlin_damping_ratio = std::sqrt(4.0 * p.g_star / p.e_star);
  return p;
}

}  // namespace

DemSystem::DemSystem(ContactLaw law, std::vector<MaterialSpec> materials,
                     const std::vector<PairOverride>& overrides, std::vector<WallSpec> walls, Vec3 gravity,
                     double skin_m, double dt_s)
    : law_(std::move(law)),
      materials_(std::move(materials)),
      nmat_(static_cast<int>(materials_.size())),
      walls_(std::move(walls)),
      g_(gravity),
      skin_(skin_m),
      dt_(dt_s) {
  // The damping constant depends only on e (restitution.hpp): compute it once per distinct e.
  pairs_.resize(static_cast<std::size_t>(nmat_) * nmat_);
  for (int a = 0; a < nmat_; ++a)
    for (int b = 0; b < nmat_; ++b) {
      const PairOverride* o = nullptr;
      for (const auto& x : overrides)
        if ((x.a == a && x.b == b) || (x.a == b && x.b == a)) o = &x;
      if (b < a) {
        pairs_[a * nmat_ + b] = pairs_[b * nmat_ + a];
        continue;
      }
      pairs_[a * nmat_ + b] = derive_pair(materials_[a], materials_[b], *law_.normal, o);
    }
  const std::size_t nw = walls_.size();
  wall_disp_.assign(nw, {});
  wall_disp_build_.assign(nw, {});
  wall_active_build_.assign(nw, 0);
  servo_v_.assign(nw, 0.0);
  wall_force_.assign(nw, {});
  sensor_next_.assign(nw, 0.0);
  sensor_acc_.resize(nw);
  sensor_nacc_.assign(nw, 0);
  sensor_samples_.resize(nw);
  for (std::size_t w = 0; w < nw; ++w)
    if (walls_[w].sensor.enabled) sensor_acc_[w].assign(walls_[w].sensor.bins, 0.0);
}

void DemSystem::add_particle(std::int64_t id, int material, double radius, const Vec3& x, const Vec3& v) {
  p_.add(id, material, radius, materials_[material].density, x, v);
  p_.f.back() = g_ * p_.mass.back();
  next_id_ = std::max(next_id_, id + 1);
  max_radius_ = std::max(max_radius_, radius);
  lists_valid_ = false;
}

void DemSystem::set_fluid(std::shared_ptr<const FluidCoupling> fluid) {
  fluid_ = std::move(fluid);
  if (fluid_) p_.enable_fluid();
}

void DemSystem::refresh_fluid() {
  if (!fluid_) return;
  const auto t0 = std::chrono::steady_clock::now();
  fluid_->evaluate(p_, g_, 0.5 * dt_);
  times_.fluid += detail::seconds(t0, std::chrono::steady_clock::now());  // the fluid phase includes the window's evaluation
  fluid_age_ = 0;
  fluid_grains_ = p_.size();
}

Stats DemSystem::stats(bool with_energy) const {
  Stats s;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    s.kinetic_translational += 0.5 * p_.mass[i] * norm2(p_.v[i]);
    s.kinetic_rotational += 0.5 / p_.inv_inertia[i] * norm2(p_.w[i]);
    s.potential_gravity -= p_.mass[i] * dot(g_, p_.x[i]);
  }
  if (with_energy) s.elastic = elastic_;
  s.pair_contacts = n_pair_contacts_;
  s.wall_contacts = n_wall_contacts_;
  s.max_overlap_m = max_overlap_;
  s.max_overlap_ratio = max_overlap_ratio_;
  return s;
}

}  // namespace qs::dem
