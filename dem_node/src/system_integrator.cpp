// DemSystem's time integration (system.hpp): velocity Verlet for translation and rotation, with
// the implicit fluid kick, the walls' prescribed or servo motion and the neighbour lists' validity
// check.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "fluid_coupling.hpp"
#include "system.hpp"
#include "system_internal.hpp"

namespace qs::dem {

using detail::seconds;

void DemSystem::fluid_kick(std::size_t i, double h) {
  // (m + m_a) dv/dt = F + F_fluid + beta (u - v), solved exactly over h for frozen F, beta, u
  // (fluid_coupling.hpp): v += h phi (a + k (u - v)), with 1/(m + m_a) and phi from the last
  // evaluation.
  const double m = p_.mass[i];
  const double inv_me = p_.fluid_inv_me[i];
  const double k = p_.fluid_beta[i] * inv_me;
  const Vec3 acc = (p_.f[i] + p_.fluid_f[i]) * inv_me + (p_.fluid_u[i] - p_.v[i]) * k;
  const Vec3 dv = acc * (p_.fluid_phi[i] * h);
  p_.v[i] += dv;
  // What the fluid forces gave the grain, less the part the fluid's own equations carry.
  p_.fluid_impulse[i] += dv * m - (p_.f[i] + p_.fluid_fp[i]) * h;
  p_.fluid_beta_dt[i] += p_.fluid_beta[i] * h;
}

void DemSystem::step() {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point s0 = Clock::now();
  const std::size_t n = p_.size();
  const double h = 0.5 * dt_;
  double max_d2 = 0;
  const bool track = lists_valid_;
  // One pass: half-kick, drift, and the body forces of the new
  // step (contacts are added to them below).
  for (std::size_t i = 0; i < n; ++i) {
    if (p_.fluid)
      fluid_kick(i, h);
    else
      p_.v[i] += p_.f[i] * (h * p_.inv_mass[i]);
    p_.w[i] += p_.t[i] * (h * p_.inv_inertia[i]);
    p_.x[i] += p_.v[i] * dt_;
    if (track) max_d2 = std::max(max_d2, norm2(p_.x[i] - x_build_[i]));
    p_.f[i] = g_ * p_.mass[i] + p_.f_ext[i];
    p_.t[i] = {};
  }
  // Walls: prescribed translation, or the servo plate's own motion (with last step's grain force).
  double max_wall = 0;
  bool activity_changed = false;
  t_ += dt_;
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    WallSpec& s = walls_[w];
    Vec3 d;
    if (s.servo.enabled) {
      if (t_ >= s.servo.start_s) {
        const Vec3 a = s.shape->axis();
        const double f_grains = -dot(wall_force_[w], a);  // grains push the plate along -axis
        const double target = s.servo.target_n(t_);
        const double acc = (target - f_grains - s.servo.damping_n_s_per_m * servo_v_[w]) / s.servo.mass_kg;
        servo_v_[w] += acc * dt_;
        d = a * (servo_v_[w] * dt_);
      }
    } else {
      d = s.velocity * dt_;
    }
    if (d.x != 0 || d.y != 0 || d.z != 0) {
      s.shape->translate(d);
      wall_disp_[w] += d;
    }
    max_wall = std::max(max_wall, norm(wall_disp_[w] - wall_disp_build_[w]));
    activity_changed |= (wall_active(w) ? 1 : 0) != wall_active_build_[w];
  }
  if (!lists_valid_ || activity_changed || std::sqrt(max_d2) + max_wall > 0.5 * skin_) lists_valid_ = false;
  const Clock::time_point s1 = Clock::now();
  if (fluid_) {
    // The update policy: every step (1), every k steps, or once a window (0; refresh_fluid() at
    // its start); always when grains were added since the last evaluation.
    const std::uint32_t k = fluid_->update_every_steps();
    ++fluid_age_;
    if (k == 1 || (k > 1 && fluid_age_ >= k) || p_.size() != fluid_grains_) {
      fluid_->evaluate(p_, g_, 0.5 * dt_);
      fluid_age_ = 0;
      fluid_grains_ = p_.size();
    }
  }
  const Clock::time_point s2 = Clock::now();
  sensor_step();
  contact_forces();
  const Clock::time_point s3 = Clock::now();
  if (p_.fluid) {
    for (std::size_t i = 0; i < n; ++i) {
      fluid_kick(i, h);
      p_.w[i] += p_.t[i] * (h * p_.inv_inertia[i]);
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      p_.v[i] += p_.f[i] * (h * p_.inv_mass[i]);
      p_.w[i] += p_.t[i] * (h * p_.inv_inertia[i]);
    }
  }
  times_.integrate += seconds(s0, s1) + seconds(s3, Clock::now());
  if (fluid_) times_.fluid += seconds(s1, s2);
  ++steps_;
  sensor_sample();
}

}  // namespace qs::dem
