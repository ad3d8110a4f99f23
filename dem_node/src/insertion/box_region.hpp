// Random placement fully inside an axis-aligned box min_m .. max_m.
#pragma once

#include "region.hpp"

namespace qs::dem {

class BoxRegion final : public RandomRegion {
 public:
  BoxRegion(const Vec3& min_m, const Vec3& max_m) : min_m_(min_m), max_m_(max_m) {}
  Kind kind() const override { return Kind::box; }
  const char* keyword() const override { return "box"; }
  double volume_m3() const override;
  void bounds(Vec3& lo, Vec3& hi) const override;
  bool candidate(Rng& rng, double r, Vec3& x) const override;
  bool holds(const Vec3& c) const override;
  const Vec3& min_m() const { return min_m_; }
  const Vec3& max_m() const { return max_m_; }

 private:
  Vec3 min_m_, max_m_;
};

}  // namespace qs::dem
