// ZeroMQ transport: the coordinator's ROUTER (Hub), a node's DEALER (Link). Frames are sent
// without a copy (zmq_msg_init_data with a shared owner) and received without a copy (the
// zmq message becomes the Buffer's owner).
#include <zmq.hpp>

#include <atomic>
#include <cstdlib>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <cstring>

#include "quicksand/error.hpp"
#include "quicksand/transport.hpp"

namespace qs {
namespace {

// glibc serves large allocations with fresh mmap()s and trims freed memory eagerly, so every
// large received frame lands in new pages and pays one page fault per 4 KiB (10-15 us each on
// the VMs we measured: 60 ms per 100k-particle exchange). Raising the thresholds keeps freed
// frames for reuse; bench/exchange_bench measured the exchange 5-20x faster at 10k-100k
// particles. QS_KEEP_MALLOC=1 opts out. (docs/decisions.md)
void tune_allocator() {
#ifdef __GLIBC__
  if (const char* keep = std::getenv("QS_KEEP_MALLOC"); keep && *keep == '1') return;
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
}

zmq::context_t& context() {
  static zmq::context_t ctx = [] {
    tune_allocator();
    return zmq::context_t(1);
  }();
  return ctx;
}

void free_owner(void* /*data*/, void* hint) {
  delete static_cast<std::shared_ptr<const void>*>(hint);
}

zmq::message_t to_message(const Buffer& b) {
  if (b.size() < 1024 || !b.owner()) return zmq::message_t(b.data(), b.size());
  auto* hold = new std::shared_ptr<const void>(b.owner());
  return zmq::message_t(const_cast<std::uint8_t*>(b.data()), b.size(), &free_owner, hold);
}

Buffer to_buffer(zmq::message_t&& m) {
  auto owner = std::make_shared<zmq::message_t>(std::move(m));
  const auto* data = static_cast<const std::uint8_t*>(owner->data());
  std::size_t size = owner->size();
  return Buffer(std::shared_ptr<const void>(owner, owner.get()), data, size);
}

void send_all(zmq::socket_t& s, Frames& frames) {
  // All messages are built before the first goes out, so a failure cannot leave half a
  // multipart message behind to be glued to the next one.
  std::vector<zmq::message_t> msgs;
  msgs.reserve(frames.size());
  for (const auto& f : frames) msgs.push_back(to_message(f));
  for (std::size_t i = 0; i < msgs.size(); ++i)
    s.send(msgs[i], i + 1 == msgs.size() ? zmq::send_flags::none : zmq::send_flags::sndmore);
}

// zmq_poll, with a signal (EINTR) counted as "nothing arrived": the caller's loop then sees the
// flag its handler set, instead of an exception escaping the run.
int poll_items(zmq::pollitem_t* items, std::size_t n, std::chrono::milliseconds timeout) {
  try {
    return zmq::poll(items, n, timeout);
  } catch (const zmq::error_t& e) {
    if (e.num() == EINTR) {
      for (std::size_t i = 0; i < n; ++i) items[i].revents = 0;
      return 0;
    }
    throw;
  }
}

Frames receive_rest(zmq::socket_t& s, zmq::message_t first) {
  Frames out;
  bool more = first.more();
  out.push_back(to_buffer(std::move(first)));
  while (more) {
    zmq::message_t m;
    (void)s.recv(m, zmq::recv_flags::none);
    more = m.more();
    out.push_back(to_buffer(std::move(m)));
  }
  return out;
}

class ZmqHub final : public Hub {
 public:
  ZmqHub() : socket_(context(), zmq::socket_type::router) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.set(zmq::sockopt::router_mandatory, 1);
    socket_.set(zmq::sockopt::sndhwm, 0);
    socket_.set(zmq::sockopt::rcvhwm, 0);
  }
  void listen(const std::string& endpoint) override {
    try {
      socket_.bind(endpoint);
    } catch (const zmq::error_t& e) {
      throw ConfigError("endpoint " + endpoint, std::string("cannot listen: ") + e.what(),
                        "an endpoint is ipc://PATH or tcp://HOST:PORT and must be free",
                        "pick another path or port");
    }
  }
  void send(const PeerId& peer, Frames frames) override {
    zmq::message_t id(peer.data(), peer.size());
    try {
      socket_.send(id, zmq::send_flags::sndmore);
      send_all(socket_, frames);
    } catch (const zmq::error_t& e) {
      throw PeerError("transport", std::string("cannot send to a node: ") + e.what(),
                      "a node must stay connected until Shutdown", "see the node's stderr");
    }
  }
  std::optional<Incoming> receive(std::chrono::milliseconds timeout) override {
    zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
    poll_items(&item, 1, timeout);
    if (!(item.revents & ZMQ_POLLIN)) return std::nullopt;
    zmq::message_t id;
    (void)socket_.recv(id, zmq::recv_flags::none);
    Incoming in;
    in.peer.assign(static_cast<const char*>(id.data()), id.size());
    if (!id.more()) return in;
    zmq::message_t first;
    (void)socket_.recv(first, zmq::recv_flags::none);
    in.frames = receive_rest(socket_, std::move(first));
    return in;
  }

 private:
  zmq::socket_t socket_;
};

class ZmqLink final : public Link {
 public:
  explicit ZmqLink(const std::string& endpoint)
      : socket_(context(), zmq::socket_type::dealer), monitor_(context(), zmq::socket_type::pair) {
    socket_.set(zmq::sockopt::linger, 2000);
    socket_.set(zmq::sockopt::sndhwm, 0);
    socket_.set(zmq::sockopt::rcvhwm, 0);
    // Connection events tell the node when the coordinator has gone away.
    static std::atomic<int> counter{0};
    const std::string mon = "inproc://qs-link-monitor-" + std::to_string(counter++);
    if (zmq_socket_monitor(socket_.handle(), mon.c_str(),
                           ZMQ_EVENT_HANDSHAKE_SUCCEEDED | ZMQ_EVENT_DISCONNECTED) == 0)
      monitor_.connect(mon);
    try {
      socket_.connect(endpoint);
    } catch (const zmq::error_t& e) {
      throw ConfigError("--connect " + endpoint, std::string("cannot connect: ") + e.what(),
                        "an endpoint is ipc://PATH or tcp://HOST:PORT",
                        "use the endpoint the coordinator printed");
    }
  }
  ~ZmqLink() override {
    // Stop the monitor before its sockets close (ZeroMQ asserts otherwise).
    zmq_socket_monitor(socket_.handle(), nullptr, 0);
  }
  void send(Frames frames) override { send_all(socket_, frames); }
  std::optional<Frames> receive(std::chrono::milliseconds timeout) override {
    using Clock = std::chrono::steady_clock;
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      zmq::pollitem_t items[2] = {{socket_.handle(), 0, ZMQ_POLLIN, 0},
                                  {monitor_.handle(), 0, ZMQ_POLLIN, 0}};
      auto left = timeout.count() < 0
                      ? std::chrono::milliseconds(-1)
                      : std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (timeout.count() >= 0 && left.count() < 0) left = std::chrono::milliseconds(0);
      poll_items(items, 2, left);
      if (items[1].revents & ZMQ_POLLIN) read_events();
      if (items[0].revents & ZMQ_POLLIN) break;
      if (timeout.count() >= 0 && Clock::now() >= deadline) return std::nullopt;
    }
    zmq::message_t first;
    (void)socket_.recv(first, zmq::recv_flags::none);
    return receive_rest(socket_, std::move(first));
  }
  bool hub_lost(std::chrono::milliseconds grace) override {
    read_events();
    // Never connected (no ZeroMQ handshake, e.g. nothing or something else listens there): a
    // minute, for a node started by hand before its coordinator. Disconnected: `grace`.
    const auto limit =
        ever_connected_ ? grace : std::max<std::chrono::milliseconds>(grace, std::chrono::seconds(60));
    return down_ && std::chrono::steady_clock::now() - down_since_ > limit;
  }

 private:
  void read_events() {
    zmq::message_t event, address;
    while (monitor_.recv(event, zmq::recv_flags::dontwait)) {
      std::uint16_t id = 0;
      if (event.size() >= 2) std::memcpy(&id, event.data(), 2);
      if (event.more()) (void)monitor_.recv(address, zmq::recv_flags::none);
      if (id == ZMQ_EVENT_DISCONNECTED && !down_) {
        down_ = true;
        down_since_ = std::chrono::steady_clock::now();
      } else if (id == ZMQ_EVENT_HANDSHAKE_SUCCEEDED) {
        down_ = false;
        ever_connected_ = true;
      }
    }
  }
  zmq::socket_t socket_;
  zmq::socket_t monitor_;
  // Down from the start until the first ZeroMQ handshake with the hub succeeds.
  bool down_ = true;
  bool ever_connected_ = false;
  std::chrono::steady_clock::time_point down_since_ = std::chrono::steady_clock::now();
};

}  // namespace

std::unique_ptr<Hub> make_zmq_hub() {
  return std::make_unique<ZmqHub>();
}
std::unique_ptr<Link> make_zmq_link(const std::string& endpoint) {
  return std::make_unique<ZmqLink>(endpoint);
}

}  // namespace qs
