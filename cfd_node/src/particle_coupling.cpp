#include "particle_coupling.hpp"

#include <algorithm>
#include <numbers>

namespace qs::cfd {

void deposit_particles(const Grid& g, const VoidFractionMapping& m, std::span<const double> positions,
                       std::span<const double> radii, std::span<const double> forces, std::span<const double> betas,
                       ParticleDeposit& out) {
  const std::size_t nc = g.cells(), np = radii.size();
  out.solid_fraction.assign(nc, 0.0);
  out.force_density.assign(3 * nc, 0.0);
  out.k_density.assign(nc, 0.0);
  out.total_force = {};
  out.outside = 0;
  const double inv_v = 1.0 / g.cell_volume();
  std::vector<CellWeight> w;
  for (std::size_t i = 0; i < np; ++i) {
    w.clear();
    const double r = radii[i];
    m.weights(g, {positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]}, r, w);
    if (w.empty()) {
      ++out.outside;
      continue;
    }
    const double vp = 4.0 / 3.0 * std::numbers::pi * r * r * r;
    for (const auto& cw : w) {
      out.solid_fraction[cw.cell] += cw.w * vp * inv_v;
      if (!forces.empty())
        for (int d = 0; d < 3; ++d) out.force_density[3 * cw.cell + d] -= cw.w * forces[3 * i + d] * inv_v;
      if (!betas.empty()) out.k_density[cw.cell] += cw.w * betas[i] * inv_v;
    }
    if (!forces.empty())
      for (int d = 0; d < 3; ++d) out.total_force[d] += forces[3 * i + d];
  }
}

void porosity_from(const ParticleDeposit& d, double floor, std::vector<double>& eps) {
  eps.resize(d.solid_fraction.size());
  for (std::size_t c = 0; c < eps.size(); ++c) eps[c] = std::max(floor, 1.0 - d.solid_fraction[c]);
}

}  // namespace qs::cfd
