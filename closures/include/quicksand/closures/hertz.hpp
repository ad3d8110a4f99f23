// Hertz's elastic contact between two spheres (the closures library: shared by dem_node's
// `hertz` normal model and the analyses that read a contact force back from an overlap).
//   a = sqrt(R* delta)                    contact radius, m
//   F = 4/3 E* a delta = 4/3 E* sqrt(R*) delta^(3/2)   elastic normal force, N
//   E* = 1 / ((1 - nu1^2) / E1 + (1 - nu2^2) / E2),  R* = r1 r2 / (r1 + r2)
// Johnson, Contact Mechanics (1985), §4.2. SI units.
#pragma once

#include <cmath>

namespace qs::closures {

// E*, Pa, of two materials (Young's moduli in Pa, Poisson ratios).
inline double hertz_effective_modulus(double e1, double nu1, double e2, double nu2) {
  return 1.0 / ((1 - nu1 * nu1) / e1 + (1 - nu2 * nu2) / e2);
}

// R*, m.
inline double hertz_effective_radius(double r1, double r2) { return r1 * r2 / (r1 + r2); }

// The contact radius a = sqrt(R* delta), m (delta >= 0, the overlap in m).
inline double hertz_contact_radius(double r_star, double delta) { return std::sqrt(r_star * delta); }

// The elastic force 4/3 E* a delta, N, from the contact radius a (the form the DEM's hot loop
// evaluates, so both give the same bits).
inline double hertz_force(double e_star, double a, double delta) { return (4.0 / 3.0) * e_star * a * delta; }

// The elastic force from the overlap alone, N (0 without overlap).
inline double hertz_force_of_overlap(double e_star, double r_star, double delta) {
  return delta > 0 ? hertz_force(e_star, hertz_contact_radius(r_star, delta), delta) : 0.0;
}

}  // namespace qs::closures
