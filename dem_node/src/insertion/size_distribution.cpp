// SizeSpec (size_distribution.hpp): drawing a diameter, and the distribution's extremes and mean.
#include "size_distribution.hpp"

#include <algorithm>

#include "quicksand/error.hpp"
#include "no_fma.hpp"  // last: no fused multiply-adds from here on

namespace qs::dem {

double SizeSpec::sample_diameter(Rng& rng) const {
  switch (kind) {
    case Kind::mono:
      return diameter_m;
    case Kind::uniform:
      return rng.uniform(min_diameter_m, max_diameter_m);
    case Kind::discrete: {
      QS_ASSERT(!diameters_m.empty() && diameters_m.size() == weights.size());
      double total = 0;
      for (const double w : weights) total += w;
      const double u = rng.uniform01() * total;
      double acc = 0;
      for (std::size_t i = 0; i < weights.size(); ++i) {
        acc += weights[i];
        if (u < acc) return diameters_m[i];
      }
      return diameters_m.back();  // u rounded up to total
    }
  }
  return diameter_m;
}

double SizeSpec::largest_diameter_m() const {
  switch (kind) {
    case Kind::mono:
      return diameter_m;
    case Kind::uniform:
      return max_diameter_m;
    case Kind::discrete:
      return diameters_m.empty() ? 0.0 : *std::max_element(diameters_m.begin(), diameters_m.end());
  }
  return diameter_m;
}

double SizeSpec::smallest_diameter_m() const {
  switch (kind) {
    case Kind::mono:
      return diameter_m;
    case Kind::uniform:
      return min_diameter_m;
    case Kind::discrete:
      return diameters_m.empty() ? 0.0 : *std::min_element(diameters_m.begin(), diameters_m.end());
  }
  return diameter_m;
}

double SizeSpec::mean_diameter_m() const {
  switch (kind) {
    case Kind::mono:
      return diameter_m;
    case Kind::uniform:
      return 0.5 * (min_diameter_m + max_diameter_m);
    case Kind::discrete: {
      double sw = 0, swd = 0;
      for (std::size_t i = 0; i < weights.size(); ++i) {
        sw += weights[i];
        swd += weights[i] * diameters_m[i];
      }
      return sw > 0 ? swd / sw : 0.0;
    }
  }
  return diameter_m;
}

}  // namespace qs::dem
