#include "vof.hpp"

#include <algorithm>
#include <cmath>

namespace qs::cfd {

Vof::Vof(const Grid& grid, const std::array<double, 6>& inflow_alpha, double compression)
    : g_(grid), inflow_alpha_(inflow_alpha), compression_(compression) {}

void Vof::advect(double dt, const std::array<std::vector<double>, 3>& u, const std::array<std::vector<double>, 3>& epsf,
                 const std::vector<double>& eps, const std::vector<double>& eps_next, const std::vector<double>& alpha,
                 std::vector<double>& water) const {
  // Water volume W = alpha eps V per cell; face volume fluxes phi = eps_f u_f A dt of this step.
  const Grid& g = g_;
  const Int3 n = g.n;
  const std::size_t nc = g.cells();
  const double vol = g.cell_volume();
  std::vector<double> wl = water;                       // low-order update
  std::array<std::vector<double>, 3> anti;              // antidiffusive flux per face, L -> R positive
  for (int d = 0; d < 3; ++d) anti[d].assign(g.faces(d), 0.0);
  for (int d = 0; d < 3; ++d) {
    const double area = vol / g.h[d];
    g.for_each_face(d, [&](const Int3& f, std::size_t ix) {
      const double phi = epsf[d][ix] * u[d][ix] * area * dt;
      if (phi == 0) return;
      const bool lo_in = f[d] > 0, hi_in = f[d] < n[d];
      if (lo_in && hi_in) {
        const std::size_t cl = g.cell(shifted(f, d, -1)), cr = g.cell(f);
        const std::size_t up = phi > 0 ? cl : cr, dn = phi > 0 ? cr : cl;
        const double fl = phi * alpha[up];
        wl[cl] -= fl;
        wl[cr] += fl;
        // Lax-Wendroff face value plus compression toward the water side (c_alpha).
        const double co = std::min(1.0, std::abs(phi) / (eps[up] * vol));
        const double a_lw = alpha[up] + 0.5 * (1 - co) * (alpha[dn] - alpha[up]);
        const double af = 0.5 * (alpha[cl] + alpha[cr]);
        const double diff = alpha[cr] - alpha[cl];
        const double comp = compression_ * std::abs(phi) * std::clamp(af, 0.0, 1.0) * std::clamp(1 - af, 0.0, 1.0) *
                            (diff > 0 ? 1.0 : diff < 0 ? -1.0 : 0.0);
        anti[d][ix] = phi * a_lw + comp - fl;
      } else {
        // Boundary face: what flows in has the boundary's water fraction.
        const std::size_t c = lo_in ? g.cell(shifted(f, d, -1)) : g.cell(f);
        const bool outflow = lo_in ? phi > 0 : phi < 0;
        const double a = outflow ? alpha[c] : inflow_alpha_[side_index(d, lo_in)];
        wl[c] += lo_in ? -phi * a : phi * a;
      }
    });
  }
  // Zalesak's limiter: bounds from the old and low-order fractions of each cell and its neighbours.
  std::vector<double> al(nc), amax(nc), amin(nc), pp(nc, 0.0), pm(nc, 0.0);
  for (std::size_t c = 0; c < nc; ++c) al[c] = wl[c] / (eps_next[c] * vol);
  g.for_each_cell_ijk([&](const Int3& c, std::size_t ic) {
    double hi = std::max(alpha[ic], al[ic]), lo = std::min(alpha[ic], al[ic]);
    for (int d = 0; d < 3; ++d)
      for (int s = -1; s <= 1; s += 2) {
        const Int3 nb = shifted(c, d, s);
        if (nb[d] < 0 || nb[d] >= n[d]) continue;
        const std::size_t in = g.cell(nb);
        hi = std::max({hi, alpha[in], al[in]});
        lo = std::min({lo, alpha[in], al[in]});
      }
    amax[ic] = std::min(hi, 1.0);
    amin[ic] = std::max(lo, 0.0);
  });
  for (int d = 0; d < 3; ++d)
    g.for_each_interior_face(d, [&](const Int3& f, std::size_t ix) {
      const double a = anti[d][ix];
      const std::size_t cl = g.cell(shifted(f, d, -1)), cr = g.cell(f);
      if (a > 0) {
        pp[cr] += a;
        pm[cl] += a;
      } else if (a < 0) {
        pp[cl] -= a;
        pm[cr] -= a;
      }
    });
  std::vector<double> rp(nc), rm(nc);
  for (std::size_t c = 0; c < nc; ++c) {
    const double qp = std::max(0.0, amax[c] * eps_next[c] * vol - wl[c]);
    const double qm = std::max(0.0, wl[c] - amin[c] * eps_next[c] * vol);
    rp[c] = pp[c] > 0 ? std::min(1.0, qp / pp[c]) : 0.0;
    rm[c] = pm[c] > 0 ? std::min(1.0, qm / pm[c]) : 0.0;
  }
  water = wl;
  for (int d = 0; d < 3; ++d)
    g.for_each_interior_face(d, [&](const Int3& f, std::size_t ix) {
      const double a = anti[d][ix];
      if (a == 0) return;
      const std::size_t cl = g.cell(shifted(f, d, -1)), cr = g.cell(f);
      const double lim = a > 0 ? std::min(rp[cr], rm[cl]) : std::min(rp[cl], rm[cr]);
      water[cl] -= lim * a;
      water[cr] += lim * a;
    });
}

void Vof::fractions(const std::vector<double>& eps, const std::vector<double>& water, std::vector<double>& alpha) const {
  const std::size_t nc = g_.cells();
  const double v = g_.cell_volume();
  for (std::size_t c = 0; c < nc; ++c) alpha[c] = water[c] / (eps[c] * v);
}

}  // namespace qs::cfd
