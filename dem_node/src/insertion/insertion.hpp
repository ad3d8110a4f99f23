// Particle insertion: where new grains appear, how big they are and when.
//
// Files (dem_node/src/insertion/): this header (InsertionSpec, Inserter) and inserter.cpp (timing,
// placement, saved progress); one region per file pair, region.hpp their interface
// (lattice_region, box_region, cylinder_region, file_region with the particle-file reader);
// size_distribution (diameters); rng (random numbers); overlap_grid (overlap checks on the
// spatial hash); registry.cpp, the table of regions and the one translation from the settings
// (dem.proto `Insertion`), the only file here that knows the schema.
//
// Regions: a simple cubic lattice, a text file of particles, or random non-overlapping placement
// in an axis-aligned box or an upright cylinder (axis along z). Random placement is random
// sequential addition (RSA, Widom 1966; Feder 1980): each new sphere gets up to `max_attempts`
// uniformly random centres, the first one whose sphere lies fully inside the region (centre at
// least r from the boundary) and overlaps neither an existing nor an already placed sphere
// (|x_i - x_j| >= r_i + r_j; touching is allowed) is kept. Overlap queries use a spatial hash
// grid (Teschner et al. 2003) over the existing grains near the region and the new ones, so one
// try costs O(1). RSA of equal spheres jams at a solid fraction of 0.38 (Talbot, Tarjus & Viot
// 2000, Phys. Rev. E 61:5429) only with unlimited tries: in a box 10-40 diameters wide it stops
// near 0.26 with the default 1000 tries per grain and near 0.31 with 10000.
//
// Timing: one-shot insertion (rate_per_s = 0) releases everything at start_s. Continuous insertion
// releases its `count` particles at rate_per_s in batches every interval_s from start_s: after the
// batch at start_s + k interval_s, floor(rate_per_s * interval_s * (k + 1)) particles (at most
// count) are due, i.e. a batch carries the particles of the interval that follows it. A batch that
// cannot place all its particles carries the rest to the next batch; a one-shot insertion that
// cannot place all of them throws RunError.
//
// Determinism: all random numbers come from Rng (rng.hpp: std::mt19937_64 bits, whose sequence
// the C++ standard fixes, converted to doubles and ranges by its own arithmetic, never by
// std::uniform_*_distribution, whose algorithm is implementation-defined); no transcendental libm
// function is on the path from the seed to a position (a cylinder's disk is sampled by rejection,
// not with sin/cos), and every .cpp file of insertion/ is compiled without fused multiply-adds.
// Diameters and positions come from two separate streams, so a particle's diameter depends only
// on the seed and on its rank in the insertion, not on how many placement tries the ones before
// it took.
//
// Times: a batch whose time is within 1e-9 (relative to the batch interval, or to the time itself
// for one-shot insertion) after t_s counts as due, so window ends summed in floating point do not
// miss a batch by one rounding.
//
// Lengths in m, times in s, velocities in m/s. No protobuf type appears in this header.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "region.hpp"
#include "rng.hpp"
#include "size_distribution.hpp"

namespace qs::dem {

struct InsertionSpec {
  std::string where;  // the scene location of this insertion, for run-time errors
  int material_index = 0;
  bool has_size = false;  // false only for a file with a diameter column
  SizeSpec size;
  std::shared_ptr<const InsertionRegion> region;  // never null once built (registry.hpp)
  std::uint64_t count = 0;  // random regions: particles to insert (lattice/file: their own number)
  std::uint64_t seed = 0;
  Vec3 velocity_m_per_s;  // initial velocity (a file's velocity columns override it)
  double rate_per_s = 0;  // 0: all at start_s
  // Batch period of continuous insertion. The config's 0 means "one window", which only the caller
  // knows: it must replace 0 by its window length before constructing the Inserter.
  double interval_s = 0;
  double start_s = 0;
  std::uint32_t max_attempts = 1000;

  bool is_random() const { return region->random() != nullptr; }
  bool is_continuous() const { return rate_per_s > 0; }
  // Particles this insertion creates in total.
  std::uint64_t total() const;
  // Volume of the region the centres and spheres must lie in (box/cylinder), m^3.
  double region_volume_m3() const { return region->volume_m3(); }
  // The smallest and largest diameter this insertion creates, m.
  std::pair<double, double> diameter_range() const;
};

// The text of a position in a message: "(x, y, z)".
std::string vec_str(const Vec3& v);

class Inserter {
 public:
  explicit Inserter(InsertionSpec spec);

  // The particles due by time t_s that have not been returned yet, placed without overlapping the
  // existing grains (centres existing_x, radii existing_r) nor each other. Call with increasing t_s.
  // Lattice and file positions are taken as given; an overlap with an existing grain throws RunError.
  std::vector<NewParticle> due(double t_s, const std::vector<Vec3>& existing_x,
                               const std::vector<double>& existing_r);
  // All particles are inserted.
  bool done() const { return inserted_ >= spec_.total(); }
  std::uint64_t inserted() const { return inserted_; }
  const InsertionSpec& spec() const { return spec_; }

  // Progress (inserted count, batches done, random streams) as bytes, and back: a run restored from
  // them with the same existing grains gives bit-identical insertions. restore() throws RunError for
  // bytes that are not an insertion state or belong to a different insertion (seed, count, region).
  std::vector<std::uint8_t> save() const;
  void restore(const std::vector<std::uint8_t>& bytes);

 private:
  std::uint64_t batches_by(double t_s) const;            // batches whose time is <= t_s
  std::uint64_t due_after(std::uint64_t batches) const;  // particles due once `batches` have come
  std::vector<NewParticle> place_random(std::uint64_t n, const std::vector<Vec3>& existing_x,
                                        const std::vector<double>& existing_r);
  std::vector<NewParticle> place_given(const std::vector<Vec3>& existing_x,
                                       const std::vector<double>& existing_r);
  std::uint64_t fingerprint() const;

  InsertionSpec spec_;
  Rng size_rng_;
  Rng place_rng_;
  std::uint64_t inserted_ = 0;
  std::uint64_t batches_done_ = 0;     // batches whose time has come (one-shot: 0 or 1)
  bool has_pending_diameter_ = false;  // the diameter drawn for a particle that did not fit yet
  double pending_diameter_m_ = 0;
};

}  // namespace qs::dem
