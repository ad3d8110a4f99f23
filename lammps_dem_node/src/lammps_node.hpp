// lammps_dem_node: a DEM node on LAMMPS (docs/lammps.md). Rank 0 runs the node SDK's lifecycle;
// every rank runs the posted operations on its LAMMPS (engine.hpp).
#pragma once

#include <memory>
#include <vector>

#include "engine.hpp"
#include "quicksand/node.hpp"

namespace qs::lmp {

std::unique_ptr<Node> make_lammps_node(Cluster& cluster, Engine& engine);
// Runs one posted operation on this rank's engine.
void execute(Engine& e, Op op, const std::vector<std::uint8_t>& payload);

}  // namespace qs::lmp
