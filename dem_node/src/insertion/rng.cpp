// Rng (rng.hpp): conversions of mt19937_64's bits and the engine's state as text.
#include "rng.hpp"

#include <limits>
#include <locale>
#include <sstream>

#include "quicksand/error.hpp"
#include "no_fma.hpp"  // last: no fused multiply-adds from here on

namespace qs::dem {

double Rng::uniform(double lo, double hi) {
  return std::min(hi, lo + (hi - lo) * uniform01());
}

std::uint64_t Rng::below(std::uint64_t n) {
  QS_ASSERT(n > 0);
  // Accept draws below the largest multiple of n (2^64 - (2^64 mod n)).
  const std::uint64_t limit =
      std::numeric_limits<std::uint64_t>::max() - (std::numeric_limits<std::uint64_t>::max() % n + 1) % n;
  for (;;) {
    const std::uint64_t v = bits();
    if (v <= limit) return v % n;
  }
}

std::string Rng::state() const {
  std::ostringstream os;
  os.imbue(std::locale::classic());
  os << engine_;
  return os.str();
}

void Rng::set_state(const std::string& s) {
  std::istringstream is(s);
  is.imbue(std::locale::classic());
  std::mt19937_64 e;
  is >> e;
  if (is.fail())
    throw RunError("insertion state", "the random generator's state is malformed", "",
                   "use a state file written by this version of dem_node");
  engine_ = e;
}

}  // namespace qs::dem
