// FlowSolver (flow_solver.hpp): the state and its setters, the particle exchange's bookkeeping,
// the step's order, the stable step, derived fields, save and restore. The step's parts are in
// files of their own: flow_predictor.cpp (momentum: advection, diffusion, the predictor),
// flow_projection.cpp (the pressure equation and the velocity correction), flow_porous.cpp (the
// porous zones' laws) and vof.cpp (the water fraction's transport).
#include "flow_solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "quicksand/error.hpp"

namespace qs::cfd {

namespace {

// A saved field: its count, checked against the grid's (the state belongs to this scene), then
// its values (quicksand/bytes.hpp's layout).
template <class T>
void get(ByteReader& r, std::vector<T>& v) {
  if (r.remaining() < sizeof(std::uint64_t)) throw RunError("cfd_node state", "the state is truncated", "", "");
  const auto n = r.pod<std::uint64_t>();
  if (n != v.size() || r.remaining() / sizeof(T) < n)
    throw RunError("cfd_node state", "the state does not fit this grid", "a state is restored into the node that saved it",
                   "restore a state of the same scene");
  r.raw(v.data(), n * sizeof(T));
}

}  // namespace

FlowSolver::FlowSolver(FlowSettings s)
    : s_(std::move(s)), pressure_(s_.grid, s_.preconditioner, s_.tolerance, s_.max_iterations) {
  const Grid& g = s_.grid;
  const std::size_t nc = g.cells();
  for (int d = 0; d < 3; ++d) inv_h_[d] = 1.0 / g.h[d];
  for (int d = 0; d < 3; ++d) {
    const std::size_t nf = g.faces(d);
    for (auto* a : {&u_[d], &ustar_[d], &dcoef_[d], &uref_[d], &face_force_[d], &q_[d], &epsf_[d], &expl_[d]})
      a->assign(nf, 0.0);
    if (g.n[d] == 1) {
      QS_ASSERT(s_.bc[side_index(d, false)].kind == BcKind::empty && s_.bc[side_index(d, true)].kind == BcKind::empty);
    }
  }
  for (const auto& b : s_.bc) has_pressure_bc_ = has_pressure_bc_ || b.kind == BcKind::pressure;
  p_.assign(nc, 0.0);
  eps_.assign(nc, 1.0);
  alpha_.assign(nc, 1.0);
  water_.assign(nc, g.cell_volume());
  rho_.assign(nc, s_.rho_w);
  mu_.assign(nc, s_.mu_w);
  epsmu_.assign(nc, s_.mu_w);
  cell_force_.assign(3 * nc, 0.0);
  cell_k_.assign(nc, 0.0);
  zone_k_.assign(nc, 0.0);
  zone_force_.assign(3 * nc, 0.0);
  zone_of_.assign(nc, -1);
  for (std::size_t z = 0; z < s_.zones.size(); ++z)
    for (std::size_t c : s_.zones[z].cells) zone_of_[c] = static_cast<std::int8_t>(z);
  rhs_.assign(nc, 0.0);
  phi_.assign(nc, 0.0);
  for (int d = 0; d < 3; ++d) resid_[d].assign(g.faces(d), 0.0);
  if (s_.surface == SurfaceKind::vof) {
    std::array<double, 6> inflow_alpha{};
    for (int k = 0; k < 6; ++k) inflow_alpha[k] = s_.bc[k].water_fraction;
    vof_ = std::make_unique<Vof>(g, inflow_alpha, s_.compression);
  }
  apply_zone_porosity(eps_);
  set_alpha(alpha_);
}

void FlowSolver::set_porosity(const std::vector<double>& eps) {
  QS_ASSERT(eps.size() == eps_.size());
  eps_ = eps;
  apply_zone_porosity(eps_);
  const double v = s_.grid.cell_volume();
  for (std::size_t c = 0; c < eps_.size(); ++c) water_[c] = alpha_[c] * eps_[c] * v;
  update_properties();
}

void FlowSolver::set_alpha(const std::vector<double>& alpha) {
  QS_ASSERT(alpha.size() == alpha_.size());
  alpha_ = alpha;
  if (s_.surface == SurfaceKind::none) std::fill(alpha_.begin(), alpha_.end(), 1.0);
  const double v = s_.grid.cell_volume();
  for (std::size_t c = 0; c < eps_.size(); ++c) water_[c] = alpha_[c] * eps_[c] * v;
  update_properties();
}

void FlowSolver::update_properties() {
  for (std::size_t c = 0; c < eps_.size(); ++c) {
    const double a = std::clamp(alpha_[c], 0.0, 1.0);
    rho_[c] = a * s_.rho_w + (1 - a) * s_.rho_a;
    mu_[c] = a * s_.mu_w + (1 - a) * s_.mu_a;
    epsmu_[c] = eps_[c] * mu_[c];
  }
}

void FlowSolver::set_particle_exchange(const std::vector<double>& force_density, const std::vector<double>& k_density) {
  QS_ASSERT(force_density.size() == cell_force_.size() && k_density.size() == cell_k_.size());
  cell_force_ = force_density;
  cell_k_ = k_density;
  has_particle_k_ = std::any_of(cell_k_.begin(), cell_k_.end(), [](double k) { return k != 0; });
}

void FlowSolver::set_exchange_reference() { uref_ = u_; }

void FlowSolver::clear_particle_exchange() {
  std::fill(cell_force_.begin(), cell_force_.end(), 0.0);
  std::fill(cell_k_.begin(), cell_k_.end(), 0.0);
  has_particle_k_ = false;
}

void FlowSolver::face_average_all(const std::vector<double>& cellv, int d, std::vector<double>& out) const {
  // face_avg() for every face normal to d, in face order, without per-face branching inside rows.
  const Grid& g = s_.grid;
  const Int3 fd = g.face_dims(d);
  out.resize(g.faces(d));
  const std::size_t sc = d == 0 ? 1 : d == 1 ? static_cast<std::size_t>(g.n[0]) : static_cast<std::size_t>(g.n[0]) * g.n[1];
  std::size_t ix = 0;
  for (int k = 0; k < fd[2]; ++k)
    for (int j = 0; j < fd[1]; ++j)
      for (int i = 0; i < fd[0]; ++i, ++ix) {
        const Int3 f{i, j, k};
        const int m = f[d];
        if (m == 0) {
          out[ix] = cellv[g.cell(f)];
        } else if (m == g.n[d]) {
          out[ix] = cellv[g.cell(shifted(f, d, -1))];
        } else {
          const std::size_t c = g.cell(f);
          out[ix] = 0.5 * (cellv[c] + cellv[c - sc]);
        }
      }
}

void FlowSolver::deposit_to_faces(const std::vector<double>& cell_force) {
  // A cell's force component d is shared by its two faces normal to d, half each: a face's force
  // density is the mean of its two cells'. A pressure-outlet face's control volume is half a cell,
  // so its half of the force makes the boundary cell's full density there. The half that falls on
  // a fixed face (a wall, an inlet, an empty direction) is taken by that boundary: the fluid next
  // to a wall passes it on at once (exchange_to_fluid() and exchange_to_walls() account for both).
  const Grid& g = s_.grid;
  for (int d = 0; d < 3; ++d) std::fill(face_force_[d].begin(), face_force_[d].end(), 0.0);
  g.for_each_cell_ijk([&](const Int3& c, std::size_t ic) {
    for (int d = 0; d < 3; ++d) {
      const double fc = cell_force[3 * ic + d];
      if (fc == 0) continue;
      for (const Int3& f : {c, shifted(c, d, 1)}) {
        if (!face_active(d, f)) continue;
        const bool boundary = f[d] == 0 || f[d] == g.n[d];
        face_force_[d][g.face(d, f)] += boundary ? fc : 0.5 * fc;
      }
    }
  });
}

Real3 FlowSolver::exchange_to_fluid() const {
  const Grid& g = s_.grid;
  Real3 out{};
  for (int d = 0; d < 3; ++d)
    g.for_each_face(d, [&](const Int3& f, std::size_t ix) {
      const bool boundary = f[d] == 0 || f[d] == g.n[d];
      out[d] += face_force_[d][ix] * (boundary ? 0.5 : 1.0) * g.cell_volume();
    });
  return out;
}

Real3 FlowSolver::exchange_to_walls() const {
  const Grid& g = s_.grid;
  Real3 out{};
  g.for_each_cell_ijk([&](const Int3& c, std::size_t ic) {
    for (int d = 0; d < 3; ++d)
      for (const Int3& f : {c, shifted(c, d, 1)})
        if (!face_active(d, f)) out[d] += 0.5 * cell_force_[3 * ic + d] * g.cell_volume();
  });
  return out;
}

double FlowSolver::stable_step(double max_courant, double max_viscous_number) const {
  // Advection: Courant number dt sum_d max|u_d| / h_d per cell. Viscosity: the diagonal of each
  // face's explicit viscous operator, sum of coefficients / (eps rho)_face; the step is
  // max_viscous_number * 2 / diag, which for a uniform fluid is nu dt sum(1/h^2) = max_viscous_number.
  const Grid& g = s_.grid;
  double cmax = 0, vmax = 0;
  for_each_cell([&](std::size_t, const std::array<std::size_t, 6>& f) {
    double cs = 0;
    for (int d = 0; d < 3; ++d) cs += std::max(std::abs(u_[d][f[2 * d]]), std::abs(u_[d][f[2 * d + 1]])) / g.h[d];
    cmax = std::max(cmax, cs);
  });
  if (!s_.implicit_viscosity) ensure_viscous_coefficients();
  for (int d = 0; d < 3; ++d) {
    if (s_.implicit_viscosity) continue;  // backward Euler: no viscous limit
    g.for_each_interior_face(d, [&](const Int3& f, std::size_t ix) {
      const std::size_t il = g.cell(shifted(f, d, -1)), ir = g.cell(f);
      const double* c = &edge_[d][6 * ix];
      double diag = c[2 * d] + c[2 * d + 1];
      for (int e = 0; e < 3; ++e) {
        if (e == d || g.n[e] < 2) continue;
        for (int sgn = 0; sgn < 2; ++sgn) {
          const bool inside = sgn ? f[e] + 1 < g.n[e] : f[e] > 0;
          diag += inside ? c[2 * e + sgn] : 3 * c[2 * e + sgn];  // the wall stencil's diagonal is 3x
        }
      }
      const double inertia = 0.5 * (eps_[il] + eps_[ir]) * 0.5 * (rho_[il] + rho_[ir]);
      vmax = std::max(vmax, diag / inertia);
    });
  }
  // A moving lid or an inlet drives the flow from the start: its speed counts too.
  for (int sd = 0; sd < 6; ++sd)
    if (s_.bc[sd].kind == BcKind::velocity) {
      double cs = 0;
      for (int d = 0; d < 3; ++d) cs += std::abs(s_.bc[sd].velocity[d]) / g.h[d];
      cmax = std::max(cmax, cs);
    }
  double dt = std::numeric_limits<double>::infinity();
  if (cmax > 0) dt = std::min(dt, max_courant / cmax);
  if (vmax > 0) dt = std::min(dt, 2 * max_viscous_number / vmax);
  return dt;
}

StepStats FlowSolver::step(double dt, const std::vector<double>& eps_next_in) {
  const Grid& g = s_.grid;
  const std::size_t nc = g.cells();
  StepStats st;
  viscous_iterations_ = 0;
  std::vector<double> eps_next = eps_next_in;
  apply_zone_porosity(eps_next);

  // Courant number of this step (from the velocity at its start).
  {
    double cmax = 0;
    for_each_cell([&](std::size_t, const std::array<std::size_t, 6>& f) {
      double cs = 0;
      for (int d = 0; d < 3; ++d) cs += std::max(std::abs(u_[d][f[2 * d]]), std::abs(u_[d][f[2 * d + 1]])) / g.h[d];
      cmax = std::max(cmax, cs);
    });
    st.courant = dt * cmax;
  }

  predict(dt, eps_next);  // flow_predictor.cpp
  project(dt, eps_next, st);  // flow_projection.cpp

  if (vof_) vof_->advect(dt, u_, epsf_, eps_, eps_next, alpha_, water_);

  // Continuity residual of the step.
  const double dmax = continuity_residual(dt, eps_next);
  last_div_ = dmax;
  st.max_divergence = dmax;
  st.viscous_iterations = viscous_iterations_;

  // The mixture's properties change only with alpha (VOF) or the porosity.
  const bool eps_changed = eps_next != eps_;
  eps_ = eps_next;
  const double v = g.cell_volume();
  if (vof_) {
    vof_->fractions(eps_, water_, alpha_);
    update_properties();
  } else if (eps_changed) {
    for (std::size_t c = 0; c < nc; ++c) water_[c] = alpha_[c] * eps_[c] * v;
    update_properties();
  }
  return st;
}

void FlowSolver::cell_velocity(std::vector<double>& out) const {
  out.resize(3 * s_.grid.cells());
  for_each_cell([&](std::size_t ic, const std::array<std::size_t, 6>& f) {
    for (int d = 0; d < 3; ++d) out[3 * ic + d] = 0.5 * (u_[d][f[2 * d]] + u_[d][f[2 * d + 1]]);
  });
}

void FlowSolver::cell_pressure_gradient(std::vector<double>& out) const {
  const Grid& g = s_.grid;
  out.assign(3 * g.cells(), 0.0);
  g.for_each_cell_ijk([&](const Int3& c, std::size_t ic) {
    for (int d = 0; d < 3; ++d) {
      if (g.n[d] < 2) continue;
      // Gradient on the lower and upper faces; a fixed (wall, inlet) face takes the other's.
      double lo = 0, hi = 0;
      bool has_lo = true, has_hi = true;
      if (c[d] > 0)
        lo = (p_[ic] - p_[g.cell(shifted(c, d, -1))]) / g.h[d];
      else if (s_.bc[side_index(d, false)].kind == BcKind::pressure)
        lo = (p_[ic] - s_.bc[side_index(d, false)].pressure_pa) / (0.5 * g.h[d]);
      else
        has_lo = false;
      if (c[d] < g.n[d] - 1)
        hi = (p_[g.cell(shifted(c, d, 1))] - p_[ic]) / g.h[d];
      else if (s_.bc[side_index(d, true)].kind == BcKind::pressure)
        hi = (s_.bc[side_index(d, true)].pressure_pa - p_[ic]) / (0.5 * g.h[d]);
      else
        has_hi = false;
      out[3 * ic + d] = has_lo && has_hi ? 0.5 * (lo + hi) : has_lo ? lo : hi;
    }
  });
}

double FlowSolver::fluid_volume() const {
  double s = 0;
  for (double e : eps_) s += e;
  return s * s_.grid.cell_volume();
}

double FlowSolver::total_water() const {
  double s = 0;
  for (double w : water_) s += w;
  return s;
}

double FlowSolver::boundary_inflow() const {
  const Grid& g = s_.grid;
  double in = 0;
  for (int d = 0; d < 3; ++d) {
    const double area = g.cell_volume() / g.h[d];
    g.for_each_face(d, [&](const Int3& f, std::size_t ix) {
      if (f[d] != 0 && f[d] != g.n[d]) return;
      const double flux = epsf_[d][ix] * u_[d][ix] * area;
      in += f[d] == 0 ? flux : -flux;
    });
  }
  return in;
}

void FlowSolver::save(std::vector<std::uint8_t>& out) const {
  ByteWriter w(out);
  for (int d = 0; d < 3; ++d) {
    w.vec(u_[d]);
    w.vec(uref_[d]);
    w.vec(epsf_[d]);
  }
  w.vec(p_);
  w.vec(eps_);
  w.vec(alpha_);
  w.vec(water_);
  w.vec(cell_force_);
  w.vec(cell_k_);
}

void FlowSolver::restore(ByteReader& r) {
  for (int d = 0; d < 3; ++d) {
    get(r, u_[d]);
    get(r, uref_[d]);
    get(r, epsf_[d]);
  }
  get(r, p_);
  get(r, eps_);
  get(r, alpha_);
  get(r, water_);
  get(r, cell_force_);
  get(r, cell_k_);
  has_particle_k_ = std::any_of(cell_k_.begin(), cell_k_.end(), [](double k) { return k != 0; });
  update_properties();
}

}  // namespace qs::cfd
