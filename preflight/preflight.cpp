#include "preflight/preflight.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "quicksand/closures/drag.hpp"

namespace qs::preflight {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A named value of a report, if it is there.
std::optional<double> value(const NodeReport& r, const std::string& name) {
  if (auto it = r.values.find(name); it != r.values.end()) return it->second;
  return std::nullopt;
}
std::string name_of(const NodeReport& r, const std::string& name) {
  auto it = r.names.find(name);
  return it == r.names.end() ? std::string() : it->second;
}

// A particle class as the DEM node reports it (class.<k>.*).
struct Class {
  std::string label;  // "class 0 (sand)"
  double density = 0, d_min = 0, d_max = 0;
};

std::vector<Class> classes(const NodeReport& dem) {
  std::vector<Class> out;
  for (int k = 0;; ++k) {
    const std::string c = "class." + std::to_string(k) + ".";
    const auto rho = value(dem, c + "density_kg_per_m3");
    const auto lo = value(dem, c + "diameter_min_m");
    const auto hi = value(dem, c + "diameter_max_m");
    if (!rho || !lo || !hi) break;
    const std::string mat = name_of(dem, c + "material");
    out.push_back({fmt::format("class {}{}", k, mat.empty() ? "" : " (" + mat + ")"), *rho, *lo, *hi});
  }
  return out;
}

// The fluid the grains are in: the liquid's density and viscosity.
struct Fluid {
  double rho = 0, mu = 0;
};

// A grain in the fluid: its drag coefficient beta (N s/m) at porosity eps and slip w, and the mass
// the drag accelerates (its own and the added mass).
struct Grain {
  const closures::DragLaw* law = nullptr;
  double d = 0, rho_s = 0, c_m = 0;
  Fluid f;
  double volume() const { return kPi / 6 * d * d * d; }
  double mass() const { return (rho_s + c_m * f.rho) * volume(); }
  double beta(double eps, double w) const {
    closures::DragInput in;
    in.diameter_m = d;
    in.porosity = eps;
    in.fluid_density = f.rho;
    in.viscosity = f.mu;
    in.slip_speed = w;
    return law->beta(in);
  }
  // The relaxation time to a fixed fluid velocity: m / beta (creeping flow at w = 0).
  double tau(double eps, double w = 0) const { return mass() / beta(eps, w); }
  // The terminal velocity in still fluid: (rho_s - rho_f) V g = beta(w) w, by bisection (beta w
  // rises with w for every law of the closures library). Negative for a grain that rises.
  double terminal(double g) const {
    const double weight = std::abs(rho_s - f.rho) * volume() * g;
    double lo = 0, hi = 1;
    while (beta(1, hi) * hi < weight && hi < 1e6) hi *= 2;
    for (int i = 0; i < 200; ++i) {
      const double m = 0.5 * (lo + hi);
      (beta(1, m) * m < weight ? lo : hi) = m;
    }
    return (rho_s >= f.rho ? 1 : -1) * 0.5 * (lo + hi);
  }
};

std::string secs(double s) {
  if (!std::isfinite(s)) return "∞";
  return fmt::format("{:.3g} s", s);
}

}  // namespace

const std::vector<std::string>& check_names() {
  static const std::vector<std::string> names{"explicit_dense_bed", "explicit_drag_step"};
  return names;
}

double growth_factor(double eps, double tau_s, double window_s, bool parallel) {
  const double a = (1 - eps) / eps;
  const double e = std::exp(-window_s / tau_s);
  if (!parallel) return std::abs(e - a * (1 - e));
  // lambda^2 - e lambda + a (1 - e) = 0: the larger root's modulus.
  const std::complex<double> disc = std::sqrt(std::complex<double>(e * e - 4 * a * (1 - e), 0));
  return std::max(std::abs((e + disc) / 2.0), std::abs((e - disc) / 2.0));
}

double largest_stable_window(double eps, double tau_s, bool parallel) {
  const double a = (1 - eps) / eps;
  if (!parallel) {
    // e - a (1 - e) = -1 at e = (a - 1) / (a + 1); for a <= 1 no window makes the mode grow.
    if (a <= 1) return std::numeric_limits<double>::infinity();
    return tau_s * std::log((a + 1) / (a - 1));
  }
  // Parallel: |lambda| is 1 at W -> 0 and reaches sqrt(a) as W grows; scan up, then bisect the
  // first crossing (at 0.2 % steps of W the crossing is bracketed to well under 1 % of it).
  if (growth_factor(eps, tau_s, 1e3 * tau_s, true) <= 1) return std::numeric_limits<double>::infinity();
  double lo = 1e-6 * tau_s;
  while (growth_factor(eps, tau_s, lo * 1.002, true) <= 1 + 1e-12) lo *= 1.002;
  double hi = lo * 1.002;
  for (int i = 0; i < 100; ++i) {
    const double m = 0.5 * (lo + hi);
    (growth_factor(eps, tau_s, m, true) <= 1 ? lo : hi) = m;
  }
  return lo;
}

Result check(const Input& in) {
  Result res;
  const auto& reports = *in.reports;
  const auto dem_it = reports.find(Role::dem);
  const auto cfd_it = reports.find(Role::cfd);
  if (dem_it == reports.end()) return res;
  const NodeReport& dem = dem_it->second;
  const double dt = in.window_s / std::max<std::uint32_t>(in.dem_substeps, 1);
  const bool explicit_scheme = in.scheme != Scheme::serial_implicit;
  const bool parallel = in.scheme == Scheme::parallel_explicit;
  if (cfd_it == reports.end()) {
    res.lines.push_back("dry scene: no fluid, no coupling numbers");
    return res;
  }
  const NodeReport& cfd = cfd_it->second;
  const std::string law_name = name_of(dem, "drag_law");
  const std::vector<Class> cls = classes(dem);
  Fluid fluid;
  if (auto r = value(cfd, "phase.water.density_kg_per_m3")) fluid.rho = *r;
  if (auto m = value(cfd, "phase.water.viscosity_pa_s")) fluid.mu = *m;
  const double c_m = value(dem, "added_mass_coefficient").value_or(0);
  const double g = std::hypot(value(dem, "gravity_x_m_per_s2").value_or(0), value(dem, "gravity_y_m_per_s2").value_or(0),
                              value(dem, "gravity_z_m_per_s2").value_or(0));
  std::unique_ptr<closures::DragLaw> law = law_name.empty() ? nullptr : closures::make_drag_law(law_name);
  const std::string update = name_of(dem, "fluid_force_update");

  // 1. Each particle class against the window and the DEM step (its smallest grain: the shortest time).
  const bool can_relax = law && fluid.mu > 0 && fluid.rho > 0 && !cls.empty();
  if (!can_relax) {
    res.lines.push_back(fmt::format(
        "relaxation times: not computed ({})",
        law_name.empty() ? "the DEM node reports no drag_law: no fluid forces, or a node that does not say"
        : !law           ? "the drag law '" + law_name + "' is not one of the closures library's"
        : cls.empty()    ? "the DEM node reports no particle classes (class.<k>.*)"
                         : "the fluid node reports no phase.water density and viscosity"));
  }
  double shortest_tau = std::numeric_limits<double>::infinity();
  double fastest_vt = 0;  // the largest terminal speed of any class's smallest or largest grain
  if (can_relax)
    for (const Class& c : cls) {
      const Grain gr{law.get(), c.d_min, c.density, c_m, fluid};
      const double tau0 = gr.tau(1);
      const double vt = g > 0 ? gr.terminal(g) : 0;
      const double vt_big = g > 0 ? Grain{law.get(), c.d_max, c.density, c_m, fluid}.terminal(g) : 0;
      fastest_vt = std::max({fastest_vt, std::abs(vt), std::abs(vt_big)});
      const double tau_t = gr.tau(1, std::abs(vt));
      shortest_tau = std::min(shortest_tau, tau_t);
      res.lines.push_back(fmt::format(
          "{}: d {} mm, {:g} kg/m3: relaxation time {} (creeping flow), {} at its terminal velocity "
          "{:.4g} m/s (Re {:.3g}) = {:.3g} windows = {:.3g} DEM steps (its smallest grain)",
          c.label, c.d_min == c.d_max ? fmt::format("{:.3g}", c.d_min * 1e3) : fmt::format("{:.3g}-{:.3g}", c.d_min * 1e3, c.d_max * 1e3), c.density, secs(tau0), secs(tau_t), vt,
          fluid.rho * std::abs(vt) * c.d_min / fluid.mu, tau_t / in.window_s, tau_t / dt));
    }
  if (can_relax) {
    if (update == "exponential")
      res.lines.push_back("the DEM node integrates the drag exactly over its step (exponential update): stable for "
                          "any relaxation time against the DEM step");
    else if (update.empty())
      res.lines.push_back("the DEM node does not say how it integrates the drag (fluid_force_update): its step "
                          "against the relaxation time is not checked");
    else
      res.lines.push_back(fmt::format("the DEM node integrates the drag {}ly", update));
    if (update == "explicit" && dt >= 2 * shortest_tau)
      res.refusals.push_back(
          {"explicit_drag_step",
           fmt::format("the DEM step {} is {:.3g} times the shortest relaxation time {}", secs(dt), dt / shortest_tau,
                       secs(shortest_tau)),
           "a drag integrated explicitly (forward Euler) grows when the step exceeds twice the relaxation time",
           fmt::format("raise time.dem_substeps to at least {:.0f}, or use a DEM node with an implicit or exact drag "
                       "update",
                       std::ceil(in.window_s / shortest_tau / 1.9))});
  }

  // 2. The fluid: cells against grains, Courant and viscous numbers of the window.
  const auto h = value(cfd, "grid.min_spacing_m");
  const auto d_max = value(dem, "largest_grain_diameter_m");
  const std::string mapping = name_of(cfd, "void_fraction_mapping");
  if (h && d_max && *d_max > 0)
    res.lines.push_back(fmt::format("cells: {:.3g} mm, {:.3g} times the largest grain ({:.3g} mm){}", *h * 1e3,
                                    *h / *d_max, *d_max * 1e3,
                                    mapping.empty() ? "" : fmt::format(", {} mapping", mapping)));
  // The implicit scheme looks for a fixed point of "fluid, then grains" in each window. With a
  // mapping whose porosity jumps as a grain (or a sub-volume of it) crosses a cell face, that map
  // is discontinuous in the grains' positions, and the iteration can flip between two states on
  // either side of a jump and never converge (seen on the paper's settling scene with the divided
  // mapping: the residual stalls at 5e-4 of the fluid force; with the kernel, 2.8 iterations a
  // window). Not a refusal: most windows have no grain at a face, and many such runs converge.
  if (!explicit_scheme && (mapping == "centre" || mapping == "divided"))
    res.warnings.push_back(fmt::format(
        "SERIAL_IMPLICIT with the {} mapping: the porosity jumps when a grain{} crosses a cell face, so a window's "
        "fixed point can flip between two states and stall; the kernel mapping (cfd.void_fraction.kernel) is "
        "continuous in the grains' positions (docs/preflight.md §4)",
        mapping, mapping == "divided" ? "'s sub-volume" : "'s centre"));
  if (h && fluid.mu > 0 && fluid.rho > 0) {
    const double nu = fluid.mu / fluid.rho;
    const double vis = nu * in.window_s / (*h * *h);
    const double vis_max = value(cfd, "time_step.max_viscous_number").value_or(0);
    std::string line = fmt::format("fluid: viscous number of the window nu W / h^2 = {:.3g}", vis);
    if (vis_max > 0 && vis > vis_max) line += fmt::format(" (the fluid sub-steps: at most {:g})", vis_max);
    double u = std::abs(value(cfd, "inlet_velocity_z_m_per_s").value_or(0));
    std::string what = "the inlet's velocity";
    if (fastest_vt > u) {
      u = fastest_vt;
      what = "the grains' largest terminal velocity";
    }
    const double cmax = value(cfd, "time_step.max_courant").value_or(0);
    if (u > 0) {
      line += fmt::format("; Courant number of the window at {} ({:.3g} m/s): {:.3g}", what, u, u * in.window_s / *h);
      if (cmax > 0 && u * in.window_s / *h > cmax) line += fmt::format(" (the fluid sub-steps: at most {:g})", cmax);
    }
    res.lines.push_back(line);
  }

  // 3. The bed at the start: its porosity over the grid, and the explicit coupling's growth factor.
  const auto grains = value(dem, "bed.grains");
  const auto vs = value(dem, "bed.solid_volume_m3");
  const auto ox = value(cfd, "grid.origin_x_m"), oy = value(cfd, "grid.origin_y_m"), oz = value(cfd, "grid.origin_z_m");
  const auto sx = value(cfd, "grid.size_x_m"), sy = value(cfd, "grid.size_y_m"), sz = value(cfd, "grid.size_z_m");
  if (!grains || !vs || !ox || !oy || !oz || !sx || !sy || !sz) {
    res.lines.push_back(
        "bed at the start: not known (the DEM node reports no bed.* or the fluid node no grid.*): the explicit "
        "coupling's growth factor is not checked");
    return res;
  }
  const double glo[3] = {*ox, *oy, *oz}, gsz[3] = {*sx, *sy, *sz};
  const char* axis[3] = {"x", "y", "z"};
  // The box of the bed's spheres, widened to whole cells: the porosity the fluid sees is its
  // cells' (a grain alone in a cell leaves it nearly all fluid; a column 1 mm wide in a 1.1 mm
  // duct leaves the duct's porosity, not the 1 mm box's).
  double box = 1, cover[3];
  for (int d = 0; d < 3; ++d) {
    const double n = value(cfd, fmt::format("grid.n{}", axis[d])).value_or(1);
    const double h = gsz[d] / std::max(n, 1.0);
    double lo = value(dem, fmt::format("bed.min_{}_m", axis[d])).value_or(INFINITY);
    double hi = value(dem, fmt::format("bed.max_{}_m", axis[d])).value_or(-INFINITY);
    lo = std::max(glo[d], glo[d] + h * std::floor((lo - glo[d]) / h + 1e-9));
    hi = std::min(glo[d] + gsz[d], glo[d] + h * std::ceil((hi - glo[d]) / h - 1e-9));
    cover[d] = std::max(0.0, hi - lo) / gsz[d];
    box *= std::max(0.0, hi - lo);
  }
  if (!(box > 0)) {
    res.lines.push_back(fmt::format("bed at the start: {:.0f} grains, none inside the fluid's grid", *grains));
    return res;
  }
  const double floor = value(cfd, "porosity_floor").value_or(0);
  const double eps = std::clamp(1 - *vs / box, std::max(floor, 1e-6), 1.0);
  // The bed spans the cross-section when its box covers the grid across (x and y, 90 %: a grain's
  // radius of gap at the walls); then the fluid cannot go round it and continuity slaves it.
  const bool spans = cover[0] >= 0.9 && cover[1] >= 0.9;
  std::string line =
      fmt::format("bed at the start: {:.0f} grain{}, porosity {:.3f} in the cells they reach ({:.0f}% x {:.0f}% of "
                  "the grid across){}",
                  *grains, *grains == 1 ? "" : "s", eps, 100 * cover[0], 100 * cover[1],
                  spans ? ": it spans the fluid's cross-section" : ": the fluid can flow round it");
  res.lines.push_back(line);
  if (!can_relax) return res;
  // The bed's grains relax to the fluid in tau_b = m / beta(eps), shortest for its lightest, smallest grain.
  double tau_b = std::numeric_limits<double>::infinity();
  for (const Class& c : cls) tau_b = std::min(tau_b, Grain{law.get(), c.d_min, c.density, c_m, fluid}.tau(eps));
  const double a = (1 - eps) / eps;
  if (!explicit_scheme) {
    res.lines.push_back(fmt::format(
        "explicit growth factor: not applicable (SERIAL_IMPLICIT iterates each window); (1-eps)/eps = {:.3g}, the "
        "bed's grains relax in {} = window / {:.3g}",
        a, secs(tau_b), in.window_s / tau_b));
    return res;
  }
  const double G = growth_factor(eps, tau_b, in.window_s, parallel);
  const double w_max = largest_stable_window(eps, tau_b, parallel);
  res.lines.push_back(fmt::format(
      "explicit growth factor per window: {:.3g} ((1-eps)/eps = {:.3g}; the bed's grains relax in {} = window / "
      "{:.3g}); windows up to {} keep it at most 1{}",
      G, a, secs(tau_b), in.window_s / tau_b, secs(w_max),
      spans ? "" : " (the fluid can flow round the bed: the factor is an upper bound)"));
  if (G > 1 && spans) {
    const char* name = parallel ? "PARALLEL_EXPLICIT" : "SERIAL_EXPLICIT";
    res.refusals.push_back(
        {"explicit_dense_bed",
         fmt::format("with {} the bed at porosity {:.3f} grows by {:.3g} per window: its grains relax to the fluid "
                     "in {} (window {}), and continuity moves the fluid by (1-eps)/eps = {:.3g} times their velocity",
                     name, eps, G, secs(tau_b), secs(in.window_s), a),
         "an explicit coupling is unstable when the growth factor of a bed spanning the fluid's cross-section is "
         "above 1 (docs/preflight.md §2)",
         fmt::format("iterate each window (coupling {{ scheme: SERIAL_IMPLICIT implicit {{ rel_tolerance: 1e-4 "
                     "anderson {{ depth: 8 }} }} }}), or shorten the window below {} (time.window_s), or accept the "
                     "risk with preflight {{ accept: \"explicit_dense_bed\" }}",
                     secs(w_max))});
  }
  return res;
}

}  // namespace qs::preflight
