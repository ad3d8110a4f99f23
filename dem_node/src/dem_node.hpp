// dem_node's adapter to the node SDK: the DEM system behind qs::Node's hooks.
//
// Output (PARTICLE_STATE, docs/protocol.md §5): ids, positions, velocities, radii at t_end.
// Input (optional): `external_force` (F64 x 3, one per grain in the order of the last output's
// ids), a force held constant over the window. Files in the node's output folder: particles_<w>.vtp
// and contacts_<w>.vtp with particles.pvd / contacts.pvd, bulk.csv, trace_<id>.csv,
// wall_<name>.csv, state_<w>.qsdem (docs/dem.md). Probe rows are kept in memory until
// WriteOutput (or the end), so an implicit iteration that restores the state never writes twice.
#pragma once

#include <memory>
#include <string>

#include "quicksand/node.hpp"

namespace qs::dem {

std::unique_ptr<Node> make_dem_node(const NodeArgs& args);

}  // namespace qs::dem
