// The exchange journal (docs/journal.md). The coordinator appends every message
// it sends or receives; a reader gets every complete record, also after a crash.
//
// File layout: the 11 bytes "QSJOURNAL1\n", then records, each a little-endian uint32 byte
// count followed by a serialized quicksand.journal.v1.Record. The first record carries the
// Header (versions, resolved scene, config hashes, .proto descriptors).
#pragma once

#include <cstdint>
#include <cstdio>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "quicksand/buffer.hpp"
#include "quicksand/journal/v1/journal.pb.h"
#include "quicksand/wire/v1/messages.pb.h"

namespace qs::journal {

namespace pb = ::quicksand::journal::v1;

inline constexpr char kMagic[] = "QSJOURNAL1\n";
inline constexpr std::size_t kMagicSize = sizeof(kMagic) - 1;

enum class Mode { full, headers, window };

struct Options {
  Mode mode = Mode::full;
  std::uint32_t window_k = 0;  // Mode::window: how many windows of full records to keep
};
// "full", "headers", "window:K". Throws ConfigError.
Options parse_mode(const std::string& text);

// The descriptors of the wire and config protos, for the header.
void add_descriptors(pb::Header* header);

class Writer {
 public:
  Writer(const std::string& path, Options options, pb::Header header);
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // One message: direction, role (wire Role number), window, iteration, its frames.
  void record(pb::Direction direction, std::uint32_t role, std::uint64_t window, std::uint32_t iteration,
              const Frames& frames, double wall_s);
  // WINDOW mode: appends the kept full records (the tail) - on failure.
  void flush_tail();
  void finish(const std::string& status, std::uint64_t windows);
  const std::string& path() const { return path_; }

 private:
  // Writes `r` followed by `frames` as its field 7 entries, without copying them.
  void write(const pb::Record& r, const std::vector<const Buffer*>& frames = {});
  struct Seen {  // a large frame written recently: forwarded copies become references
    Buffer frame;
    std::uint64_t record = 0;
    std::uint32_t position = 0;
    std::uint64_t digest = 0;
  };
  const Seen* seen(const Buffer& b) const;
  std::string path_;
  Options options_;
  std::FILE* file_ = nullptr;
  std::deque<pb::Record> tail_;
  std::deque<Seen> seen_;
  std::uint64_t records_ = 0;  // records written after the header
};

struct Contents {
  pb::Header header;
  std::vector<pb::Record> records;  // without the header record; frame references resolved
  bool truncated = false;           // a partial record at the end was dropped
  bool finished = false;            // a trailer was found
  std::string status;               // the trailer's status
};

// Reads every complete record. Throws ConfigError when the file is not a journal.
Contents read(const std::string& path);

// The replies one node (wire role number) sent in a recorded run, in order, without its Hello,
// which goes to `hello` when given. What replay compares with and what replay_node serves.
std::vector<const pb::Record*> replies_of(const Contents& c, std::uint32_t role,
                                          ::quicksand::wire::v1::Hello* hello = nullptr);

// The frames of a FULL (or tail) record, as a message again.
Frames frames_of(const pb::Record& r);

}  // namespace qs::journal
