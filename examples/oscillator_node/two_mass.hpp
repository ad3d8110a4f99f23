// The exact solution of two masses on springs joined by a coupling spring:
//
//   m1 x1'' = -k1 x1 + kc (x2 - x1)
//   m2 x2'' = -k2 x2 + kc (x1 - x2)
//
// by modal decomposition: with q = M^(1/2) x, q'' = -A q, A = M^(-1/2) K M^(-1/2) symmetric,
// A = Phi diag(w_i^2) Phi^T, and q(t) = sum_i phi_i (phi_i.q0 cos w_i t + phi_i.q0' / w_i sin w_i t).
// Units: kg, N/m, m, m/s, s.
#pragma once

#include <array>

namespace qs::oscillator {

struct TwoMass {
  double m1 = 1, k1 = 1, m2 = 1, k2 = 1, kc = 1;
  double x10 = 0, v10 = 0, x20 = 0, v20 = 0;
};

class TwoMassExact {
 public:
  explicit TwoMassExact(const TwoMass& p);  // throws std::invalid_argument when a mode is not oscillatory
  // {x1(t), x2(t)}
  std::array<double, 2> position(double t) const;
  // {x1'(t), x2'(t)}
  std::array<double, 2> velocity(double t) const;
  std::array<double, 2> omegas() const { return omega_; }

 private:
  TwoMass p_;
  std::array<double, 2> omega_{};
  std::array<std::array<double, 2>, 2> phi_{};  // phi_[mode][component]
  std::array<double, 2> a_{}, b_{};             // modal amplitudes
};

}  // namespace qs::oscillator
