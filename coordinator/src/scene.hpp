// The resolved scene: loaded, overridden (--set), checked, with the numbers derived from it.
#pragma once

#include <string>
#include <vector>

#include "quicksand/config.hpp"
#include "quicksand/config/v1/scene.pb.h"

namespace qs::coord {

namespace cfg = ::quicksand::config::v1;

struct ResolvedScene {
  cfg::Scene scene;
  std::string path;  // where it came from
  std::string dir;   // the folder relative paths in the scene are taken from
  std::string text;  // the resolved text the nodes load (--config)
  std::string hash;  // config_hash_string(text)
  std::vector<std::string> overrides;
  SourceMap where;

  // Derived
  std::uint64_t windows = 0;
  std::uint32_t dem_substeps = 100;
  bool has_cfd = false;
  cfg::Scheme scheme = cfg::SERIAL_EXPLICIT;
  bool linear_waveform = false;
  std::uint32_t min_iterations = 1, max_iterations = 50;
  double divergence_factor = 1e8;
  bool derived_step = false;           // the DEM step came from the Rayleigh time
  std::vector<std::string> dem_lines;  // dem_node's models and derived numbers (DEM physics scenes)
  std::vector<std::string> cfd_lines;  // cfd_node's models and derived numbers (fluid physics scenes)
  std::vector<std::string> fluid_lines;  // the fluid forces on the grains (drag law and its form)

  std::string scheme_name() const;
  std::string acceleration_name() const;  // "none" for explicit schemes
  // The model section each node runs (the set fields of dem/cfd other than launch).
  std::string model_of(const google::protobuf::Message& node) const;
};

// Loads `path`, applies the overrides and checks every rule. Throws ConfigError (exit 2).
ResolvedScene resolve_scene(const std::string& path, const std::vector<std::string>& overrides);
// The same from text already read (the journal's scene, for replay).
ResolvedScene resolve_scene_text(const std::string& text, const std::string& path,
                                 const std::vector<std::string>& overrides, const std::string& dir = "");

// What `coordinator validate` prints: the resolved scene, the active models, derived numbers.
std::string describe(const ResolvedScene& s);

}  // namespace qs::coord
