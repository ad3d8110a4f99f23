// Replay's comparison (docs/journal.md §6): each reply of the live node against the one the
// journal recorded, bit for bit, in order; the first divergence stops the run (exit 1).
#pragma once

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "quicksand/error.hpp"
#include "quicksand/journal.hpp"
#include "run.hpp"
#include "session.hpp"

namespace qs::coord {

class ReplayComparator {
 public:
  ReplayComparator(const ReplaySetup& setup)
      : live_(setup.live),
        expected_(
            journal::replies_of(setup.recorded, static_cast<std::uint32_t>(wire::to_wire(setup.live)))) {}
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
    const FieldSet recorded = wire::reply_fields(env, frames, "journal");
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
    ++compared_;
  }
  std::size_t compared() const { return compared_; }
  std::size_t expected() const { return expected_.size(); }

 private:
  [[noreturn]] void fail(const pb::Envelope& env, const std::string& field, const std::string& what) {
    throw RunError(fmt::format("replay, {} node, window {}, iteration {}", role_name(live_), env.window(),
                               env.iteration()),
                   fmt::format("first divergence in {} of {}, {}", wire::body_name(env), field, what),
                   "replay expects the live node to reproduce its recorded replies bit for bit",
                   "if a parameter was changed on purpose this is the expected answer; otherwise "
                   "look for uninitialised memory, unordered reductions or time-dependent code");
  }
  Role live_;
  std::vector<const journal::pb::Record*> expected_;
  std::size_t next_ = 0, compared_ = 0;
};

}  // namespace qs::coord
