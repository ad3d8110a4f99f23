#include "quicksand/journal.hpp"

#include <google/protobuf/descriptor.pb.h>

#include <unistd.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <functional>
#include <limits>
#include <set>

#include <fmt/format.h>

#include "quicksand/config/v1/scene.pb.h"
#include "quicksand/error.hpp"
#include "quicksand/hash.hpp"
#include "quicksand/wire/v1/messages.pb.h"

namespace qs::journal {

Options parse_mode(const std::string& text) {
  Options o;
  if (text == "full")
    o.mode = Mode::full;
  else if (text == "headers")
    o.mode = Mode::headers;
  else if (text.rfind("window:", 0) == 0) {
    o.mode = Mode::window;
    std::uint32_t k = 0;
    const char* b = text.c_str() + 7;
    const char* e = text.c_str() + text.size();
    const auto [ptr, err] = std::from_chars(b, e, k);
    if (err != std::errc() || ptr != e || k == 0)
      throw ConfigError("--journal-mode " + text, "K must be a whole number from 1 to 4294967295",
                        "window:K keeps the last K windows", "write e.g. window:5");
    o.window_k = static_cast<std::uint32_t>(k);
  } else {
    throw ConfigError("--journal-mode " + text, "unknown journal mode",
                      "the modes are full, headers and window:K", "write one of them");
  }
  return o;
}

void add_descriptors(pb::Header* header) {
  std::set<std::string> done;
  std::vector<const google::protobuf::FileDescriptor*> todo{
      ::quicksand::wire::v1::Envelope::descriptor()->file(),
      ::quicksand::config::v1::Scene::descriptor()->file(), pb::Record::descriptor()->file()};
  // Dependencies first, as FileDescriptorSet readers expect.
  std::vector<const google::protobuf::FileDescriptor*> order;
  std::function<void(const google::protobuf::FileDescriptor*)> visit =
      [&](const google::protobuf::FileDescriptor* f) {
        if (!done.insert(f->name()).second) return;
        for (int i = 0; i < f->dependency_count(); ++i) visit(f->dependency(i));
        order.push_back(f);
      };
  for (const auto* f : todo) visit(f);
  for (const auto* f : order) f->CopyTo(header->mutable_descriptors()->add_file());
}

Writer::Writer(const std::string& path, Options options, pb::Header header) : path_(path), options_(options) {
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_)
    throw ConfigError("--journal " + path, "cannot create the journal file",
                      "the journal's folder must exist and be writable", "pick another path");
  std::fwrite(kMagic, 1, kMagicSize, file_);
  header.set_mode(options.mode == Mode::full      ? pb::FULL
                  : options.mode == Mode::headers ? pb::HEADERS
                                                  : pb::WINDOW);
  header.set_window_k(options.window_k);
  pb::Record r;
  *r.mutable_header() = std::move(header);
  write(r);
}

Writer::~Writer() {
  if (file_) std::fclose(file_);
}

namespace {
std::size_t put_varint(std::uint64_t v, unsigned char* out) {
  std::size_t n = 0;
  while (v >= 0x80) {
    out[n++] = static_cast<unsigned char>(v | 0x80);
    v >>= 7;
  }
  out[n++] = static_cast<unsigned char>(v);
  return n;
}
// Frames smaller than this are cheap to write again; larger ones are looked up.
constexpr std::size_t kRefMin = 4096;
constexpr std::size_t kSeenMax = 16;  // about two messages of particle fields
}  // namespace

void Writer::write(const pb::Record& r, const std::vector<const Buffer*>& frames) {
  std::string bytes;
  r.SerializeToString(&bytes);
  // Each frame is field 7 (bytes): tag 0x3a, varint length, the bytes. Protobuf readers accept
  // repeated fields after the others, so the record parses as if they had been serialized in.
  std::vector<std::array<unsigned char, 11>> heads(frames.size());
  std::vector<std::size_t> head_len(frames.size());
  std::uint64_t total = bytes.size();
  for (std::size_t i = 0; i < frames.size(); ++i) {
    heads[i][0] = 0x3a;
    head_len[i] = 1 + put_varint(frames[i]->size(), heads[i].data() + 1);
    total += head_len[i] + frames[i]->size();
  }
  // Protobuf parses messages under 2 GiB only; a larger record could be written but not read.
  if (total > static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
    throw RunError(
        "journal " + path_, fmt::format("a message of {} bytes does not fit a journal record", total),
        "a journal record is under 2 GiB", "use --journal-mode headers (or none) for runs this large");
  const std::uint32_t n = static_cast<std::uint32_t>(total);
  unsigned char len[4] = {static_cast<unsigned char>(n), static_cast<unsigned char>(n >> 8),
                          static_cast<unsigned char>(n >> 16), static_cast<unsigned char>(n >> 24)};
  const long start = std::ftell(file_);
  bool ok =
      std::fwrite(len, 1, 4, file_) == 4 && std::fwrite(bytes.data(), 1, bytes.size(), file_) == bytes.size();
  for (std::size_t i = 0; ok && i < frames.size(); ++i)
    ok = std::fwrite(heads[i].data(), 1, head_len[i], file_) == head_len[i] &&
         std::fwrite(frames[i]->data(), 1, frames[i]->size(), file_) == frames[i]->size();
  // Hand the record to the kernel now: a crash of this process then loses nothing written.
  ok = ok && std::fflush(file_) == 0;
  if (!ok) {
    // Cut the torn record off, so that the file stays readable up to the last whole record.
    const int err = errno;
    std::clearerr(file_);
    if (start >= 0 && ::ftruncate(::fileno(file_), start) == 0) std::fseek(file_, start, SEEK_SET);
    throw RunError("journal " + path_, std::string("cannot write the journal: ") + std::strerror(err),
                   "the journal's disk must have room", "free space, or run with --journal none");
  }
  if (!r.has_header()) ++records_;
}

const Writer::Seen* Writer::seen(const Buffer& b) const {
  if (b.size() < kRefMin) return nullptr;
  for (const auto& s : seen_)
    if (s.frame.data() == b.data() && s.frame.size() == b.size()) return &s;
  return nullptr;
}

void Writer::record(pb::Direction direction, std::uint32_t role, std::uint64_t window,
                    std::uint32_t iteration, const Frames& frames, double wall_s) {
  pb::Record r;
  r.set_direction(direction);
  r.set_role(role);
  r.set_window(window);
  r.set_iteration(iteration);
  r.set_wall_s(wall_s);
  if (!frames.empty()) r.set_envelope(frames[0].data(), frames[0].size());
  const bool full = options_.mode == Mode::full;
  std::vector<const Buffer*> payload;
  std::vector<Seen> fresh;
  for (std::size_t i = 1; i < frames.size(); ++i) {
    const Buffer& f = frames[i];
    r.add_frame_sizes(f.size());
    const Seen* s = seen(f);
    if (full) {
      if (s) {
        auto* ref = r.add_frame_refs();
        ref->set_frame(static_cast<std::uint32_t>(i));
        ref->set_record(s->record);
        ref->set_source_frame(s->position);
      } else {
        payload.push_back(&f);
        if (f.size() >= kRefMin) fresh.push_back(Seen{f, records_, static_cast<std::uint32_t>(i), 0});
      }
    } else {
      // The same bytes forwarded to the partner keep their digest: computed once.
      const std::uint64_t d = s ? s->digest : frame_digest(f.data(), f.size());
      r.add_frame_digests(d);
      if (!s && f.size() >= kRefMin) fresh.push_back(Seen{f, records_, static_cast<std::uint32_t>(i), d});
    }
  }
  write(r, payload);
  for (auto& s : fresh) seen_.push_back(std::move(s));
  while (seen_.size() > kSeenMax) seen_.pop_front();
  if (options_.mode == Mode::window) {
    pb::Record t = r;
    t.clear_frame_digests();
    for (std::size_t i = 1; i < frames.size(); ++i) t.add_frames(frames[i].data(), frames[i].size());
    t.set_replayed_tail(true);
    tail_.push_back(std::move(t));
    // Keep records of the last K windows only.
    while (!tail_.empty() && tail_.front().window() + options_.window_k <= window) tail_.pop_front();
  }
}

void Writer::flush_tail() {
  for (const auto& r : tail_) write(r);
  tail_.clear();
}

void Writer::finish(const std::string& status, std::uint64_t windows) {
  pb::Record r;
  r.mutable_trailer()->set_status(status);
  r.mutable_trailer()->set_windows(windows);
  write(r);
}

Contents read(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f)
    throw ConfigError(path, "cannot open the journal", "the path must name a journal file", "check the path");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> hold(f, &std::fclose);
  char magic[kMagicSize];
  if (std::fread(magic, 1, kMagicSize, f) != kMagicSize || std::memcmp(magic, kMagic, kMagicSize) != 0)
    throw ConfigError(path, "not a quicksand journal (bad magic bytes)", "a journal starts with QSJOURNAL1",
                      "give a file written by --journal");
  std::fseek(f, 0, SEEK_END);
  const std::uint64_t file_size = static_cast<std::uint64_t>(std::max(0L, std::ftell(f)));
  std::fseek(f, static_cast<long>(kMagicSize), SEEK_SET);
  Contents c;
  bool first = true;
  for (;;) {
    unsigned char len[4];
    const std::size_t got = std::fread(len, 1, 4, f);
    if (got == 0) break;
    if (got < 4) {
      c.truncated = true;
      break;
    }
    const std::uint32_t n = len[0] | (len[1] << 8) | (len[2] << 16) | (std::uint32_t(len[3]) << 24);
    // A length beyond the end of the file is a torn (or damaged) record: do not allocate it.
    const long here = std::ftell(f);
    if (n > static_cast<std::uint32_t>(std::numeric_limits<int>::max()) || here < 0 ||
        static_cast<std::uint64_t>(here) + n > file_size) {
      c.truncated = true;
      break;
    }
    std::string bytes(n, '\0');
    if (std::fread(bytes.data(), 1, n, f) != n) {
      c.truncated = true;
      break;
    }
    pb::Record r;
    if (!r.ParseFromString(bytes)) {
      c.truncated = true;
      break;
    }
    if (first) {
      if (!r.has_header())
        throw ConfigError(path, "the journal has no header record", "the first record is the header",
                          "the file is damaged");
      c.header = r.header();
      first = false;
      continue;
    }
    if (r.has_trailer()) {
      c.finished = true;
      c.status = r.trailer().status();
      continue;
    }
    c.records.push_back(std::move(r));
  }
  if (first)
    throw ConfigError(path, "the journal has no complete header", "the first record is the header",
                      "the run stopped before writing anything");
  // Resolve frame references: every record then holds all of its frames. Referenced frames are
  // always stored in full in their record, so one pass in order suffices.
  for (std::size_t k = 0; k < c.records.size(); ++k) {
    pb::Record& r = c.records[k];
    if (r.frame_refs_size() == 0) continue;
    std::vector<std::string> all(static_cast<std::size_t>(r.frame_sizes_size()));
    std::vector<bool> is_ref(all.size(), false);
    bool bad = r.frames_size() + r.frame_refs_size() != r.frame_sizes_size();
    for (const auto& ref : r.frame_refs()) {
      if (bad) break;
      // Unsigned comparisons throughout: the indices come from the file.
      if (ref.frame() == 0 || ref.frame() > all.size() || is_ref[ref.frame() - 1] || ref.record() >= k) {
        bad = true;
        break;
      }
      const pb::Record& src = c.records[ref.record()];
      if (ref.source_frame() == 0 || ref.source_frame() > static_cast<std::uint32_t>(src.frames_size())) {
        bad = true;
        break;
      }
      all[ref.frame() - 1] = src.frames(static_cast<int>(ref.source_frame() - 1));
      is_ref[ref.frame() - 1] = true;
    }
    if (bad) {
      c.truncated = true;
      c.records.resize(k);
      return c;
    }
    int next = 0;
    for (std::size_t i = 0; i < all.size(); ++i)
      if (!is_ref[i]) all[i] = r.frames(next++);
    r.clear_frames();
    r.clear_frame_refs();
    for (auto& f : all) r.add_frames(std::move(f));
  }
  return c;
}

std::vector<const pb::Record*> replies_of(const Contents& c, std::uint32_t role,
                                          ::quicksand::wire::v1::Hello* hello) {
  std::vector<const pb::Record*> out;
  for (const auto& r : c.records) {
    if (r.direction() != pb::FROM_NODE || r.role() != role) continue;
    ::quicksand::wire::v1::Envelope env;
    env.ParseFromString(r.envelope());
    if (env.has_hello()) {
      if (hello) *hello = env.hello();
      continue;
    }
    out.push_back(&r);
  }
  return out;
}

Frames frames_of(const pb::Record& r) {
  Frames frames;
  frames.push_back(Buffer(std::string(r.envelope())));
  for (const auto& b : r.frames()) frames.push_back(Buffer(std::string(b)));
  return frames;
}

}  // namespace qs::journal
