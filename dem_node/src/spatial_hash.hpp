// The DEM's spatial hash: cubic cells of side h from an origin, hashed into a power-of-two table
// of buckets (Teschner et al. 2003), each bucket a chain of the entries filed under its cells.
// Memory is O(entries) however far apart the points are; cells that share a bucket only cost
// extra distance checks, which the callers do anyway. Two callers: the neighbour lists
// (system_neighbors.cpp: every grain under the cell of its centre, 14 cells searched per grain)
// and insertion's overlap checks (insertion/overlap_grid.cpp: the grains near a region, the new
// ones added one by one as they are placed, 27 cells searched per try).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "quicksand/error.hpp"
#include "vec3.hpp"

namespace qs::dem {

class SpatialHash {
 public:
  // The grid: cells of side 1 / inv_h from `origin`, cell coordinates clamped to [lo[a], hi[a]]
  // along axis a.
  void set_grid(const Vec3& origin, double inv_h, const double (&lo)[3], const double (&hi)[3]) {
    origin_ = origin;
    inv_h_ = inv_h;
    for (int a = 0; a < 3; ++a) {
      lo_[a] = lo[a];
      hi_[a] = hi[a];
    }
  }

  // Empties the table: at least `min_buckets` buckets (the next power of two), room for `entries`
  // entries. Storage is kept from one call to the next.
  void clear(std::size_t min_buckets, std::size_t entries) {
    QS_ASSERT(entries < static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()));
    std::size_t buckets = 1;
    while (buckets < min_buckets) buckets *= 2;
    head_.assign(buckets, -1);
    mask_ = buckets - 1;
    next_.clear();
    item_.clear();
    next_.reserve(entries);
    item_.reserve(entries);
  }

  // The cell coordinate of c along axis a: floor((c - origin) / h), clamped (a coordinate that is
  // not finite gives the low end). Far-away points are clamped together into the end cells, where
  // the distance checks tell them apart.
  std::int64_t coord(double c, int a) const {
    const double f = std::floor((c - origin_[a]) * inv_h_);
    if (!(f > lo_[a])) return static_cast<std::int64_t>(lo_[a]);
    if (!(f < hi_[a])) return static_cast<std::int64_t>(hi_[a]);
    return static_cast<std::int64_t>(f);
  }

  // The bucket of cell (i, j, k): the coordinates times three odd 64-bit constants, xor-ed, the
  // high bits folded down, masked to the table.
  std::size_t bucket(std::int64_t i, std::int64_t j, std::int64_t k) const {
    std::uint64_t h = static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4Full;
    h ^= static_cast<std::uint64_t>(k) * 0x165667B19E3779F9ull;
    h ^= h >> 29;
    return static_cast<std::size_t>(h) & mask_;
  }

  // Files `item` under bucket b.
  void file(std::size_t b, std::int32_t item) {
    next_.push_back(head_[b]);
    item_.push_back(item);
    head_[b] = static_cast<std::int32_t>(next_.size() - 1);
  }

  // Calls f(item) for each entry of bucket b, the last filed first.
  template <class F>
  void for_each(std::size_t b, F&& f) const {
    for (std::int32_t e = head_[b]; e >= 0; e = next_[static_cast<std::size_t>(e)]) f(item_[static_cast<std::size_t>(e)]);
  }
  // Calls f(item) for the entries of bucket b, the last filed first, until f returns true;
  // returns whether it did.
  template <class F>
  bool any_of(std::size_t b, F&& f) const {
    for (std::int32_t e = head_[b]; e >= 0; e = next_[static_cast<std::size_t>(e)])
      if (f(item_[static_cast<std::size_t>(e)])) return true;
    return false;
  }

 private:
  Vec3 origin_;
  double inv_h_ = 1;
  double lo_[3] = {0, 0, 0}, hi_[3] = {0, 0, 0};
  std::vector<std::int32_t> head_, next_, item_;
  std::size_t mask_ = 0;
};

}  // namespace qs::dem
