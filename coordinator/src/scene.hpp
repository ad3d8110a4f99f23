// The resolved scene: loaded, overridden (--set), checked, with the numbers derived from it.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "quicksand/config.hpp"
#include "quicksand/node.hpp"
#include "quicksand/config/v1/scene.pb.h"

namespace qs::coord {

namespace cfg = ::quicksand::config::v1;

// The scene in two steps: resolve_scene() reads the coordinator's part and cuts out each node's
// settings (which the coordinator never parses); complete_scene() takes the nodes' reports
// (Configured) and derives what depends on them (the window, the resolved text).
struct ResolvedScene {
  cfg::Scene scene;  // the coordinator's part
  std::string path;  // where it came from
  std::string dir;   // the folder relative paths in the scene are taken from
  std::string text;  // the resolved text (coordinator part + each node's resolved settings), after complete_scene
  std::string hash;  // config_hash_string(text)
  std::vector<std::string> overrides;                        // every --set, as given
  std::map<Role, std::string> settings_text;                 // each role's settings (blanked around, split_sections)
  std::map<Role, std::vector<std::string>> node_overrides;   // --set dem.X=V as X=V, per role
  std::map<Role, NodeReport> reports;                        // the nodes' reports (Configured)
  SourceMap where;
  // A role whose section came from another file (replay --swap): that file and its folder, which
  // its node is configured with (file:line:col of its settings, relative paths) instead of path, dir.
  struct Source {
    std::string path, dir;
  };
  std::map<Role, Source> section_source;
  const std::string& source_of(Role r) const {
    const auto it = section_source.find(r);
    return it == section_source.end() ? path : it->second.path;
  }
  const std::string& dir_of(Role r) const {
    const auto it = section_source.find(r);
    return it == section_source.end() ? dir : it->second.dir;
  }

  // Derived
  std::uint64_t windows = 0;
  std::uint32_t dem_substeps = 100;
  bool has_cfd = false;
  cfg::Scheme scheme = cfg::SERIAL_EXPLICIT;
  bool linear_waveform = false;
  std::uint32_t min_iterations = 1, max_iterations = 50;
  double divergence_factor = 1e8;
  bool derived_step = false;  // the DEM step came from the DEM node's preferred step
  // Per sending role: the fields of its output the partner gets (none: all), after complete_scene.
  std::map<Role, std::optional<std::vector<std::string>>> sends;
  // The pre-flight guard's lines (docs/preflight.md), after complete_scene; and the refusals the
  // scene accepted (a warning each at the start of the run).
  std::vector<std::string> preflight_lines;
  std::vector<std::string> preflight_warnings;
  std::vector<std::string> preflight_accepted;

  std::string scheme_name() const;
  std::string acceleration_name() const;  // "none" for explicit schemes
  // What each node runs, as it reports it ("none" before it is configured).
  std::string model_of(Role r) const;
};

// Loads `path`, applies the overrides to the coordinator's part and checks its rules. Throws
// ConfigError (exit 2).
ResolvedScene resolve_scene(const std::string& path, const std::vector<std::string>& overrides);
// The same from text already read (the journal's scene, for replay).
ResolvedScene resolve_scene_text(const std::string& text, const std::string& path,
                                 const std::vector<std::string>& overrides, const std::string& dir = "");
// The first step of resolve_scene_text alone: the text cut into the coordinator's part (parsed, the
// overrides applied) and each node's settings, no rule checked (replay --swap reads a scene that
// may hold one role's section only).
ResolvedScene read_scene_text(const std::string& text, const std::string& path,
                              const std::vector<std::string>& overrides, const std::string& dir = "");
// Refuses a role's launch block without a program or with a negative timeout (ConfigError at
// `where`'s location of "<role>.launch").
void check_launch(const cfg::Launch& launch, const std::string& role, const SourceMap& where);

// A scene without time.window_s gets its window from the DEM node's report (s.reports); t_end_s is
// rounded up to whole windows. Does nothing when the window is set or no report gives a step.
void derive_window(ResolvedScene& s);
// With the nodes' reports: derives the window (when the scene sets none), checks the time section
// and the DEM step against the DEM node's limit, and assembles the resolved text. Throws ConfigError.
void complete_scene(ResolvedScene& s, std::map<Role, NodeReport> reports);
// The resolved scene's text: the coordinator's part and each node's resolved settings.
std::string assemble_text(const ResolvedScene& s);

// What `coordinator validate` prints: the resolved scene, the active models, derived numbers.
std::string describe(const ResolvedScene& s);

}  // namespace qs::coord
