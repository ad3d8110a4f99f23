// The locally averaged incompressible Navier-Stokes equations with porosity eps(x, t), one fluid
// or a water/air mixture, on a uniform staggered (MAC) grid (docs/cfd.md):
//
//   continuity   d(eps)/dt + div(eps u) = 0
//   momentum     eps rho Du/Dt = -c grad p + div(eps mu grad u) + eps rho g - K (u - u_ref) + E
//
// with c = eps (MODEL_A) or 1 (MODEL_B), rho = alpha rho_w + (1 - alpha) rho_a and
// mu = alpha mu_w + (1 - alpha) mu_a; K (N s/m^4) and E (N/m^3) are the momentum exchange with the
// solid (particles, porous zones), K treated implicitly. The advective term is written as
// rho [div(eps u u) - u div(eps u)] = eps rho (u . grad) u, with van Leer-limited (or central)
// face values.
//
// One step (dt) is an incremental projection: a predictor u* = u^n + D R with the last pressure
// and the exchange implicit (R the whole explicit balance; with implicit viscosity the delta form
// (1/D - L)(u* - u^n) = R), then the pressure change phi from
//   div( eps c D grad phi ) = div(eps u*) + (eps^{n+1} - eps^n) / dt,   D = 1 / (eps rho / dt + K),
// and u = u* - D c grad phi, p += phi. A steady state is the discrete steady equation; the discrete
// continuity equation holds to the pressure solver's tolerance, including d(eps)/dt, so the fluid
// volume balances. The run starts from the pressure that balances the body forces
// (initialize_pressure()).
// The water fraction is advected after the projection with the step's volume fluxes by a
// flux-corrected (Zalesak) scheme: upwind fluxes plus limited Lax-Wendroff (and optional interface
// compression) fluxes, conservative by construction and bounded in [0, 1] (vof.hpp).
//
// The parts are in files of their own: flow_predictor.cpp (the momentum equation and the
// predictor), flow_projection.cpp (the pressure equation and the correction), flow_porous.cpp
// (porous zones), vof.cpp (the water fraction); flow_solver.cpp holds the state and the step's order.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "grid.hpp"
#include "pressure_solver.hpp"
#include "quicksand/bytes.hpp"
#include "vof.hpp"

namespace qs::cfd {

enum class Form { model_a, model_b };
enum class BcKind { empty, wall, slip, velocity, pressure };
enum class SurfaceKind { none, fixed, vof };

struct BoundaryCondition {
  BcKind kind = BcKind::wall;
  Real3 velocity{};           // m/s (velocity inlet; a moving wall)
  double pressure_pa = 0;     // pressure outlet
  double water_fraction = 0;  // alpha of fluid entering through it
};

// A porous zone's sink law, per unit volume, acting on the interstitial slip u - v_s.
struct PorousLaw {
  enum class Kind { ergun, darcy } kind = Kind::ergun;
  double diameter_m = 0, sphericity = 1;  // Ergun
  double permeability_m2 = 0;              // Darcy
};
struct PorousZoneSpec {
  std::vector<std::size_t> cells;
  double porosity = 1;
  PorousLaw law;
  Real3 solid_velocity{};
};

struct FlowSettings {
  Grid grid;
  std::array<BoundaryCondition, 6> bc;  // by side_index(d, high)
  Form form = Form::model_b;
  bool stokes = false;
  Real3 gravity{0, 0, -9.81};
  double rho_w = 1000, mu_w = 1e-3, rho_a = 1.2, mu_a = 1.8e-5;
  SurfaceKind surface = SurfaceKind::none;
  double compression = 0;  // c_alpha
  Preconditioner preconditioner = Preconditioner::dic;
  double tolerance = 1e-10;
  std::uint32_t max_iterations = 2000;
  std::vector<PorousZoneSpec> zones;
  bool implicit_viscosity = false;  // true: backward Euler in the viscous term (closed boxes only, cfd_scene.cpp)
  bool central_advection = false;  // true: central face values (second order, for cell Reynolds numbers below 2)
};

struct StepStats {
  std::uint32_t pressure_iterations = 0;
  double pressure_residual = 0;
  bool refactored = false;
  double courant = 0;           // max over cells of dt sum_d |u_d| / h_d (outflow faces)
  double max_divergence = 0;    // max |div(eps u) + d(eps)/dt| after the step, 1/s
  std::uint32_t viscous_iterations = 0;  // implicit viscosity: CG iterations of the step (all components)
};

class FlowSolver {
 public:
  explicit FlowSolver(FlowSettings s);

  const FlowSettings& settings() const { return s_; }
  const Grid& grid() const { return s_.grid; }

  // State. Face velocities per direction; cell pressure (Pa), porosity, water fraction alpha,
  // water volume per cell (m^3; the conserved quantity of the VOF).
  std::vector<double>& velocity(int d) { return u_[d]; }
  const std::vector<double>& velocity(int d) const { return u_[d]; }
  const std::vector<double>& pressure() const { return p_; }
  const std::vector<double>& porosity() const { return eps_; }
  const std::vector<double>& alpha() const { return alpha_; }
  const std::vector<double>& density() const { return rho_; }
  const std::vector<double>& viscosity() const { return mu_; }
  const std::vector<double>& water_volume() const { return water_; }

  // Sets the porosity now (no time derivative: the initial state, a restore).
  void set_porosity(const std::vector<double>& eps);
  // Sets alpha (initial water fraction) and the water volumes and mixture properties from it.
  void set_alpha(const std::vector<double>& alpha);
  // Sets the pressure (a restore; the initial hydrostatic guess).
  void set_pressure(const std::vector<double>& p) { p_ = p; }

  // Momentum exchange with particles, per cell: force density the fluid receives (N/m^3, 3
  // components, x fastest per cell: index 3 c + d) and the implicit coefficient K (N s/m^4).
  // The reference velocity of the implicit part is the face velocity at the last
  // set_exchange_reference() (the field the particles were given).
  void set_particle_exchange(const std::vector<double>& force_density, const std::vector<double>& k_density);
  void set_exchange_reference();
  void clear_particle_exchange();
  // The particle force of the last step, N, split into what the fluid's momentum equations
  // received (summed over faces times their control volumes) and what went straight to walls
  // (the halves on fixed faces). Their sum is the deposited total (tested).
  Real3 exchange_to_fluid() const;
  Real3 exchange_to_walls() const;

  // The largest stable step for the current velocity: max_courant and max_viscous_number.
  double stable_step(double max_courant, double max_viscous_number) const;

  // One step of dt, ending with porosity eps_next (eps_next may be porosity() itself).
  StepStats step(double dt, const std::vector<double>& eps_next);

  void refactor_preconditioner() { pressure_.refactor(); }
  // Solves for the pressure that balances the body forces with the fluid at rest (the start of a
  // run, a porosity or exchange set at once); velocities are not changed.
  void initialize_pressure();

  // Cell-centred velocity (3 per cell) and pressure gradient (3 per cell, Pa/m).
  void cell_velocity(std::vector<double>& out) const;
  void cell_pressure_gradient(std::vector<double>& out) const;
  // Total fluid volume sum eps V, m^3, and water volume sum W, m^3.
  double fluid_volume() const;
  double total_water() const;
  // Net volume flux into the box through its boundaries at the current velocity, m^3/s.
  double boundary_inflow() const;
  // max |div(eps u) + (eps - eps_prev)/dt| for the last step, 1/s.
  double last_divergence() const { return last_div_; }

  // Bytes that let a restore continue bit for bit (appended to out; restore reads them from r).
  void save(std::vector<std::uint8_t>& out) const;
  void restore(ByteReader& r);

 private:
  void update_properties();
  void update_zone_exchange();
  double face_avg(const std::vector<double>& cellv, int d, const Int3& f) const;
  void face_average_all(const std::vector<double>& cellv, int d, std::vector<double>& out) const;
  double u_at(int d, Int3 f) const;  // u_d at face node f; beyond a tangential boundary: the ghost value
  double ghost_tangential(int d, int e, bool high, double inner) const;
  // Its velocity is solved (interior, pressure boundary). Here, inline: the predictor's, the
  // projection's and the exchange's face loops ask it of every face.
  bool face_active(int d, const Int3& f) const {
    if (f[d] > 0 && f[d] < s_.grid.n[d]) return true;
    return s_.bc[side_index(d, f[d] != 0)].kind == BcKind::pressure;
  }
  void deposit_to_faces(const std::vector<double>& cell_force);
  void apply_zone_porosity(std::vector<double>& eps) const;
  void explicit_terms(int d, std::vector<double>& a) const;
  template <bool Interior>
  double face_terms(int d, const Int3& f) const;
  double pressure_face_gradient(int d, const Int3& f) const;
  double divergence(std::size_t c, const std::array<std::size_t, 6>& faces, const std::array<std::vector<double>, 3>& v) const;
  // Calls fn(c, faces) for every cell in index order, faces = {x lo, x hi, y lo, y hi, z lo, z hi}
  // (indices into the face arrays), without recomputing them from (i, j, k).
  template <class Fn>
  void for_each_cell(Fn&& fn) const {
    const Int3 n = s_.grid.n;
    const std::size_t nx = n[0], ny = n[1];
    std::size_t c = 0;
    for (int k = 0; k < n[2]; ++k)
      for (int j = 0; j < n[1]; ++j) {
        std::size_t fx = (nx + 1) * (j + ny * k), fy = nx * (j + (ny + 1) * k), fz = c;
        for (int i = 0; i < n[0]; ++i, ++c, ++fx, ++fy, ++fz)
          fn(c, std::array<std::size_t, 6>{fx, fx + 1, fy, fy + nx, fz, fz + nx * ny});
      }
  }
  // The step's parts (step() calls them in this order): the predictor with the pressure
  // equation's coefficients (flow_predictor.cpp), the projection (flow_projection.cpp), the
  // continuity residual of the step (1/s).
  void predict(double dt, const std::vector<double>& eps_next);
  void project(double dt, const std::vector<double>& eps_next, StepStats& st);
  double continuity_residual(double dt, const std::vector<double>& eps_next) const;
  void pin_reference();
  void implicit_viscous_predictor(int d);
  void ensure_viscous_coefficients() const;

  FlowSettings s_;
  Real3 inv_h_{};  // 1 / cell size per direction: the hot loops multiply instead of dividing
  std::array<std::vector<double>, 3> u_, ustar_, dcoef_, uref_, face_force_, q_, epsf_;
  std::vector<double> p_, eps_, alpha_, water_, rho_, mu_, epsmu_;
  std::vector<double> cell_force_, cell_k_;  // particle exchange per cell
  std::vector<double> zone_k_, zone_force_;  // porous-zone exchange per cell (K, and 3 E components)
  std::vector<std::int8_t> zone_of_;         // zone index per cell, -1 outside
  std::vector<double> rhs_, phi_, scratch_, fkp_, fkz_;
  std::array<std::vector<double>, 3> frho3_;
  bool has_particle_k_ = false;
  std::array<std::vector<double>, 3> resid_;
  std::vector<double> vdiag_, vx_, vr_, vz_, vp_, vq_;
  std::array<std::vector<double>, 3> vcoef_, vvisc_, vcache_;
  mutable std::vector<double> edge_key_;
  mutable std::array<std::vector<double>, 3> edge_;
  std::uint32_t viscous_iterations_ = 0;  // of the current step
  std::array<std::vector<double>, 3> expl_;
  PressureSolver pressure_;
  std::unique_ptr<Vof> vof_;  // the water fraction's transport; none without a VOF surface
  bool has_pressure_bc_ = false;
  double last_div_ = 0;
};

}  // namespace qs::cfd
