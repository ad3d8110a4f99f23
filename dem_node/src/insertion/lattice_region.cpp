#include "lattice_region.hpp"

#include <fmt/format.h>
#include "no_fma.hpp"  // last: no fused multiply-adds from here on

namespace qs::dem {

double LatticeRegion::volume_m3() const {
  const double s = spacing_m_;
  return s * s * s * static_cast<double>(places());
}

std::vector<NewParticle> LatticeRegion::grains(const SizeSpec& size, Rng& size_rng, const Vec3& velocity) const {
  std::vector<NewParticle> out;
  out.reserve(places());
  for (std::uint32_t k = 0; k < nz_; ++k)
    for (std::uint32_t j = 0; j < ny_; ++j)
      for (std::uint32_t i = 0; i < nx_; ++i) {
        NewParticle p;
        p.radius = 0.5 * size.sample_diameter(size_rng);
        p.x = {origin_m_.x + spacing_m_ * i, origin_m_.y + spacing_m_ * j, origin_m_.z + spacing_m_ * k};
        p.v = velocity;
        out.push_back(p);
      }
  return out;
}

std::string LatticeRegion::name_of(std::size_t n, const NewParticle&) const {
  return fmt::format("lattice site {}", n);
}

}  // namespace qs::dem
