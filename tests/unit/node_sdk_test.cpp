// The node SDK's fixed lifecycle, driven by hand over the in-memory transport, with the
// oscillator node as the solver.
#include <gtest/gtest.h>

#include <future>
#include <thread>

#include "oscillator_node.hpp"
#include "quicksand/config.hpp"
#include "quicksand/transport.hpp"
#include "quicksand/wire_codec.hpp"
#include "run_helpers.hpp"

namespace qs {
namespace {

namespace pb = wire::pb;

class NodeSdk : public ::testing::Test {
 protected:
  void start(const std::string& role) {
    NodeArgs args;
    args.role = role;
    args.config_path = test::source("configs/oscillators/scene.textproto");
    node_ = oscillator::make_node(args, read_file(args.config_path));
    link_ = net_.make_link(role);
    hub_ = net_.make_hub();
    done_ = std::async(std::launch::async, [this] { return run_node(*node_, *link_, "fnv1a64:test"); });
  }
  pb::Envelope receive(Frames* frames = nullptr) {
    auto in = hub_->receive(std::chrono::milliseconds(5000));
    EXPECT_TRUE(in.has_value());
    if (!in) return {};
    if (frames) *frames = in->frames;
    return wire::decode_envelope(in->frames, "node");
  }
  void send(pb::Envelope env, Frames extra = {}) {
    Frames f{wire::encode_envelope(env)};
    for (auto& x : extra) f.push_back(x);
    hub_->send(peer_, std::move(f));
  }
  FieldSet advance(std::uint64_t window, const FieldSet& input) {
    pb::Envelope e;
    e.set_window(window);
    e.set_t_start_s(0.02 * window);
    e.set_t_end_s(0.02 * (window + 1));
    e.mutable_advance()->set_substeps(100);
    Frames extra;
    wire::encode_fields(input, e.mutable_advance()->mutable_input(), extra);
    send(e, extra);
    Frames frames;
    const auto rep = receive(&frames);
    EXPECT_TRUE(rep.has_advanced()) << rep.DebugString();
    EXPECT_EQ(rep.window(), window);
    return wire::decode_fields(rep.advanced().output(), frames, "node");
  }
  void start_and_init() {
    start("dem");
    ASSERT_TRUE(receive().has_hello());
    pb::Envelope init;
    init.mutable_init()->set_window_s(0.01);
    send(init);
    ASSERT_TRUE(receive().has_ready());
  }
  // Sends `env`, expects an Error PROTOCOL whose message holds `text`, and the node to exit 3.
  void expect_protocol_error(const pb::Envelope& env, const std::string& text) {
    send(env);
    const auto err = receive();
    ASSERT_TRUE(err.has_error());
    EXPECT_EQ(err.error().code(), pb::Error::PROTOCOL);
    EXPECT_NE(err.error().message().find(text), std::string::npos) << err.error().message();
    EXPECT_EQ(done_.get(), 3);
  }
  MemoryNetwork net_;
  std::unique_ptr<Node> node_;
  std::unique_ptr<Link> link_;
  std::unique_ptr<Hub> hub_;
  std::future<int> done_;
  PeerId peer_ = "dem";
};

FieldSet force(double f) {
  FieldSet s;
  s.add_f64("force", std::span(&f, 1));
  return s;
}

TEST_F(NodeSdk, LifecycleAndBitIdenticalRestore) {
  start("dem");
  const auto hello = receive();
  ASSERT_TRUE(hello.has_hello());
  EXPECT_EQ(hello.hello().role(), pb::DEM);
  EXPECT_EQ(hello.hello().config_hash(), "fnv1a64:test");
  EXPECT_TRUE(hello.hello().capabilities().checkpoint());
  pb::Envelope init;
  init.mutable_init()->set_window_s(0.02);
  send(init);
  Frames frames;
  const auto ready = receive(&frames);
  ASSERT_TRUE(ready.has_ready());
  const FieldSet initial = wire::decode_fields(ready.ready().output(), frames, "node");
  EXPECT_EQ(initial.find("displacement")->f64_at(0), 0.5);  // x0 of the scene's DEM mass

  pb::Envelope save;
  save.mutable_save_state()->set_slot(3);
  send(save);
  ASSERT_TRUE(receive().has_ready());
  const FieldSet a = advance(0, force(-0.5));
  pb::Envelope restore;
  restore.mutable_restore_state()->set_slot(3);
  send(restore);
  ASSERT_TRUE(receive().has_ready());
  const FieldSet b = advance(0, force(-0.5));
  EXPECT_FALSE(first_difference(a, b));
  const FieldSet c = advance(0, force(-0.4));  // another input gives another output
  EXPECT_TRUE(first_difference(a, c));

  pb::Envelope bye;
  bye.mutable_shutdown();
  send(bye);
  const auto fin = receive();
  ASSERT_TRUE(fin.has_finished());
  ASSERT_GE(fin.finished().metrics_size(), 1);
  EXPECT_EQ(fin.finished().metrics(0).name(), "max_abs_error");
  EXPECT_EQ(done_.get(), 0);
}

TEST_F(NodeSdk, RestoreOfAnUnsavedSlotIsAProtocolError) {
  start_and_init();
  pb::Envelope restore;
  restore.mutable_restore_state()->set_slot(5);
  expect_protocol_error(restore, "slot 5 which was never saved");
}

TEST_F(NodeSdk, ACommandBeforeInitIsAProtocolError) {
  start("dem");
  ASSERT_TRUE(receive().has_hello());
  pb::Envelope adv;
  adv.mutable_advance()->set_substeps(1);
  expect_protocol_error(adv, "Advance before Init");
}

TEST_F(NodeSdk, AnUnexpectedMessageIsAProtocolError) {
  start_and_init();
  pb::Envelope wrong;
  wrong.mutable_advanced();
  expect_protocol_error(wrong, "unexpected Advanced");
}

TEST_F(NodeSdk, ASolverFailureIsReportedAsError) {
  start_and_init();
  // The partner sends a field the oscillator does not read: the node says so and stops.
  FieldSet wrong;
  const double v = 1;
  wrong.add_f64("pressure", std::span(&v, 1));
  pb::Envelope e;
  e.mutable_advance()->set_substeps(10);
  e.set_t_end_s(0.01);
  Frames extra;
  wire::encode_fields(wrong, e.mutable_advance()->mutable_input(), extra);
  send(e, extra);
  const auto err = receive();
  ASSERT_TRUE(err.has_error());
  EXPECT_NE(err.error().message().find("did not send field 'force'"), std::string::npos);
  EXPECT_EQ(done_.get(), 1);
}

}  // namespace
}  // namespace qs
