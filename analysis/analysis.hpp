// Benchmark analyses (scene `analysis { ... }`, docs/benchmarks.md): observers of a run. Each is fed
// the nodes' reports (Configured: the named quantities of docs/protocol.md §4) and each window's
// accepted outputs (the DEM node's PARTICLE_STATE, the fluid node's CELL_FIELDS), so a replacement
// node is checked the same way; no analysis reads a node's settings. An analysis writes the
// compared series as CSV in the output folder and its errors and parameters into summary.json.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "quicksand/config.hpp"
#include "quicksand/config/v1/scene.pb.h"
#include "quicksand/fields.hpp"
#include "quicksand/node.hpp"

namespace qs::analysis {

namespace cfg = ::quicksand::config::v1;

// What an analysis is built from: the scene's coordination part (its analysis section, the time),
// where each of its fields is (for errors), and the nodes' reports.
struct Context {
  const cfg::Scene& scene;
  const SourceMap& where;
  std::uint64_t windows = 0;
  double window_s = 0;
  bool has_cfd = false;
  const std::map<Role, NodeReport>& reports;
};

class Analysis {
 public:
  virtual ~Analysis() = default;
  // The DEM node's output at t (its Ready, then each window's accepted output).
  virtual void record(const FieldSet& dem_state) = 0;
  // The fluid node's output of the same window (after record()), in scenes with a fluid.
  virtual void record_fluid(const FieldSet& /*cells*/) {}
  // Writes the CSV files into `out` and adds to summary.json's "metrics" and "parameters".
  virtual void finish(const std::filesystem::path& out, nlohmann::ordered_json& metrics,
                      nlohmann::ordered_json& parameters) = 0;
};

// The scene's analysis, or null. Throws ConfigError (at the field) when the scene cannot be analysed.
std::unique_ptr<Analysis> make_analysis(const Context& c);

}  // namespace qs::analysis
