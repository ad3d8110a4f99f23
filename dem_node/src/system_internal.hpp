// Helpers that several of DemSystem's source files share (system*.cpp); not part of the
// solver's interface.
#pragma once

#include <chrono>

namespace qs::dem::detail {

// Seconds between two readings of the steady clock (StepTimes).
inline double seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace qs::dem::detail
