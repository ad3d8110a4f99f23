// Buffer: an immutable, shared run of bytes. A received ZeroMQ frame becomes a Buffer without a
// copy, and a Buffer is sent without a copy, so the coordinator forwards large particle arrays
// from one node to the other without touching them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace qs {

class Buffer {
 public:
  Buffer() = default;
  // Takes ownership of the bytes.
  explicit Buffer(std::vector<std::uint8_t> bytes);
  explicit Buffer(std::string bytes);
  // Shares an owner that keeps [data, data + size) alive.
  Buffer(std::shared_ptr<const void> owner, const std::uint8_t* data, std::size_t size)
      : owner_(std::move(owner)), data_(data), size_(size) {}
  Buffer(const Buffer&) = default;
  Buffer& operator=(const Buffer&) = default;
  // A moved-from Buffer is empty (not a view of bytes it no longer keeps alive).
  Buffer(Buffer&& o) noexcept : owner_(std::move(o.owner_)), data_(o.data_), size_(o.size_) {
    o.data_ = nullptr;
    o.size_ = 0;
  }
  Buffer& operator=(Buffer&& o) noexcept {
    if (this != &o) {
      owner_ = std::move(o.owner_);
      data_ = o.data_;
      size_ = o.size_;
      o.data_ = nullptr;
      o.size_ = 0;
    }
    return *this;
  }

  static Buffer copy_of(const void* data, std::size_t size);

  const std::uint8_t* data() const { return data_; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  std::span<const std::uint8_t> bytes() const { return {data_, size_}; }
  std::string_view view() const { return {reinterpret_cast<const char*>(data_), size_}; }
  const std::shared_ptr<const void>& owner() const { return owner_; }

 private:
  std::shared_ptr<const void> owner_;
  const std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
};

// One protocol message: frame 0 is the serialized Envelope, the rest are raw arrays.
using Frames = std::vector<Buffer>;

}  // namespace qs
