// Shared by the CFD tests: a fluid scene from textproto text, and a driver that advances a solver
// with the node's sub-step rule (Courant and viscous limits).
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "cfd_scene.hpp"
#include "quicksand/config.hpp"
#include "quicksand/cfd/v1/cfd.pb.h"
#include "quicksand/node.hpp"

namespace qs::cfd::testing {

// `text` is a scene (its cfd section is cut out as the coordinator does); gravity is the DEM
// node's default, (0, 0, -9.81), unless the cfd section sets it.
inline CfdScene scene_from_text(const std::string& text) {
  const ConfigureRequest r = configure_request_for(text, "cfd", "test.textproto");
  quicksand::cfd::v1::CfdSettings settings;
  SourceMap map;
  map.file = "test.textproto";
  parse_settings(r, &settings, &map);
  CfdContext ctx;
  ctx.window_s = r.window_s;
  return build_cfd_scene(settings, map, ctx);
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
