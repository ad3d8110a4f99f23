// replay --swap (docs/journal.md §6b): the live role's node taken from another scene file, run
// against the recording's partner with the recording's time, coupling and output, which fix the
// message sequence. Those sections of the other file are checked against the recording's here.
#pragma once

#include <string>

#include "scene.hpp"

namespace qs::coord {

// `s` is the recorded scene with the replay's --set applied, `recorded` its coordinator part without
// them. Refuses (ConfigError, exit 2, nothing written) a --set that changes the recording's time,
// coupling or output section; a `scene_path` without a section for `live`, or whose launch block
// names no program that can be found; and a `scene_path` whose time, coupling or output section
// (where it has one: a section it leaves out is the recording's) would change the recorded message
// sequence, naming the first such field. Then puts `scene_path`'s section for `live` (launch and
// settings, with the --set of that role) into `s`, and configures the node from that file.
void swap_section(ResolvedScene& s, const cfg::Scene& recorded, Role live, const std::string& scene_path);

}  // namespace qs::coord
