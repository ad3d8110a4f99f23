// cfd_node: the CFD role of quicksand (the pore fluid). Thin: the node SDK runs the lifecycle,
// qs::cfd::make_cfd_node builds the solver from the settings that Configure brings.
#include "cfd_node.hpp"
#include "quicksand/node.hpp"

int main(int argc, char** argv) { return qs::node_main(argc, argv, "cfd_node", &qs::cfd::make_cfd_node); }
