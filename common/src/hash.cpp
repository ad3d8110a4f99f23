#include "quicksand/hash.hpp"

#include <cstring>

#include <fmt/format.h>

namespace qs {

std::uint64_t fnv1a64(const void* data, std::size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (std::size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}

std::string config_hash_string(std::string_view bytes) {
  return fmt::format("fnv1a64:{:016x}", fnv1a64(bytes.data(), bytes.size()));
}

// h starts at the size; each little-endian 8-byte word w (the tail zero-padded) does
//   h = (h ^ w) * 0x9E3779B97F4A7C15, h ^= h >> 29
// and at the end h ^= h >> 32. Documented in docs/journal.md.
std::uint64_t frame_digest(const void* data, std::size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint64_t h = size;
  std::size_t i = 0;
  for (; i + 8 <= size; i += 8) {
    std::uint64_t w;
    std::memcpy(&w, p + i, 8);
    h = (h ^ w) * 0x9E3779B97F4A7C15ULL;
    h ^= h >> 29;
  }
  if (i < size) {
    std::uint64_t w = 0;
    std::memcpy(&w, p + i, size - i);
    h = (h ^ w) * 0x9E3779B97F4A7C15ULL;
    h ^= h >> 29;
  }
  h ^= h >> 32;
  return h;
}

}  // namespace qs
