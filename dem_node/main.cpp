// dem_node: the DEM role of quicksand (discrete element grains). Thin: the node SDK runs the
// lifecycle, qs::dem::make_dem_node builds the solver from the settings that Configure brings.
#include "dem_node.hpp"
#include "quicksand/node.hpp"

int main(int argc, char** argv) { return qs::node_main(argc, argv, "dem_node", &qs::dem::make_dem_node); }
