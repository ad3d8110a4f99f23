#include "quicksand/node.hpp"

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <map>

#include <fmt/format.h>

#include "quicksand/config.hpp"
#include "quicksand/config/v1/scene.pb.h"
#include "quicksand/error.hpp"
#include "quicksand/hash.hpp"
#include "quicksand/log.hpp"
#include "quicksand/transport.hpp"
#include "quicksand/wire_codec.hpp"

namespace qs {
namespace pb = wire::pb;
using Clock = std::chrono::steady_clock;

const char* role_name(Role r) {
  return r == Role::dem ? "dem" : "cfd";
}

NodeReport Node::configure(const ConfigureRequest& request) {
  if (has_content(request.settings_text))
    throw ConfigError(request.source, fmt::format("{} takes no settings", info().name),
                      "a node's section holds only its launch block and the settings its program reads",
                      "remove the other fields from the section");
  if (!request.overrides.empty())
    throw ConfigError("--set " + request.role_prefix + request.overrides.front(), fmt::format("{} takes no settings", info().name),
                      "--set ROLE.X=V sets the node's setting X", "remove the override");
  return {};
}

void parse_settings(const ConfigureRequest& request, google::protobuf::Message* settings, SourceMap* map) {
  parse_textproto(request.settings_text, request.source, settings, map);
  for (const auto& o : request.overrides) apply_override(settings, o, map, request.role_prefix);
}

std::string settings_hash(const google::protobuf::Message& settings) {
  return config_hash_string(to_textproto(settings));
}

ConfigureRequest configure_request_for(const std::string& scene_text, const std::string& role,
                                       const std::string& source, const std::vector<std::string>& overrides) {
  const SceneSections parts = split_sections(scene_text, source, {"dem", "cfd"});
  ConfigureRequest r;
  r.settings_text = parts.settings.at(role);
  r.source = source;
  r.role_prefix = role + ".";
  for (const auto& o : overrides)
    if (o.rfind(r.role_prefix, 0) == 0) r.overrides.push_back(o.substr(r.role_prefix.size()));
  ::quicksand::config::v1::Scene scene;
  parse_textproto(parts.coordinator_text, source, &scene);
  r.window_s = scene.time().window_s();
  r.dem_substeps = scene.time().dem_substeps() == 0 ? 100 : scene.time().dem_substeps();
  r.t_end_s = scene.time().t_end_s();
  return r;
}

// The SDK's report and the wire's, both ways.
void wire::report_to_wire(const NodeReport& r, pb::NodeReport* w) {
  for (const auto& l : r.lines) w->add_lines(l);
  w->set_resolved_settings(r.resolved_settings);
  w->set_settings_hash(r.resolved_settings.empty() ? "" : config_hash_string(r.resolved_settings));
  w->set_model(r.model);
  w->set_max_stable_step_s(r.max_stable_step_s);
  w->set_preferred_step_s(r.preferred_step_s);
  w->set_fluid_force_form(r.fluid_force_form);
  auto* c = w->mutable_capabilities();
  c->set_checkpoint(r.capabilities.checkpoint);
  c->set_deterministic(r.capabilities.deterministic);
  for (const auto& x : r.capabilities.reads) c->add_reads(x);
  for (const auto& x : r.capabilities.writes) c->add_writes(x);
  for (const auto& [k, v] : r.values) (*w->mutable_values())[k] = v;
  for (const auto& [k, v] : r.names) (*w->mutable_names())[k] = v;
}

NodeReport wire::report_from_wire(const pb::NodeReport& w) {
  NodeReport r;
  for (const auto& l : w.lines()) r.lines.push_back(l);
  r.resolved_settings = w.resolved_settings();
  r.model = w.model();
  r.max_stable_step_s = w.max_stable_step_s();
  r.preferred_step_s = w.preferred_step_s();
  r.fluid_force_form = w.fluid_force_form();
  r.capabilities.checkpoint = w.capabilities().checkpoint();
  r.capabilities.deterministic = w.capabilities().deterministic();
  for (const auto& x : w.capabilities().reads()) r.capabilities.reads.push_back(x);
  for (const auto& x : w.capabilities().writes()) r.capabilities.writes.push_back(x);
  for (const auto& [k, v] : w.values()) r.values[k] = v;
  for (const auto& [k, v] : w.names()) r.names[k] = v;
  return r;
}

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

class Replier {
 public:
  explicit Replier(Link& link) : link_(link) {}
  void send(pb::Envelope& env, Frames extra = {}) {
    env.set_seq(++seq_);
    Frames frames;
    frames.reserve(extra.size() + 1);
    frames.push_back(wire::encode_envelope(env));
    for (auto& f : extra) frames.push_back(std::move(f));
    link_.send(std::move(frames));
  }
  void error(pb::Error::Code code, const std::string& message, Role role,
             const pb::Envelope* request = nullptr) {
    pb::Envelope env;
    if (request) {
      env.set_window(request->window());
      env.set_iteration(request->iteration());
    }
    env.mutable_error()->set_code(code);
    env.mutable_error()->set_message(message);
    env.mutable_error()->set_role(wire::to_wire(role));
    send(env);
  }

 private:
  Link& link_;
  std::uint64_t seq_ = 0;
};

bool coordinator_gone() {
  static const char* pid_s = std::getenv("QS_COORDINATOR_PID");
  if (!pid_s) return false;
  const pid_t pid = static_cast<pid_t>(std::atoll(pid_s));
  return pid > 0 && ::kill(pid, 0) != 0;
}

}  // namespace

NodeArgs NodeArgs::parse(int argc, char** argv) {
  NodeArgs a;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](const char* flag) -> std::string {
      if (i + 1 >= argc)
        throw ConfigError(std::string("argument ") + flag, "needs a value",
                          "node usage: --connect ENDPOINT --role dem|cfd", "give the value after the flag");
      return argv[++i];
    };
    if (arg == "--connect")
      a.endpoint = value("--connect");
    else if (arg == "--role")
      a.role = value("--role");
    else
      a.extra.push_back(arg);
  }
  if (a.endpoint.empty() || (a.role != "dem" && a.role != "cfd"))
    throw ConfigError("command line", "missing or bad --connect or --role",
                      "node usage: --connect ENDPOINT --role dem|cfd (the settings come over the protocol)",
                      "the coordinator passes these; by hand, copy the command it prints "
                      "for --attach");
  return a;
}

int run_node(Node& node, Link& link) {
  const NodeInfo info = node.info();
  Replier out(link);
  {
    pb::Envelope env;
    auto* h = env.mutable_hello();
    h->set_role(wire::to_wire(info.role));
    h->set_name(info.name);
    h->set_protocol_min(info.protocol_min);
    h->set_protocol_max(info.protocol_max);
    h->set_version(info.version);
    h->set_pid(::getpid());
    auto* c = h->mutable_capabilities();
    c->set_checkpoint(info.capabilities.checkpoint);
    c->set_deterministic(info.capabilities.deterministic);
    for (const auto& r : info.capabilities.reads) c->add_reads(r);
    for (const auto& w : info.capabilities.writes) c->add_writes(w);
    out.send(env);
  }
  std::map<std::uint32_t, std::vector<std::uint8_t>> saved;
  bool configured = false;   // Configure comes first, then Init, then every other command
  bool initialized = false;
  const std::string who = "coordinator";
  for (;;) {
    std::optional<Frames> frames;
    while (!(frames = link.receive(std::chrono::milliseconds(1000)))) {
      // A launched node knows the coordinator's pid; an attached one watches the connection.
      if (coordinator_gone() || link.hub_lost(std::chrono::seconds(10))) {
        log::error("the coordinator is gone; stopping");
        return static_cast<int>(ExitCode::peer);
      }
    }
    pb::Envelope req;
    try {
      req = wire::decode_envelope(*frames, who);
    } catch (const Error& e) {
      out.error(pb::Error::PROTOCOL, format_error(e), info.role);
      return static_cast<int>(ExitCode::peer);
    }
    pb::Envelope rep;
    rep.set_window(req.window());
    rep.set_iteration(req.iteration());
    rep.set_t_start_s(req.t_start_s());
    rep.set_t_end_s(req.t_end_s());
    const bool is_configure = req.body_case() == pb::Envelope::kConfigure;
    const bool is_init = req.body_case() == pb::Envelope::kInit;
    const bool is_shutdown = req.body_case() == pb::Envelope::kShutdown;
    const char* order = nullptr;
    if (is_configure && configured)
      order = "after Configure: Configure comes once";
    else if (!configured && !is_configure && !is_shutdown)
      order = "before Configure: Configure comes first";
    else if (is_init && initialized)
      order = "after Init: Init comes once";
    else if (configured && !initialized && !is_init && !is_shutdown)
      order = "before Init: Init follows Configure";
    if (order) {
      out.error(pb::Error::PROTOCOL, fmt::format("{} {}", wire::body_name(req), order), info.role, &req);
      return static_cast<int>(ExitCode::peer);
    }
    try {
      switch (req.body_case()) {
        case pb::Envelope::kConfigure: {
          configured = true;
          const auto& c = req.configure();
          ConfigureRequest cr;
          cr.settings_text = c.settings_text();
          cr.source = c.source();
          for (const auto& o : c.overrides()) cr.overrides.push_back(o);
          cr.role_prefix = std::string(role_name(info.role)) + ".";
          cr.scene_dir = c.scene_dir();
          cr.window_s = c.window_s();
          cr.dem_substeps = c.dem_substeps();
          cr.t_end_s = c.t_end_s();
          if (c.has_partner()) cr.partner = wire::report_from_wire(c.partner());
          const NodeReport report = node.configure(cr);
          wire::report_to_wire(report, rep.mutable_configured()->mutable_report());
          out.send(rep);
          break;
        }
        case pb::Envelope::kInit: {
          initialized = true;
          const auto& in = req.init();
          InitInfo ii;
          ii.protocol_version = in.protocol_version();
          ii.t_start_s = in.t_start_s();
          ii.t_end_s = in.t_end_s();
          ii.window_s = in.window_s();
          ii.dem_substeps = in.dem_substeps();
          ii.output_dir = in.output_dir();
          ii.linear_waveform = in.waveform() == 2;
          if (in.has_partner()) ii.partner = wire::report_from_wire(in.partner());
          FieldSet initial = node.init(ii);
          Frames extra;
          wire::encode_fields(initial, rep.mutable_ready()->mutable_output(), extra);
          out.send(rep, std::move(extra));
          break;
        }
        case pb::Envelope::kAdvance: {
          const auto t0 = Clock::now();
          const auto& adv = req.advance();
          std::optional<FieldSet> input, input_start;
          if (adv.has_input()) input = wire::decode_fields(adv.input(), *frames, who);
          if (adv.has_input_start()) input_start = wire::decode_fields(adv.input_start(), *frames, who);
          double ser = seconds_since(t0);
          AdvanceRequest ar;
          ar.window = req.window();
          ar.iteration = req.iteration();
          ar.t_start_s = req.t_start_s();
          ar.t_end_s = req.t_end_s();
          ar.substeps = adv.substeps();
          ar.input = input ? &*input : nullptr;
          ar.input_start = input_start ? &*input_start : nullptr;
          const auto t1 = Clock::now();
          AdvanceResult res = node.advance(ar);
          const double compute = seconds_since(t1);
          const auto t2 = Clock::now();
          Frames extra;
          auto* a = rep.mutable_advanced();
          wire::encode_fields(res.output, a->mutable_output(), extra);
          for (const auto& [k, v] : res.diagnostics) (*a->mutable_diagnostics()->mutable_values())[k] = v;
          a->mutable_diagnostics()->set_compute_s(compute);
          ser += seconds_since(t2);
          a->mutable_diagnostics()->set_serialize_s(ser);
          out.send(rep, std::move(extra));
          break;
        }
        case pb::Envelope::kSaveState:
          saved[req.save_state().slot()] = node.save_state();
          rep.mutable_ready();
          out.send(rep);
          break;
        case pb::Envelope::kRestoreState: {
          auto it = saved.find(req.restore_state().slot());
          if (it == saved.end()) {
            out.error(
                pb::Error::PROTOCOL,
                fmt::format("RestoreState of slot {} which was never saved", req.restore_state().slot()),
                info.role, &req);
            return static_cast<int>(ExitCode::peer);
          }
          node.restore_state(it->second);
          rep.mutable_ready();
          out.send(rep);
          break;
        }
        case pb::Envelope::kWriteOutput:
          node.write_output(req.write_output().directory(), req.window());
          rep.mutable_ready();
          out.send(rep);
          break;
        case pb::Envelope::kShutdown: {
          if (req.shutdown().abort()) {
            log::error("the coordinator stopped the run: {}", req.shutdown().reason());
            return static_cast<int>(ExitCode::peer);
          }
          auto* fin = rep.mutable_finished();
          // A node shut down before Init (validate) has no results: it answers with no metrics.
          for (const auto& m : initialized ? node.finish() : std::vector<NodeMetric>{}) {
            auto* pm = fin->add_metrics();
            pm->set_name(m.name);
            pm->set_value(m.value);
            pm->set_reduce(m.reduce == NodeMetric::Reduce::max   ? pb::Metric::MAX
                           : m.reduce == NodeMetric::Reduce::sum ? pb::Metric::SUM
                                                                 : pb::Metric::NONE);
            pm->set_machine(m.machine);
          }
          out.send(rep);
          return 0;
        }
        default:
          out.error(pb::Error::PROTOCOL,
                    fmt::format("unexpected {} from the coordinator", wire::body_name(req)), info.role, &req);
          return static_cast<int>(ExitCode::peer);
      }
    } catch (const Error& e) {
      const std::string text = format_error(e);
      log::error("{}", text);
      // A malformed command (its field sets do not match its frames) is the coordinator's fault.
      const auto code = e.code() == ExitCode::usage  ? pb::Error::CONFIG
                        : e.code() == ExitCode::peer ? pb::Error::PROTOCOL
                                                     : pb::Error::SOLVER;
      out.error(code, text, info.role, &req);
      return static_cast<int>(e.code());
    } catch (const std::exception& e) {
      log::error("solver failure: {}", e.what());
      out.error(pb::Error::SOLVER, std::string("solver failure: ") + e.what(), info.role, &req);
      return static_cast<int>(ExitCode::run_failed);
    }
  }
}

int node_main(int argc, char** argv, const std::string& program, std::unique_ptr<Node> (*make)(const NodeArgs& args)) {
  log::set_program(program);
  NodeArgs args;
  try {
    args = NodeArgs::parse(argc, argv);
  } catch (const Error& e) {
    log::error("{}", format_error(e));
    return static_cast<int>(e.code());
  }
  log::set_program(program + "/" + args.role);
  std::unique_ptr<Link> link;
  try {
    // A coordinator on this host offers a shared-memory folder for large frames.
    const char* shm_dir = std::getenv("QS_SHM_DIR");
    link = make_zmq_link(args.endpoint, shm_dir ? shm_dir : "");
  } catch (const Error& e) {
    log::error("{}", format_error(e));
    return static_cast<int>(e.code());
  }
  const Role role = args.role == "dem" ? Role::dem : Role::cfd;
  try {
    std::unique_ptr<Node> node = make(args);
    return run_node(*node, *link);
  } catch (const Error& e) {
    // The node could not be built: say so to the coordinator (it is waiting for a Hello).
    const std::string text = format_error(e);
    log::error("{}", text);
    Replier(*link).error(e.code() == ExitCode::usage ? pb::Error::CONFIG : pb::Error::SOLVER, text, role);
    return static_cast<int>(e.code());
  } catch (const std::exception& e) {
    log::error("{}", e.what());
    Replier(*link).error(pb::Error::SOLVER, e.what(), role);
    return static_cast<int>(ExitCode::run_failed);
  }
}

}  // namespace qs
