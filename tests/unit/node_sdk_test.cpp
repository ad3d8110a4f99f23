// The node SDK's fixed lifecycle, driven by hand over the in-memory transport, with the
// oscillator node as the solver.
#include <gtest/gtest.h>

#include <algorithm>
#include <future>
#include <thread>

#include <fmt/format.h>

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
    role_ = role;
    node_ = oscillator::make_node(args);
    link_ = net_.make_link(role);
    hub_ = net_.make_hub();
    done_ = std::async(std::launch::async, [this] { return run_node(*node_, *link_); });
  }
  // Configure as the coordinator sends it: the role's section of `scene_text` (the shipped
  // oscillator scene unless given).
  pb::Envelope configure_envelope(std::string scene_text = {}) const {
    const std::string path = test::source("configs/oscillators/scene.textproto");
    if (scene_text.empty()) scene_text = read_file(path);
    const ConfigureRequest r = configure_request_for(scene_text, role_, path);
    pb::Envelope env;
    auto* c = env.mutable_configure();
    c->set_protocol_version(kProtocolMax);
    c->set_settings_text(r.settings_text);
    c->set_source(r.source);
    c->set_window_s(r.window_s);
    c->set_dem_substeps(r.dem_substeps);
    c->set_t_end_s(r.t_end_s);
    return env;
  }
  void configure() {
    send(configure_envelope());
    const auto rep = receive();
    ASSERT_TRUE(rep.has_configured()) << rep.DebugString();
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
    configure();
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
  std::string role_;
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
  EXPECT_EQ(hello.hello().name(), "oscillator_node");
  EXPECT_TRUE(hello.hello().capabilities().checkpoint());
  // Configure: the node parses its own section and reports its mass (for the partner's exact
  // solution) and what it reads and writes.
  send(configure_envelope());
  const auto configured = receive();
  ASSERT_TRUE(configured.has_configured()) << configured.DebugString();
  const auto& report = configured.configured().report();
  EXPECT_EQ(report.values().at("mass_kg"), 1.0);
  EXPECT_EQ(report.values().at("x0_m"), 0.5);
  ASSERT_EQ(report.capabilities().writes_size(), 1);
  EXPECT_EQ(report.capabilities().writes(0), "displacement");
  EXPECT_EQ(report.settings_hash().rfind("fnv1a64:", 0), 0u);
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

TEST_F(NodeSdk, ACommandBeforeConfigureIsAProtocolError) {
  start("dem");
  ASSERT_TRUE(receive().has_hello());
  pb::Envelope init;
  init.mutable_init()->set_window_s(0.01);
  expect_protocol_error(init, "Init before Configure");
}

TEST_F(NodeSdk, ACommandBeforeInitIsAProtocolError) {
  start("dem");
  ASSERT_TRUE(receive().has_hello());
  configure();
  pb::Envelope adv;
  adv.mutable_advance()->set_substeps(1);
  expect_protocol_error(adv, "Advance before Init");
}

// A setting the node's schema does not have: an Error CONFIG at the line and column of the
// user's file (the section is cut out with its line breaks kept), with "did you mean".
TEST_F(NodeSdk, ABadSettingIsAConfigErrorAtItsLineInTheSceneFile) {
  start("dem");
  ASSERT_TRUE(receive().has_hello());
  std::string text = read_file(test::source("configs/oscillators/scene.textproto"));
  const std::size_t at = text.find("mass_kg: 1.0");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 7, "mass_kgs");
  const std::size_t line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(at), '\n');
  send(configure_envelope(text));
  const auto err = receive();
  ASSERT_TRUE(err.has_error());
  EXPECT_EQ(err.error().code(), pb::Error::CONFIG);
  EXPECT_NE(err.error().message().find(fmt::format("scene.textproto:{}:", line)), std::string::npos) << err.error().message();
  EXPECT_NE(err.error().message().find("unknown field 'mass_kgs'"), std::string::npos) << err.error().message();
  EXPECT_NE(err.error().message().find("did you mean 'mass_kg'?"), std::string::npos) << err.error().message();
  EXPECT_EQ(done_.get(), 2);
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
