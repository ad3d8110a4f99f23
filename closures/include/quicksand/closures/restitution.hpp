// Restitution of a damped power-law contact (the closures library: dem_node's restitution mappings
// and lammps_dem_node's translation of a restitution into LAMMPS's damping coefficient):
// m* d'' = -k d^p - c sqrt(S m*) d', S = dF/dd = p k d^(p-1)
// (p = 3/2 Hertz, p = 1 Hooke). Scaling d = L u, t = T s with T^2 = m*/(k L^(p-1)) and L chosen so
// that the impact speed is 1 turns it into
//     u'' = -u^p - c sqrt(p) u^((p-1)/2) u',   u(0) = 0, u'(0) = 1,
// which has no parameter but c: the realised restitution depends on c (and on whether the damped
// force may pull, `clip`), never on the impact speed, mass or stiffness. With the clip the grains
// separate when the force reaches zero; they fly apart at the speed they have then.
#pragma once

namespace qs::closures {

// e = -u'(end) for dashpot constant c.
double restitution_of_damping(double p, double c, bool clip);
// The c that gives restitution e (bisection on the monotone map above), 0 for e = 1.
double damping_for_restitution(double p, double e, bool clip);
// beta = ln e / sqrt(ln^2 e + pi^2) (Tsuji et al. 1992; exact for a linear spring-dashpot).
double tsuji_beta(double e);

}  // namespace qs::closures
