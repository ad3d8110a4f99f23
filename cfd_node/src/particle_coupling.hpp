// Particles to cells: the solid volume fraction and the momentum exchange, deposited with one
// set of weights (void_fraction/mapping.hpp), so the force the fluid receives is exactly minus
// the sum of the particles' fluid forces.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "void_fraction/mapping.hpp"

namespace qs::cfd {

struct ParticleDeposit {
  std::vector<double> solid_fraction;  // per cell: sum w V_p / V_cell
  std::vector<double> force_density;   // 3 per cell, N/m^3: what the fluid receives (-sum w F / V_cell)
  std::vector<double> k_density;       // per cell, N s/m^4: sum w beta / V_cell
  Real3 total_force{};                 // sum of the particles' fluid forces that were deposited, N
  std::size_t outside = 0;             // particles whose weights fell outside the grid (not deposited)
};

// positions: 3 per particle; radii: 1; forces: 3 per particle or empty; betas: 1 or empty.
void deposit_particles(const Grid& g, const VoidFractionMapping& m, std::span<const double> positions,
                       std::span<const double> radii, std::span<const double> forces, std::span<const double> betas,
                       ParticleDeposit& out);

// Porosity from the solid fraction: 1 - solid, never below the floor.
void porosity_from(const ParticleDeposit& d, double floor, std::vector<double>& eps);

}  // namespace qs::cfd
