// In-memory transport for unit tests: queues guarded by a mutex, same semantics as ZeroMQ's
// ROUTER/DEALER pair (messages are whole, ordered per peer, and keep their frames).
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>

#include "quicksand/error.hpp"
#include "quicksand/transport.hpp"

namespace qs {

struct MemoryNetwork::State {
  std::mutex mutex;
  std::condition_variable to_hub_cv;
  std::deque<Incoming> to_hub;
  std::map<PeerId, std::deque<Frames>> to_peer;
  std::condition_variable to_peer_cv;
};

namespace {

template <typename Pred>
bool wait_for(std::condition_variable& cv, std::unique_lock<std::mutex>& lock,
              std::chrono::milliseconds timeout, Pred pred) {
  if (timeout.count() < 0) {
    cv.wait(lock, pred);
    return true;
  }
  return cv.wait_for(lock, timeout, pred);
}

class MemoryHub final : public Hub {
 public:
  explicit MemoryHub(std::shared_ptr<MemoryNetwork::State> s) : s_(std::move(s)) {}
  void listen(const std::string&) override {}
  void send(const PeerId& peer, Frames frames) override {
    std::lock_guard lock(s_->mutex);
    s_->to_peer[peer].push_back(std::move(frames));
    s_->to_peer_cv.notify_all();
  }
  std::optional<Incoming> receive(std::chrono::milliseconds timeout) override {
    std::unique_lock lock(s_->mutex);
    if (!wait_for(s_->to_hub_cv, lock, timeout, [&] { return !s_->to_hub.empty(); })) return std::nullopt;
    Incoming in = std::move(s_->to_hub.front());
    s_->to_hub.pop_front();
    return in;
  }

 private:
  std::shared_ptr<MemoryNetwork::State> s_;
};

class MemoryLink final : public Link {
 public:
  MemoryLink(std::shared_ptr<MemoryNetwork::State> s, PeerId id) : s_(std::move(s)), id_(std::move(id)) {}
  void send(Frames frames) override {
    std::lock_guard lock(s_->mutex);
    s_->to_hub.push_back(Incoming{id_, std::move(frames)});
    s_->to_hub_cv.notify_all();
  }
  std::optional<Frames> receive(std::chrono::milliseconds timeout) override {
    std::unique_lock lock(s_->mutex);
    auto& q = s_->to_peer[id_];
    if (!wait_for(s_->to_peer_cv, lock, timeout, [&] { return !q.empty(); })) return std::nullopt;
    Frames f = std::move(q.front());
    q.pop_front();
    return f;
  }

 private:
  std::shared_ptr<MemoryNetwork::State> s_;
  PeerId id_;
};

}  // namespace

MemoryNetwork::MemoryNetwork() : state_(std::make_shared<State>()) {}
MemoryNetwork::~MemoryNetwork() = default;
std::unique_ptr<Hub> MemoryNetwork::make_hub() {
  return std::make_unique<MemoryHub>(state_);
}
std::unique_ptr<Link> MemoryNetwork::make_link(const PeerId& peer) {
  return std::make_unique<MemoryLink>(state_, peer);
}

}  // namespace qs
