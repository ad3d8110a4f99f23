// Shared-memory frames for the ZeroMQ transport on one host (docs/decisions.md §14).
//
// A sender with a shared-memory folder copies each large raw frame into one of its own segments
// (files in that folder, mapped once and recycled) and sends a reference instead of the bytes.
// A receiver maps the segment read-only (once, cached) and sees a Buffer that points into it.
// The coordinator forwards a received reference as a reference, so a node's output reaches its
// partner with one copy in all. A segment is reused only after the coordinator, which holds the
// data as long as any partner may read them, says it has let go (a release message).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace qs::shm {

// Frames of at least this size travel through shared memory.
constexpr std::size_t kMinFrame = 64 * 1024;

class Mapping {
 public:
  Mapping(const std::string& path, std::size_t size, bool writable, bool create);
  ~Mapping();
  Mapping(const Mapping&) = delete;
  Mapping& operator=(const Mapping&) = delete;
  std::uint8_t* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
  int fd_ = -1;
};

// The sender's recycled segments.
class Writer {
 public:
  Writer(std::string dir, std::string prefix) : dir_(std::move(dir)), prefix_(std::move(prefix)) {}
  // Removes its segment files (mappings elsewhere stay valid), so that a node that outlives its
  // coordinator leaves no data in /dev/shm.
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  // Copies the bytes into a free segment (a new one when none fits) and returns its name.
  std::string place(const std::uint8_t* data, std::size_t size);
  void release(const std::string& name);
  std::size_t segments() const { return segs_.size(); }

 private:
  struct Segment {
    std::string name;
    std::unique_ptr<Mapping> map;
    bool busy = false;
  };
  std::string dir_, prefix_;
  std::vector<Segment> segs_;
};

// The receiver's read-only mappings, by segment name.
class Reader {
 public:
  explicit Reader(std::string dir) : dir_(std::move(dir)) {}
  // The mapping of `name`, which must hold at least `size` bytes. Throws PeerError otherwise.
  std::shared_ptr<const Mapping> map(const std::string& name, std::size_t size);

 private:
  std::string dir_;
  std::map<std::string, std::shared_ptr<const Mapping>> maps_;
};

}  // namespace qs::shm
