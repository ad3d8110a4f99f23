// Random placement fully inside an upright cylinder: axis along +z from base_centre_m, radius_m,
// height_m.
#pragma once

#include "region.hpp"

namespace qs::dem {

class CylinderRegion final : public RandomRegion {
 public:
  CylinderRegion(const Vec3& base_centre_m, double radius_m, double height_m)
      : base_centre_m_(base_centre_m), radius_m_(radius_m), height_m_(height_m) {}
  Kind kind() const override { return Kind::cylinder; }
  const char* keyword() const override { return "cylinder"; }
  double volume_m3() const override;
  void bounds(Vec3& lo, Vec3& hi) const override;
  bool candidate(Rng& rng, double r, Vec3& x) const override;
  bool holds(const Vec3& c) const override;
  double radius_m() const { return radius_m_; }
  double height_m() const { return height_m_; }

 private:
  Vec3 base_centre_m_;
  double radius_m_, height_m_;
};

}  // namespace qs::dem
