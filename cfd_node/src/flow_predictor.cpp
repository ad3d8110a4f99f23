// FlowSolver's momentum equation (flow_solver.hpp): the explicit advection and diffusion terms,
// the viscous operator's coefficients, the implicit viscous step and the predictor.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "flow_solver.hpp"
#include "quicksand/error.hpp"

namespace qs::cfd {

namespace {

// van Leer-limited face value between an upwind node a and a downwind node b (aa: the node
// upwind of a): second order where the field is smooth, first order at extrema.
inline double limited(double aa, double a, double b) {
  const double db = b - a;
  if (std::abs(db) <= 1e-300) return a;
  const double r = (a - aa) / db;
  const double psi = (r + std::abs(r)) / (1.0 + std::abs(r));
  return a + 0.5 * psi * db;
}

// Viscosity on an edge between cells: the harmonic mean, which keeps the shear stress continuous
// across a water/air interface (an arithmetic mean gives the air next to water the water's
// viscosity, and the explicit step a limit 50 times shorter).
inline double edge_mu(double a, double b) { return 2 * a * b / (a + b); }
inline double edge_mu(double a, double b, double c, double d) {
  return 4 / (1 / a + 1 / b + 1 / c + 1 / d);
}

}  // namespace

double FlowSolver::ghost_tangential(int d, int e, bool high, double inner) const {
  const BoundaryCondition& b = s_.bc[side_index(e, high)];
  switch (b.kind) {
    case BcKind::wall: return -inner;
    case BcKind::velocity: return 2 * b.velocity[d] - inner;
    default: return inner;  // slip, pressure outlet (zero gradient), empty
  }
}

double FlowSolver::u_at(int d, Int3 f) const {
  const Grid& g = s_.grid;
  const Int3 fd = g.face_dims(d);
  // Along d the node index is clamped (the boundary face holds its own value).
  f[d] = std::clamp(f[d], 0, fd[d] - 1);
  for (int e = 0; e < 3; ++e) {
    if (e == d) continue;
    if (f[e] < 0) {
      Int3 m = f;
      m[e] = std::min(-f[e] - 1, g.n[e] - 1);
      return ghost_tangential(d, e, false, u_at(d, m));
    }
    if (f[e] >= g.n[e]) {
      Int3 m = f;
      m[e] = std::max(2 * g.n[e] - 1 - f[e], 0);
      return ghost_tangential(d, e, true, u_at(d, m));
    }
  }
  return u_[d][g.face(d, f)];
}

// The viscous operator's coefficients on the interior faces, 6 per face (to the -x, +x, -y, +y,
// -z, +z neighbour), N s/m^4 per (m/s): along d eps mu of the cell between the two nodes over h^2;
// across, the harmonic mean of the four cells around the edge over h^2, or at a no-slip wall
// (or inlet) the harmonic mean of the two wall cells over h^2 (the wall stencil multiplies it);
// 0 for slip, outlet and empty sides. Rebuilt when eps mu changed; the explicit terms, the step
// limit and the implicit predictor all read it, so the three agree.
void FlowSolver::ensure_viscous_coefficients() const {
  if (edge_key_ == epsmu_ && !edge_[0].empty()) return;
  edge_key_ = epsmu_;
  const Grid& g = s_.grid;
  const Int3 n = g.n;
  for (int d = 0; d < 3; ++d) {
    edge_[d].assign(6 * g.faces(d), 0.0);
    g.for_each_interior_face(d, [&](const Int3& f, std::size_t ix) {
      const Int3 cl = shifted(f, d, -1);
      const std::size_t il = g.cell(cl), ir = g.cell(f);
      double* c = &edge_[d][6 * ix];
      c[2 * d] = epsmu_[il] / (g.h[d] * g.h[d]);
      c[2 * d + 1] = epsmu_[ir] / (g.h[d] * g.h[d]);
      for (int e = 0; e < 3; ++e) {
        if (e == d || n[e] < 2) continue;
        const double h2 = g.h[e] * g.h[e];
        for (int sgn = -1; sgn <= 1; sgn += 2) {
          const Int3 fn = shifted(f, e, sgn);
          double v = 0;
          if (fn[e] >= 0 && fn[e] < n[e]) {
            v = edge_mu(epsmu_[il], epsmu_[ir], epsmu_[g.cell(shifted(cl, e, sgn))], epsmu_[g.cell(shifted(f, e, sgn))]) / h2;
          } else {
            const BcKind kind = s_.bc[side_index(e, sgn > 0)].kind;
            if (kind == BcKind::wall || kind == BcKind::velocity) v = edge_mu(epsmu_[il], epsmu_[ir]) / h2;
          }
          c[2 * e + (sgn > 0)] = v;
        }
      }
    });
  }
}

// The explicit part of the momentum equation on the faces normal to d, N/m^3:
//   -rho [div(eps u u_d) - u_d div(eps u)] + div(eps mu grad u_d)
// Faces whose whole stencil (two nodes each way) is inside take the direct path; the others look
// their neighbours up through u_at(), which supplies the boundary's ghost values.
template <bool Interior>
double FlowSolver::face_terms(int d, const Int3& f) const {
  const Grid& g = s_.grid;
  const Int3 n = g.n;
  const Int3 fd = g.face_dims(d);
  const std::size_t sd[3] = {1, static_cast<std::size_t>(fd[0]), static_cast<std::size_t>(fd[0]) * fd[1]};
  const std::size_t ix = g.face(d, f);
  const std::vector<double>& ud = u_[d];
  auto node = [&](int e, int k) -> double {
    if constexpr (Interior) {
      return ud[static_cast<std::size_t>(static_cast<std::ptrdiff_t>(ix) + static_cast<std::ptrdiff_t>(k) * static_cast<std::ptrdiff_t>(sd[e]))];
    } else {
      return u_at(d, shifted(f, e, k));
    }
  };
  const Int3 cl = shifted(f, d, -1), cr = f;  // the two cells the face separates
  const std::size_t il = g.cell(cl), ir = g.cell(cr);
  const double uf = ud[ix];
  const double* ec = &edge_[d][6 * ix];
  double adv = 0, divq = 0, visc = 0;
  const bool central = s_.central_advection;
  auto limited = [central](double aa, double a, double b) { return central ? 0.5 * (a + b) : qs::cfd::limited(aa, a, b); };
  // Along d: the control volume's faces are the centres of cl and cr.
  {
    const std::vector<double>& qd = q_[d];
    const double qr = 0.5 * (qd[ix] + qd[ix + sd[d]]);
    const double ql = 0.5 * (qd[ix - sd[d]] + qd[ix]);
    const double up1 = node(d, 1), um1 = node(d, -1);
    if (!s_.stokes) {
      const double pr = qr >= 0 ? limited(um1, uf, up1) : limited(node(d, 2), up1, uf);
      const double pl = ql >= 0 ? limited(node(d, -2), um1, uf) : limited(up1, uf, um1);
      adv += (qr * pr - ql * pl) * inv_h_[d];
      divq += (qr - ql) * inv_h_[d];
    }
    visc += ec[2 * d + 1] * (up1 - uf) - ec[2 * d] * (uf - um1);
  }
  for (int e = 0; e < 3; ++e) {
    if (e == d || n[e] < 2) continue;  // an empty direction carries neither flux nor shear
    const Int3 fe = g.face_dims(e);
    const std::size_t qe_s[3] = {1, static_cast<std::size_t>(fe[0]), static_cast<std::size_t>(fe[0]) * fe[1]};
    const std::size_t qel = g.face(e, cl), qer = g.face(e, cr);  // e-faces of cl and cr on their low side
    for (int s = -1; s <= 1; s += 2) {
      const bool high = s > 0;
      const bool inside = Interior || (f[e] + s >= 0 && f[e] + s < n[e]);
      const BoundaryCondition& b = s_.bc[side_index(e, high)];
      // Transport through the edge: the e-flux of cl and cr on side s.
      const double qe = 0.5 * (q_[e][qel + (high ? qe_s[e] : 0)] + q_[e][qer + (high ? qe_s[e] : 0)]);
      const double un = inside ? node(e, s) : 0.0;
      if (!s_.stokes) {
        double phi;
        if (inside) {
          phi = qe * s >= 0 ? limited(node(e, -s), uf, un) : limited(node(e, 2 * s), un, uf);
        } else {
          phi = b.kind == BcKind::wall ? 0.0 : b.kind == BcKind::velocity ? b.velocity[d] : uf;
        }
        adv += s * qe * phi * inv_h_[e];
        divq += s * qe * inv_h_[e];
      }
      const double ce = ec[2 * e + high];  // eps mu / h^2 of this side (ensure_viscous_coefficients)
      if (inside) {
        visc += ce * (un - uf);
      } else if (b.kind == BcKind::wall || b.kind == BcKind::velocity) {
        // No slip: the wall gradient from the quadratic through the wall value and the two
        // nearest nodes (second order; exact for a parabola).
        const double uw = b.kind == BcKind::velocity ? b.velocity[d] : 0.0;
        visc += ce * (8 * uw - 9 * uf + node(e, -s)) / 3;
      }
    }
  }
  const double rho_f = 0.5 * (rho_[il] + rho_[ir]);
  return -rho_f * (adv - uf * divq) + visc;
}

void FlowSolver::explicit_terms(int d, std::vector<double>& a) const {
  ensure_viscous_coefficients();
  const Grid& g = s_.grid;
  const Int3 n = g.n;
  std::fill(a.begin(), a.end(), 0.0);
  if (n[d] < 2) return;
  g.for_each_interior_face(d, [&](const Int3& f, std::size_t ix) {
    bool interior = f[d] >= 2 && f[d] <= n[d] - 2;
    for (int e = 0; e < 3 && interior; ++e)
      if (e != d && n[e] > 1) interior = f[e] >= 2 && f[e] <= n[e] - 3;
    a[ix] = interior ? face_terms<true>(d, f) : face_terms<false>(d, f);
  });
  // A pressure outlet face takes the explicit acceleration of its interior neighbour (zero normal
  // gradient of du/dt): that face's terms (N/m^3) times the ratio of the two faces' inertia
  // eps rho. The outlet face's is its cell's; the interior face's is the mean of its two cells'.
  // Copying the force density itself gave an air cell under the outlet the acceleration of a
  // face half in water, 400 times too large, and a surface that sloshed below the outlet drove
  // air jets through it that grew without bound (tests/validation/cfd_vof_test.cpp).
  for (int high = 0; high < 2; ++high) {
    if (s_.bc[side_index(d, high != 0)].kind != BcKind::pressure) continue;
    const int m = high ? n[d] : 0, mi = high ? n[d] - 1 : 1;
    g.for_each_face(d, [&](const Int3& f, std::size_t ix) {
      if (f[d] != m) return;
      Int3 fi = f;
      fi[d] = mi;
      const std::size_t cb = g.cell(high ? shifted(f, d, -1) : f);      // the outlet face's cell
      const std::size_t cn = g.cell(high ? shifted(f, d, -2) : shifted(f, d, 1));  // the next one in
      const double inertia_in = 0.25 * (eps_[cb] + eps_[cn]) * (rho_[cb] + rho_[cn]);
      a[ix] = a[g.face(d, fi)] * (eps_[cb] * rho_[cb] / inertia_in);
    });
  }
}

double FlowSolver::pressure_face_gradient(int d, const Int3& f) const {
  const Grid& g = s_.grid;
  if (f[d] == 0) return (p_[g.cell(f)] - s_.bc[side_index(d, false)].pressure_pa) * (2 * inv_h_[d]);
  if (f[d] == g.n[d]) return (s_.bc[side_index(d, true)].pressure_pa - p_[g.cell(shifted(f, d, -1))]) * (2 * inv_h_[d]);
  return (p_[g.cell(f)] - p_[g.cell(shifted(f, d, -1))]) * inv_h_[d];
}

// Delta form of an implicit viscous step (backward Euler in the viscous term):
//   (eps rho / dt + K - L) (u* - u^n) = R
// with L the symmetric part of the viscous operator between interior faces (a wall's
// second-order stencil enters by its diagonal; couplings to boundary faces stay explicit, in R).
// Solved by Jacobi-preconditioned CG; it changes only the transient, not a steady state (R = 0).
void FlowSolver::implicit_viscous_predictor(int d) {
  const Grid& g = s_.grid;
  const Int3 n = g.n;
  if (n[d] < 2) return;
  const Int3 fd = g.face_dims(d);
  const std::size_t nf = g.faces(d);
  const std::size_t sd[3] = {1, static_cast<std::size_t>(fd[0]), static_cast<std::size_t>(fd[0]) * fd[1]};
  auto& diag = vdiag_;
  auto& coef = vcoef_[d];  // 6 per face: couplings to the -x, +x, -y, +y, -z, +z neighbours
  auto& vd = vvisc_[d];    // the viscous part of each interior face's diagonal (0: not interior)
  // From the shared viscous coefficients: couplings between interior faces, and the viscous part
  // of each interior face's diagonal (a wall side counts 3x, the wall stencil's diagonal).
  ensure_viscous_coefficients();
  if (vcache_[d] != epsmu_ || coef.empty()) {
    vcache_[d] = epsmu_;
    coef.assign(6 * nf, 0.0);
    vd.assign(nf, 0.0);
    g.for_each_interior_face(d, [&](const Int3& f, std::size_t ix) {
      const double* c = &edge_[d][6 * ix];
      double dg = 0;
      for (int e = 0; e < 3; ++e) {
        if (g.n[e] < 2) continue;
        for (int sgn = 0; sgn < 2; ++sgn) {
          const double v = c[2 * e + sgn];
          const bool couple = e == d ? (sgn ? f[d] + 1 < n[d] : f[d] - 1 > 0) : (sgn ? f[e] + 1 < n[e] : f[e] > 0);
          const bool wall_side = e != d && !couple;
          dg += wall_side ? 3 * v : v;
          if (couple) coef[6 * ix + 2 * e + sgn] = v;
        }
      }
      vd[ix] = dg > 0 ? dg : 1e-300;  // marks the face as interior
    });
  }
  diag.assign(nf, 0.0);
  bool any = false;
  for (std::size_t ix = 0; ix < nf; ++ix)
    if (vd[ix] != 0) {
      diag[ix] = 1.0 / dcoef_[d][ix] + vd[ix];
      any = true;
    }
  if (!any) return;
  // CG on the interior faces for delta = u* - u^n; rows of other faces are identity.
  auto apply = [&](const std::vector<double>& x, std::vector<double>& y) {
    for (std::size_t ix = 0; ix < nf; ++ix) {
      if (diag[ix] == 0) {
        y[ix] = 0;
        continue;
      }
      double v = diag[ix] * x[ix];
      for (int e = 0; e < 3; ++e) {
        const double cm = coef[6 * ix + 2 * e], cp = coef[6 * ix + 2 * e + 1];
        if (cm != 0) v -= cm * x[ix - sd[e]];
        if (cp != 0) v -= cp * x[ix + sd[e]];
      }
      y[ix] = v;
    }
  };
  std::vector<double>& x = vx_;
  std::vector<double>& r = vr_;
  std::vector<double>& z = vz_;
  std::vector<double>& pp = vp_;
  std::vector<double>& q = vq_;
  for (auto* v : {&x, &r, &z, &pp, &q}) v->assign(nf, 0.0);
  double bnorm2 = 0, scale2 = 0;
  for (std::size_t ix = 0; ix < nf; ++ix)
    if (diag[ix] != 0) {
      x[ix] = resid_[d][ix] * dcoef_[d][ix];  // the explicit step as the first guess
      bnorm2 += resid_[d][ix] * resid_[d][ix];
      const double m = u_[d][ix] / dcoef_[d][ix];  // the momentum term (eps rho / dt + K) u^n
      scale2 += m * m;
    }
  if (bnorm2 == 0) return;
  apply(x, q);
  double rz = 0;
  for (std::size_t ix = 0; ix < nf; ++ix)
    if (diag[ix] != 0) {
      r[ix] = resid_[d][ix] - q[ix];
      z[ix] = r[ix] / diag[ix];
      pp[ix] = z[ix];
      rz += r[ix] * z[ix];
    }
  // The pressure's tolerance, relative to the larger of ||R|| and the momentum term's norm: the
  // viscous solve shapes the transient only (R -> 0 at a steady state, where the scheme is exact
  // whatever this tolerance), so near a steady state it need not chase a vanishing R.
  const double tol2 = s_.tolerance * s_.tolerance * std::max(bnorm2, scale2);
  std::uint32_t it = 0;
  double rr = 0;
  for (std::size_t ix = 0; ix < nf; ++ix) rr += r[ix] * r[ix];
  while (rr > tol2 && it < 1000) {
    apply(pp, q);
    double pq = 0;
    for (std::size_t ix = 0; ix < nf; ++ix) pq += pp[ix] * q[ix];
    const double alpha = rz / pq;
    double rz_new = 0;
    rr = 0;
    for (std::size_t ix = 0; ix < nf; ++ix) {
      if (diag[ix] == 0) continue;
      x[ix] += alpha * pp[ix];
      r[ix] -= alpha * q[ix];
      z[ix] = r[ix] / diag[ix];
      rz_new += r[ix] * z[ix];
      rr += r[ix] * r[ix];
    }
    const double beta = rz_new / rz;
    rz = rz_new;
    for (std::size_t ix = 0; ix < nf; ++ix)
      if (diag[ix] != 0) pp[ix] = z[ix] + beta * pp[ix];
    ++it;
  }
  if (rr > tol2)
    throw RunError("cfd_node", fmt::format("the implicit viscous step did not converge in {} iterations", it),
                   "every fluid step solves its viscous system", "shorten the step (time_step.max_courant)");
  viscous_iterations_ += it;
  for (std::size_t ix = 0; ix < nf; ++ix)
    if (diag[ix] != 0) ustar_[d][ix] = u_[d][ix] + x[ix];
}

// The predictor: the explicit terms at the step's start, the exchange (particles, porous zones),
// and u* = u^n + D R face by face; the same loop writes the pressure equation's face coefficients
// (eps c D / h^2, with D = 1 / (eps rho / dt + K) of the predictor) for project().
void FlowSolver::predict(double dt, const std::vector<double>& eps_next) {
  const Grid& g = s_.grid;
  const Int3 n = g.n;
  // Explicit terms with the state at the start of the step.
  for (int d = 0; d < 3; ++d) {
    face_average_all(eps_, d, q_[d]);
    for (std::size_t ix = 0; ix < q_[d].size(); ++ix) q_[d][ix] *= u_[d][ix];
  }
  for (int d = 0; d < 3; ++d) explicit_terms(d, expl_[d]);
  update_zone_exchange();
  deposit_to_faces(cell_force_);

  // Predictor with the implicit exchange, and the pressure equation's coefficients.
  std::vector<double>& diag_extra = pressure_.extra_diagonal();
  std::fill(diag_extra.begin(), diag_extra.end(), 0.0);
  std::fill(rhs_.begin(), rhs_.end(), 0.0);
  for (int d = 0; d < 3; ++d) {
    std::vector<double>& a = pressure_.face_coefficient(d);
    const double h2 = g.h[d] * g.h[d];
    face_average_all(eps_next, d, epsf_[d]);
    // Face densities change only with the water fraction; exchange coefficients only when set.
    if (s_.surface != SurfaceKind::none || frho3_[d].empty()) face_average_all(rho_, d, frho3_[d]);
    const std::vector<double>& frho_ = frho3_[d];
    if (has_particle_k_) face_average_all(cell_k_, d, fkp_); else fkp_.assign(g.faces(d), 0.0);
    if (!s_.zones.empty()) face_average_all(zone_k_, d, fkz_); else fkz_.assign(g.faces(d), 0.0);
    g.for_each_face(d, [&](const Int3& f, std::size_t ix) {
      const double ef = epsf_[d][ix];
      a[ix] = 0;
      if (!face_active(d, f)) {
        const BoundaryCondition& b = s_.bc[side_index(d, f[d] != 0)];
        ustar_[d][ix] = (f[d] == 0 || f[d] == n[d]) && b.kind == BcKind::velocity ? b.velocity[d] : 0.0;
        dcoef_[d][ix] = 0;
        return;
      }
      const double rf = frho_[ix];
      const double kp = fkp_[ix], kz = fkz_[ix];
      double vs = 0, ez = 0;
      if (kz > 0 || !s_.zones.empty()) {
        // Zone skeleton velocity and buoyancy reaction, face-averaged.
        const auto zone_vs = [&](std::size_t c) { return zone_of_[c] >= 0 ? s_.zones[zone_of_[c]].solid_velocity[d] : 0.0; };
        const bool lo_in = f[d] > 0, hi_in = f[d] < n[d];
        const std::size_t cl = lo_in ? g.cell(shifted(f, d, -1)) : g.cell(f), ch = hi_in ? g.cell(f) : cl;
        const double kl = zone_k_[cl], kh = zone_k_[ch];
        vs = (kl + kh) > 0 ? (kl * zone_vs(cl) + kh * zone_vs(ch)) / (kl + kh) : 0.0;
        ez = 0.5 * (zone_force_[3 * cl + d] + zone_force_[3 * ch + d]);
      }
      const double inertia = ef * rf / dt;
      const double dc = 1.0 / (inertia + kp + kz);
      const double cf = s_.form == Form::model_a ? ef : 1.0;
      dcoef_[d][ix] = dc;
      // Incremental form: the predictor carries the last pressure, the projection its change.
      // R is the whole explicit balance at u^n; at a steady state R = 0 is the discrete steady
      // equation, whatever the implicit operator below is.
      const double r = expl_[d][ix] + kp * (uref_[d][ix] - u_[d][ix]) + kz * (vs - u_[d][ix]) + face_force_[d][ix] + ez +
                       ef * rf * s_.gravity[d] - cf * pressure_face_gradient(d, f);
      resid_[d][ix] = r;
      ustar_[d][ix] = u_[d][ix] + dc * r;
      if (f[d] > 0 && f[d] < n[d]) {
        a[ix] = ef * cf * dc / h2;
      } else {
        const Int3 c = f[d] == 0 ? f : shifted(f, d, -1);
        diag_extra[g.cell(c)] += 2 * ef * cf * dc / h2;  // the change of a fixed boundary pressure is 0
      }
    });
    if (s_.implicit_viscosity) implicit_viscous_predictor(d);
  }
}

}  // namespace qs::cfd
