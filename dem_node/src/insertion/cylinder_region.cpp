#include "cylinder_region.hpp"
#include "no_fma.hpp"  // last: no fused multiply-adds from here on

namespace qs::dem {

double CylinderRegion::volume_m3() const {
  return kPi * radius_m_ * radius_m_ * height_m_;
}

void CylinderRegion::bounds(Vec3& lo, Vec3& hi) const {
  lo = base_centre_m_ - Vec3{radius_m_, radius_m_, 0};
  hi = base_centre_m_ + Vec3{radius_m_, radius_m_, height_m_};
}

// Uniform in the disk of radius R - r by rejection from the square (no sin/cos: libm differs
// between platforms), then z: two draws per try of the square, one for z.
bool CylinderRegion::candidate(Rng& rng, double r, Vec3& x) const {
  const double rho = radius_m_ - r;
  double u, v;
  do {
    u = 2.0 * rng.uniform01() - 1.0;
    v = 2.0 * rng.uniform01() - 1.0;
  } while (u * u + v * v > 1.0);
  x.x = base_centre_m_.x + rho * u;
  x.y = base_centre_m_.y + rho * v;
  x.z = rng.uniform(base_centre_m_.z + r, base_centre_m_.z + height_m_ - r);
  const double dx = x.x - base_centre_m_.x, dy = x.y - base_centre_m_.y;
  return dx * dx + dy * dy <= rho * rho;
}

bool CylinderRegion::holds(const Vec3& c) const {
  Vec3 lo, hi;
  bounds(lo, hi);
  const double dx = c.x - base_centre_m_.x, dy = c.y - base_centre_m_.y;
  return c.z >= lo.z && c.z <= hi.z && dx * dx + dy * dy <= radius_m_ * radius_m_;
}

}  // namespace qs::dem
