// Transports: in-memory and ZeroMQ deliver whole messages with all frames, in order.
#include <gtest/gtest.h>

#include <unistd.h>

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
