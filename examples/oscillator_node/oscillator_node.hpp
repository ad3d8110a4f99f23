// The oscillator test node: the example to follow when writing a quicksand node.
//
// Two masses on springs joined by a coupling spring kc (two_mass.hpp) are split between two
// nodes, as preCICE's oscillator tutorial splits them (Dirichlet-Neumann):
//  - role DEM integrates mass 1 with `dem_substeps` velocity-Verlet sub-steps per window,
//      m1 x1'' = -k1 x1 + F(t),
//    where F(t) is the coupling force it reads from the CFD role; it writes x1 at t_end
//    (field "displacement").
//  - role CFD integrates mass 2 with `oscillator.substeps` sub-steps and holds the spring kc,
//      m2 x2'' = -k2 x2 + kc (x1(t) - x2),
//    where x1(t) is read from the DEM role; it writes the spring's force on mass 1 at t_end,
//    F = kc (x2 - x1) (field "force").
// A node sends K = samples_per_window values per window, at t_start + j window / K (j = 1..K), so
// that the exchanged data are a waveform, as in preCICE's waveform iteration. The receiver holds
// each sample over the sub-interval it ends (CONSTANT waveform) or interpolates linearly through
// the partner's value at t_start and the samples (LINEAR). Data of the previous window (explicit
// schemes) are held at their last value. Each node compares its mass with the exact
// solution at every sub-step and reports the largest deviation as the metric max_abs_error. Each
// node reports its mass in Configured (mass_kg, stiffness_n_per_m, x0_m, v0_m_per_s, and the CFD
// role coupling_stiffness_n_per_m): the CFD role reads the DEM role's in Configure, the DEM role
// the CFD role's in Init, and each builds the exact solution of both.
#pragma once

#include <memory>
#include <string>

#include "quicksand/node.hpp"

namespace qs::oscillator {

// The node for the role of `args`, unconfigured: its settings (oscillator.proto) come in Configure.
// args.extra may hold --fault=WRONG_PROTOCOL (advertise protocol 99 in Hello, for tests).
std::unique_ptr<Node> make_node(const NodeArgs& args);

}  // namespace qs::oscillator
