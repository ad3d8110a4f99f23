#include "overlap_grid.hpp"

#include <algorithm>
#include <cmath>

#include "quicksand/error.hpp"
#include "no_fma.hpp"  // last: no fused multiply-adds from here on

namespace qs::dem {

OverlapGrid::OverlapGrid(const Vec3& lo, const Vec3& hi, double r_max, const std::vector<Vec3>& ex,
                         const std::vector<double>& er, std::size_t expected_new) {
  QS_ASSERT(r_max > 0 && ex.size() == er.size());
  const double inv_h = 1.0 / (2.0 * r_max);
  double clamp_lo[3], clamp_hi[3];
  for (int a = 0; a < 3; ++a) {
    // Every centre in [lo, hi] has a cell in [0, ncell); queries reach one cell further.
    const double n = std::floor(std::max(0.0, hi[a] - lo[a]) * inv_h) + 1.0;
    QS_ASSERT(n < 1e15);
    ncell_[a] = static_cast<std::int64_t>(n);
    // Far-away coordinates are clamped outside the range any query visits (a wrong cell there
    // can only add candidates, which the exact distance check then discards).
    clamp_lo[a] = -3.0;
    clamp_hi[a] = static_cast<double>(ncell_[a]) + 2.0;
  }
  hash_.set_grid(lo, inv_h, clamp_lo, clamp_hi);
  // Which existing grains matter, and how many table entries they need.
  struct Filed {
    std::size_t j;
    std::int64_t c0[3], c1[3];  // cell range (inclusive) for a large grain
    bool large;
  };
  std::vector<Filed> filed;
  std::size_t entries = 0;
  for (std::size_t j = 0; j < ex.size(); ++j) {
    const double rj = er[j];
    if (!(rj > 0)) continue;
    double gap2 = 0;  // squared distance from the centre to the box
    for (int a = 0; a < 3; ++a) {
      const double c = ex[j][a];
      const double e = c < lo[a] ? lo[a] - c : c > hi[a] ? c - hi[a] : 0.0;
      gap2 += e * e;
    }
    const double reach = rj + r_max;
    if (gap2 >= reach * reach) continue;  // cannot overlap (touching is allowed)
    Filed f{j, {0, 0, 0}, {0, 0, 0}, rj > r_max};
    if (f.large) {
      double cells = 1;  // as a double: the product of three cell counts may exceed int64
      for (int a = 0; a < 3; ++a) {
        // Queries visit cells -1 .. ncell (one beyond the centres' range, which rounding may
        // stretch by one more): file the large grain in that range only.
        f.c0[a] = std::max<std::int64_t>(-2, hash_.coord(ex[j][a] - rj, a));
        f.c1[a] = std::min<std::int64_t>(ncell_[a] + 1, hash_.coord(ex[j][a] + rj, a));
        cells *= static_cast<double>(std::max<std::int64_t>(0, f.c1[a] - f.c0[a] + 1));
      }
      if (cells > static_cast<double>(kMaxStampedCells)) {
        large_.push_back(static_cast<std::uint32_t>(x_.size()));
        f.c1[0] = f.c0[0] - 1;  // file under no cell
      } else {
        entries += static_cast<std::size_t>(cells);
      }
    } else {
      ++entries;
    }
    filed.push_back(f);
    x_.push_back(ex[j]);
    r_.push_back(rj);
    origin_.push_back(static_cast<std::int64_t>(j));
  }
  hash_.clear(std::max<std::size_t>(1024, 2 * (entries + expected_new)), entries, expected_new);
  x_.reserve(x_.size() + expected_new);
  r_.reserve(r_.size() + expected_new);
  // Put in the reverse of the order the grains and cells are listed in (every loop backwards), so
  // that a query meets them last listed first, after the spheres added since, newest first: the
  // order of one chain per bucket (which grain an overlap error names depends on it).
  for (std::size_t i = filed.size(); i-- > 0;) {
    const Filed& f = filed[i];
    const auto item = static_cast<std::uint32_t>(i);
    if (!f.large) {
      hash_.put(bucket_of(x_[i]), item);
      continue;
    }
    if (f.c1[0] < f.c0[0]) continue;  // in the list of large grains
    for (std::int64_t k = f.c1[2]; k >= f.c0[2]; --k)
      for (std::int64_t jj = f.c1[1]; jj >= f.c0[1]; --jj)
        for (std::int64_t ii = f.c1[0]; ii >= f.c0[0]; --ii) hash_.put(hash_.bucket(ii, jj, k), item);
  }
  hash_.seal();
}

std::int64_t OverlapGrid::overlap(const Vec3& x, double r) const {
  const std::int64_t ci = hash_.coord(x.x, 0), cj = hash_.coord(x.y, 1), ck = hash_.coord(x.z, 2);
  std::size_t hit = 0;
  const auto overlaps = [&](std::uint32_t p) {
    const double s = r + r_[p];
    hit = p;
    return norm2(x - x_[hit]) < s * s;
  };
  for (std::int64_t k = ck - 1; k <= ck + 1; ++k)
    for (std::int64_t j = cj - 1; j <= cj + 1; ++j)
      for (std::int64_t i = ci - 1; i <= ci + 1; ++i)
        if (hash_.any_of(hash_.bucket(i, j, k), overlaps)) return origin_[hit];
  for (const std::uint32_t p : large_)
    if (overlaps(p)) return origin_[hit];
  return -1;
}

}  // namespace qs::dem
