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

#include "acceleration.hpp"
#include "analysis/analysis.hpp"
#include "iterated_data.hpp"
#include "journal_budget.hpp"
#include "process.hpp"
#include "quicksand/error.hpp"
#include "quicksand/log.hpp"
#include "scene.hpp"
#include "session.hpp"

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
// implemented; ARCHITECTURE §1 requires it for any other address).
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

// Compares the live node's replies with the journal's, in order (replay).
class ReplayComparator {
 public:
  ReplayComparator(const ReplaySetup& setup)
      : live_(setup.live),
        expected_(
            journal::replies_of(setup.recorded, static_cast<std::uint32_t>(wire::to_wire(setup.live)))) {}
  void check(const NodeSlot& slot, const Reply& live) {
    if (slot.role != live_) return;
    if (next_ >= expected_.size())
      fail(live.env, "<sequence>",
           fmt::format("the live node sent {} after the recorded run ended", wire::body_name(live.env)));
    const journal::pb::Record& rec = *expected_[next_++];
    const Frames frames = journal::frames_of(rec);
    const pb::Envelope env = wire::decode_envelope(frames, "journal");
    if (env.body_case() != live.env.body_case() || env.window() != live.env.window() ||
        env.iteration() != live.env.iteration())
      fail(live.env, "<sequence>",
           fmt::format("the live node sent {} (window {}, iteration {}), the journal has {} "
                       "(window {}, iteration {})",
                       wire::body_name(live.env), live.env.window(), live.env.iteration(),
                       wire::body_name(env), env.window(), env.iteration()));
    const FieldSet recorded = wire::reply_fields(env, frames, "journal");
    if (auto d = first_difference(live.fields, recorded)) {
      if (!d->field.empty() && d->field[0] == '<') fail(live.env, d->field, d->detail);
      fail(live.env, "field '" + d->field + "'",
           fmt::format("index {}: {:.17g} (live) against {:.17g} (recorded), difference {:.3g}", d->index,
                       d->a, d->b, d->a - d->b));
    }
    if (env.has_finished()) {
      const auto& a = live.env.finished().metrics();
      const auto& b = env.finished().metrics();
      if (a.size() != b.size())
        fail(live.env, "<metrics>",
             fmt::format("{} metrics (live) against {} (recorded)", a.size(), b.size()));
      for (int i = 0; i < std::min(a.size(), b.size()); ++i) {
        const double va = a[i].value(), vb = b[i].value();
        // Bit for bit on purpose: replay promises the same bits, and -0.0 is not 0.0 here.
        // A measurement of the machine (wall time, memory) is not a result: only its name counts.
        const bool machine = a[i].machine() || b[i].machine();
        if (a[i].name() != b[i].name() ||
            (!machine && std::memcmp(&va, &vb, 8) != 0))  // NOLINT(bugprone-suspicious-memory-comparison)
          fail(live.env, "metric " + a[i].name(),
               fmt::format("{} = {:.17g} (live) against {:.17g} (recorded)", a[i].name(), a[i].value(),
                           b[i].value()));
      }
    }
    ++compared_;
  }
  std::size_t compared() const { return compared_; }
  std::size_t expected() const { return expected_.size(); }

 private:
  [[noreturn]] void fail(const pb::Envelope& env, const std::string& field, const std::string& what) {
    throw RunError(fmt::format("replay, {} node, window {}, iteration {}", role_name(live_), env.window(),
                               env.iteration()),
                   fmt::format("first divergence in {} of {}, {}", wire::body_name(env), field, what),
                   "replay expects the live node to reproduce its recorded replies bit for bit",
                   "if a parameter was changed on purpose this is the expected answer; otherwise "
                   "look for uninitialised memory, unordered reductions or time-dependent code");
  }
  Role live_;
  std::vector<const journal::pb::Record*> expected_;
  std::size_t next_ = 0, compared_ = 0;
};

class Runner {
 public:
  Runner(const RunOptions& o, const ResolvedScene& s, Session& session, fs::path out, analysis::Analysis* analysis)
      : o_(o), s_(s), session_(session), out_(std::move(out)), analysis_(analysis) {}

  void init() {
    for (Role r : roles()) {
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
      (r == Role::dem ? last_dem_ : last_cfd_) = std::move(rep.fields);
    }
    record_analysis();
  }

  void loop() {
    const double dt = s_.scene.time().window_s();
    const auto start = Clock::now();
    auto last_print = start;
    const bool tty = o_.progress && ::isatty(2);
    std::unique_ptr<Acceleration> accel = make_acceleration();
    const std::uint64_t every = s_.scene.output().every_windows();
    const bool partial = o_.replay && o_.replay->windows;
    const std::uint64_t windows = partial ? std::min(s_.windows, *o_.replay->windows) : s_.windows;
    for (std::uint64_t w = 0; w < windows; ++w) {
      // t = w * dt, not a running sum: the same window always has the same times.
      const double t0 = static_cast<double>(w) * dt, t1 = static_cast<double>(w + 1) * dt;
      std::uint32_t its = 1;
      if (!s_.has_cfd) {
        last_dem_ = advance(Role::dem, w, 0, t0, t1, nullptr, nullptr);
      } else if (s_.scheme == cfg::SERIAL_EXPLICIT) {
        FieldSet cfd = advance(Role::cfd, w, 0, t0, t1, &last_dem_, nullptr);
        last_dem_ = advance(Role::dem, w, 0, t0, t1, &cfd, nullptr);
        last_cfd_ = std::move(cfd);
      } else if (s_.scheme == cfg::PARALLEL_EXPLICIT) {
        parallel_window(w, t0, t1);
      } else {
        its = implicit_window(*accel, w, t0, t1);
      }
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
  std::string status_ = "ok";

 private:
  // The accepted outputs of the start and of each window, for the scene's analysis.
  void record_analysis() {
    if (!analysis_) return;
    analysis_->record(last_dem_);
    if (s_.has_cfd) analysis_->record_fluid(last_cfd_);
  }

  std::vector<Role> roles() const {
    std::vector<Role> r{Role::dem};
    if (s_.has_cfd) r.insert(r.begin(), Role::cfd);
    return r;
  }

  std::unique_ptr<Acceleration> make_acceleration() const {
    const auto& im = s_.scene.coupling().implicit();
    switch (im.acceleration_case()) {
      case cfg::Implicit::kAitken:
        return std::make_unique<Aitken>(im.aitken().initial_omega() == 0 ? 0.5 : im.aitken().initial_omega(),
                                        im.aitken().max_omega());
      case cfg::Implicit::kAnderson:
        return std::make_unique<Anderson>(
            im.anderson().depth() == 0 ? 10 : static_cast<int>(im.anderson().depth()),
            im.anderson().initial_omega() == 0 ? 0.5 : im.anderson().initial_omega(),
            static_cast<int>(im.anderson().reuse_windows()));
      case cfg::Implicit::kConstant:
        return std::make_unique<ConstantRelaxation>(im.constant().omega() == 0 ? 1.0 : im.constant().omega());
      default:
        return std::make_unique<ConstantRelaxation>(1.0);
    }
  }

  pb::Envelope advance_envelope(Role role, std::uint64_t w, std::uint32_t it, double t0, double t1,
                                const FieldSet* input, const FieldSet* input_start, Frames& extra) {
    pb::Envelope env;
    env.set_window(w);
    env.set_iteration(it);
    env.set_t_start_s(t0);
    env.set_t_end_s(t1);
    auto* a = env.mutable_advance();
    if (role == Role::dem) a->set_substeps(s_.dem_substeps);
    extra.clear();
    // Only the fields the scene sends to this node (coupling.dem_sends / cfd_sends): the buffers
    // are shared, not copied.
    const auto sent_by = s_.sends.find(role == Role::dem ? Role::cfd : Role::dem);
    const std::vector<std::string>* only = sent_by != s_.sends.end() && sent_by->second ? &*sent_by->second : nullptr;
    auto put = [&](const FieldSet& f, pb::FieldSet* out) {
      if (!only) return wire::encode_fields(f, out, extra);
      FieldSet sent;
      sent.kind = f.kind;
      sent.t_s = f.t_s;
      sent.grid = f.grid;
      for (const auto& field : f.fields)
        if (std::find(only->begin(), only->end(), field.name) != only->end()) sent.fields.push_back(field);
      wire::encode_fields(sent, out, extra);
    };
    if (input) put(*input, a->mutable_input());
    if (input_start) put(*input_start, a->mutable_input_start());
    return env;
  }

  void simple(Role role, std::uint64_t w, std::uint32_t it, pb::Envelope env) {
    env.set_window(w);
    env.set_iteration(it);
    session_.call(role, std::move(env), pb::Envelope::kReady);
  }
  void save(Role role, std::uint64_t w, std::uint32_t it, std::uint32_t slot) {
    pb::Envelope e;
    e.mutable_save_state()->set_slot(slot);
    simple(role, w, it, e);
  }
  void restore(Role role, std::uint64_t w, std::uint32_t it, std::uint32_t slot) {
    pb::Envelope e;
    e.mutable_restore_state()->set_slot(slot);
    simple(role, w, it, e);
  }

  FieldSet advance(Role role, std::uint64_t w, std::uint32_t it, double t0, double t1, const FieldSet* input,
                   const FieldSet* input_start) {
    Frames extra;
    pb::Envelope env = advance_envelope(role, w, it, t0, t1, input, input_start, extra);
    if (!o_.check_determinism) return session_.call(role, env, pb::Envelope::kAdvanced, extra).fields;
    // Determinism check: advance, go back, advance again, compare bit for bit.
    save(role, w, it, kDeterminismSlot);
    Reply a = session_.call(role, env, pb::Envelope::kAdvanced, extra);
    restore(role, w, it, kDeterminismSlot);
    Reply b = session_.call(role, env, pb::Envelope::kAdvanced, extra);
    if (auto d = first_difference(a.fields, b.fields)) {
      status_ = "not_deterministic";
      throw RunError(fmt::format("{} node, window {}, iteration {}", role_name(role), w, it),
                     fmt::format("the window repeated from saved state gave other bits: {}", d->detail),
                     "a node gives the same output for the same state and inputs (replay and "
                     "implicit coupling rely on it)",
                     "look for state that save_state misses, uninitialised memory, or "
                     "order-dependent reductions");
    }
    return std::move(b.fields);
  }

  void parallel_window(std::uint64_t w, double t0, double t1) {
    if (o_.check_determinism) {
      FieldSet cfd = advance(Role::cfd, w, 0, t0, t1, &last_dem_, nullptr);
      last_dem_ = advance(Role::dem, w, 0, t0, t1, &last_cfd_, nullptr);
      last_cfd_ = std::move(cfd);
      return;
    }
    Frames ec, ed;
    pb::Envelope c = advance_envelope(Role::cfd, w, 0, t0, t1, &last_dem_, nullptr, ec);
    pb::Envelope d = advance_envelope(Role::dem, w, 0, t0, t1, &last_cfd_, nullptr, ed);
    session_.send(Role::cfd, c, ec);
    session_.send(Role::dem, d, ed);
    Reply rc = session_.wait(Role::cfd, pb::Envelope::kAdvanced);
    Reply rd = session_.wait(Role::dem, pb::Envelope::kAdvanced);
    last_cfd_ = std::move(rc.fields);
    last_dem_ = std::move(rd.fields);
  }

  // The data the scheme iterates on, with their measures: the scene's coupling.implicit.data, or
  // the default from the DEM node's report (iterated_data.hpp).
  std::vector<DatumMeasure> measures(const FieldSet& dem) const {
    const auto& im = s_.scene.coupling().implicit();
    std::vector<DatumMeasure> out;
    if (im.data_size() > 0) {
      for (const auto& d : im.data())
        out.push_back({d.name(), d.abs_tolerance() != 0 ? d.abs_tolerance() : im.abs_tolerance(),
                       d.rel_tolerance() != 0 ? d.rel_tolerance() : im.rel_tolerance()});
      return out;
    }
    const auto it = s_.reports.find(Role::dem);
    for (const auto& name : default_iterated_data(it == s_.reports.end() ? std::vector<std::string>{}
                                                                           : it->second.capabilities.writes,
                                                  dem))
      out.push_back({name, im.abs_tolerance(), im.rel_tolerance()});
    return out;
  }

  // (Re)builds the layout of the iterated data for a DEM output, and forgets the acceleration's
  // history when the particles changed (ids in id order: a reorder in memory is no change).
  void layout_for(const FieldSet& dem, Acceleration& accel, std::uint64_t w) {
    if (iter_ && iter_->same_layout(dem)) return;
    iter_.emplace(dem, measures(dem), fmt::format("coupling, window {}", w));
    accel.reset();
    if (iterated_names_.empty()) iterated_names_ = iter_->names();
  }

  std::uint32_t implicit_window(Acceleration& accel, std::uint64_t w, double t0, double t1) {
    const auto& im = s_.scene.coupling().implicit();
    for (Role r : roles()) save(r, w, 0, kIterationSlot);
    layout_for(last_dem_, accel, w);
    accel.begin_window();
    FieldSet x = last_dem_;  // the first guess: the DEM output at t_start
    Eigen::VectorXd xv = iter_->gather(x);
    double r0 = 0;
    bool first_residual = true;
    const FieldSet* dem_start = s_.linear_waveform ? &last_dem_ : nullptr;
    const FieldSet* cfd_start = s_.linear_waveform ? &last_cfd_ : nullptr;
    for (std::uint32_t k = 0;; ++k) {
      if (k > 0)
        for (Role r : roles()) restore(r, w, k, kIterationSlot);
      FieldSet cfd = advance(Role::cfd, w, k, t0, t1, &x, dem_start);
      FieldSet dem = advance(Role::dem, w, k, t0, t1, &cfd, cfd_start);
      if (!iter_->same_layout(dem)) {
        if (k == 0) {
          // Particles were inserted or removed in this window: the previous window's output is no
          // guess. Take this output as the first one and iterate on.
          layout_for(dem, accel, w);
          accel.begin_window();
          x = dem;
          xv = iter_->gather(x);
          first_residual = true;
          continue;
        }
        status_ = "node_failed";
        throw PeerError(fmt::format("dem node, window {}, iteration {}", w, k),
                        fmt::format("its particles or the sizes of {} changed within the window", iter_->names()),
                        "after the window's first iteration the exchanged data keep their layout",
                        "make the node's output depend only on its state at the window's start and "
                        "its input");
      }
      const Eigen::VectorXd gx = iter_->gather(dem);
      const std::vector<DatumResidual> res = iter_->residuals(xv, gx);
      double rn = 0;  // the measured data's residual, for the divergence test
      for (const auto& d : res) rn = std::hypot(rn, d.norm);
      if (first_residual) r0 = rn;
      first_residual = false;
      const bool converged = std::all_of(res.begin(), res.end(), [](const DatumResidual& d) { return d.converged; });
      if (converged && k + 1 >= s_.min_iterations) {
        last_dem_ = std::move(dem);
        last_cfd_ = std::move(cfd);
        accel.end_window();
        return k + 1;
      }
      if (!std::isfinite(rn) || rn > s_.divergence_factor * std::max(r0, 1e-300)) {
        status_ = "diverged";
        throw RunError(fmt::format("coupling, window {}, iteration {}", w, k),
                       fmt::format("the implicit iteration diverges: residual {:.3g} is {:.3g} times the "
                                   "window's first ({:.3g})",
                                   rn, rn / std::max(r0, 1e-300), r0),
                       fmt::format("a residual above divergence_factor ({:g}) times the first is divergence",
                                   s_.divergence_factor),
                       "use aitken or anderson acceleration, a smaller constant omega, or a shorter window");
      }
      if (k + 1 >= s_.max_iterations) {
        std::string each;
        for (const auto& d : res)
          each += fmt::format("{}{} {:.3g} (of {:.3g}){}", each.empty() ? "" : ", ", d.name, d.norm, d.value_norm,
                              d.converged ? "" : " not converged");
        if (im.continue_unconverged()) {
          log::warn("window {}: not converged after {} iterations ({}); going on", w, k + 1, each);
          last_dem_ = std::move(dem);
          last_cfd_ = std::move(cfd);
          accel.end_window();
          return k + 1;
        }
        status_ = "not_converged";
        throw RunError(fmt::format("coupling, window {}", w),
                       fmt::format("not converged after {} iterations: residuals {}", k + 1, each),
                       "each window converges within coupling.implicit.max_iterations",
                       "raise max_iterations, loosen the tolerances, use anderson, or set "
                       "continue_unconverged: true");
      }
      xv = accel.next(xv, gx);
      x = iter_->scatter(dem, xv);  // the latest DEM output with the accelerated data
    }
  }

  void write_output(std::uint64_t w) {
    for (Role r : roles()) {
      pb::Envelope e;
      e.mutable_write_output()->set_directory((out_ / role_name(r)).string());
      simple(r, w, 0, e);
    }
  }

  static constexpr std::uint32_t kIterationSlot = 0, kDeterminismSlot = 1;
  const RunOptions& o_;
  const ResolvedScene& s_;
  Session& session_;
  fs::path out_;
  analysis::Analysis* analysis_;
  FieldSet last_dem_, last_cfd_;
  std::optional<IteratedData> iter_;  // implicit: the layout of the iterated data

 public:
  std::string iterated_names_;  // implicit: the data iterated on (for the summary)
};

// Whether process pid exists and is not a zombie (a killed coordinator stays one until its
// parent reaps it, which may be never if that is an init that does not), or is not ours to signal.
bool process_running(long pid) {
  if (::kill(static_cast<pid_t>(pid), 0) != 0) return errno != ESRCH;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return true;  // no /proc: take it as alive
  const std::size_t close = line.rfind(')');   // the state follows the command name in parentheses
  return close == std::string::npos || close + 2 >= line.size() || line[close + 2] != 'Z';
}

// A run's private folders are named quicksand-<coordinator pid>-XXXXXX. A coordinator that is
// killed (SIGKILL, the OOM killer, a batch system's time limit) cannot remove its own; each new
// run removes, in the folder where it makes its own, those of this user whose coordinator is gone
// (decisions.md §47). A folder whose pid is alive, or not ours to signal, is left alone.
void remove_stale_run_dirs(const fs::path& parent) {
  std::error_code ec;
  fs::directory_iterator it(parent, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    constexpr std::string_view prefix = "quicksand-";
    if (name.rfind(prefix, 0) != 0) continue;
    const std::size_t dash = name.find('-', prefix.size());
    if (dash == std::string::npos || dash == prefix.size() || dash > prefix.size() + 9 ||
        name.size() != dash + 7)
      continue;
    long pid = 0;
    bool digits = true;
    for (std::size_t k = prefix.size(); k < dash; ++k) {
      digits &= name[k] >= '0' && name[k] <= '9';
      pid = pid * 10 + (name[k] - '0');
    }
    struct stat st {};
    if (!digits || pid <= 0 || pid == ::getpid() || ::lstat(it->path().c_str(), &st) != 0 ||
        !S_ISDIR(st.st_mode) || st.st_uid != ::getuid())
      continue;
    if (process_running(pid)) continue;
    std::error_code rm;
    fs::remove_all(it->path(), rm);
  }
}

// Where the private run folder goes: $TMPDIR if it is set, absolute and short enough for the
// socket's path (a Unix socket's path has at most 107 bytes), else /tmp.
std::string run_dir_parent() {
  const char* t = std::getenv("TMPDIR");
  if (t && t[0] == '/' && std::strlen(t) <= 60 && fs::is_directory(t)) return t;
  return "/tmp";
}

struct RunDir {
  std::string path;
  explicit RunDir(const std::string& parent) {
    remove_stale_run_dirs(parent);
    std::string tmpl = fmt::format("{}/quicksand-{}-XXXXXX", parent, ::getpid());
    // mkdtemp makes it mode 0700
    if (!::mkdtemp(tmpl.data()))
      throw RunError(tmpl, "cannot create the private run folder", "the folder above must be writable",
                     "free space there");
    path = tmpl;
  }
  RunDir(const RunDir&) = delete;
  RunDir& operator=(const RunDir&) = delete;
  ~RunDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// Configures the nodes: the DEM node first, then the CFD node with the DEM node's report (its
// equation form and gravity follow the DEM node's). Returns the reports.
// The DEM node first: a window the scene leaves out is derived from its report, and the CFD node
// is configured for that window with the DEM node's report as its partner (form, gravity).
std::map<Role, NodeReport> configure_nodes(Session& session, ResolvedScene& s) {
  std::map<Role, NodeReport> reports;
  for (Role r : {Role::dem, Role::cfd}) {
    if (r == Role::cfd && !s.has_cfd) continue;
    pb::Envelope env;
    auto* c = env.mutable_configure();
    c->set_protocol_version(std::min<std::uint32_t>(kProtocolMax, session.slot(r).hello.protocol_max()));
    c->set_settings_text(s.settings_text.at(r));
    c->set_source(s.path);
    if (auto it = s.node_overrides.find(r); it != s.node_overrides.end())
      for (const auto& ov : it->second) c->add_overrides(ov);
    c->set_scene_dir(s.dir);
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
  std::optional<ReplayComparator> comparator;
  if (o.replay) {
    comparator.emplace(*o.replay);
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
    session.handshake(implicit || o.check_determinism, o.check_determinism || o.replay.has_value());
    complete_scene(s, configure_nodes(session, s));
    // A benchmark's analysis (its configuration errors come before anything is written).
    analysis = o.replay ? nullptr
                        : analysis::make_analysis({s.scene, s.where, s.windows, s.scene.time().window_s(),
                                                   s.has_cfd, s.reports});
  } catch (...) {
    session.kill_all("the scene was refused");
    throw;
  }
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
    if (runner_ptr && !runner_ptr->iterated_names_.empty()) summary["iterations"]["data"] = runner_ptr->iterated_names_;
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
      std::printf(
          "reproduced: %zu replies of the %s node match the journal bit for bit, up to window %llu "
          "(the journal ends in window %llu)\n",
          comparator->compared(), role_name(o.replay->live),
          static_cast<unsigned long long>(runner.windows_done_ == 0 ? 0 : runner.windows_done_ - 1),
          static_cast<unsigned long long>(runner.windows_done_));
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
    if (o.replay) {
      std::printf("reproduced: %zu replies of the %s node match the journal bit for bit\n",
                  comparator->compared(), role_name(o.replay->live));
    }
    log::info("done: {} windows, summary in {}", runner.windows_done_, (out / "summary.json").string());
    return 0;
  } catch (const std::exception& ex) {
    // Every way out of a started run ends the same: nodes stopped, summary.json and the journal's
    // trailer written with the status, one message printed.
    const auto* e = dynamic_cast<const Error*>(&ex);
    int code = e ? static_cast<int>(e->code()) : static_cast<int>(ExitCode::run_failed);
    const std::string text = e ? format_error(*e) : std::string("internal error: ") + ex.what();
    session.kill_all(e ? e->what_part() : ex.what());
    std::string status = runner.status_ != "ok"             ? runner.status_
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
