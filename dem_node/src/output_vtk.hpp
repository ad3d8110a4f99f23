// Output files of the DEM node: VTK XML PolyData (.vtp) snapshots of the grains and of the contact
// network, the ParaView collection (.pvd) that lists them with their times, and CSV time series.
//
// .vtp files use appended raw binary data (VTK file format 1.0, header_type="UInt64",
// byte_order="LittleEndian": each array is an 8-byte little-endian byte count followed by the
// values), which ParaView and VTK read directly. The time is in the FieldData arrays TIME (and
// TimeValue, the name VTK's readers take the time of a file series from), written as ASCII text
// that reads back to the same double.
//
// Snapshots and collections are written to "<path>.tmp" and renamed onto <path> when complete, so a
// crash leaves either the previous file or the new one, never half of one (rename is atomic within
// a filesystem; no fsync is done, so a power loss may still lose the latest file).
// CSV files are time series that grow: a CsvWriter creates its file (and writes the header) at
// construction and appends whole rows on flush(); a process killed during a flush can leave a
// half-written last line, nothing else can.
//
// Any I/O failure throws qs::RunError whose `where` is the file's path and whose message has the
// system's error text (strerror(errno)).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "particles.hpp"
#include "quicksand/output_files.hpp"
#include "vec3.hpp"

namespace qs::dem {

// A snapshot of the grains: points are the centres, one vertex cell per point; PointData id
// (Int64), radius and diameter (Float64, m), velocity (m/s), angular_velocity (rad/s), force (N)
// (Float64 x 3), material (Int32).
void write_particles_vtp(const std::string& path, const Particles& p, double time_s);

// One contact of the network. Between two grains a and b are their centres; for a wall contact b is
// the contact point on the wall and id_b = -1 - wall index.
struct ContactRecord {
  Vec3 a, b;                    // m
  double normal_force = 0;      // |F_n|, N
  double tangential_force = 0;  // |F_t|, N
  double overlap = 0;           // m
  std::int64_t id_a = 0, id_b = 0;
};

// One line cell per contact from a to b; CellData normal_force, tangential_force, overlap
// (Float64), id_a, id_b (Int64). An empty list gives a valid file with no cells.
void write_contacts_vtp(const std::string& path, const std::vector<ContactRecord>& contacts, double time_s);

// The collection and CSV writers are shared with the fluid node (quicksand/output_files.hpp).
using qs::CsvWriter;
using qs::PvdSeries;

}  // namespace qs::dem
