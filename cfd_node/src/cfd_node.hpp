// cfd_node's adapter to the node SDK: the fluid solver behind qs::Node's hooks.
//
// Input (PARTICLE_STATE, docs/protocol.md §5): positions and radii give the porosity the window
// ends with (the fluid moves from the previous window's porosity to it linearly over its
// sub-steps, so d(eps)/dt enters continuity); fluid_force (the force each particle felt, averaged
// over the DEM sub-steps) and drag_beta are deposited with the same weights and held over the
// window (the fluid receives minus the force; beta makes the exchange implicit, see
// flow_solver.hpp). Output (CELL_FIELDS, x fastest): porosity, fluid_velocity,
// pressure_gradient, mixture_density, viscosity, and water_fraction when there is a surface.
// Sub-steps per window: the fewest equal steps within the Courant and viscous limits.
// Files: fluid_<w>.vti with fluid.pvd, probe_points.csv, line_<name>.csv (docs/cfd.md).
#pragma once

#include <memory>
#include <string>

#include "quicksand/node.hpp"

namespace qs::cfd {

// The node, unconfigured: its settings come in Configure (the scene's cfd section, quicksand.cfd.v1).
std::unique_ptr<Node> make_cfd_node(const NodeArgs& args);

}  // namespace qs::cfd
