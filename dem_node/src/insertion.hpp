// Particle insertion: where new grains appear, how big they are and when.
//
// Regions (dem.proto `Insertion`): a simple cubic lattice, a text file of particles, or random
// non-overlapping placement in an axis-aligned box or an upright cylinder (axis along z).
// Random placement is random sequential addition (RSA, Widom 1966; Feder 1980): each new sphere
// gets up to `max_attempts` uniformly random centres, the first one whose sphere lies fully inside
// the region (centre at least r from the boundary) and overlaps neither an existing nor an already
// placed sphere (|x_i - x_j| >= r_i + r_j; touching is allowed) is kept. Overlap queries use a
// spatial hash grid (Teschner et al. 2003) over the existing grains near the region and the new
// ones, so one try costs O(1). RSA of equal spheres jams at a solid fraction of 0.38 (Talbot,
// Tarjus & Viot 2000, Phys. Rev. E 61:5429) only with unlimited tries: in a box 10-40 diameters
// wide it stops near 0.26 with the default 1000 tries per grain and near 0.31 with 10000.
//
// Timing: one-shot insertion (rate_per_s = 0) releases everything at start_s. Continuous insertion
// releases its `count` particles at rate_per_s in batches every interval_s from start_s: after the
// batch at start_s + k interval_s, floor(rate_per_s * interval_s * (k + 1)) particles (at most
// count) are due, i.e. a batch carries the particles of the interval that follows it. A batch that
// cannot place all its particles carries the rest to the next batch; a one-shot insertion that
// cannot place all of them throws RunError.
//
// Determinism: all random numbers come from Rng below (std::mt19937_64 bits, whose sequence the C++
// standard fixes, converted to doubles and ranges by this file's own arithmetic, never by
// std::uniform_*_distribution, whose algorithm is implementation-defined); no transcendental libm
// function is on the path from the seed to a position (a cylinder's disk is sampled by rejection,
// not with sin/cos), and insertion.cpp is compiled without fused multiply-adds. Diameters and
// positions come from two separate streams, so a particle's diameter depends only on the seed and
// on its rank in the insertion, not on how many placement tries the ones before it took.
//
// Times: a batch whose time is within 1e-9 (relative to the batch interval, or to the time itself
// for one-shot insertion) after t_s counts as due, so window ends summed in floating point do not
// miss a batch by one rounding.
//
// Lengths in m, times in s, velocities in m/s. No protobuf type appears in this header.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "vec3.hpp"

namespace quicksand::dem::v1 {
class Insertion;
}

namespace qs::dem {

// Deterministic random numbers: the same seed gives the same bits on every platform and standard
// library (the mt19937_64 sequence is fixed by the C++ standard; conversions are done here).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  std::uint64_t bits() { return engine_(); }
  // Uniform in [0, 1): the top 53 bits of one draw, times 2^-53.
  double uniform01() { return static_cast<double>(bits() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi] (hi included only through rounding; never beyond hi).
  double uniform(double lo, double hi);
  // Uniform integer in [0, n), n > 0, without modulo bias (rejection of the top partial range).
  std::uint64_t below(std::uint64_t n);
  // The engine's full state as text (the standard's portable representation) and back.
  std::string state() const;
  void set_state(const std::string& s);  // throws RunError on a malformed state
  bool operator==(const Rng& o) const { return engine_ == o.engine_; }

 private:
  std::mt19937_64 engine_;
};

// Diameter distribution, by number.
struct SizeSpec {
  enum class Kind { mono, uniform, discrete };
  Kind kind = Kind::mono;
  double diameter_m = 0;      // mono
  double min_diameter_m = 0;  // uniform: d uniform in [min, max]
  double max_diameter_m = 0;
  std::vector<double> diameters_m;  // discrete: d_i with probability w_i / sum(w)
  std::vector<double> weights;

  // mono draws nothing; uniform draws one number; discrete draws one number.
  double sample_diameter(Rng& rng) const;
  double largest_diameter_m() const;
  double smallest_diameter_m() const;
  double mean_diameter_m() const;
};

struct NewParticle {
  std::int64_t id = -1;  // -1: the caller assigns the next free id; file insertion keeps the file's ids
  double radius = 0;     // m
  Vec3 x, v;             // m, m/s
};

struct InsertionSpec {
  enum class Region { lattice, box, cylinder, file };
  struct Lattice {
    Vec3 origin_m;
    double spacing_m = 0;
    std::uint32_t nx = 0, ny = 0, nz = 0;
  };
  struct Box {
    Vec3 min_m, max_m;
  };
  struct Cylinder {  // upright: axis along +z from base_centre
    Vec3 base_centre_m;
    double radius_m = 0;
    double height_m = 0;
  };
  struct File {
    std::string path;                    // as opened (scene_dir joined)
    std::vector<NewParticle> particles;  // read and checked by insertion_from_config; radius 0 means
                                         // "no diameter column": drawn from `size` at insertion
  };

  std::string where;  // the scene location of this insertion, for run-time errors
  int material_index = 0;
  bool has_size = false;  // false only for a file with a diameter column
  SizeSpec size;
  Region region = Region::box;
  Lattice lattice;
  Box box;
  Cylinder cylinder;
  File file;
  std::uint64_t count = 0;  // box/cylinder: particles to insert (lattice/file: their own number)
  std::uint64_t seed = 0;
  Vec3 velocity_m_per_s;  // initial velocity (a file's velocity columns override it)
  double rate_per_s = 0;  // 0: all at start_s
  // Batch period of continuous insertion. The config's 0 means "one window", which only the caller
  // knows: it must replace 0 by its window length before constructing the Inserter.
  double interval_s = 0;
  double start_s = 0;
  std::uint32_t max_attempts = 1000;

  bool is_random() const { return region == Region::box || region == Region::cylinder; }
  bool is_continuous() const { return rate_per_s > 0; }
  // Particles this insertion creates in total.
  std::uint64_t total() const;
  // Volume of the region the centres and spheres must lie in (box/cylinder), m^3.
  double region_volume_m3() const;
};

// Reads and checks one `insertion { ... }` of the scene. `where_prefix` locates it in the scene
// (e.g. "scene.textproto:12:3"), `scene_dir` is the folder a relative file path is taken from.
// Throws ConfigError (where, what, rule, fix) for a value that cannot work: non-positive or
// non-finite sizes, an empty region, count 0 for a random region, negative rate/interval/start,
// weights not positive or not one per diameter, particles larger than the region, more solid
// volume than the region holds, continuous insertion on a lattice or file, a bad particle file
// (errors name path:line:col).
InsertionSpec insertion_from_config(const quicksand::dem::v1::Insertion& cfg,
                                    const std::string& where_prefix, const std::string& scene_dir,
                                    int material_index);

// Reads a particle file: lines "id x y z [vx vy vz [diameter]]", '#' starts a comment, blank lines
// are skipped, every particle line has the same number of columns. Missing velocities are
// `default_velocity`; a missing diameter leaves radius 0. Throws ConfigError naming path:line:col.
std::vector<NewParticle> read_particle_file(const std::string& path, const Vec3& default_velocity);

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
