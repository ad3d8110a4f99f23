// oscillator_node: a test solver of a known problem; see oscillator_node.hpp.
#include "oscillator_node.hpp"

int main(int argc, char** argv) {
  return qs::node_main(argc, argv, "oscillator_node", &qs::oscillator::make_node);
}
