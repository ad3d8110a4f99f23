// The pre-flight guard (docs/preflight.md): before a coupled run starts, the numbers that decide
// whether it is stable, computed from what the nodes report about themselves (docs/protocol.md §4)
// and the coupling the scene chooses; and a refusal of the combinations known to be unstable, with
// the numbers and the fix, unless the scene accepts the risk (`preflight { accept: "<check>" }`).
//
// Like the analyses it reads no node's settings: a replacement node that reports the same named
// quantities is guarded the same way, and one that reports fewer gets the lines it can (the guard
// says what it could not compute and why).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "quicksand/node.hpp"

namespace qs::preflight {

enum class Scheme { serial_explicit, parallel_explicit, serial_implicit };

struct Input {
  Scheme scheme = Scheme::serial_explicit;
  double window_s = 0;
  std::uint32_t dem_substeps = 100;
  const std::map<Role, NodeReport>* reports = nullptr;
};

// A combination known to be unstable. `check` is the name a scene accepts it by.
struct Refusal {
  std::string check;
  std::string what;  // the numbers
  std::string why;   // the rule
  std::string fix;   // how to fix it (and how to accept the risk)
};

struct Result {
  std::vector<std::string> lines;     // what `validate` prints under "# pre-flight"
  std::vector<std::string> warnings;  // risks that do not refuse the scene (printed as warnings)
  std::vector<Refusal> refusals;      // every check that fails, accepted or not
};

// The names of the checks, in the order they are made (a scene's `accept` entries must be one).
const std::vector<std::string>& check_names();

Result check(const Input& in);

// The explicit coupling's growth factor per window of the mode that continuity slaves in a bed
// spanning the fluid's cross-section (docs/preflight.md §2): |lambda| of the serial (the DEM holds
// the fluid of the window's start) or parallel (one window older) recurrence, for a bed of
// porosity eps whose grains relax to a fixed fluid velocity in tau_s. Above 1 the mode grows.
double growth_factor(double eps, double tau_s, double window_s, bool parallel);

// The largest window whose growth factor is at most 1 (infinity when every window is stable).
double largest_stable_window(double eps, double tau_s, bool parallel);

}  // namespace qs::preflight
