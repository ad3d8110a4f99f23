// The node SDK: a solver becomes a quicksand node by implementing the hooks of Node and calling
// run_node() from main(). The lifecycle is fixed here, not in the solver:
//
//   connect -> Hello -> [Configure -> Configured -> [Init -> Ready]]
//           -> loop { Advance -> Advanced | SaveState -> Ready | RestoreState -> Ready
//                     | WriteOutput -> Ready }
//           -> Shutdown -> Finished -> exit 0
//
// Contract for the hooks (as in Chrono's co-simulation nodes):
//  - configure() gets the node's own settings (its section of the scene, in its own schema, which
//    it parses and checks) and reports what the coordinator and the analyses need to know. It may
//    be the last call (`coordinator validate`): build nothing expensive there that init() redoes.
//  - advance() may take many internal steps but must not communicate; it returns the node's
//    output at t_end. It is called with the same inputs again after restore_state() and must
//    then give the same bits (determinism), which replay and implicit coupling rely on.
//  - save_state() returns everything needed to continue bit for bit; restore_state() gets it back.
//  - A hook reports a user-facing problem by throwing qs::Error (its message goes to the
//    coordinator in an Error reply); anything else thrown is reported as a solver failure.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "quicksand/fields.hpp"

namespace google::protobuf {
class Message;
}

namespace qs {

class SourceMap;

enum class Role { dem, cfd };
const char* role_name(Role r);

struct Capabilities {
  bool checkpoint = true;
  bool deterministic = true;
  std::vector<std::string> reads, writes;
};

struct NodeInfo {
  Role role = Role::dem;
  std::string name;     // program name for messages
  std::string version;  // the program's version
  Capabilities capabilities;
  std::uint32_t protocol_min = 2, protocol_max = 2;  // the SDK's range (kProtocolMin/Max) unless a test overrides it
};

// What a configured node tells the coordinator (wire NodeReport, docs/protocol.md §4).
struct NodeReport {
  std::vector<std::string> lines;  // models and derived numbers, for `coordinator validate`
  std::string resolved_settings;   // text format, overrides applied
  std::string model;               // short name for summary.json
  double max_stable_step_s = 0;    // DEM: the largest sub-step accepted (0: none)
  double preferred_step_s = 0;     // DEM: the sub-step a derived window uses
  std::string fluid_force_form;    // "MODEL_A", "MODEL_B" or ""
  Capabilities capabilities;       // reads and writes as configured
  std::map<std::string, double> values;      // named quantities (docs/protocol.md §4)
  std::map<std::string, std::string> names;  // named choices
};

struct ConfigureRequest {
  std::string settings_text;           // the scene with all but this node's settings blanked
  std::string source;                  // the scene file's path (for file:line:col)
  std::vector<std::string> overrides;  // "path=value", relative to the settings
  std::string role_prefix;             // "dem." (for messages about overrides)
  std::string scene_dir;               // relative paths in the settings are taken from here
  double window_s = 0;                 // 0: the window is derived from this node's report
  std::uint32_t dem_substeps = 0;
  double t_end_s = 0;
  std::optional<NodeReport> partner;   // the CFD node gets the DEM node's
};

struct InitInfo {
  std::uint32_t protocol_version = 0;
  double t_start_s = 0, t_end_s = 0, window_s = 0;
  std::uint32_t dem_substeps = 0;
  std::string output_dir;
  bool linear_waveform = false;
  std::optional<NodeReport> partner;  // the partner's report (none in a dry scene)
};

struct AdvanceRequest {
  std::uint64_t window = 0;
  std::uint32_t iteration = 0;
  double t_start_s = 0, t_end_s = 0;
  std::uint32_t substeps = 0;
  // The inputs are valid during advance() only (they may view the partner's shared memory):
  // copy what must outlive the call.
  const FieldSet* input = nullptr;        // partner's latest output, or null
  const FieldSet* input_start = nullptr;  // LINEAR waveform: partner's output at t_start, or null
};

struct AdvanceResult {
  FieldSet output;
  std::vector<std::pair<std::string, double>> diagnostics;  // residuals, CFL, ...
};

struct NodeMetric {
  std::string name;
  double value = 0;
  enum class Reduce { none, max, sum } reduce = Reduce::none;
  bool machine = false;  // wall time, memory...: differs run to run; replay does not compare it
};

class Node {
 public:
  virtual ~Node() = default;
  // What Hello says: role, name, version, checkpoint and determinism (before any settings).
  virtual NodeInfo info() const = 0;
  // Parses and checks the node's settings; throws ConfigError (file:line:col) on a bad one. The
  // default accepts no settings.
  virtual NodeReport configure(const ConfigureRequest& request);
  // Returns the node's output at t_start, which its partner reads in the first window.
  virtual FieldSet init(const InitInfo& init) = 0;
  virtual AdvanceResult advance(const AdvanceRequest& request) = 0;
  virtual std::vector<std::uint8_t> save_state() = 0;
  virtual void restore_state(const std::vector<std::uint8_t>& state) = 0;
  virtual void write_output(const std::string& /*directory*/, std::uint64_t /*window*/) {}
  // Called on Shutdown: the node's metrics against its reference solution.
  virtual std::vector<NodeMetric> finish() { return {}; }
};

class Link;

// Standard node command line: --connect ENDPOINT --role dem|cfd [extra...] (the settings come
// over the protocol, in Configure).
struct NodeArgs {
  std::string endpoint;
  std::string role;
  std::vector<std::string> extra;
  static NodeArgs parse(int argc, char** argv);  // throws ConfigError
};

// The protocol versions this SDK speaks.
// Protocol 2: the node's settings come in Configure (protocol 1 nodes read the scene file).
constexpr std::uint32_t kProtocolMin = 2;
constexpr std::uint32_t kProtocolMax = 2;

// Runs the fixed lifecycle on `link` until Shutdown. Returns the process exit code (0 after an
// orderly Shutdown).
int run_node(Node& node, Link& link);

// Convenience for main(): parse args, build the node with `make`, connect over ZeroMQ, run, and
// turn errors into messages and exit codes. Never throws.
int node_main(int argc, char** argv, const std::string& program, std::unique_ptr<Node> (*make)(const NodeArgs& args));

// For a node's configure(): parses request.settings_text into `settings` (unknown fields and bad
// syntax are errors at file:line:col), applies the overrides, and fills `map` with each field's
// location. Paths in `map` are relative to the settings ("materials[0].name").
void parse_settings(const ConfigureRequest& request, google::protobuf::Message* settings, SourceMap* map);
// "fnv1a64:<16 hex>" of the settings' text format.
std::string settings_hash(const google::protobuf::Message& settings);

// The request a coordinator would send for `role` of the scene `scene_text` (tests, tools):
// the role's settings cut out, the time section's window, sub-steps and end time copied.
ConfigureRequest configure_request_for(const std::string& scene_text, const std::string& role,
                                       const std::string& source, const std::vector<std::string>& overrides = {});

}  // namespace qs
