// The restitution mappings are the closures library's (quicksand/closures/restitution.hpp), shared
// with lammps_dem_node.
#pragma once

#include "quicksand/closures/restitution.hpp"

namespace qs::dem {

using closures::damping_for_restitution;
using closures::restitution_of_damping;
using closures::tsuji_beta;

}  // namespace qs::dem
