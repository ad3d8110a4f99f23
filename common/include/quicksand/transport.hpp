// Transport: how messages move between the coordinator and its nodes. The coordinator holds a
// Hub (one ROUTER socket, many peers); a node holds a Link (one DEALER socket to the hub).
// Implementations: ZeroMQ (transport_zmq.cpp) and in-memory (transport_memory.cpp, for tests).
// No ZeroMQ type appears here.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "quicksand/buffer.hpp"

namespace qs {

using PeerId = std::string;  // opaque routing id of a connected node

struct Incoming {
  PeerId peer;
  Frames frames;
};

class Hub {
 public:
  virtual ~Hub() = default;
  // Endpoints this hub listens on (ZeroMQ: "ipc://...", "tcp://127.0.0.1:5555").
  virtual void listen(const std::string& endpoint) = 0;
  virtual void send(const PeerId& peer, Frames frames) = 0;
  // Waits up to `timeout` for a message from any peer.
  virtual std::optional<Incoming> receive(std::chrono::milliseconds timeout) = 0;
};

class Link {
 public:
  virtual ~Link() = default;
  virtual void send(Frames frames) = 0;
  // Waits up to `timeout` (negative: forever) for a message from the hub.
  virtual std::optional<Frames> receive(std::chrono::milliseconds timeout) = 0;
  // True when the connection to the hub has been down for longer than `grace` (the coordinator
  // is gone). Transports that cannot tell return false.
  virtual bool hub_lost(std::chrono::milliseconds /*grace*/) { return false; }
};

// ZeroMQ implementation. With a shared-memory folder (same host only), large raw frames travel
// through segments in it instead of the socket (common/src/shm.hpp); "" turns that off.
std::unique_ptr<Hub> make_zmq_hub(const std::string& shm_dir = "");
std::unique_ptr<Link> make_zmq_link(const std::string& endpoint, const std::string& shm_dir = "");

// In-memory implementation: a hub and links connected in the same process, thread safe.
class MemoryNetwork {
 public:
  MemoryNetwork();
  ~MemoryNetwork();
  std::unique_ptr<Hub> make_hub();
  // A link that connects to the hub created by make_hub(); `peer` is its routing id.
  std::unique_ptr<Link> make_link(const PeerId& peer);

  struct State;

 private:
  std::shared_ptr<State> state_;
};

}  // namespace qs
