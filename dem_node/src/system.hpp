// The DEM system: grains, walls, the contact law, the neighbour lists and the time integrator.
//
// Time integration is velocity Verlet (LAMMPS' nve/sphere), second order, for translation and
// rotation of spheres:
//   v += dt/2 F/m, w += dt/2 T/I;  x += dt v;  forces at the new x (with the half-step v, w);
//   v += dt/2 F/m, w += dt/2 T/I.
// Forces: gravity, the external (coupling) force held over a window, and contacts. The contact
// loop fills batches of kContactBatch contacts, evaluates the normal, tangential and rolling
// models on each batch (one virtual call per category per batch) and scatters forces and torques
// with Newton's third law. With fluid forces (set_fluid), the drag and added mass enter each
// half-kick implicitly (fluid_coupling.hpp) and the other fluid forces as explicit forces.
//
// Neighbour search is O(N): a hashed cell list (cell size = the largest pair cut-off plus the
// skin; hashing keeps memory O(N) however far a grain flies) builds a half Verlet list of pairs
// closer than r_i + r_j + skin, each pair under its larger index (so the contact loop's partners
// are grains it passed a moment ago, still in cache), and a list of the walls within the skin of
// each grain. The lists are rebuilt when the largest grain displacement plus the largest wall
// displacement since the last build exceeds skin/2, which guarantees no contact is missed.
// Contact history (tangential and rolling springs) lives beside each list entry and is carried
// across rebuilds; each grain's entries in contact come first, in partner order, so the springs
// the loop reads are together and the forces add up in the order of a list sorted by partner.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "contact/contact.hpp"
#include "quicksand/bytes.hpp"
#include "contact/registry.hpp"
#include "particles.hpp"
#include "spatial_hash.hpp"
#include "walls/wall_shape.hpp"

namespace qs::dem {

class FluidCoupling;

struct MaterialSpec {
  std::string name;
  double density = 0;          // kg/m^3
  double youngs_modulus = 0;   // Pa
  double poisson_ratio = 0;
  double restitution = 1;
  double friction = 0;
  double rolling_friction = 0;
};

struct PairOverride {
  int a = 0, b = 0;
  bool has_restitution = false, has_friction = false, has_rolling = false;
  double restitution = 1, friction = 0, rolling_friction = 0;
};

struct ServoSpec {
  bool enabled = false;
  double force_n = 0;          // target force p A, N
  double mass_kg = 1;
  double damping_n_s_per_m = 0;
  double start_s = 0;
  double step_force_n = 0;     // added to the target from step_at_s on, N
  double step_at_s = 0;
  double step_ramp_s = 0;      // the step rises linearly over this long (0: at once)
  // The target force at time t, N.
  double target_n(double t) const {
    if (t < step_at_s) return force_n;
    if (!(step_ramp_s > 0) || t >= step_at_s + step_ramp_s) return force_n + step_force_n;
    return force_n + step_force_n * (t - step_at_s) / step_ramp_s;
  }
};

struct SensorSpec {
  bool enabled = false;
  bool by_radius = true;
  int bins = 20;
  double min_m = 0, max_m = 0;
  Vec3 centre;                 // by radius: distance measured in the plane normal to the wall's axis
  Vec3 axis{1, 0, 0};          // by position (default: x)
  double every_s = 0;
  double average_s = 0;
};

struct WallSpec {
  std::string name;
  int material = 0;
  std::unique_ptr<WallShape> shape;
  Vec3 velocity;               // prescribed translation, m/s
  ServoSpec servo;
  double active_from_s = 0, active_until_s = 0;  // until 0: forever
  SensorSpec sensor;
};

// A sample of a wall sensor: force per bin (N, summed normal force of the contacts in the bin,
// averaged over the sample's steps).
struct SensorSample {
  double t_s = 0;
  std::vector<double> force;
};

struct Stats {
  double kinetic_translational = 0;  // J
  double kinetic_rotational = 0;     // J
  double potential_gravity = 0;      // J, -sum m g.x
  double elastic = 0;                // J, stored in contact springs (last force evaluation)
  std::size_t pair_contacts = 0;     // touching grain pairs
  std::size_t wall_contacts = 0;
  double max_overlap_m = 0;
  double max_overlap_ratio = 0;      // overlap / smaller radius
};

// Wall time of the parts of the steps, s, summed since the system was made (the steady clock, read
// nine times a step: ~0.2% of a 1k-grain step). For the node's metrics: they say where
// a scene's time goes. Not part of the state: a restart counts from zero (a restore within a run
// keeps counting: the steps it repeats cost time too).
struct StepTimes {
  double integrate = 0;  // the half-kicks (with the implicit drag), the drift, wall motion, the list check
  double neighbour = 0;  // neighbour list builds (with the spatial sort)
  double pairs = 0;      // the grain-grain contact loop, with the models of its batches
  double walls = 0;      // the grain-wall contacts, with the models of the last batch
  double fluid = 0;      // re-evaluating the fluid forces after each drift
};

struct ContactInfo {  // one touching contact, for the contact network output
  std::int32_t i = 0, j = 0;  // j < 0: wall -1 - j
  Vec3 point;
  double fn = 0, ft = 0, overlap = 0;
};

// A reader of dem_node's state bytes: a read past their end throws std::runtime_error("state:
// truncated").
ByteReader dem_state_reader(const std::uint8_t* cur, const std::uint8_t* end);

class DemSystem {
 public:
  DemSystem(ContactLaw law, std::vector<MaterialSpec> materials, const std::vector<PairOverride>& overrides,
            std::vector<WallSpec> walls, Vec3 gravity, double skin_m, double dt_s);

  Particles& particles() { return p_; }
  const Particles& particles() const { return p_; }
  const std::vector<MaterialSpec>& materials() const { return materials_; }
  const PairParams& pair(int a, int b) const { return pairs_[a * nmat_ + b]; }
  const ContactLaw& law() const { return law_; }
  const std::vector<WallSpec>& walls() const { return walls_; }
  double dt() const { return dt_; }
  double time() const { return t_; }
  std::uint64_t steps() const { return steps_; }
  double skin() const { return skin_; }

  // Appends a grain (the neighbour lists are rebuilt before the next force evaluation).
  void add_particle(std::int64_t id, int material, double radius, const Vec3& x, const Vec3& v);
  std::int64_t next_id() const { return next_id_; }

  // Computes the forces of the current state: call it once, after the first grains are placed;
  // step() keeps them current, and a restored state holds them. It is an evaluation with side
  // effects: each call advances the contacts' spring histories by one step, like a step does.
  void compute_forces();
  // Sum the contact springs' stored energy at every force evaluation (for Stats::elastic).
  void track_energy(bool on) { want_energy_ = on; }
  void step();

  // Fluid forces (fluid_coupling.hpp): set once, before the first step; each grain then carries
  // its fluid terms (Particles::fluid_*), which step() re-evaluates after every drift and
  // refresh_fluid() re-evaluates at the current state (new fields at a window's start).
  void set_fluid(std::shared_ptr<const FluidCoupling> fluid);
  void refresh_fluid();

  Stats stats(bool with_energy) const;
  // The touching contacts with their forces, re-evaluated at the current state (the state is
  // left bit for bit as it was).
  std::vector<ContactInfo> contact_network();
  // Wall sensors' samples since the last call (taken by the caller for writing; a restore drops
  // those of the steps it undoes).
  std::vector<std::vector<SensorSample>>& sensor_samples() { return sensor_samples_; }
  // Servo plate positions: displacement of each wall since the start, m.
  const std::vector<Vec3>& wall_displacement() const { return wall_disp_; }
  // The force the grains exert on each wall at the last step, N.
  const std::vector<Vec3>& wall_force() const { return wall_force_; }
  std::uint64_t neighbour_builds() const { return builds_; }
  const StepTimes& step_times() const { return times_; }
  // Entries of the half neighbour list (pairs closer than r_i + r_j + skin at the last build).
  std::size_t list_pairs() const { return nbr_.size(); }
  // Times the grains were reordered in memory (spatial sort at a list build); indices change.
  std::uint64_t reorders() const { return reorders_; }

  // The state as bytes (quicksand/bytes.hpp's layout), appended to out, and back from [cur, end):
  // restore advances cur past what it read and throws std::runtime_error for a state that is
  // truncated or of another layout or scene.
  void save(std::vector<std::uint8_t>& out) const;
  void restore(const std::uint8_t*& cur, const std::uint8_t* end);

 private:
  void build_lists();
  void contact_forces();  // adds the contacts to f and t (compute_forces resets them first)
  bool wall_active(std::size_t w) const;
  void flush(Contact* batch, int n);
  void sensor_step();    // before the forces: which sensors sample this step (system_sensors.cpp)
  void sensor_sample();  // after the step: counts it into the running samples, emits those due
  void fluid_kick(std::size_t i, double h);

  ContactLaw law_;
  std::vector<MaterialSpec> materials_;
  int nmat_ = 0;
  std::vector<PairParams> pairs_;
  std::vector<WallSpec> walls_;
  Vec3 g_;
  double skin_, dt_;

  Particles p_;
  std::shared_ptr<const FluidCoupling> fluid_;
  // Steps since the fluid terms were last evaluated, and the grains then (the update policy,
  // FluidSpec::update_every_steps; reset at each window's start by refresh_fluid()).
  std::uint32_t fluid_age_ = 0;
  std::size_t fluid_grains_ = 0;
  double t_ = 0;
  std::uint64_t steps_ = 0;
  std::int64_t next_id_ = 1;

  // neighbour lists (half list: the pairs (i, j), j < i, under i) with history, and grain-wall
  // candidates. Grain i's entries are [start_[i], start_[i + 1]); the first of them, up to
  // contact_end_[i], are the pairs in contact at the last evaluation, the others have no history
  // (zero springs). The contact loop keeps that order as contacts open and close (decision 45).
  std::vector<std::uint32_t> start_;
  std::vector<std::uint32_t> contact_end_;
  std::vector<std::int32_t> nbr_;
  std::vector<Vec3> xi_;                 // tangential history per entry
  std::vector<Vec3> roll_;               // rolling history per entry (empty without rolling)
  struct WallEntry {
    std::int32_t i, w;
    ContactHistory h;
  };
  std::vector<WallEntry> wall_list_;
  std::vector<Vec3> x_build_;  // positions at the last build
  std::vector<Vec3> wall_disp_, wall_disp_build_;
  std::vector<unsigned char> wall_active_build_;
  std::vector<double> servo_v_;  // servo plates' velocity along their axis, m/s
  std::vector<Vec3> wall_force_;
  bool lists_valid_ = false;
  std::uint64_t builds_ = 0, reorders_ = 0;
  double max_radius_ = 0;

  // sensors
  std::vector<double> sensor_next_;  // next sample time
  std::vector<std::vector<double>> sensor_acc_;
  std::vector<int> sensor_nacc_;
  std::vector<std::vector<SensorSample>> sensor_samples_;
  bool sensing_ = false;                // some sensor samples this step
  std::vector<unsigned char> sensing_w_;  // which

  // scratch
  SpatialHash cells_;  // the grains' cells at the last build (spatial_hash.hpp)
  double elastic_ = 0;
  StepTimes times_;
  bool want_energy_ = false;
  bool recording_ = false;
  std::vector<ContactInfo> network_;
  std::size_t n_pair_contacts_ = 0, n_wall_contacts_ = 0;
  double max_overlap_ = 0, max_overlap_ratio_ = 0;
};

}  // namespace qs::dem
