#include "quicksand/hash.hpp"

#include <algorithm>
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

// Four independent lanes, so that the multiplications overlap (about 3x the speed of one
// chain). Lane j starts at size + j; the k-th little-endian 8-byte word w (the tail zero-padded
// to a whole word) goes to lane k mod 4:
//   h = (h ^ w) * 0x9E3779B97F4A7C15, h ^= h >> 29
// and the lanes are folded in order: d = lane0; for j = 1..3: d = (d ^ lane_j) * K, d ^= d >> 29;
// finally d ^= d >> 32. Documented in docs/journal.md.
std::uint64_t frame_digest(const void* data, std::size_t size) {
  constexpr std::uint64_t K = 0x9E3779B97F4A7C15ULL;
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint64_t h[4] = {size, size + 1, size + 2, size + 3};
  auto mix = [](std::uint64_t x, std::uint64_t w) {
    x = (x ^ w) * K;
    return x ^ (x >> 29);
  };
  std::size_t i = 0, k = 0;
  for (; i + 32 <= size; i += 32, k += 4) {
    std::uint64_t w[4];
    std::memcpy(w, p + i, 32);
    h[0] = mix(h[0], w[0]);
    h[1] = mix(h[1], w[1]);
    h[2] = mix(h[2], w[2]);
    h[3] = mix(h[3], w[3]);
  }
  for (; i < size; i += 8, ++k) {
    std::uint64_t w = 0;
    std::memcpy(&w, p + i, std::min<std::size_t>(8, size - i));
    h[k % 4] = mix(h[k % 4], w);
  }
  std::uint64_t d = h[0];
  for (int j = 1; j < 4; ++j) d = mix(d, h[j]);
  return d ^ (d >> 32);
}

}  // namespace qs
