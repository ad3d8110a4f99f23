// lammps_dem_node's settings turned into what LAMMPS is told (docs/lammps.md): the commands, in
// the order every build issues them, the grains to create, and the numbers the node's own fix
// external callback needs. Every setting is checked here, before LAMMPS sees a command: LAMMPS
// ends the process on a bad one.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lammps.pb.h"
#include "quicksand/config.hpp"

namespace qs::lmp {

namespace cfg = ::quicksand::lammps::v1;

// A material, as the grains of LAMMPS atom type `type` (1-based) and as a wall's partner.
struct MaterialPlan {
  std::string name;
  double density = 0, youngs_modulus = 0, poisson_ratio = 0, restitution = 1, friction = 0, rolling_friction = 0;
};

// A grain created at the start.
struct GrainPlan {
  std::int64_t id = 0;  // 0 until the plan numbers it
  int type = 1;
  double x[3] = {0, 0, 0};
  double v[3] = {0, 0, 0};
  double diameter = 0;
};

// One insertion, in the order of the settings.
struct InsertPlan {
  std::vector<GrainPlan> grains;
};

// A servo plate: a body of the node (mass, damper, pressure load) moving a wall/gran/region plane
// along its normal; the node integrates it in the callback (engine.cpp).
struct ServoPlan {
  bool on = false;
  std::string wall;      // the wall's name
  std::string fix_id;    // its wall/gran/region fix
  int axis = 2;          // 0, 1, 2
  double sign = -1;      // the normal's sign along the axis (towards the grains)
  double position0 = 0;  // the plate's coordinate along the axis at the start
  double pressure = 0, step_pressure = 0, step_at = 0, start = 0, area = 0, mass = 0, damping = 0;
};

struct Plan {
  // Time.
  double dt = 0, window_s = 0;
  std::uint32_t substeps = 0;
  double rayleigh_s = 0, step_limit_s = 0, preferred_step_s = 0, contact_time_s = 0;
  // Box and types.
  double box_lo[3] = {0, 0, 0}, box_hi[3] = {0, 0, 0};
  std::vector<MaterialPlan> materials;  // LAMMPS type k + 1 is materials[k]
  int grain_material = 0;               // the first insertion's
  std::uint32_t processors[3] = {0, 0, 0};
  // Commands: `model` after the box (or after read_restart), then the walls' fixes, then the node's.
  std::vector<std::string> model;
  std::vector<std::string> walls;       // regions and fixes of the walls, in order
  std::vector<InsertPlan> inserts;
  std::uint64_t grains = 0;             // grains the run will have
  double largest_diameter = 0, smallest_diameter = 0;
  // The callback's numbers.
  double gravity[3] = {0, 0, -9.81};
  bool fluid = false;
  std::string drag_law;  // closures registry name
  bool model_a = false;
  double added_mass_coefficient = 0;
  ServoPlan servo;
  std::vector<std::string> wall_names;
  // Outputs.
  bool dump = true, echo = false;
  std::uint64_t untimed_steps = 0;
  // `coordinator validate` lines.
  std::vector<std::string> lines;
};

// The plan for a window of `window_s` in `substeps` steps; window_s == 0: the preferred step.
// `check_step` refuses a step above the stable limit (at init; configure reports the limit first).
// Throws ConfigError at the setting's file:line:col.
Plan make_plan(const cfg::LammpsSettings& s, const SourceMap& map, const std::string& scene_dir, double window_s,
               std::uint32_t substeps, bool check_step);

// LAMMPS's `damping tsuji` coefficient that gives the damping constant c of the Hertz law
// m* d'' = -K d^1.5 - c sqrt(1.5 K m*) d^0.25 d' (closures/restitution.hpp): LAMMPS takes the
// coefficient e_in, sets alpha = P(e_in) (its polynomial fit of Tsuji et al. 1992) and damps with
// alpha sqrt(m* K) d^0.25, so alpha = c sqrt(1.5). Throws std::domain_error when alpha is beyond
// what P reaches on [0, 1].
double lammps_tsuji_coefficient(double c);
double lammps_tsuji_alpha(double e_in);

}  // namespace qs::lmp
