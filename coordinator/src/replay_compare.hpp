// Replay's comparisons (docs/journal.md §6, §6b): each reply of the live node against the one the
// journal recorded, in order. RecordedSequence holds the recorded replies and checks that the live
// node's follow them (kind, window, iteration): a departure stops the run (exit 1). What it then
// compares is its subclass's: ReplayComparator (here) bit for bit, where the first difference stops
// the run too; SwapComparator (swap_compare.hpp) field by field, with figures of how far apart the
// two are, and no stop.
#pragma once

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "quicksand/error.hpp"
#include "quicksand/journal.hpp"
#include "run.hpp"
#include "session.hpp"

namespace qs::coord {

class RecordedSequence {
 public:
  explicit RecordedSequence(const ReplaySetup& setup)
      : live_(setup.live),
        expected_(
            journal::replies_of(setup.recorded, static_cast<std::uint32_t>(wire::to_wire(setup.live)))) {}
  virtual ~RecordedSequence() = default;

  // One reply of any node (the session's observer): the live node's is checked against the next
  // recorded one, the replay node's pass.
  void check(const NodeSlot& slot, const Reply& live) {
    if (slot.role != live_) return;
    if (next_ >= expected_.size())
      fail(live.env, "<sequence>",
           fmt::format("the live node sent {} after the recorded run ended", wire::body_name(live.env)));
    const journal::pb::Record& rec = *expected_[next_++];
    const Frames frames = journal::frames_of(rec);
    const pb::Envelope env = wire::decode_envelope(frames, "journal");
    if (env.body_case() != live.env.body_case() || env.window() != live.env.window() ||
        env.iteration() != live.env.iteration())
      fail(live.env, "<sequence>",
           fmt::format("the live node sent {} (window {}, iteration {}), the journal has {} "
                       "(window {}, iteration {})",
                       wire::body_name(live.env), live.env.window(), live.env.iteration(),
                       wire::body_name(env), env.window(), env.iteration()));
    compare(slot, live, env, wire::reply_fields(env, frames, "journal"));
    ++compared_;
  }
  std::size_t compared() const { return compared_; }
  std::size_t expected() const { return expected_.size(); }

  // Writes the comparison's part of summary.json (and its files in `out`), whatever the end.
  virtual void summarise(const std::filesystem::path& /*out*/, nlohmann::ordered_json& /*summary*/) const {}
  // Prints the result of a replay that ended in order; `up_to`: the recording was cut short and
  // was replayed up to the end of this many windows.
  virtual void print_result(std::optional<std::uint64_t> up_to) const = 0;

  // Set by the run: the windows in which the live node's data would have ended an implicit window
  // at another iteration than the recording (the scheme follows the recording, scheme.hpp).
  std::uint64_t windows_converged_otherwise = 0;

 protected:
  // A live reply in the recorded sequence against the recorded one (its envelope and fields).
  virtual void compare(const NodeSlot& slot, const Reply& live, const pb::Envelope& recorded,
                       const FieldSet& recorded_fields) = 0;
  virtual std::string rule() const = 0;
  virtual std::string fix() const = 0;
  [[noreturn]] void fail(const pb::Envelope& env, const std::string& field, const std::string& what) const {
    throw RunError(fmt::format("replay, {} node, window {}, iteration {}", role_name(live_), env.window(),
                               env.iteration()),
                   fmt::format("first divergence in {} of {}, {}", wire::body_name(env), field, what), rule(),
                   fix());
  }
  Role live_;

 private:
  std::vector<const journal::pb::Record*> expected_;
  std::size_t next_ = 0, compared_ = 0;
};

// Bit for bit: every field, its time and the Finished metrics; the first difference stops the run.
class ReplayComparator final : public RecordedSequence {
 public:
  using RecordedSequence::RecordedSequence;

  void print_result(std::optional<std::uint64_t> up_to) const override {
    if (up_to)
      std::printf(
          "reproduced: %zu replies of the %s node match the journal bit for bit, up to window %llu "
          "(the journal ends in window %llu)\n",
          compared(), role_name(live_), static_cast<unsigned long long>(*up_to == 0 ? 0 : *up_to - 1),
          static_cast<unsigned long long>(*up_to));
    else
      std::printf("reproduced: %zu replies of the %s node match the journal bit for bit\n", compared(),
                  role_name(live_));
  }

 private:
  void compare(const NodeSlot&, const Reply& live, const pb::Envelope& env,
               const FieldSet& recorded) override {
    if (auto d = first_difference(live.fields, recorded)) {
      if (!d->field.empty() && d->field[0] == '<') fail(live.env, d->field, d->detail);
      fail(live.env, "field '" + d->field + "'",
           fmt::format("index {}: {:.17g} (live) against {:.17g} (recorded), difference {:.3g}", d->index,
                       d->a, d->b, d->a - d->b));
    }
    if (env.has_finished()) {
      const auto& a = live.env.finished().metrics();
      const auto& b = env.finished().metrics();
      if (a.size() != b.size())
        fail(live.env, "<metrics>",
             fmt::format("{} metrics (live) against {} (recorded)", a.size(), b.size()));
      for (int i = 0; i < std::min(a.size(), b.size()); ++i) {
        const double va = a[i].value(), vb = b[i].value();
        // Bit for bit on purpose: replay promises the same bits, and -0.0 is not 0.0 here.
        // A measurement of the machine (wall time, memory) is not a result: only its name counts.
        const bool machine = a[i].machine() || b[i].machine();
        if (a[i].name() != b[i].name() ||
            (!machine && std::memcmp(&va, &vb, 8) != 0))  // NOLINT(bugprone-suspicious-memory-comparison)
          fail(live.env, "metric " + a[i].name(),
               fmt::format("{} = {:.17g} (live) against {:.17g} (recorded)", a[i].name(), a[i].value(),
                           b[i].value()));
      }
    }
  }
  std::string rule() const override {
    return "replay expects the live node to reproduce its recorded replies bit for bit";
  }
  std::string fix() const override {
    return "if a parameter was changed on purpose this is the expected answer; otherwise "
           "look for uninitialised memory, unordered reductions or time-dependent code";
  }
};

}  // namespace qs::coord
