// coordinator: launches and drives the DEM and CFD nodes (docs/protocol.md).
#include "run.hpp"

int main(int argc, char** argv) {
  return qs::coord::coordinator_main(argc, argv);
}
