// coordinator: launches and drives the DEM and CFD nodes (ARCHITECTURE §1, §3).
#include "run.hpp"

int main(int argc, char** argv) {
  return qs::coord::coordinator_main(argc, argv);
}
