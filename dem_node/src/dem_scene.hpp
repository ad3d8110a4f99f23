// From the scene (dem { ... }) to a ready DemSystem: materials, contact law, walls, insertion,
// the time step and its check against the Rayleigh limit. With the registries of contact/, walls/
// and insertion/ (which translate their own sections), the only place the generated config types
// meet the solver's own types.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "fluid_coupling.hpp"
#include "insertion/insertion.hpp"
#include "system.hpp"

namespace quicksand::dem::v1 {
class DemSettings;
}
namespace qs {
class SourceMap;
}

namespace qs::dem {

struct OutputSpec {
  bool vtk = true, contacts = true, bulk = true, state_file = false;
  double probe_every_s = 0;  // 0: every window
  std::vector<std::int64_t> traces;
  std::uint64_t untimed_steps = 0;
};

struct DemScene {
  std::unique_ptr<DemSystem> system;
  std::shared_ptr<FluidCoupling> fluid;  // null without fluid forces; the system holds it too
  std::vector<Inserter> inserters;
  std::vector<int> insert_material;
  OutputSpec output;
  double dt_s = 0;
  std::uint32_t substeps = 0;
  double window_s = 0;
  double rayleigh_s = 0;        // Rayleigh time of the smallest grain (Hertz), s
  double step_limit_s = 0;      // the largest step accepted, s
  double reference_step_s = 0;  // the time the step fractions refer to: Rayleigh (Hertz), t_c / 5 (Hooke)
  double preferred_step_s = 0;  // time_step.rayleigh_fraction (0: 0.2) of reference_step_s
  double contact_time_s = 0;    // Hertz: binary contact time at 1 m/s; Hooke: pi sqrt(m*/k)
  double largest_diameter_m = 0;  // the largest grain any insertion creates, m
  std::string restart_file;     // absolute path, or empty
};

// The coupling window the solver is built for: window_s / substeps is its step.
struct StepTime {
  double window_s = 0;
  std::uint32_t substeps = 100;
};

// Builds the DEM solver from dem_node's settings (the scene's dem section). `scene_dir` resolves
// relative paths. Throws ConfigError with the location from `map` (file:line:col) for every user
// error; a step above the stable limit is refused only when `check_step` (the coordinator checks it
// first, against the step_limit_s this reports, at the user's time section).
DemScene build_dem_scene(const quicksand::dem::v1::DemSettings& settings, const SourceMap& map,
                         const std::string& scene_dir, StepTime time, bool check_step = true);

// `time` with its window derived when it has none (0): `substeps` steps of the preferred step, as
// the coordinator derives it from this node's report. Builds the scene once to learn the step.
StepTime derived_step_time(const quicksand::dem::v1::DemSettings& settings, const SourceMap& map,
                           const std::string& scene_dir, StepTime time);

// Adds to s.system the grains of s's insertions that are due by t_s, insertion by insertion (one
// that is done is skipped); true when any were added.
bool insert_due(DemScene& s, double t_s);

// True when the settings ask for DEM physics (materials and insertion).
bool has_dem_physics(const quicksand::dem::v1::DemSettings& settings);

// The active models and derived numbers, one line each (for `coordinator validate` and the log).
std::vector<std::string> describe(const DemScene& s);

}  // namespace qs::dem
