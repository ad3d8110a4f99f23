#include "quicksand/journal.hpp"

#include <google/protobuf/descriptor.pb.h>

#include <cstring>
#include <functional>
#include <set>

#include <fmt/format.h>

#include "quicksand/config/v1/scene.pb.h"
#include "quicksand/error.hpp"
#include "quicksand/hash.hpp"
#include "quicksand/wire/v1/messages.pb.h"

namespace qs::journal {

Options parse_mode(const std::string& text) {
  Options o;
  if (text == "full") o.mode = Mode::full;
  else if (text == "headers") o.mode = Mode::headers;
  else if (text.rfind("window:", 0) == 0) {
    o.mode = Mode::window;
    char* end = nullptr;
    const long k = std::strtol(text.c_str() + 7, &end, 10);
    if (*end != '\0' || k <= 0)
      throw ConfigError("--journal-mode " + text, "K must be a positive whole number",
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
      ::quicksand::config::v1::Scene::descriptor()->file(),
      pb::Record::descriptor()->file()};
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

Writer::Writer(const std::string& path, Options options, pb::Header header)
    : path_(path), options_(options) {
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_)
    throw ConfigError("--journal " + path, "cannot create the journal file",
                      "the journal's folder must exist and be writable", "pick another path");
  std::fwrite(kMagic, 1, kMagicSize, file_);
  header.set_mode(options.mode == Mode::full ? pb::FULL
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

void Writer::write(const pb::Record& r) {
  std::string bytes;
  r.SerializeToString(&bytes);
  const std::uint32_t n = static_cast<std::uint32_t>(bytes.size());
  unsigned char len[4] = {static_cast<unsigned char>(n), static_cast<unsigned char>(n >> 8),
                          static_cast<unsigned char>(n >> 16), static_cast<unsigned char>(n >> 24)};
  std::fwrite(len, 1, 4, file_);
  std::fwrite(bytes.data(), 1, bytes.size(), file_);
  // Hand the record to the kernel now: a crash of this process then loses nothing written.
  std::fflush(file_);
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
  for (std::size_t i = 1; i < frames.size(); ++i) {
    r.add_frame_sizes(frames[i].size());
    if (full) r.add_frames(frames[i].data(), frames[i].size());
    else r.add_frame_digests(frame_digest(frames[i].data(), frames[i].size()));
  }
  write(r);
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
    throw ConfigError(path, "cannot open the journal", "the path must name a journal file",
                      "check the path");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> hold(f, &std::fclose);
  char magic[kMagicSize];
  if (std::fread(magic, 1, kMagicSize, f) != kMagicSize || std::memcmp(magic, kMagic, kMagicSize) != 0)
    throw ConfigError(path, "not a quicksand journal (bad magic bytes)",
                      "a journal starts with QSJOURNAL1", "give a file written by --journal");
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
  return c;
}

Frames frames_of(const pb::Record& r) {
  Frames frames;
  frames.push_back(Buffer(std::string(r.envelope())));
  for (const auto& b : r.frames()) frames.push_back(Buffer(std::string(b)));
  return frames;
}

}  // namespace qs::journal
