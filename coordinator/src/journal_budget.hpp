// How large a run's journal will be, and whether it fits (docs/journal.md, "Size"). The estimate
// is made before anything is written, from the nodes' reports (output_bytes_max: the largest
// output a node sends per window) and the scheme: FULL writes each window's outputs once (a frame
// forwarded to the partner is a reference) and about kRecordBytes of envelope per message.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "quicksand/journal.hpp"
#include "scene.hpp"

namespace qs::coord {

struct JournalEstimate {
  bool known = false;
  std::string unknown_reason;         // why not (a node reports no output_bytes_max)
  double header_bytes = 0;            // the header record: the scene and the schemas
  double window_payload_bytes = 0;    // the outputs of one advance of every node
  double window_record_bytes = 0;     // the envelopes of one advance of every node
  double repeat_payload_bytes = 0;    // what each advance after a window's first adds besides its
                                      // replies: implicit, the accelerated DEM output sent afresh
  std::uint64_t windows = 0;
  std::uint32_t advances_low = 1, advances_high = 1;  // per window: implicit iterations, determinism repeats
  // Bytes of the journal in `mode` with `advances` advances per window.
  double bytes(const journal::Options& mode, std::uint32_t advances) const;
};

JournalEstimate estimate_journal(const ResolvedScene& s, bool check_determinism);

// One line for validate and the run's log: the chosen mode's size, the others', the free space.
std::string describe_journal(const JournalEstimate& e, const journal::Options& mode, const std::string& path);

// Refuses (ConfigError, exit 2) a journal whose smallest estimate does not fit in the free space
// of the file system that will hold `path`, naming the modes that fit.
void check_journal_fits(const JournalEstimate& e, const journal::Options& mode, const std::string& path);

}  // namespace qs::coord
