// replay --swap's comparison (docs/journal.md §6b): a swapped node's replies against the recorded
// node's, given the same inputs (the recorded partner's outputs), reply by reply in the recorded
// sequence. The sequence must be the recorded one (RecordedSequence); the values need not be. Per
// reply that carries fields, items are matched by `ids` when both sides have them, and each field
// gets the count of values compared, max |live - recorded|, the RMS of the difference, the RMS of
// the recorded values and their ratio (the relative RMS). The rows go to swap_differences.csv, the
// worst relative RMS per field and both nodes' Finished metrics to summary.json "swap", and a
// per-window table to stdout.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "replay_compare.hpp"

namespace qs::coord {

// One field of one reply, live against recorded.
struct FieldDifferences {
  std::string field;
  std::uint64_t count = 0;  // values compared (matched items x components)
  double max_abs = 0;       // max |live - recorded| (NaN when a difference is not finite)
  double sum_d2 = 0;        // sum of (live - recorded)^2
  double sum_r2 = 0;        // sum of recorded^2
  std::string note;  // why values were not compared ("live only", "sizes 4 (live) against 3 (recorded)")
  double rms_diff() const;
  double rms_recorded() const;
  double rel_rms() const;  // rms_diff / rms_recorded: 0 when both are 0, inf when only the latter is
};

// One reply that carries fields: Init's Ready or an Advanced.
struct ReplyDifferences {
  std::string reply;  // "Ready" (Init) or "Advanced"
  std::uint64_t window = 0;
  std::uint32_t iteration = 0;
  bool by_id = false;                              // items matched by ids
  std::uint64_t live_only = 0, recorded_only = 0;  // ids on one side only
  double dt_s = 0;                                 // t_s, live - recorded
  std::vector<FieldDifferences> fields;
};

// The differences of two field sets (free, for tests): items matched by ids when both have an
// "ids" field (i64, one component) and the field has one value set per id; else by position when
// the sizes agree; else not compared (a note says why). The ids field itself is no row.
ReplyDifferences field_differences(const FieldSet& live, const FieldSet& recorded);

class SwapComparator final : public RecordedSequence {
 public:
  SwapComparator(const ReplaySetup& setup, std::string swap_scene);
  void summarise(const std::filesystem::path& out, nlohmann::ordered_json& summary) const override;
  void print_result(std::optional<std::uint64_t> up_to) const override;
  const std::vector<ReplyDifferences>& rows() const { return rows_; }

 private:
  void compare(const NodeSlot& slot, const Reply& live, const pb::Envelope& recorded,
               const FieldSet& recorded_fields) override;
  std::string rule() const override;
  std::string fix() const override;

  std::string scene_;
  pb::Hello live_hello_, recorded_hello_;
  NodeReport live_report_, recorded_report_;
  pb::Finished live_finished_, recorded_finished_;
  bool finished_ = false;
  std::vector<ReplyDifferences> rows_;
  // (reply, window, iteration) -> row: the determinism check's repeat of an Advance replaces it.
  std::map<std::tuple<std::string, std::uint64_t, std::uint32_t>, std::size_t> row_of_;
  mutable std::string csv_;  // where summarise() wrote the CSV (for the printed result)
};

}  // namespace qs::coord
