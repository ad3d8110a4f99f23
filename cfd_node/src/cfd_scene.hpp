// From the scene (cfd { ... }) to a ready FlowSolver and what the node needs around it: the
// void-fraction mapping, the sub-step limits, the outputs. The only place the generated config
// types meet the fluid solver's own types; every user error names file:line:col.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "flow_solver.hpp"
#include "void_fraction/mapping.hpp"

namespace quicksand::config::v1 {
class Scene;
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

// True when the scene's cfd section asks for fluid physics (a grid).
bool has_cfd_physics(const quicksand::config::v1::Scene& scene);

// Builds the fluid side of a scene. Throws ConfigError with the location from `map`.
CfdScene build_cfd_scene(const quicksand::config::v1::Scene& scene, const SourceMap& map);

// A solver in the scene's initial state (alpha, velocity; porosity 1 outside porous zones).
std::unique_ptr<FlowSolver> make_solver(const CfdScene& s);

// The active models and derived numbers, one line each (for `coordinator validate` and the log).
std::vector<std::string> describe(const CfdScene& s);

}  // namespace qs::cfd
