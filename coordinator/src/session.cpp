#include "session.hpp"

#include <unistd.h>

#include <algorithm>

#include <fmt/format.h>

#include "quicksand/error.hpp"
#include "quicksand/log.hpp"
#include "quicksand/node.hpp"

namespace qs::coord {

using Clock = std::chrono::steady_clock;

namespace {
double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
}  // namespace

Session::Session(Hub& hub, journal::Writer* journal) : hub_(hub), journal_(journal), t0_(Clock::now()) {}

double Session::elapsed() const {
  return since(t0_);
}

NodeSlot& Session::add(Role role, std::unique_ptr<Process> process, std::string attach_endpoint,
                       double reply_timeout_s, double startup_timeout_s) {
  auto s = std::make_unique<NodeSlot>();
  s->role = role;
  s->label = role_name(role);
  s->process = std::move(process);
  s->attach_endpoint = std::move(attach_endpoint);
  s->reply_timeout_s = reply_timeout_s;
  s->startup_timeout_s = startup_timeout_s > 0 ? startup_timeout_s : 30;
  slots_[index(role)] = std::move(s);
  return *slots_[index(role)];
}

NodeSlot& Session::slot(Role role) {
  QS_ASSERT(slots_[index(role)]);
  return *slots_[index(role)];
}

void Session::journal_record(journal::pb::Direction dir, Role role, const Frames& frames,
                             const pb::Envelope& env) {
  if (!journal_) {
    // Before the journal exists (the scene is still being checked), keep the records for it.
    if (buffering_) held_.push_back({dir, role, env.window(), env.iteration(), frames, elapsed()});
    return;
  }
  journal_->record(dir, wire::to_wire(role), env.window(), env.iteration(), frames, elapsed());
}

void Session::set_journal(journal::Writer* journal) {
  journal_ = journal;
  buffering_ = false;
  if (journal_)
    for (const auto& h : held_)
      journal_->record(h.dir, wire::to_wire(h.role), h.window, h.iteration, h.frames, h.wall_s);
  held_.clear();
}

[[noreturn]] void Session::fail(NodeSlot& s, const std::string& what, const std::string& rule,
                                const std::string& fix) {
  // "dem node (oscillator_node, pid 123), window 3, iteration 0", leaving out what is unknown.
  std::vector<std::string> known;
  if (!s.hello.name().empty()) known.push_back(s.hello.name());
  if (s.process) known.push_back(fmt::format("pid {}", s.process->pid()));
  std::string who = fmt::format("{} node", s.label);
  if (!known.empty()) who += fmt::format(" ({})", fmt::join(known, ", "));
  who += fmt::format(", window {}, iteration {}", s.window, s.iteration);
  std::string tail;
  if (s.process) {
    // Give a dying process a moment so that its last words reach the log.
    for (int i = 0; i < 20 && !s.process->exited(); ++i) usleep(10000);
    tail =
        fmt::format("\n  last lines of its output ({}):\n{}", s.process->log_path(), s.process->log_tail(15));
  }
  kill_all(fmt::format("{} node: {}", s.label, what));
  throw PeerError(who, what + tail, rule, fix);
}

void Session::kill_all(const std::string& reason) {
  for (auto& s : slots_) {
    if (!s || !s->connected || s->aborted) continue;
    s->aborted = true;
    if (s->process && s->process->exited()) continue;
    pb::Envelope env;
    env.set_seq(++s->seq);
    env.set_window(s->window);
    env.set_iteration(s->iteration);
    env.mutable_shutdown()->set_abort(true);
    env.mutable_shutdown()->set_reason(reason);
    Frames frames{wire::encode_envelope(env)};
    journal_record(journal::pb::TO_NODE, s->role, frames, env);
    try {
      hub_.send(s->peer, std::move(frames));
    } catch (const Error&) {
      // the node is gone already
    }
  }
  for (auto& s : slots_)
    if (s && s->process) s->process->stop(0.3);
}

void Session::check_alive(NodeSlot& s, const char* waiting_for) {
  if (!s.process) return;
  if (auto how = s.process->exited()) {
    // Its last message may still be in flight: an Error says more than the exit status.
    while (pump(20)) {
    }
    // A node that replied and then exited (after Finished) is fine: the reply is handled first.
    if (!s.mailbox.empty() && !s.mailbox.front().env.has_error()) return;
    // Before Hello its last words are among the messages of unknown peers.
    if (!s.connected)
      for (const auto& in : unknown_) {
        pb::Envelope env;
        if (!in.frames.empty() && in.frames[0].size() < (64u << 20) &&
            env.ParseFromArray(in.frames[0].data(), static_cast<int>(in.frames[0].size())) &&
            env.has_error() && wire::from_wire(env.error().role()) == s.role)
          fail(s, fmt::format("the node refused to start and {}:\n{}", *how, env.error().message()),
               "a node that cannot run the scene says why before Hello", "see the node's message");
      }
    for (const auto& r : s.mailbox) {
      if (configuring_ && r.env.has_error() && r.env.error().code() == pb::Error::CONFIG) {
        // It refused its settings and exited before the coordinator read why: still a user error.
        const std::string text = r.env.error().message();
        kill_all(fmt::format("{} node: configuration refused", s.label));
        throw ConfigError("", text);
      }
      if (r.env.has_error())
        fail(s, fmt::format("the node reported an error and {}:\n{}", *how, r.env.error().message()),
             "a node reports a failure with Error; the run cannot go on without it",
             "see the node's message and output");
    }
    fail(s, fmt::format("the node {} while the coordinator waited for its {}", *how, waiting_for),
         "a node stays up and answers every command until Shutdown",
         "read the node's output below; run it under a debugger with --attach");
  }
}

bool Session::pump(int timeout_ms) {
  auto in = hub_.receive(std::chrono::milliseconds(timeout_ms));
  if (!in) return false;
  NodeSlot* from = nullptr;
  for (auto& s : slots_)
    if (s && s->connected && s->peer == in->peer) from = s.get();
  if (!from) {
    unknown_.push_back(std::move(*in));
    return true;
  }
  const auto t = Clock::now();
  Reply r;
  try {
    r.env = wire::decode_envelope(in->frames, from->label + " node");
  } catch (const PeerError&) {
    // The message that broke the protocol is the one worth keeping: journal it as it came.
    pb::Envelope at;
    at.set_window(from->window);
    at.set_iteration(from->iteration);
    journal_record(journal::pb::FROM_NODE, from->role, in->frames, at);
    throw;
  }
  journal_record(journal::pb::FROM_NODE, from->role, in->frames, r.env);
  r.fields = wire::reply_fields(r.env, in->frames, from->label + " node");
  r.frames = std::move(in->frames);
  timings.serialize_recv += since(t);
  from->mailbox.push_back(std::move(r));
  return true;
}

void Session::handshake(bool need_checkpoint, bool need_determinism) {
  const auto start = Clock::now();
  for (;;) {
    bool all = true;
    for (auto& s : slots_)
      if (s && !s->connected) all = false;
    if (all) break;
    while (!unknown_.empty()) {
      Incoming in = std::move(unknown_.front());
      unknown_.pop_front();
      pb::Envelope env = wire::decode_envelope(in.frames, "a node");
      if (env.has_error()) {
        if (env.error().role() != pb::DEM && env.error().role() != pb::CFD)
          throw PeerError("a node (role unknown)", "sent an Error before Hello: " + env.error().message(),
                          "a node that fails before Hello says its role in Error.role", "see the message");
        const Role r = wire::from_wire(env.error().role());
        if (!slots_[index(r)])
          throw PeerError("a node", "sent an Error before Hello: " + env.error().message());
        NodeSlot& s = slot(r);
        fail(s, "the node refused to start:\n" + env.error().message(),
             "a node that cannot run the scene says why before Hello", "see the node's message");
      }
      if (!env.has_hello())
        throw PeerError("a node", fmt::format("sent {} before Hello", wire::body_name(env)),
                        "a node's first message is Hello (docs/protocol.md)", "fix the node");
      const auto& h = env.hello();
      if (h.role() != pb::DEM && h.role() != pb::CFD)
        throw PeerError(fmt::format("node {} (pid {})", h.name(), h.pid()), "its Hello names no role",
                        "Hello.role is DEM or CFD", "fix the node");
      const Role r = wire::from_wire(h.role());
      if (!slots_[index(r)])
        throw PeerError(fmt::format("{} node ({}, pid {})", role_name(r), h.name(), h.pid()),
                        fmt::format("connected, but the scene has no {} node", role_name(r)),
                        "only the roles of the scene may connect", "stop the extra node");
      NodeSlot& s = slot(r);
      if (s.connected)
        throw PeerError(fmt::format("{} node ({}, pid {})", s.label, h.name(), h.pid()),
                        "a second node claims this role", "one node per role", "stop the extra node");
      s.peer = in.peer;
      s.connected = true;
      s.hello = h;
      journal_record(journal::pb::FROM_NODE, r, in.frames, env);
      const std::string who = fmt::format("{} node ({} {}, pid {})", s.label, h.name(), h.version(), h.pid());
      if (h.protocol_max() < kProtocolMin || h.protocol_min() > kProtocolMax) {
        kill_all();
        throw PeerError(who,
                        fmt::format("speaks protocol versions {}..{}; this coordinator speaks {}..{}",
                                    h.protocol_min(), h.protocol_max(), kProtocolMin, kProtocolMax),
                        "the two ranges must overlap (docs/protocol.md, versioning)",
                        "use a node and a coordinator from the same quicksand release");
      }
      if (need_checkpoint && !h.capabilities().checkpoint()) {
        kill_all();
        throw PeerError(who, "cannot save and restore its state (capability checkpoint is off)",
                        "SERIAL_IMPLICIT and --check-determinism repeat windows from saved state",
                        "use an explicit scheme, or a node with checkpoint support");
      }
      if (need_determinism && !h.capabilities().deterministic()) {
        kill_all();
        throw PeerError(who, "does not promise determinism (capability deterministic is off)",
                        "replay and --check-determinism compare outputs bit for bit",
                        "use a deterministic node");
      }
      log::debug("{} connected", who);
    }
    for (auto& s : slots_) {
      if (!s || s->connected) continue;
      check_alive(*s, "Hello");
      if (since(start) > s->startup_timeout_s)
        fail(*s, fmt::format("no Hello within {} s", s->startup_timeout_s),
             "a node says Hello soon after it starts (launch.startup_timeout_s)",
             s->attach_endpoint.empty() ? "check the node's output below"
                                        : "start the node by hand with the command printed above");
    }
    if (interrupted && *interrupted) {
      kill_all();
      throw RunError("coordinator", "interrupted", "", "");
    }
    pump(100);
  }
}

void Session::send(Role role, pb::Envelope env, Frames extra) {
  NodeSlot& s = slot(role);
  const auto t = Clock::now();
  env.set_seq(++s.seq);
  s.window = env.window();
  s.iteration = env.iteration();
  s.sent_at = Clock::now();
  Frames frames;
  frames.reserve(extra.size() + 1);
  frames.push_back(wire::encode_envelope(env));
  for (auto& f : extra) frames.push_back(std::move(f));
  timings.serialize_send += since(t);
  journal_record(journal::pb::TO_NODE, role, frames, env);
  try {
    hub_.send(s.peer, std::move(frames));
  } catch (const PeerError& e) {
    check_alive(s, "command");
    fail(s, e.what_part(), e.rule(), e.fix());
  }
}

Reply Session::wait(Role role, pb::Envelope::BodyCase expect) {
  NodeSlot& s = slot(role);
  const auto start = Clock::now();
  // Adaptive timeout: 50 x the node's slowest Advance so far, at least 5 s; until one Advance
  // has been timed, and for the other commands (which may write files), at least the startup
  // timeout.
  const double adaptive = std::max(5.0, 50.0 * s.slowest_reply_s);
  const double timeout = s.reply_timeout_s > 0 ? s.reply_timeout_s
                         : expect == pb::Envelope::kAdvanced && s.slowest_reply_s > 0
                             ? adaptive
                             : std::max(adaptive, s.startup_timeout_s);
  for (;;) {
    if (!s.mailbox.empty()) {
      Reply r = std::move(s.mailbox.front());
      s.mailbox.pop_front();
      timings.wait += since(start);
      // From the command, not from the wait: in the parallel scheme a node works while the
      // coordinator waits for the other one.
      const double took = since(s.sent_at);
      if (configuring_ && r.env.has_error() && r.env.error().code() == pb::Error::CONFIG) {
        // The node refused its settings: a user error, already at file:line:col.
        kill_all(fmt::format("{} node: configuration refused", s.label));
        throw ConfigError("", r.env.error().message());
      }
      if (r.env.has_error())
        fail(s, fmt::format("the node reported an error:\n{}", r.env.error().message()),
             "a node reports a failure with Error; the run cannot go on without it",
             "see the node's message and output");
      if (r.env.body_case() != expect)
        fail(s,
             fmt::format("sent {} where the protocol expects a reply to the last command",
                         wire::body_name(r.env)),
             "each command gets one reply (docs/protocol.md)", "fix the node");
      if (r.env.window() != s.window || r.env.iteration() != s.iteration)
        fail(s, fmt::format("replied for window {} iteration {}", r.env.window(), r.env.iteration()),
             "a reply echoes the window and iteration of its command", "fix the node");
      if (r.env.has_advanced()) {
        const auto& d = r.env.advanced().diagnostics();
        (role == Role::dem ? timings.dem_compute : timings.cfd_compute) += d.compute_s();
        timings.node_serialize += d.serialize_s();
        if (role == Role::dem) ++timings.dem_advances;
        s.slowest_reply_s = std::max(s.slowest_reply_s, took);
      }
      if (observer) observer(s, r);
      return r;
    }
    if (interrupted && *interrupted) {
      kill_all();
      throw RunError("coordinator", "interrupted by a signal", "", "");
    }
    check_alive(s, "reply");
    if (since(s.sent_at) > timeout)
      fail(s, fmt::format("no reply within {:.3g} s: the node hangs", timeout),
           "a node answers each command within launch.reply_timeout_s; 0 = 50 x its slowest Advance, "
           "at least 5 s, and at least launch.startup_timeout_s before the first Advance and for "
           "other commands",
           "find where it waits (attach a debugger to its pid), or raise launch.reply_timeout_s");
    while (pump(s.mailbox.empty() ? 50 : 0)) {
      if (!s.mailbox.empty()) break;
    }
    // Messages from peers that have not said Hello cannot appear after the handshake.
    if (!unknown_.empty()) {
      unknown_.clear();
      log::warn("ignored a message from an unknown peer");
    }
  }
}

std::vector<std::pair<Role, pb::Finished>> Session::shutdown() {
  std::vector<std::pair<Role, pb::Finished>> out;
  for (auto& s : slots_) {
    if (!s) continue;
    pb::Envelope env;
    env.set_window(s->window);
    env.set_iteration(s->iteration);
    env.mutable_shutdown();
    send(s->role, env);
  }
  for (auto& s : slots_) {
    if (!s) continue;
    Reply r = wait(s->role, pb::Envelope::kFinished);
    out.emplace_back(s->role, r.env.finished());
  }
  for (auto& s : slots_)
    if (s && s->process) s->process->stop(5.0);
  return out;
}

}  // namespace qs::coord
