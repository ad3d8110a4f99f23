// The DEM's spatial hash: cubic cells of side h from an origin, hashed into a power-of-two table
// of buckets (Teschner et al. 2003). Memory is O(entries) however far apart the points are; cells
// that share a bucket only cost extra distance checks, which the callers do anyway.
//
// Entries are filed in two ways, in this order: many at once (put() each, then seal(): a
// compressed table, the fastest to visit) and then, one by one, entries that queries must find at
// once (add(): a chain per bucket). A query visits a bucket's added entries first, newest first,
// then its sealed ones in the order they were put.
//
// Two callers: the neighbour lists (system_neighbors.cpp: every grain put under the cell of its
// centre, 14 cells searched per grain) and insertion's overlap checks (insertion/overlap_grid.cpp:
// the grains near a region put, the new ones added one by one as they are placed, 27 cells
// searched per try).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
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
  // put() and `added` add() entries. Storage is kept from one call to the next.
  void clear(std::size_t min_buckets, std::size_t entries, std::size_t added = 0) {
    QS_ASSERT(entries + added < static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()));
    std::size_t buckets = 1;
    while (buckets < min_buckets) buckets *= 2;
    mask_ = buckets - 1;
    put_bucket_.clear();
    put_item_.clear();
    put_bucket_.reserve(entries);
    put_item_.reserve(entries);
    start_.clear();
    items_.clear();
    head_.clear();
    next_.clear();
    chain_item_.clear();
    next_.reserve(added);
    chain_item_.reserve(added);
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

  // Files `item` under bucket b, for seal().
  void put(std::size_t b, std::uint32_t item) {
    put_bucket_.push_back(b);
    put_item_.push_back(item);
  }

  // Makes the put() entries the compressed table: a counting sort by bucket, each bucket's entries
  // in the order they were put.
  void seal() {
    const std::size_t buckets = mask_ + 1, n = put_bucket_.size();
    start_.assign(buckets + 1, 0);
    for (const std::size_t b : put_bucket_) ++start_[b];
    for (std::size_t b = 1; b < buckets; ++b) start_[b] += start_[b - 1];  // start_[b]: bucket b's end
    start_[buckets] = static_cast<std::uint32_t>(n);
    items_.resize(n);
    // Each bucket fills from its end down to its start, which start_[b] then holds.
    for (std::size_t e = n; e-- > 0;) items_[--start_[put_bucket_[e]]] = put_item_[e];
  }

  // Files `item` under bucket b after seal(): queries find it from now on.
  void add(std::size_t b, std::uint32_t item) {
    if (head_.empty()) head_.assign(mask_ + 1, -1);
    next_.push_back(head_[b]);
    chain_item_.push_back(item);
    head_[b] = static_cast<std::int32_t>(next_.size() - 1);
  }

  // The sealed entries of bucket b, in the order they were put: all of them for a caller that adds
  // none (the neighbour lists: a plain loop over them is the fastest visit).
  std::span<const std::uint32_t> sealed(std::size_t b) const {
    return {items_.data() + start_[b], items_.data() + start_[b + 1]};
  }

  // Calls f(item) for the entries of bucket b, the added ones newest first, then the sealed ones,
  // until f returns true; returns whether it did.
  template <class F>
  bool any_of(std::size_t b, F&& f) const {
    if (!head_.empty())
      for (std::int32_t e = head_[b]; e >= 0; e = next_[static_cast<std::size_t>(e)])
        if (f(chain_item_[static_cast<std::size_t>(e)])) return true;
    for (std::uint32_t k = start_[b], end = start_[b + 1]; k < end; ++k)
      if (f(items_[k])) return true;
    return false;
  }

 private:
  Vec3 origin_;
  double inv_h_ = 1;
  double lo_[3] = {0, 0, 0}, hi_[3] = {0, 0, 0};
  std::size_t mask_ = 0;
  std::vector<std::size_t> put_bucket_;   // put(): bucket and item of each entry
  std::vector<std::uint32_t> put_item_;
  std::vector<std::uint32_t> start_;      // sealed: bucket b's entries are items_[start_[b] .. start_[b + 1])
  std::vector<std::uint32_t> items_;
  std::vector<std::int32_t> head_, next_;  // added: a chain per bucket (entries into chain_item_), -1 ends it
  std::vector<std::uint32_t> chain_item_;
};

}  // namespace qs::dem
