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

#include <unistd.h>

#include <map>
#include <mutex>
#include <set>

#include <fmt/format.h>

#include "quicksand/error.hpp"
#include "quicksand/transport.hpp"
#include "shm.hpp"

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

// ---- shared-memory framing (docs/protocol.md, "Shared memory") ---------------------------------
// A message on a link that uses shared memory starts with a transport frame:
//   "\0QSTX" (5 bytes), a type byte (1: a message follows, 2: segments released), a little-endian
//   uint32 n, then for type 1 one byte per following frame: 0 = the bytes themselves, 1 = a
//   reference (little-endian uint64 size, then the segment's file name); for type 2 the n frames
//   that follow are the names of released segments.
// No Envelope starts with a zero byte (a protobuf tag is never 0), so the two cannot be confused.
constexpr char kMagic[5] = {'\0', 'Q', 'S', 'T', 'X'};
constexpr std::size_t kHeadFixed = 10;

bool has_transport_frame(const Frames& f) {
  return !f.empty() && f[0].size() >= kHeadFixed && std::memcmp(f[0].data(), kMagic, 5) == 0;
}

Buffer transport_frame(std::uint8_t type, const std::vector<std::uint8_t>& kinds, std::uint32_t n) {
  std::vector<std::uint8_t> h(kHeadFixed + kinds.size());
  std::memcpy(h.data(), kMagic, 5);
  h[5] = type;
  std::memcpy(h.data() + 6, &n, 4);
  if (!kinds.empty()) std::memcpy(h.data() + kHeadFixed, kinds.data(), kinds.size());
  return Buffer(std::move(h));
}

Buffer reference_frame(const std::string& name, std::uint64_t size) {
  std::string r(8 + name.size(), '\0');
  std::memcpy(r.data(), &size, 8);
  std::memcpy(r.data() + 8, name.data(), name.size());
  return Buffer(std::move(r));
}

struct Reference {
  std::string name;
  std::uint64_t size = 0;
};

// Splits a received message with a transport frame: type, and the frames with references kept
// as they are (kind 1 marks them).
std::uint8_t parse_transport(const Frames& in, std::vector<std::uint8_t>& kinds) {
  const Buffer& h = in[0];
  std::uint32_t n;
  std::memcpy(&n, h.data() + 6, 4);
  const std::uint8_t type = h.data()[5];
  if (type == 1 && (h.size() != kHeadFixed + n || in.size() != n + 1u))
    throw PeerError("transport", "a shared-memory transport frame does not match its message",
                    "docs/protocol.md, shared memory", "fix the sending node");
  kinds.assign(h.data() + kHeadFixed, h.data() + h.size());
  return type;
}

Reference parse_reference(const Buffer& b) {
  if (b.size() < 9)
    throw PeerError("transport", "a shared-memory reference is too short", "docs/protocol.md, shared memory",
                    "fix the sending node");
  Reference r;
  std::memcpy(&r.size, b.data(), 8);
  r.name.assign(reinterpret_cast<const char*>(b.data()) + 8, b.size() - 8);
  return r;
}

class ZmqHub final : public Hub {
 public:
  explicit ZmqHub(std::string shm_dir)
      : socket_(context(), zmq::socket_type::router),
        shm_dir_(std::move(shm_dir)),
        reader_(shm_dir_),
        state_(std::make_shared<State>()) {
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
    try {
      if (shm_peers_.count(peer)) {
        send_releases(peer);
        frames = to_references(std::move(frames));
      }
      zmq::message_t id(peer.data(), peer.size());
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
    if (has_transport_frame(in.frames)) {
      if (shm_dir_.empty())
        throw PeerError("transport", "a node sent shared-memory frames to a coordinator without them",
                        "shared memory is used only when the coordinator offers it (QS_SHM_DIR)",
                        "start the node without QS_SHM_DIR");
      shm_peers_.insert(in.peer);
      in.frames = from_references(in.peer, std::move(in.frames));
    }
    return in;
  }

 private:
  // What the hub shares with the Buffers it hands out: a dying view queues its segment's release.
  struct State {
    std::mutex mutex;
    std::map<PeerId, std::vector<std::string>> releases;
    std::map<const std::uint8_t*, Reference> views;  // live views of segments, by address
  };
  struct Lease {
    std::shared_ptr<const shm::Mapping> map;
    std::weak_ptr<State> state;
    PeerId peer;
    std::string name;
    ~Lease() {
      if (auto st = state.lock()) {
        std::lock_guard lock(st->mutex);
        st->releases[peer].push_back(name);
        st->views.erase(map->data());
      }
    }
  };

  Frames from_references(const PeerId& peer, Frames in) {
    std::vector<std::uint8_t> kinds;
    if (parse_transport(in, kinds) != 1)
      throw PeerError("transport", "a node sent a release message", "only the coordinator releases segments",
                      "fix the node");
    Frames out;
    out.reserve(in.size() - 1);
    for (std::size_t i = 1; i < in.size(); ++i) {
      if (kinds[i - 1] == 0) {
        out.push_back(std::move(in[i]));
        continue;
      }
      const Reference r = parse_reference(in[i]);
      auto lease = std::make_shared<Lease>();
      lease->map = reader_.map(r.name, r.size);
      lease->state = state_;
      lease->peer = peer;
      lease->name = r.name;
      const std::uint8_t* data = lease->map->data();
      {
        std::lock_guard lock(state_->mutex);
        state_->views[data] = r;
      }
      out.push_back(Buffer(std::shared_ptr<const void>(lease, lease.get()), data, r.size));
    }
    return out;
  }

  // Frames that are views of a segment go on as references; the rest as bytes.
  Frames to_references(Frames in) {
    std::vector<std::uint8_t> kinds(in.size(), 0);
    Frames out;
    out.reserve(in.size() + 1);
    out.emplace_back();
    {
      std::lock_guard lock(state_->mutex);
      for (std::size_t i = 0; i < in.size(); ++i) {
        auto it = i > 0 ? state_->views.find(in[i].data()) : state_->views.end();
        if (it != state_->views.end() && it->second.size == in[i].size()) {
          kinds[i] = 1;
          out.push_back(reference_frame(it->second.name, it->second.size));
        } else {
          out.push_back(std::move(in[i]));
        }
      }
    }
    out[0] = transport_frame(1, kinds, static_cast<std::uint32_t>(kinds.size()));
    return out;
  }

  void send_releases(const PeerId& peer) {
    std::vector<std::string> names;
    {
      std::lock_guard lock(state_->mutex);
      auto it = state_->releases.find(peer);
      if (it == state_->releases.end() || it->second.empty()) return;
      names.swap(it->second);
    }
    Frames msg{transport_frame(2, {}, static_cast<std::uint32_t>(names.size()))};
    for (const auto& n : names) msg.push_back(Buffer(n));
    zmq::message_t id(peer.data(), peer.size());
    socket_.send(id, zmq::send_flags::sndmore);
    send_all(socket_, msg);
  }

  zmq::socket_t socket_;
  std::string shm_dir_;
  shm::Reader reader_;
  std::shared_ptr<State> state_;
  std::set<PeerId> shm_peers_;
};

class ZmqLink final : public Link {
 public:
  ZmqLink(const std::string& endpoint, const std::string& shm_dir)
      : socket_(context(), zmq::socket_type::dealer),
        monitor_(context(), zmq::socket_type::pair),
        shm_dir_(shm_dir),
        writer_(shm_dir, fmt::format("n{}-{}", ::getpid(), link_counter()++)),
        reader_(shm_dir) {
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
  void send(Frames frames) override {
    if (!shm_dir_.empty()) {
      // Large raw frames go into this node's segments; the Envelope (frame 0) never does.
      std::vector<std::uint8_t> kinds(frames.size(), 0);
      Frames out;
      out.reserve(frames.size() + 1);
      out.emplace_back();
      for (std::size_t i = 0; i < frames.size(); ++i) {
        if (i > 0 && frames[i].size() >= shm::kMinFrame) {
          kinds[i] = 1;
          out.push_back(reference_frame(writer_.place(frames[i].data(), frames[i].size()), frames[i].size()));
        } else {
          out.push_back(std::move(frames[i]));
        }
      }
      out[0] = transport_frame(1, kinds, static_cast<std::uint32_t>(kinds.size()));
      frames = std::move(out);
    }
    send_all(socket_, frames);
  }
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
      if (items[0].revents & ZMQ_POLLIN) {
        zmq::message_t first;
        (void)socket_.recv(first, zmq::recv_flags::none);
        Frames in = receive_rest(socket_, std::move(first));
        if (!has_transport_frame(in)) return in;
        std::vector<std::uint8_t> kinds;
        if (parse_transport(in, kinds) == 2) {
          // The coordinator let go of some of our segments: they may be written again.
          for (std::size_t i = 1; i < in.size(); ++i) writer_.release(std::string(in[i].view()));
          continue;
        }
        Frames out;
        for (std::size_t i = 1; i < in.size(); ++i) {
          if (kinds[i - 1] == 0) {
            out.push_back(std::move(in[i]));
            continue;
          }
          // A view into the partner's segment: valid while this command is handled.
          const Reference r = parse_reference(in[i]);
          auto map = reader_.map(r.name, r.size);
          const std::uint8_t* data = map->data();
          out.push_back(Buffer(std::shared_ptr<const void>(map, map.get()), data, r.size));
        }
        return out;
      }
      if (timeout.count() >= 0 && Clock::now() >= deadline) return std::nullopt;
    }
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
  static std::atomic<int>& link_counter() {
    static std::atomic<int> c{0};
    return c;
  }
  zmq::socket_t socket_;
  zmq::socket_t monitor_;
  std::string shm_dir_;
  shm::Writer writer_;
  shm::Reader reader_;
  // Down from the start until the first ZeroMQ handshake with the hub succeeds.
  bool down_ = true;
  bool ever_connected_ = false;
  std::chrono::steady_clock::time_point down_since_ = std::chrono::steady_clock::now();
};

}  // namespace

std::unique_ptr<Hub> make_zmq_hub(const std::string& shm_dir) {
  return std::make_unique<ZmqHub>(shm_dir);
}
std::unique_ptr<Link> make_zmq_link(const std::string& endpoint, const std::string& shm_dir) {
  return std::make_unique<ZmqLink>(endpoint, shm_dir);
}

}  // namespace qs
