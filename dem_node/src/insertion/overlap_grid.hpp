// Overlap checks for placing spheres among others, on the DEM's spatial hash (spatial_hash.hpp),
// with cells of side h = 2 r_max (r_max: the largest radius to be placed) from `lo`. A sphere no
// larger than r_max is filed under the cell of its centre; a larger one under every cell its
// bounding box touches (within the cells a query can reach), or, when that is too many cells, in a
// short list checked on every query. A query for a sphere (x, r <= r_max) visits the 27 cells
// around x's cell: any sphere overlapping it has either its centre within h of x (small) or a
// point within r_max of x inside its bounding box (large), so it is found. One try costs O(1).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "../spatial_hash.hpp"
#include "../vec3.hpp"

namespace qs::dem {

class OverlapGrid {
 public:
  // Grid over the box [lo, hi] that new centres lie in. Existing grains that cannot reach a new
  // sphere in that box are left out. `expected_new`: how many spheres add() may file.
  OverlapGrid(const Vec3& lo, const Vec3& hi, double r_max, const std::vector<Vec3>& ex,
              const std::vector<double>& er, std::size_t expected_new);

  // The index (into the constructor's existing arrays) of a grain that the sphere (x, r) overlaps,
  // -2 for an overlap with a sphere placed by add(), or -1 for none (touching is no overlap).
  std::int64_t overlap(const Vec3& x, double r) const;

  // Files a new sphere (r <= r_max).
  void add(const Vec3& x, double r) {
    const auto item = static_cast<std::uint32_t>(x_.size());
    x_.push_back(x);
    r_.push_back(r);
    origin_.push_back(-2);
    hash_.add(bucket_of(x), item);
  }

 private:
  static constexpr std::int64_t kMaxStampedCells = 512;

  std::size_t bucket_of(const Vec3& x) const {
    return hash_.bucket(hash_.coord(x.x, 0), hash_.coord(x.y, 1), hash_.coord(x.z, 2));
  }

  SpatialHash hash_;
  std::int64_t ncell_[3] = {1, 1, 1};
  std::vector<Vec3> x_;
  std::vector<double> r_;
  std::vector<std::int64_t> origin_;  // existing index, or -2 for an added sphere
  std::vector<std::uint32_t> large_;
};

}  // namespace qs::dem
