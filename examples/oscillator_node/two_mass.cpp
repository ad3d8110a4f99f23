#include "two_mass.hpp"

#include <cmath>
#include <stdexcept>

namespace qs::oscillator {

TwoMassExact::TwoMassExact(const TwoMass& p) : p_(p) {
  if (p.m1 <= 0 || p.m2 <= 0) throw std::invalid_argument("masses must be positive");
  const double s1 = std::sqrt(p.m1), s2 = std::sqrt(p.m2);
  const double a = (p.k1 + p.kc) / p.m1, d = (p.k2 + p.kc) / p.m2, b = -p.kc / (s1 * s2);
  const double th = 0.5 * std::atan2(2 * b, a - d);
  const double c = std::cos(th), s = std::sin(th);
  phi_[0] = {c, s};
  phi_[1] = {-s, c};
  const double l0 = a * c * c + 2 * b * s * c + d * s * s;
  const double l1 = a * s * s - 2 * b * s * c + d * c * c;
  if (!(l0 > 0) || !(l1 > 0)) throw std::invalid_argument("a mode of the system is not oscillatory");
  omega_ = {std::sqrt(l0), std::sqrt(l1)};
  const std::array<double, 2> q0{s1 * p.x10, s2 * p.x20}, dq0{s1 * p.v10, s2 * p.v20};
  for (int i = 0; i < 2; ++i) {
    a_[i] = phi_[i][0] * q0[0] + phi_[i][1] * q0[1];
    b_[i] = (phi_[i][0] * dq0[0] + phi_[i][1] * dq0[1]) / omega_[i];
  }
}

std::array<double, 2> TwoMassExact::position(double t) const {
  std::array<double, 2> q{0, 0};
  for (int i = 0; i < 2; ++i) {
    const double m = a_[i] * std::cos(omega_[i] * t) + b_[i] * std::sin(omega_[i] * t);
    q[0] += phi_[i][0] * m;
    q[1] += phi_[i][1] * m;
  }
  return {q[0] / std::sqrt(p_.m1), q[1] / std::sqrt(p_.m2)};
}

std::array<double, 2> TwoMassExact::velocity(double t) const {
  std::array<double, 2> q{0, 0};
  for (int i = 0; i < 2; ++i) {
    const double w = omega_[i];
    const double m = w * (-a_[i] * std::sin(w * t) + b_[i] * std::cos(w * t));
    q[0] += phi_[i][0] * m;
    q[1] += phi_[i][1] * m;
  }
  return {q[0] / std::sqrt(p_.m1), q[1] / std::sqrt(p_.m2)};
}

}  // namespace qs::oscillator
