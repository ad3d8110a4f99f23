// Plain byte serialisation of trivially copyable values, vectors of them and strings: the one
// byte writer and reader of the tree, for the nodes' saved states (dem_node's system and insertion
// progress, cfd_node's solver and adapter). Save then restore must give the same bits, so values
// are copied as they are in memory, never printed and parsed.
//
// Layout: a value is its sizeof(T) bytes as in memory (little-endian: this header refuses another
// machine); a vector or a string is its element count as a uint64, then its elements' bytes. These
// bytes are in state files and journals: a change here changes them.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

namespace qs {

static_assert(std::endian::native == std::endian::little,
              "saved states are little-endian; a big-endian port must swap bytes here");

// Appends to a byte vector.
class ByteWriter {
 public:
  explicit ByteWriter(std::vector<std::uint8_t>& out) : out_(out) {}
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* b = reinterpret_cast<const std::uint8_t*>(&v);
    out_.insert(out_.end(), b, b + sizeof(T));
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    pod(static_cast<std::uint64_t>(v.size()));
    const auto* b = reinterpret_cast<const std::uint8_t*>(v.data());
    out_.insert(out_.end(), b, b + v.size() * sizeof(T));
  }
  void str(const std::string& s) {
    pod(static_cast<std::uint64_t>(s.size()));
    out_.insert(out_.end(), s.begin(), s.end());
  }

 private:
  std::vector<std::uint8_t>& out_;
};

// Reads [begin, end) front to back. A read that needs more bytes than remain calls `truncated`,
// which is expected to throw the caller's own error. Without it (or if it returns), that read
// and every later one give zeros (an empty vector or string) and ok() turns false, so a caller
// can read a whole record and check once.
class ByteReader {
 public:
  using Truncated = void (*)();
  ByteReader(const std::uint8_t* begin, const std::uint8_t* end, Truncated truncated = nullptr)
      : cur_(begin), end_(end), truncated_(truncated) {}
  explicit ByteReader(const std::vector<std::uint8_t>& bytes, Truncated truncated = nullptr)
      : ByteReader(bytes.data(), bytes.data() + bytes.size(), truncated) {}

  template <class T>
  void pod(T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (!take(sizeof(T))) {
      v = T{};
      return;
    }
    std::memcpy(&v, cur_, sizeof(T));
    cur_ += sizeof(T);
  }
  template <class T>
  T pod() {
    T v{};
    pod(v);
    return v;
  }
  // Resizes v to the count read.
  template <class T>
  void vec(std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    std::uint64_t n = 0;
    pod(n);
    if (!ok_ || n > remaining() / sizeof(T)) {
      v.clear();
      fail();
      return;
    }
    v.resize(n);
    raw(v.data(), n * sizeof(T));
  }
  std::string str() {
    std::uint64_t n = 0;
    pod(n);
    if (!ok_ || n > remaining()) {
      fail();
      return {};
    }
    std::string s(reinterpret_cast<const char*>(cur_), n);
    cur_ += n;
    return s;
  }
  // The next n bytes into dst (a caller that knows the size itself).
  void raw(void* dst, std::size_t n) {
    if (!take(n)) return;
    if (n) std::memcpy(dst, cur_, n);
    cur_ += n;
  }

  bool ok() const { return ok_; }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - cur_); }
  const std::uint8_t* position() const { return cur_; }

 private:
  bool take(std::size_t n) {
    if (ok_ && remaining() >= n) return true;
    fail();
    return false;
  }
  void fail() {
    if (truncated_) truncated_();
    ok_ = false;
  }

  const std::uint8_t* cur_;
  const std::uint8_t* end_;
  Truncated truncated_;
  bool ok_ = true;
};

}  // namespace qs
