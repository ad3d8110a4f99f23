#include "quicksand/closures/restitution.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace qs::closures {

double tsuji_beta(double e) {
  if (e >= 1.0) return 0.0;
  const double l = std::log(e);
  return l / std::sqrt(l * l + M_PI * M_PI);
}

double restitution_of_damping(double p, double c, bool clip) {
  // RK4 in s. The undamped contact lasts s ~ 3.2 (Hertz) / pi (Hooke); 20000 steps make the
  // truncation error ~1e-13 away from u = 0, where u^((p-1)/2) has an unbounded derivative; that
  // start-up term limits the accuracy to about 1e-9 in e, far below any use of e.
  const double h = 2e-4;
  const double q = 0.5 * (p - 1.0), sp = std::sqrt(p);
  auto acc = [&](double u, double v, bool& pulling) {
    const double up = u > 0 ? u : 0.0;
    double a = -std::pow(up, p) - c * sp * std::pow(up, q) * v;
    pulling = a > 0;
    if (clip && a > 0) a = 0;
    return a;
  };
  double u = 0, v = 1;
  for (int k = 0; k < 2000000; ++k) {
    bool pull = false;
    const double k1u = v, k1v = acc(u, v, pull);
    const double k2u = v + 0.5 * h * k1v, k2v = acc(u + 0.5 * h * k1u, v + 0.5 * h * k1v, pull);
    const double k3u = v + 0.5 * h * k2v, k3v = acc(u + 0.5 * h * k2u, v + 0.5 * h * k2v, pull);
    const double k4u = v + h * k3v, k4v = acc(u + h * k3u, v + h * k3v, pull);
    const double un = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
    const double vn = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (un <= 0) {
      // Crossed u = 0 within this step: interpolate the speed linearly at the crossing.
      const double f = u / (u - un);
      return -(v + f * (vn - v));
    }
    u = un;
    v = vn;
    if (clip && v < 0) {
      bool pulling = false;
      acc(u, v, pulling);
      if (pulling) return -v;  // the force reached zero while the overlap is open: they separate
    }
  }
  throw std::runtime_error("restitution_of_damping: the contact did not end");
}

double damping_for_restitution(double p, double e, bool clip) {
  if (!(e > 0 && e <= 1)) throw std::invalid_argument("restitution must be in (0, 1]");
  if (e == 1.0) return 0.0;
  double lo = 0, hi = 1;
  while (restitution_of_damping(p, hi, clip) > e) hi *= 2;
  for (int k = 0; k < 60 && hi - lo > 1e-13 * hi; ++k) {
    const double mid = 0.5 * (lo + hi);
    (restitution_of_damping(p, mid, clip) > e ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace qs::closures
