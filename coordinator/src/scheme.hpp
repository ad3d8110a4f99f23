// A coupling scheme (as preCICE's cplscheme): how one window advances the two nodes, given the
// Exchange that talks to them. One file per scheme: scheme_explicit.cpp (the DEM node alone,
// SERIAL_EXPLICIT, PARALLEL_EXPLICIT) and scheme_implicit.cpp (SERIAL_IMPLICIT).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "exchange.hpp"
#include "scene.hpp"

namespace qs::coord {

// Replay: the iterations each window took in the recording (index: window; 0 or past the end:
// not recorded). The implicit scheme repeats them instead of deciding by its convergence test, so
// that a replay follows the recorded message sequence whatever the live node's data do.
using RecordedIterations = std::vector<std::uint32_t>;

class CouplingScheme {
 public:
  virtual ~CouplingScheme() = default;
  // Advances window w over [t0, t1] and leaves the accepted outputs in ex.last_dem and
  // ex.last_cfd. Returns the iterations it took (1 for an explicit scheme).
  virtual std::uint32_t window(Exchange& ex, std::uint64_t w, double t0, double t1) = 0;
  // The data convergence is judged on, for the summary ("" for an explicit scheme).
  virtual std::string iterated_data() const { return ""; }
  // Replay: the windows in which the convergence test, on the live node's data, would have ended
  // the window at another iteration than the recording did (0 for an explicit scheme).
  virtual std::uint64_t windows_converged_otherwise() const { return 0; }
};

// The scheme of the scene: the DEM node alone in a dry scene, else coupling.scheme; `recorded`
// (replay) the recorded iterations to follow.
std::unique_ptr<CouplingScheme> make_scheme(const ResolvedScene& s, const RecordedIterations* recorded = nullptr);

// The roles a window commands, CFD first.
inline std::vector<Role> roles(const ResolvedScene& s) {
  std::vector<Role> r{Role::dem};
  if (s.has_cfd) r.insert(r.begin(), Role::cfd);
  return r;
}

std::unique_ptr<CouplingScheme> make_dem_alone();
std::unique_ptr<CouplingScheme> make_serial_explicit();
std::unique_ptr<CouplingScheme> make_parallel_explicit();
std::unique_ptr<CouplingScheme> make_serial_implicit(const ResolvedScene& s, const RecordedIterations* recorded);

inline std::unique_ptr<CouplingScheme> make_scheme(const ResolvedScene& s, const RecordedIterations* recorded) {
  if (!s.has_cfd) return make_dem_alone();
  if (s.scheme == cfg::SERIAL_EXPLICIT) return make_serial_explicit();
  if (s.scheme == cfg::PARALLEL_EXPLICIT) return make_parallel_explicit();
  return make_serial_implicit(s, recorded);
}

}  // namespace qs::coord
