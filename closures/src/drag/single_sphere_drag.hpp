// Shared by the single-sphere laws: F = (pi/8) Cd rho d^2 |w| w, i.e. beta = (pi/8) rho d^2 (Cd |w|),
// with Cd |w| written so that it stays finite at zero slip.
#pragma once

#include <numbers>

namespace qs::closures {

inline double beta_from_cd_times_speed(double rho, double d, double cd_speed) {
  return std::numbers::pi / 8 * rho * d * d * cd_speed;
}

}  // namespace qs::closures
