// Deterministic random numbers for insertion: the same seed gives the same bits on every platform
// and standard library. The bits are std::mt19937_64's, whose sequence the C++ standard fixes; the
// conversions to doubles and ranges are this file's own arithmetic, never
// std::uniform_*_distribution's, whose algorithm is implementation-defined.
#pragma once

#include <cstdint>
#include <random>
#include <string>

namespace qs::dem {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  std::uint64_t bits() { return engine_(); }
  // Uniform in [0, 1): the top 53 bits of one draw, times 2^-53.
  double uniform01() { return static_cast<double>(bits() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi] (hi included only through rounding; never beyond hi).
  double uniform(double lo, double hi);
  // Uniform integer in [0, n), n > 0, without modulo bias (rejection of the top partial range).
  std::uint64_t below(std::uint64_t n);
  // The engine's full state as text (the standard's portable representation) and back.
  std::string state() const;
  void set_state(const std::string& s);  // throws RunError on a malformed state
  bool operator==(const Rng& o) const { return engine_ == o.engine_; }

 private:
  std::mt19937_64 engine_;
};

}  // namespace qs::dem
