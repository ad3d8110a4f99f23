// A fluid node's CELL_FIELDS as a DEM node reads them at a grain (docs/coupling.md §2): porosity,
// mixture density, viscosity, fluid velocity and (for MODEL_A drag laws) the pressure gradient,
// interpolated trilinearly between cell centres, constant beyond the outer centres and along a
// direction of one cell. Shared by dem_node and lammps_dem_node, so that both solvers see the
// same fluid at the same point, to the bit.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "quicksand/fields.hpp"

namespace qs::closures {

struct CellSample {
  double porosity = 1, density = 0, viscosity = 0;
  double velocity[3] = {0, 0, 0};
  double pressure_gradient[3] = {0, 0, 0};
};

class CellFields {
 public:
  // Takes a window's CELL_FIELDS; `needs_pressure_gradient` for MODEL_A laws, `law` names the
  // drag law in messages. Throws PeerError (at `where`) when a field is missing or does not fit
  // the grid.
  void set(const FieldSet& cells, bool needs_pressure_gradient, const std::string& law, const std::string& where);
  bool has_fields() const { return have_; }
  const Grid& grid() const { return grid_; }

  // The fluid at (x, y, z); the defaults of CellSample before any fields came.
  CellSample sample(double x, double y, double z) const {
    CellSample s;
    if (!have_) return s;
    std::int64_t i0[3], i1[3];
    double w1[3];
    const double xs[3] = {x, y, z};
    for (int d = 0; d < 3; ++d) {
      const std::int64_t n = grid_.dims[d];
      const double q = (xs[d] - grid_.origin_m[d]) / grid_.spacing_m[d] - 0.5;
      if (n == 1 || !(q > 0)) {
        i0[d] = i1[d] = 0;
        w1[d] = 0;
      } else if (q >= static_cast<double>(n - 1)) {
        i0[d] = i1[d] = n - 1;
        w1[d] = 0;
      } else {
        i0[d] = static_cast<std::int64_t>(q);
        i1[d] = i0[d] + 1;
        w1[d] = q - static_cast<double>(i0[d]);
      }
    }
    // The eight corners' weights and offsets, per axis first: a clamped axis has weight 0 on its
    // upper corner, which then reads the lower corner's cell. The corners are summed in the order
    // c = bx + 2 by + 4 bz, each weight the product (w_x w_y) w_z, unrolled and without branches.
    // Local sums (not the returned sample's members, which the compiler would have to reload).
    const std::int64_t nx = grid_.dims[0], nxy = grid_.dims[0] * grid_.dims[1];
    const double wx[2] = {1 - w1[0], w1[0]}, wy[2] = {1 - w1[1], w1[1]}, wz[2] = {1 - w1[2], w1[2]};
    const std::int64_t ox[2] = {i0[0], i1[0]}, oy[2] = {nx * i0[1], nx * i1[1]}, oz[2] = {nxy * i0[2], nxy * i1[2]};
    double w[8];
    const Cell* k[8];
#pragma GCC unroll 8
    for (int c = 0; c < 8; ++c) {
      const int bx = c & 1, by = (c >> 1) & 1, bz = (c >> 2) & 1;
      w[c] = wx[bx] * wy[by] * wz[bz];
      k[c] = cells_.data() + static_cast<std::size_t>(ox[bx] + oy[by] + oz[bz]);
    }
    double eps = 0, rho = 0, mu = 0, ux = 0, uy = 0, uz = 0, gx = 0, gy = 0, gz = 0;
#pragma GCC unroll 8
    for (int c = 0; c < 8; ++c) {
      eps += w[c] * k[c]->eps;
      rho += w[c] * k[c]->rho;
      mu += w[c] * k[c]->mu;
      ux += k[c]->u[0] * w[c], uy += k[c]->u[1] * w[c], uz += k[c]->u[2] * w[c];
    }
    if (need_grad_p_) {
#pragma GCC unroll 8
      for (int c = 0; c < 8; ++c) gx += k[c]->gp[0] * w[c], gy += k[c]->gp[1] * w[c], gz += k[c]->gp[2] * w[c];
    }
    s.porosity = eps, s.density = rho, s.viscosity = mu;
    s.velocity[0] = ux, s.velocity[1] = uy, s.velocity[2] = uz;
    s.pressure_gradient[0] = gx, s.pressure_gradient[1] = gy, s.pressure_gradient[2] = gz;
    return s;
  }

 private:
  bool have_ = false;
  bool need_grad_p_ = false;
  Grid grid_;
  // One record per cell, so that the eight corners of an interpolation read eight records.
  struct Cell {
    double eps, rho, mu;
    double u[3], gp[3];
  };
  std::vector<Cell> cells_;
};

}  // namespace qs::closures
