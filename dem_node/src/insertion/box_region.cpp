#include "box_region.hpp"
#include "no_fma.hpp"  // last: no fused multiply-adds from here on

namespace qs::dem {

double BoxRegion::volume_m3() const {
  const Vec3 e = max_m_ - min_m_;
  return e.x * e.y * e.z;
}

void BoxRegion::bounds(Vec3& lo, Vec3& hi) const {
  lo = min_m_;
  hi = max_m_;
}

// Three draws: x, y, z, each uniform in the range that keeps the sphere inside.
bool BoxRegion::candidate(Rng& rng, double r, Vec3& x) const {
  x.x = rng.uniform(min_m_.x + r, max_m_.x - r);
  x.y = rng.uniform(min_m_.y + r, max_m_.y - r);
  x.z = rng.uniform(min_m_.z + r, max_m_.z - r);
  return true;
}

bool BoxRegion::holds(const Vec3& c) const {
  return c.z >= min_m_.z && c.z <= max_m_.z && c.x >= min_m_.x && c.x <= max_m_.x && c.y >= min_m_.y &&
         c.y <= max_m_.y;
}

}  // namespace qs::dem
