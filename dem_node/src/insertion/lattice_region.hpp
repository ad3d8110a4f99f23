// A simple cubic lattice: origin + spacing (i, j, k), i < nx, j < ny, k < nz, i fastest; every
// grain's diameter is drawn from the insertion's size.
#pragma once

#include "region.hpp"

namespace qs::dem {

class LatticeRegion final : public GivenRegion {
 public:
  LatticeRegion(const Vec3& origin_m, double spacing_m, std::uint32_t nx, std::uint32_t ny, std::uint32_t nz)
      : origin_m_(origin_m), spacing_m_(spacing_m), nx_(nx), ny_(ny), nz_(nz) {}
  Kind kind() const override { return Kind::lattice; }
  const char* keyword() const override { return "lattice"; }
  double volume_m3() const override;
  std::uint64_t places() const override { return static_cast<std::uint64_t>(nx_) * ny_ * nz_; }
  std::vector<NewParticle> grains(const SizeSpec& size, Rng& size_rng, const Vec3& velocity) const override;
  std::string name_of(std::size_t n, const NewParticle& p) const override;

 private:
  Vec3 origin_m_;
  double spacing_m_;
  std::uint32_t nx_, ny_, nz_;
};

}  // namespace qs::dem
