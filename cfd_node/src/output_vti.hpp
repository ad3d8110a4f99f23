// The fluid grid as VTK XML ImageData (.vti), for ParaView: CellData pressure (Pa), porosity,
// water_fraction, density (kg/m^3), viscosity (Pa s) and velocity (m/s, 3 components, the cell
// centres' average of the face values); FieldData TIME and TimeValue. Appended raw binary data
// (UInt64 headers, little endian), written to <path>.tmp and renamed, so a crash never leaves half
// a file. Listed in fluid.pvd (the DEM's PvdSeries format).
#pragma once

#include <string>

#include "flow_solver.hpp"

namespace qs::cfd {

void write_fluid_vti(const std::string& path, const FlowSolver& s, double time_s);

}  // namespace qs::cfd
