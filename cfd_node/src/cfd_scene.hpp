// From the scene (cfd { ... }) to a ready FlowSolver and what the node needs around it: the
// void-fraction mapping, the sub-step limits, the outputs. With void_fraction/registry.cpp (which
// builds the mapping from its section), the only place the generated config types meet the fluid
// solver's own types; every user error names file:line:col.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "flow_solver.hpp"
#include "void_fraction/mapping.hpp"

namespace quicksand::cfd::v1 {
class CfdSettings;
}
namespace qs {
class SourceMap;
}

namespace qs::cfd {

struct PointProbeSpec {
  std::string name;
  Real3 x{};
};
struct LineProbeSpec {
  std::string name;
  Real3 from{}, to{};
  unsigned points = 50;
};
struct CfdOutputSpec {
  bool vtk = true;
  std::vector<PointProbeSpec> points;
  std::vector<LineProbeSpec> lines;
  double probe_every_s = 0;
};

struct CfdScene {
  FlowSettings flow;
  std::vector<double> initial_alpha;  // per cell
  Real3 initial_velocity{};
  std::unique_ptr<VoidFractionMapping> mapping;
  double porosity_floor = 0.2;
  double max_courant = 0.5, max_viscous_number = 0.35;
  unsigned min_substeps = 1;
  double window_s = 0;
  CfdOutputSpec output;
};

// What the settings are built with besides themselves: the run's window and the DEM node's report.
struct CfdContext {
  double window_s = 0;
  std::string partner_form;                // the form its fluid forces are written for ("MODEL_A", "MODEL_B", "")
  std::string partner_drag_law;            // its drag law's name, for messages ("" if it reports none)
  std::optional<Real3> partner_gravity;    // its gravity, when it reports one
  double partner_largest_diameter_m = 0;   // its largest grain, m (0 when it reports none)
};

// True when the settings ask for fluid physics (a grid).
bool has_cfd_physics(const quicksand::cfd::v1::CfdSettings& settings);

// Builds the fluid side of a scene from cfd_node's settings (the scene's cfd section). Throws
// ConfigError with the location from `map` (paths relative to the section: "grid.nz").
CfdScene build_cfd_scene(const quicksand::cfd::v1::CfdSettings& settings, const SourceMap& map, const CfdContext& ctx);

// A solver in the scene's initial state (alpha, velocity; porosity 1 outside porous zones).
std::unique_ptr<FlowSolver> make_solver(const CfdScene& s);

// The active models and derived numbers, one line each (for `coordinator validate` and the log).
std::vector<std::string> describe(const CfdScene& s);

}  // namespace qs::cfd
