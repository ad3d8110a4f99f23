// Shared by the CFD tests: a fluid scene from textproto text, and a driver that advances a solver
// with the node's sub-step rule (Courant and viscous limits).
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "cfd_scene.hpp"
#include "quicksand/config.hpp"
#include "quicksand/config/v1/scene.pb.h"

namespace qs::cfd::testing {

inline CfdScene scene_from_text(const std::string& text) {
  quicksand::config::v1::Scene scene;
  SourceMap map;
  map.file = "test.textproto";
  parse_textproto(text, "test.textproto", &scene, &map);
  return build_cfd_scene(scene, map);
}

struct RunStats {
  std::uint64_t steps = 0;
  std::uint32_t max_iterations = 0;
  std::uint64_t total_iterations = 0;
  double max_divergence = 0;
};

// Advances `solver` by `duration` s in steps no longer than the scene's limits (and max_dt),
// with the porosity held.
inline RunStats advance(FlowSolver& solver, const CfdScene& s, double duration, double max_dt = 1e300) {
  RunStats r;
  double t = 0;
  const std::vector<double> eps = solver.porosity();
  while (t < duration * (1 - 1e-12)) {
    double dt = std::min({solver.stable_step(s.max_courant, s.max_viscous_number), max_dt, duration - t});
    const StepStats st = solver.step(dt, eps);
    t += dt;
    ++r.steps;
    r.max_iterations = std::max(r.max_iterations, st.pressure_iterations);
    r.total_iterations += st.pressure_iterations;
    r.max_divergence = std::max(r.max_divergence, st.max_divergence);
  }
  return r;
}

}  // namespace qs::cfd::testing
