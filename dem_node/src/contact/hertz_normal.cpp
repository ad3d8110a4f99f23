#include "hertz_normal.hpp"

#include <cmath>

#include "quicksand/closures/hertz.hpp"
#include "restitution.hpp"

namespace qs::dem {

void HertzNormal::evaluate(Contact* c, int n) const {
  for (int k = 0; k < n; ++k) {
    Contact& x = c[k];
    const double a = closures::hertz_contact_radius(x.r_star, x.overlap);  // m
    const double es = x.pair->e_star;
    x.a = a;
    x.sn = 2.0 * es * a;
    const double gamma = x.pair->damping_c * std::sqrt(x.sn * x.m_star);
    x.gamma_n = gamma;
    double f = closures::hertz_force(es, a, x.overlap) - gamma * x.vn;
    if (!attract_ && f < 0) f = 0;
    x.fn = f;
  }
}

double HertzNormal::damping_constant(double e) const {
  if (exact_) return damping_for_restitution(1.5, e, !attract_);
  return 2.0 * std::sqrt(5.0 / 6.0) * std::fabs(tsuji_beta(e));
}

double HertzNormal::realised_restitution(double c) const { return restitution_of_damping(1.5, c, !attract_); }

double HertzNormal::elastic_energy(const Contact* c, int n) const {
  double e = 0;  // integral of 4/3 E* sqrt(R*) d^1.5 = 8/15 E* sqrt(R*) d^2.5
  for (int k = 0; k < n; ++k) e += (8.0 / 15.0) * c[k].pair->e_star * std::sqrt(c[k].r_star) * std::pow(c[k].overlap, 2.5);
  return e;
}

}  // namespace qs::dem
