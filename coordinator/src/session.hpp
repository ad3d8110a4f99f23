// The coordinator's side of the protocol: one NodeSlot per role, sending commands, waiting for
// replies with timeouts, noticing dead and hung nodes, journaling every message.
#pragma once

#include <array>
#include <chrono>
#include <csignal>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "process.hpp"
#include "quicksand/fields.hpp"
#include "quicksand/journal.hpp"
#include "quicksand/node.hpp"
#include "quicksand/transport.hpp"
#include "quicksand/wire_codec.hpp"

namespace qs::coord {

namespace pb = wire::pb;

struct Reply {
  pb::Envelope env;
  Frames frames;
  FieldSet fields;  // Ready(output) or Advanced(output), decoded
};

struct Timings {
  double dem_compute = 0, cfd_compute = 0, node_serialize = 0;
  double serialize_send = 0;  // encoding commands (outside the waits)
  double serialize_recv = 0;  // decoding replies (inside the waits)
  double wait = 0;            // blocked waiting for replies
  std::uint64_t dem_advances = 0;  // Advanced replies of the DEM node (iterations and repeats included)
};

struct NodeSlot {
  Role role = Role::dem;
  std::string label;                 // "dem" / "cfd"
  std::unique_ptr<Process> process;  // null when attached
  std::string attach_endpoint;       // set when attached
  PeerId peer;
  bool connected = false;
  pb::Hello hello;
  std::uint64_t seq = 0;
  double reply_timeout_s = 0;  // 0 = adaptive
  double startup_timeout_s = 30;
  double slowest_reply_s = 0;
  std::deque<Reply> mailbox;                      // replies that arrived while waiting for another node
  bool aborted = false;                           // told to stop after a failure
  std::chrono::steady_clock::time_point sent_at;  // when the last command went out
  std::uint64_t window = 0;                       // of the last command sent (a reply must echo it)
  std::uint32_t iteration = 0;
};

// Observes every reply (replay compares the live node's replies with the recorded ones).
using ReplyObserver = std::function<void(const NodeSlot&, const Reply&)>;

class Session {
 public:
  // Without a journal the session keeps every record until set_journal() (so that the journal of a
  // run holds its Hello and Configure, written only once the scene is checked).
  Session(Hub& hub, journal::Writer* journal);
  void set_journal(journal::Writer* journal);
  NodeSlot& add(Role role, std::unique_ptr<Process> process, std::string attach_endpoint,
                double reply_timeout_s, double startup_timeout_s);
  NodeSlot& slot(Role role);
  bool has(Role role) const { return slots_[index(role)] != nullptr; }

  // Waits for the Hello of every node; checks protocol ranges and capabilities.
  void handshake(bool need_checkpoint, bool need_determinism);
  // Until the scene is checked (the nodes configured), a node's Error CONFIG is a user error
  // (exit 2, nothing written); after it, a node failure (exit 3): the run folder exists by then.
  void end_configuration() { configuring_ = false; }

  // Sends a command (window, iteration, times set by the caller) with optional raw frames.
  void send(Role role, pb::Envelope env, Frames extra = {});
  // Waits for the node's reply to the last command; throws PeerError on Error, death, hang.
  Reply wait(Role role, pb::Envelope::BodyCase expect);
  Reply call(Role role, pb::Envelope env, pb::Envelope::BodyCase expect, Frames extra = {}) {
    send(role, std::move(env), std::move(extra));
    return wait(role, expect);
  }

  // Orderly end: Shutdown to each node, collect Finished, wait for the processes.
  std::vector<std::pair<Role, pb::Finished>> shutdown();
  // Disorderly end: tell every connected node to stop (attached ones too), then kill what runs.
  void kill_all(const std::string& reason = "the run failed");

  Timings timings;
  ReplyObserver observer;
  double elapsed() const;
  const volatile std::sig_atomic_t* interrupted = nullptr;  // set by a signal handler

 private:
  bool configuring_ = true;
  static int index(Role r) { return r == Role::dem ? 0 : 1; }
  // Receives one message (any peer) within `timeout_ms`; false on timeout.
  bool pump(int timeout_ms);
  void check_alive(NodeSlot& s, const char* waiting_for);
  [[noreturn]] void fail(NodeSlot& s, const std::string& what, const std::string& rule,
                         const std::string& fix);
  void journal_record(journal::pb::Direction dir, Role role, const Frames& frames, const pb::Envelope& env);

  Hub& hub_;
  journal::Writer* journal_;
  struct Held {
    journal::pb::Direction dir;
    Role role;
    std::uint64_t window;
    std::uint32_t iteration;
    Frames frames;
    double wall_s;
  };
  bool buffering_ = true;
  std::vector<Held> held_;
  std::array<std::unique_ptr<NodeSlot>, 2> slots_;
  std::deque<Incoming> unknown_;  // messages from peers that have not said Hello yet
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace qs::coord
