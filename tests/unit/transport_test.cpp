// Transports: in-memory and ZeroMQ deliver whole messages with all frames, in order.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <thread>

#include "quicksand/error.hpp"
#include "quicksand/transport.hpp"
#include "run_helpers.hpp"

namespace qs {
namespace {

Frames message(std::size_t big) {
  Frames f;
  f.push_back(Buffer(std::string("head")));
  f.push_back(Buffer(std::vector<std::uint8_t>(big, 0xab)));
  f.push_back(Buffer(std::string()));
  return f;
}

void check(const Frames& f, std::size_t big) {
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].view(), "head");
  ASSERT_EQ(f[1].size(), big);
  EXPECT_EQ(f[1].data()[big - 1], 0xab);
  EXPECT_EQ(f[2].size(), 0u);
}

TEST(TransportUnit, MemoryRoundTrip) {
  MemoryNetwork net;
  auto hub = net.make_hub();
  auto a = net.make_link("a");
  auto b = net.make_link("b");
  a->send(message(10));
  b->send(message(20));
  auto m1 = hub->receive(std::chrono::milliseconds(100));
  auto m2 = hub->receive(std::chrono::milliseconds(100));
  ASSERT_TRUE(m1 && m2);
  EXPECT_EQ(m1->peer, "a");
  check(m1->frames, 10);
  hub->send("b", message(30));
  auto r = b->receive(std::chrono::milliseconds(100));
  ASSERT_TRUE(r);
  check(*r, 30);
  EXPECT_FALSE(a->receive(std::chrono::milliseconds(10)));
  EXPECT_FALSE(hub->receive(std::chrono::milliseconds(10)));
}

TEST(TransportUnit, ZmqRoundTripWithLargeFrames) {
  test::TempDir dir;
  const std::string ep = "ipc://" + (dir / "s");
  auto hub = make_zmq_hub();
  hub->listen(ep);
  auto link = make_zmq_link(ep);
  const std::size_t big = 8u << 20;  // 8 MiB: the zero-copy path
  link->send(message(big));
  auto in = hub->receive(std::chrono::milliseconds(5000));
  ASSERT_TRUE(in);
  check(in->frames, big);
  // Forward the received frames as they are (what the coordinator does with particle data).
  hub->send(in->peer, std::move(in->frames));
  auto back = link->receive(std::chrono::milliseconds(5000));
  ASSERT_TRUE(back);
  check(*back, big);
}

TEST(TransportUnit, ZmqListenOnABadEndpointIsAConfigError) {
  auto hub = make_zmq_hub();
  EXPECT_THROW(hub->listen("nonsense://x"), Error);
}

}  // namespace
}  // namespace qs

namespace qs {
namespace {

// The shared-memory data plane: a node's large frame reaches the hub as a view of the node's
// segment, is forwarded to another node as a reference, arrives with the same bytes, and the
// segment is reused once the hub has let go of it.
TEST(TransportUnit, SharedMemoryForwardsAndRecyclesSegments) {
  test::TempDir dir;
  const std::string shm = dir / "shm";
  std::filesystem::create_directories(shm);
  const std::string ep = "ipc://" + (dir / "s");
  auto hub = make_zmq_hub(shm);
  hub->listen(ep);
  auto dem = make_zmq_link(ep, shm);
  auto cfd = make_zmq_link(ep, shm);
  std::vector<std::uint8_t> bytes(1u << 20);
  for (int round = 0; round < 20; ++round) {
    for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<std::uint8_t>(i * 31 + round);
    dem->send(Frames{Buffer(std::string("env")), Buffer(bytes), Buffer(std::string("small"))});
    auto in = hub->receive(std::chrono::milliseconds(5000));
    ASSERT_TRUE(in);
    ASSERT_EQ(in->frames.size(), 3u);
    ASSERT_EQ(in->frames[1].size(), bytes.size());
    EXPECT_EQ(std::memcmp(in->frames[1].data(), bytes.data(), bytes.size()), 0) << "round " << round;
    EXPECT_EQ(in->frames[2].view(), "small");
    // Learn the CFD link's peer id, then forward the DEM's frames to it.
    cfd->send(Frames{Buffer(std::string("hello"))});
    auto hello = hub->receive(std::chrono::milliseconds(5000));
    ASSERT_TRUE(hello);
    hub->send(hello->peer, in->frames);
    auto fwd = cfd->receive(std::chrono::milliseconds(5000));
    ASSERT_TRUE(fwd);
    ASSERT_EQ(fwd->size(), 3u);
    EXPECT_EQ(std::memcmp((*fwd)[1].data(), bytes.data(), bytes.size()), 0) << "round " << round;
    // The hub lets go; the release travels with its next message to the DEM link.
    const PeerId dem_peer = in->peer;
    in.reset();
    hub->send(dem_peer, Frames{Buffer(std::string("next"))});
    auto next = dem->receive(std::chrono::milliseconds(5000));
    ASSERT_TRUE(next);
    EXPECT_EQ((*next)[0].view(), "next");
  }
  // Recycled, not one segment per round (two at most: a release arrives after the next send).
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(shm)) files += e.is_regular_file();
  EXPECT_GE(files, 1u);
  EXPECT_LE(files, 2u);
}

}  // namespace
}  // namespace qs
