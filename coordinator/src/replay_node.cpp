// replay_node: serves one role's recorded replies from a journal, so that the other role can run
// (and be debugged) alone, without its expensive partner. Launched by `coordinator replay`; by
// hand: replay_node --connect EP --role cfd --journal JOURNAL.
// It answers each command with the next recorded reply of its role and checks that the command
// is the one the recording had (same kind, window, iteration).
#include <deque>

#include <fmt/format.h>

#include "quicksand/error.hpp"
#include "quicksand/journal.hpp"
#include "quicksand/node.hpp"
#include "quicksand/wire_codec.hpp"

namespace qs {
namespace {

namespace pb = wire::pb;

class ReplayNode final : public Node {
 public:
  ReplayNode(Role role, const std::string& path) : role_(role) {
    contents_ = journal::read(path);
    replies_ = journal::replies_of(contents_, static_cast<std::uint32_t>(wire::to_wire(role)), &hello_);
    if (contents_.header.mode() != journal::pb::FULL)
      throw ConfigError(path, "the journal holds no payloads", "replay needs --journal-mode full",
                        "record the run again with --journal-mode full");
  }

  NodeInfo info() const override {
    NodeInfo i;
    i.role = role_;
    i.name = "replay_node";
    i.version = QS_VERSION;
    i.capabilities.checkpoint = true;
    i.capabilities.deterministic = true;
    for (const auto& r : hello_.capabilities().reads()) i.capabilities.reads.push_back(r);
    for (const auto& w : hello_.capabilities().writes()) i.capabilities.writes.push_back(w);
    return i;
  }

  NodeReport configure(const ConfigureRequest&) override {
    return wire::report_from_wire(next(pb::Envelope::kConfigured, 0, 0, "Configure").first.configured().report());
  }
  FieldSet init(const InitInfo&) override { return next(pb::Envelope::kReady, 0, 0, "Init").second; }

  AdvanceResult advance(const AdvanceRequest& r) override {
    AdvanceResult out;
    out.output = next(pb::Envelope::kAdvanced, r.window, r.iteration, "Advance").second;
    return out;
  }
  std::vector<std::uint8_t> save_state() override {
    next(pb::Envelope::kReady, -1, -1, "SaveState");
    return {};
  }
  void restore_state(const std::vector<std::uint8_t>&) override {
    next(pb::Envelope::kReady, -1, -1, "RestoreState");
  }
  void write_output(const std::string&, std::uint64_t) override {
    next(pb::Envelope::kReady, -1, -1, "WriteOutput");
  }
  std::vector<NodeMetric> finish() override {
    auto [env, _] = next(pb::Envelope::kFinished, -1, -1, "Shutdown");
    std::vector<NodeMetric> m;
    for (const auto& pm : env.finished().metrics())
      m.push_back({pm.name(), pm.value(),
                   pm.reduce() == pb::Metric::MAX   ? NodeMetric::Reduce::max
                   : pm.reduce() == pb::Metric::SUM ? NodeMetric::Reduce::sum
                                                    : NodeMetric::Reduce::none,
                   pm.machine()});
    return m;
  }

 private:
  // The next recorded reply; it must be of kind `expect` (and, for Advance, the same window and
  // iteration), or the run has left the recording.
  std::pair<pb::Envelope, FieldSet> next(pb::Envelope::BodyCase expect, long long window, long long it,
                                         const char* command) {
    if (at_ >= replies_.size())
      throw RunError(fmt::format("replay_node ({})", role_name(role_)),
                     fmt::format("the run sent {} after the recording of this role ended", command),
                     "the replay node serves the recorded replies in order",
                     "the live node's run differs from the recorded one; see the coordinator's report");
    const journal::pb::Record& rec = *replies_[at_++];
    Frames frames = journal::frames_of(rec);
    pb::Envelope env = wire::decode_envelope(frames, "journal");
    if (env.body_case() != expect || (window >= 0 && (static_cast<long long>(env.window()) != window ||
                                                      static_cast<long long>(env.iteration()) != it)))
      throw RunError(fmt::format("replay_node ({})", role_name(role_)),
                     fmt::format("the run sent {} (window {}, iteration {}); the recording's next reply is "
                                 "{} (window {}, iteration {})",
                                 command, window, it, wire::body_name(env), env.window(), env.iteration()),
                     "the replay node serves the recorded replies in order",
                     "the live node's run differs from the recorded one; see the coordinator's report");
    return {env, wire::reply_fields(env, frames, "journal")};
  }

  Role role_;
  journal::Contents contents_;
  pb::Hello hello_;
  std::vector<const journal::pb::Record*> replies_;
  std::size_t at_ = 0;
};

std::unique_ptr<Node> make(const NodeArgs& args) {
  std::string journal;
  for (std::size_t i = 0; i + 1 < args.extra.size(); ++i)
    if (args.extra[i] == "--journal") journal = args.extra[i + 1];
  if (journal.empty())
    throw ConfigError("command line", "replay_node needs --journal FILE",
                      "it serves the replies recorded in a journal", "add --journal FILE");
  return std::make_unique<ReplayNode>(args.role == "dem" ? Role::dem : Role::cfd, journal);
}

}  // namespace
}  // namespace qs

int main(int argc, char** argv) {
  return qs::node_main(argc, argv, "replay_node", &qs::make);
}
