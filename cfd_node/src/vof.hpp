// The water fraction's transport (volume of fluid) of a water/air scene: the water volume per
// cell W = alpha eps V is advected after the projection with the step's volume fluxes by a
// flux-corrected (Zalesak) scheme: upwind fluxes plus limited Lax-Wendroff (and optional interface
// compression) fluxes, conservative by construction and bounded in [0, 1]. The solver holds one
// for a VOF surface (flow_solver.hpp) and none otherwise; the fields stay the solver's.
#pragma once

#include <array>
#include <vector>

#include "grid.hpp"

namespace qs::cfd {

class Vof {
 public:
  // inflow_alpha: the water fraction of what flows in through each side of the box (by
  // side_index); compression: c_alpha in [0, 2] (0: none).
  Vof(const Grid& grid, const std::array<double, 6>& inflow_alpha, double compression);

  // One step of dt: moves the water volumes W (m^3 per cell) with the face volume fluxes
  // epsf u A dt of the step's end velocity u and face porosity epsf, from the water fractions alpha
  // of its start; eps and eps_next are the cell porosities at its start and end.
  void advect(double dt, const std::array<std::vector<double>, 3>& u, const std::array<std::vector<double>, 3>& epsf,
              const std::vector<double>& eps, const std::vector<double>& eps_next, const std::vector<double>& alpha,
              std::vector<double>& water) const;
  // The water fractions of the water volumes: alpha = W / (eps V).
  void fractions(const std::vector<double>& eps, const std::vector<double>& water, std::vector<double>& alpha) const;

 private:
  Grid g_;
  std::array<double, 6> inflow_alpha_;
  double compression_;
};

}  // namespace qs::cfd
