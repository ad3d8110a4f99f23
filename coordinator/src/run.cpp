#include "run.hpp"

#include <errno.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <string_view>

#include <fmt/chrono.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "analysis/analysis.hpp"
#include "journal_budget.hpp"
#include "replay_compare.hpp"
#include "run_dir.hpp"
#include "scheme.hpp"
#include "process.hpp"
#include "quicksand/error.hpp"
#include "quicksand/log.hpp"
#include "scene.hpp"
#include "session.hpp"
#include "swap_compare.hpp"
#include "swap_scene.hpp"

namespace qs::coord {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using json = nlohmann::ordered_json;

void write_atomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out)
      throw RunError(path.string(), "cannot write the file", "the output folder must be writable",
                     "check permissions and free space");
  }
  fs::rename(tmp, path);
}

namespace {

volatile std::sig_atomic_t g_interrupted = 0;
void on_signal(int) {
  g_interrupted = 1;
}

// Refuses endpoints that would expose the run: TCP binds to loopback only (CURVE is not
// implemented; the design requires it for any other address, docs/protocol.md §1).
void check_endpoint(const std::string& ep, const std::string& where) {
  if (ep.rfind("ipc://", 0) == 0) return;
  if (ep.rfind("tcp://127.0.0.1:", 0) == 0) return;
  if (ep.rfind("tcp://localhost:", 0) == 0 || ep.rfind("tcp://[::1]:", 0) == 0)
    throw ConfigError(where, fmt::format("'{}': ZeroMQ binds numeric addresses only", ep),
                      "a TCP endpoint is tcp://127.0.0.1:PORT", "write tcp://127.0.0.1:PORT");
  if (ep.rfind("tcp://", 0) == 0)
    throw ConfigError(where, fmt::format("'{}' is not a loopback address", ep),
                      "TCP endpoints bind to 127.0.0.1; other addresses need ZeroMQ CURVE keys, "
                      "which this release does not set up",
                      "use tcp://127.0.0.1:PORT (and an SSH tunnel across hosts) or ipc://PATH");
  throw ConfigError(where, fmt::format("'{}' is not an endpoint", ep),
                    "an endpoint is ipc://PATH or tcp://127.0.0.1:PORT", "write one of those");
}

// A run after its scene is checked: Init, the windows through the scene's coupling scheme, the
// outputs and the analysis's records.
class Runner {
 public:
  Runner(const RunOptions& o, const ResolvedScene& s, Session& session, fs::path out, analysis::Analysis* analysis)
      : o_(o), s_(s), session_(session), out_(std::move(out)), analysis_(analysis),
        ex_(s, session, o.check_determinism),
        scheme_(make_scheme(s, o.replay ? &o.replay->iterations : nullptr)) {}

  void init() {
    for (Role r : roles(s_)) {
      pb::Envelope env;
      auto* in = env.mutable_init();
      // The highest version both sides speak (the handshake checked that the ranges overlap).
      in->set_protocol_version(std::min<std::uint32_t>(kProtocolMax, session_.slot(r).hello.protocol_max()));
      in->set_t_start_s(0);
      // The end of the last window, as the loop computes it (windows x window, not t_end_s).
      in->set_t_end_s(static_cast<double>(s_.windows) * s_.scene.time().window_s());
      in->set_window_s(s_.scene.time().window_s());
      in->set_dem_substeps(s_.dem_substeps);
      in->set_output_dir((out_ / role_name(r)).string());
      in->set_waveform(s_.linear_waveform ? 2 : 1);
      const Role partner = r == Role::dem ? Role::cfd : Role::dem;
      if (auto it = s_.reports.find(partner); it != s_.reports.end())
        wire::report_to_wire(it->second, in->mutable_partner());
      Reply rep = session_.call(r, env, pb::Envelope::kReady);
      (r == Role::dem ? ex_.last_dem : ex_.last_cfd) = std::move(rep.fields);
    }
    record_analysis();
  }

  void loop() {
    const double dt = s_.scene.time().window_s();
    const auto start = Clock::now();
    auto last_print = start;
    const bool tty = o_.progress && ::isatty(2);
    const std::uint64_t every = s_.scene.output().every_windows();
    const bool partial = o_.replay && o_.replay->windows;
    const std::uint64_t windows = partial ? std::min(s_.windows, *o_.replay->windows) : s_.windows;
    for (std::uint64_t w = 0; w < windows; ++w) {
      // t = w * dt, not a running sum: the same window always has the same times.
      const double t0 = static_cast<double>(w) * dt, t1 = static_cast<double>(w + 1) * dt;
      const std::uint32_t its = scheme_->window(ex_, w, t0, t1);
      record_analysis();
      iterations_total_ += its;
      iterations_max_ = std::max(iterations_max_, its);
      windows_done_ = w + 1;
      if (every > 0 && (w + 1) % every == 0 && w + 1 < s_.windows) write_output(w);
      if (partial) continue;  // no progress line for a replay cut short
      if (tty) {
        const auto now = Clock::now();
        if (now - last_print > std::chrono::milliseconds(200) || w + 1 == s_.windows) {
          last_print = now;
          const double el = std::chrono::duration<double>(now - start).count();
          const double rate = (w + 1) / std::max(el, 1e-9);
          std::fprintf(stderr, "\r[coordinator] window %llu/%llu  t = %.6g s  %.3g windows/s  ETA %.1f s   ",
                       static_cast<unsigned long long>(w + 1), static_cast<unsigned long long>(s_.windows),
                       t1, rate, (s_.windows - w - 1) / rate);
          std::fflush(stderr);
        }
      }
    }
    if (tty && !partial) std::fprintf(stderr, "\n");
    if (!partial) write_output(s_.windows == 0 ? 0 : s_.windows - 1);
  }

  std::uint64_t windows_done_ = 0;
  std::uint64_t iterations_total_ = 0;
  std::uint32_t iterations_max_ = 0;
  const std::string& status() const { return ex_.status; }
  std::string iterated_data() const { return scheme_->iterated_data(); }
  std::uint64_t windows_converged_otherwise() const { return scheme_->windows_converged_otherwise(); }

 private:
  // The accepted outputs of the start and of each window, for the scene's analysis.
  void record_analysis() {
    if (!analysis_) return;
    analysis_->record(ex_.last_dem);
    if (s_.has_cfd) analysis_->record_fluid(ex_.last_cfd);
  }

  void write_output(std::uint64_t w) {
    for (Role r : roles(s_)) {
      pb::Envelope e;
      e.mutable_write_output()->set_directory((out_ / role_name(r)).string());
      ex_.simple(r, w, 0, e);
    }
  }

  const RunOptions& o_;
  const ResolvedScene& s_;
  Session& session_;
  fs::path out_;
  analysis::Analysis* analysis_;
  Exchange ex_;
  std::unique_ptr<CouplingScheme> scheme_;
};

// Configures the nodes and returns their reports. The DEM node first: a window the scene leaves out is derived from its report, and the CFD node
// is configured for that window with the DEM node's report as its partner (form, gravity).
std::map<Role, NodeReport> configure_nodes(Session& session, ResolvedScene& s) {
  std::map<Role, NodeReport> reports;
  derive_window(s);  // from time.dem_dt_s, when it is set (it needs no report)
  for (Role r : {Role::dem, Role::cfd}) {
    if (r == Role::cfd && !s.has_cfd) continue;
    pb::Envelope env;
    auto* c = env.mutable_configure();
    c->set_protocol_version(std::min<std::uint32_t>(kProtocolMax, session.slot(r).hello.protocol_max()));
    c->set_settings_text(s.settings_text.at(r));
    c->set_source(s.source_of(r));
    if (auto it = s.node_overrides.find(r); it != s.node_overrides.end())
      for (const auto& ov : it->second) c->add_overrides(ov);
    c->set_scene_dir(s.dir_of(r));
    const auto& t = s.scene.time();
    c->set_window_s(t.window_s());
    c->set_dem_substeps(t.dem_substeps() == 0 ? 100 : t.dem_substeps());
    c->set_t_end_s(t.t_end_s());
    if (r == Role::cfd && reports.count(Role::dem)) wire::report_to_wire(reports.at(Role::dem), c->mutable_partner());
    Reply rep = session.call(r, env, pb::Envelope::kConfigured);
    reports[r] = wire::report_from_wire(rep.env.configured().report());
    if (r == Role::dem) {
      s.reports = reports;
      derive_window(s);
    }
  }
  return reports;
}

}  // namespace

int run(const RunOptions& o) {
  // 1. Everything that can be refused is refused before anything is written: the coordinator's
  //    part of the scene here, the nodes' settings by the nodes (Configure) below.
  ResolvedScene s = o.scene_text ? resolve_scene_text(*o.scene_text, o.scene_path, o.overrides, o.scene_dir)
                                 : resolve_scene(o.scene_path, o.overrides);
  for (const auto& [role, ep] : o.attach) {
    check_endpoint(ep, fmt::format("--attach {}={}", role_name(role), ep));
    if (role == Role::cfd && !s.has_cfd)
      throw ConfigError(fmt::format("--attach cfd={}", ep), "the scene has no cfd node",
                        "--attach names a role of the scene", "attach dem, or add a cfd section");
  }
  if (o.replay && o.replay->live == Role::cfd && !s.has_cfd)
    throw ConfigError("--role cfd", "the recorded scene has no cfd node",
                      "replay runs a role of the recording", "replay --role dem");
  if (o.replay && o.replay->swap_scene)
    swap_section(s, read_scene_text(*o.scene_text, o.scene_path, {}, o.scene_dir).scene, o.replay->live,
                 *o.replay->swap_scene);
  std::map<Role, std::string> programs;
  for (Role r : {Role::dem, Role::cfd}) {
    if (r == Role::cfd && !s.has_cfd) continue;
    if (o.attach.count(r)) continue;
    const auto& launch = r == Role::dem ? s.scene.dem().launch() : s.scene.cfd().launch();
    if (o.replay && o.replay->live != r)
      programs[r] = resolve_program("replay_node", "replay node");
    else
      programs[r] =
          resolve_program(launch.program(), s.where.where(std::string(role_name(r)) + ".launch.program"));
  }
  // The endpoints are bound and a journal's folder checked before --out is created, so that
  // their failures too leave nothing behind.
  RunDir rundir(run_dir_parent());
  const std::string endpoint = "ipc://" + rundir.path + "/coordinator.sock";
  // Launched nodes share large frames through a private folder in /dev/shm (docs/decisions.md).
  std::optional<RunDir> shm_dir;
  if (o.shared_memory && fs::is_directory("/dev/shm")) shm_dir.emplace("/dev/shm");
  auto hub = make_zmq_hub(shm_dir ? shm_dir->path : "");
  hub->listen(endpoint);
  std::set<std::string> bound;
  for (const auto& [role, ep] : o.attach)
    if (bound.insert(ep).second) hub->listen(ep);  // both roles may attach on one endpoint
  if (!o.validate_only && !o.journal_path.empty() && o.journal_path != "none") {
    const fs::path parent = fs::absolute(o.journal_path).parent_path();
    if (!fs::is_directory(parent) || ::access(parent.c_str(), W_OK) != 0)
      throw ConfigError("--journal " + o.journal_path, "its folder does not exist or is not writable",
                        "the journal's folder must exist", "create the folder or pick another path");
  }
  fs::path out = o.out_dir.empty() ? fs::path("out") / (s.scene.name().empty() ? "scene" : s.scene.name())
                                   : fs::path(o.out_dir);

  // 2. The nodes: launched (their logs in the private folder until the scene is checked), Hello,
  //    Configure. A node that refuses its settings ends the run here with its message (exit 2).
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  ::signal(SIGPIPE, SIG_IGN);
  // Exit statuses of the nodes are needed: a SIGCHLD ignored by the parent would discard them.
  ::signal(SIGCHLD, SIG_DFL);
  Session session(*hub, nullptr);
  session.interrupted = &g_interrupted;
  std::unique_ptr<RecordedSequence> comparator;
  if (o.replay) {
    if (o.replay->swap_scene)
      comparator = std::make_unique<SwapComparator>(*o.replay, *o.replay->swap_scene);
    else
      comparator = std::make_unique<ReplayComparator>(*o.replay);
    session.observer = [&](const NodeSlot& slot, const Reply& r) { comparator->check(slot, r); };
  }
  for (Role r : {Role::dem, Role::cfd}) {
    if (r == Role::cfd && !s.has_cfd) continue;
    const auto& launch = r == Role::dem ? s.scene.dem().launch() : s.scene.cfd().launch();
    if (auto it = o.attach.find(r); it != o.attach.end()) {
      session.add(r, nullptr, it->second, launch.reply_timeout_s(),
                  launch.startup_timeout_s() > 0 ? launch.startup_timeout_s() : 300);
      std::string args;
      for (const auto& a : launch.args()) args += " " + a;
      log::info("waiting for the {} node at {}; start it with:\n  {} --connect {} --role {}{}", role_name(r),
                it->second, launch.program(), it->second, role_name(r), args);
      continue;
    }
    std::vector<std::string> argv{programs[r], "--connect", endpoint, "--role", role_name(r)};
    if (o.replay && o.replay->live != r) {
      argv.push_back("--journal");
      argv.push_back(o.replay->journal_path);
    } else {
      for (const auto& a : launch.args()) argv.push_back(a);
    }
    std::vector<std::string> env;
    if (shm_dir) env.push_back("QS_SHM_DIR=" + shm_dir->path);
    auto proc = std::make_unique<Process>(argv, rundir.path + "/" + role_name(r) + ".log", env);
    // A replay node reads its whole journal before it says Hello: give it time.
    const double startup = o.replay && o.replay->live != r ? std::max(600.0, launch.startup_timeout_s())
                                                           : launch.startup_timeout_s();
    session.add(r, std::move(proc), "", launch.reply_timeout_s(), startup);
  }
  const bool implicit = s.scheme == cfg::SERIAL_IMPLICIT;
  std::unique_ptr<analysis::Analysis> analysis;
  try {
    // A swapped node need not promise determinism: it is not held to the recorded bits.
    const bool bit_for_bit = o.replay && !o.replay->swap_scene;
    session.handshake(implicit || o.check_determinism, o.check_determinism || bit_for_bit);
    complete_scene(s, configure_nodes(session, s));
    // A benchmark's analysis (its configuration errors come before anything is written).
    analysis = o.replay ? nullptr
                        : analysis::make_analysis({s.scene, s.where, s.windows, s.scene.time().window_s(),
                                                   s.has_cfd, s.reports});
  } catch (...) {
    session.kill_all("the scene was refused");
    throw;
  }
  session.end_configuration();
  // The journal's size, from the nodes' reports; a journal that would not fit is refused here.
  const std::string journal_file = o.journal_path.empty() ? (out / "journal.qsj").string() : o.journal_path;
  const JournalEstimate journal_size = estimate_journal(s, o.check_determinism);
  const std::string journal_line = describe_journal(journal_size, o.journal_options, journal_file);
  if (o.validate_only) {
    std::fputs(describe(s).c_str(), stdout);
    std::printf("%s\n", journal_line.c_str());
    if (!o.write_scene.empty()) {
      std::FILE* f = std::fopen(o.write_scene.c_str(), "wb");
      if (!f) {
        session.kill_all("validate ends here");
        throw ConfigError("--write-scene " + o.write_scene, "cannot create the file",
                          "the folder must exist and be writable", "pick another path");
      }
      std::fwrite(s.text.data(), 1, s.text.size(), f);
      std::fclose(f);
    }
    session.shutdown();
    return 0;
  }

  log::info("{}", journal_line);
  for (const auto& line : s.preflight_lines) log::info("pre-flight: {}", line);
  for (const auto& line : s.preflight_warnings) log::warn("pre-flight: {}", line);
  for (const auto& line : s.preflight_accepted) log::warn("pre-flight: accepted risk: {}", line);
  try {
    check_journal_fits(journal_size, o.journal_options, journal_file);
  } catch (...) {
    session.kill_all("the journal would not fit");
    throw;
  }

  // The output folder, now that the whole scene is checked.
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    session.kill_all("the output folder cannot be created");
    throw ConfigError("--out " + out.string(), "cannot create the output folder: " + ec.message(),
                      "the output folder must be creatable", "pick another --out");
  }
  out = fs::absolute(out);
  fs::create_directories(out / "logs");
  for (Role r : {Role::dem, Role::cfd}) fs::create_directories(out / role_name(r));
  for (Role r : {Role::dem, Role::cfd})
    if (session.has(r) && session.slot(r).process)
      session.slot(r).process->move_log((out / "logs" / (std::string(role_name(r)) + ".log")).string());
  const fs::path scene_file = out / "scene.textproto";
  write_atomically(scene_file, s.text);

  // 2. Journal.
  std::unique_ptr<journal::Writer> jw;
  const std::string& jpath = journal_file;
  if (jpath != "none") {
    journal::pb::Header h;
    h.set_quicksand_version(QS_VERSION);
    h.set_protocol_version(kProtocolMax);
    h.set_scene_path(s.path);
    h.set_scene_text(s.text);
    h.set_scene_hash(s.hash);
    for (const auto& ov : o.overrides) h.add_overrides(ov);
    h.set_check_determinism(o.check_determinism);
    const auto now = std::chrono::system_clock::now();
    h.set_created_utc(
        fmt::format("{:%Y-%m-%dT%H:%M:%SZ}", fmt::gmtime(std::chrono::system_clock::to_time_t(now))));
    journal::add_descriptors(&h);
    jw = std::make_unique<journal::Writer>(jpath, o.journal_options, std::move(h));
  }

  session.set_journal(jw.get());  // the records of the handshake and Configure go in first

  json summary;
  summary["scene"] = s.scene.name();
  summary["scene_path"] = s.path;
  Runner* runner_ptr = nullptr;
  auto finish_summary = [&](const std::string& status, int code, const std::string& error,
                            const std::vector<std::pair<Role, pb::Finished>>& finished) {
    summary["status"] = status;
    summary["exit_code"] = code;
    if (!error.empty()) summary["error"] = error;
    summary["models"] = {{"dem", s.model_of(Role::dem)},
                         {"cfd", s.has_cfd ? s.model_of(Role::cfd) : "none"},
                         {"coupling", s.scheme_name()},
                         {"waveform", s.linear_waveform ? "LINEAR" : "CONSTANT"},
                         {"acceleration", s.acceleration_name()}};
    const std::uint64_t wdone = runner_ptr ? runner_ptr->windows_done_ : 0;
    summary["windows"] = wdone;
    summary["windows_planned"] = s.windows;
    summary["dem_substeps"] = s.dem_substeps;
    // Every DEM advance, implicit iterations and determinism repeats included.
    summary["dem_substeps_total"] = session.timings.dem_advances * s.dem_substeps;
    const std::uint64_t itot = runner_ptr ? runner_ptr->iterations_total_ : 0;
    summary["iterations"] = {{"total", itot},
                             {"max", runner_ptr ? runner_ptr->iterations_max_ : 0},
                             {"mean", wdone ? static_cast<double>(itot) / wdone : 0.0}};
    if (runner_ptr && !runner_ptr->iterated_data().empty()) summary["iterations"]["data"] = runner_ptr->iterated_data();
    const auto& t = session.timings;
    const double total = session.elapsed();
    const double node_work = t.dem_compute + t.cfd_compute + t.node_serialize;
    summary["timings_s"] = {{"dem_compute", t.dem_compute},
                            {"cfd_compute", t.cfd_compute},
                            {"serialize", t.serialize_send + t.serialize_recv + t.node_serialize},
                            {"transport_wait", std::max(0.0, t.wait - node_work - t.serialize_recv)},
                            {"coordinator", std::max(0.0, total - t.wait - t.serialize_send)},
                            {"total", total}};
    json metrics = json::object();
    std::map<std::string, double> reduced;
    for (const auto& [role, fin] : finished) {
      for (const auto& m : fin.metrics()) {
        metrics[fmt::format("{}.{}", role_name(role), m.name())] = m.value();
        if (m.reduce() == pb::Metric::MAX)
          reduced[m.name()] = reduced.count(m.name()) ? std::max(reduced[m.name()], m.value()) : m.value();
        else if (m.reduce() == pb::Metric::SUM)
          reduced[m.name()] += m.value();
      }
    }
    for (const auto& [k, v] : reduced) metrics[k] = v;
    summary["metrics"] = metrics;
    json nodes = json::object();
    for (Role r : {Role::dem, Role::cfd}) {
      if (!session.has(r)) continue;
      const auto& sl = session.slot(r);
      nodes[role_name(r)] = {{"program", sl.hello.name()},
                             {"version", sl.hello.version()},
                             {"pid", sl.hello.pid()},
                             {"attached", !sl.attach_endpoint.empty()},
                             {"log", sl.process ? sl.process->log_path() : ""}};
    }
    summary["nodes"] = nodes;
    summary["journal"] = jw ? jw->path() : "";
    json parameters = {{"window_s", s.scene.time().window_s()}, {"t_end_s", s.scene.time().t_end_s()}};
    if (analysis && status == "ok") {
      analysis->finish(out, metrics, parameters);
      summary["metrics"] = metrics;
    }
    summary["parameters"] = parameters;
    if (comparator) {
      if (runner_ptr) comparator->windows_converged_otherwise = runner_ptr->windows_converged_otherwise();
      comparator->summarise(out, summary);
    }
    write_atomically(out / "summary.json", summary.dump(2) + "\n");
  };

  Runner runner(o, s, session, out, analysis.get());
  runner_ptr = &runner;
  try {
    runner.init();
    runner.loop();
    if (o.replay && o.replay->windows) {
      // The recording ends here: stop the nodes without Shutdown (none was recorded).
      session.kill_all("replay: the journal ends here");
      finish_summary("ok", 0, "", {});
      if (jw) jw->finish("ok", runner.windows_done_);
      comparator->print_result(runner.windows_done_);
      return 0;
    }
    auto finished = session.shutdown();
    if (o.replay && (comparator->compared() != comparator->expected() || comparator->expected() == 0))
      throw RunError("replay",
                     fmt::format("the live node sent {} replies, the journal has {}", comparator->compared(),
                                 comparator->expected()),
                     "a reproduced run has the same replies", "compare the two runs' summaries");
    finish_summary("ok", 0, "", finished);
    if (jw) jw->finish("ok", runner.windows_done_);
    if (comparator) comparator->print_result(std::nullopt);
    log::info("done: {} windows, summary in {}", runner.windows_done_, (out / "summary.json").string());
    return 0;
  } catch (const std::exception& ex) {
    // Every way out of a started run ends the same: nodes stopped, summary.json and the journal's
    // trailer written with the status, one message printed.
    const auto* e = dynamic_cast<const Error*>(&ex);
    int code = e ? static_cast<int>(e->code()) : static_cast<int>(ExitCode::run_failed);
    const std::string text = e ? format_error(*e) : std::string("internal error: ") + ex.what();
    session.kill_all(e ? e->what_part() : ex.what());
    std::string status = runner.status() != "ok"             ? runner.status()
                         : e && e->code() == ExitCode::peer ? "node_failed"
                         : o.replay                         ? "replay_diverged"
                                                            : "failed";
    if (g_interrupted) {
      status = "interrupted";
      code = static_cast<int>(ExitCode::run_failed);
    }
    log::error("{}", text);
    try {
      finish_summary(status, code, text, {});
    } catch (const std::exception& e2) {
      log::error("cannot write summary.json: {}", e2.what());
    }
    if (jw) {
      jw->flush_tail();
      jw->finish(status, runner.windows_done_);
    }
    return code;
  }
}

}  // namespace qs::coord
