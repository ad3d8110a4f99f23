// Size distributions of inserted grains, by number: one diameter, diameters uniform in a range, or
// a discrete list of diameters with weights. A distribution draws from the insertion's size stream
// only (insertion.hpp, "Determinism"), one number per grain (none for one diameter).
#pragma once

#include <vector>

#include "rng.hpp"

namespace qs::dem {

constexpr double kPi = 3.14159265358979323846;

// The volume of a sphere of diameter d.
inline double sphere_volume(double d) {
  return kPi / 6.0 * d * d * d;
}

// Diameter distribution, by number.
struct SizeSpec {
  enum class Kind { mono, uniform, discrete };
  Kind kind = Kind::mono;
  double diameter_m = 0;      // mono
  double min_diameter_m = 0;  // uniform: d uniform in [min, max]
  double max_diameter_m = 0;
  std::vector<double> diameters_m;  // discrete: d_i with probability w_i / sum(w)
  std::vector<double> weights;

  // mono draws nothing; uniform draws one number; discrete draws one number.
  double sample_diameter(Rng& rng) const;
  double largest_diameter_m() const;
  double smallest_diameter_m() const;
  double mean_diameter_m() const;
};

}  // namespace qs::dem
