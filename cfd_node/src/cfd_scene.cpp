#include "cfd_scene.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>

#include "quicksand/config.hpp"
#include "quicksand/cfd/v1/cfd.pb.h"
#include "quicksand/error.hpp"
#include "void_fraction/registry.hpp"

namespace qs::cfd {
namespace cfg = ::quicksand::cfd::v1;

namespace {

Real3 r3(const cfg::Vec3& v) { return {v.x(), v.y(), v.z()}; }

const char* side_name(int s) {
  static const char* names[] = {"x_min", "x_max", "y_min", "y_max", "z_min", "z_max"};
  return names[s];
}

const cfg::Boundary& boundary_of(const cfg::Boundaries& b, int s) {
  switch (s) {
    case 0: return b.x_min();
    case 1: return b.x_max();
    case 2: return b.y_min();
    case 3: return b.y_max();
    case 4: return b.z_min();
    default: return b.z_max();
  }
}
bool has_boundary(const cfg::Boundaries& b, int s) {
  switch (s) {
    case 0: return b.has_x_min();
    case 1: return b.has_x_max();
    case 2: return b.has_y_min();
    case 3: return b.has_y_max();
    case 4: return b.has_z_min();
    default: return b.has_z_max();
  }
}

// Fraction of [a, b] covered by [lo, hi].
double overlap(double a, double b, double lo, double hi) {
  return std::max(0.0, std::min(b, hi) - std::max(a, lo)) / (b - a);
}

}  // namespace

bool has_cfd_physics(const cfg::CfdSettings& c) { return c.has_grid(); }

CfdScene build_cfd_scene(const cfg::CfdSettings& c, const SourceMap& map, const CfdContext& ctx) {
  CfdScene out;
  // `map` holds paths relative to the section ("grid.nz"); messages name the user's ("cfd.grid.nz").
  auto at = [&](const std::string& path) { return map.where(path.rfind("cfd.", 0) == 0 ? path.substr(4) : path); };
  FlowSettings& f = out.flow;

  // Grid.
  if (!c.has_grid())
    throw ConfigError(at(""), "cfd has no grid", "the fluid is solved on a uniform Cartesian grid",
                      "add cfd { grid { origin_m {...} size_m { x: 0.02 y: 0.01 z: 0.05 } nx: 20 ny: 10 nz: 50 } }");
  const auto& gr = c.grid();
  Grid& g = f.grid;
  g.origin = r3(gr.origin_m());
  const Real3 size = r3(gr.size_m());
  const unsigned counts[3] = {gr.nx(), gr.ny(), gr.nz()};
  const char* axis = "xyz";
  for (int d = 0; d < 3; ++d) {
    if (!(size[d] > 0) || !std::isfinite(size[d]))
      throw ConfigError(at("grid.size_m"), fmt::format("cfd.grid.size_m.{} is {}", axis[d], size[d]),
                        "the box has a positive extent in each direction (a 2D slice is one cell thick, not zero)",
                        fmt::format("set size_m.{} > 0", axis[d]));
    g.n[d] = counts[d] == 0 ? 1 : static_cast<int>(counts[d]);
    g.h[d] = size[d] / g.n[d];
  }
  if (g.cells() > 50'000'000ull)
    throw ConfigError(at("grid"), fmt::format("the grid has {} cells", g.cells()),
                      "cfd_node holds at most 5e7 cells (about 10 GB)", "use coarser cells");

  // Phases and surface.
  const auto& ph = c.phases();
  if (!ph.has_water())
    throw ConfigError(at("phases"), "cfd.phases has no water", "the pore liquid is always present",
                      "add phases { water { density_kg_per_m3: 1000 viscosity_pa_s: 1e-3 } }");
  auto need_phase = [&](const cfg::FluidPhase& p, const std::string& path) {
    if (!(p.density_kg_per_m3() > 0) || !(p.viscosity_pa_s() > 0))
      throw ConfigError(at(path), fmt::format("{} has density {} kg/m^3 and viscosity {} Pa s", path,
                                              p.density_kg_per_m3(), p.viscosity_pa_s()),
                        "a fluid has positive density and viscosity",
                        "water: 1000 and 1e-3; air: 1.2 and 1.8e-5");
  };
  need_phase(ph.water(), "cfd.phases.water");
  f.rho_w = ph.water().density_kg_per_m3();
  f.mu_w = ph.water().viscosity_pa_s();
  out.initial_alpha.assign(g.cells(), 1.0);
  if (ph.surface_case() == cfg::Phases::kStatic || ph.surface_case() == cfg::Phases::kVof) {
    const std::string kind = ph.surface_case() == cfg::Phases::kStatic ? "static" : "vof";
    if (!ph.has_air())
      throw ConfigError(at("phases." + kind), fmt::format("surface {} needs a second phase, and air is not set", kind),
                        "a surface separates water from air",
                        "add phases { air { density_kg_per_m3: 1.2 viscosity_pa_s: 1.8e-5 } }");
    need_phase(ph.air(), "cfd.phases.air");
    f.rho_a = ph.air().density_kg_per_m3();
    f.mu_a = ph.air().viscosity_pa_s();
    const double level = kind == "static" ? ph.static_().level_m() : ph.vof().level_m();
    for (std::size_t i = 0; i < g.cells(); ++i) {
      const Int3 ijk = g.cell_ijk(i);
      const double z0 = g.origin[2] + ijk[2] * g.h[2];
      out.initial_alpha[i] = std::clamp((level - z0) / g.h[2], 0.0, 1.0);
    }
    if (kind == "vof") {
      f.surface = SurfaceKind::vof;
      const auto& v = ph.vof();
      f.compression = v.compression();
      if (f.compression < 0 || f.compression > 2)
        throw ConfigError(at("phases.vof.compression"), fmt::format("compression is {}", v.compression()),
                          "c_alpha is in [0, 2] (OpenFOAM's default is 1)", "leave it out (no compression) or set 1");
      for (int b = 0; b < v.water_boxes_size(); ++b) {
        const Real3 lo = r3(v.water_boxes(b).min_m()), hi = r3(v.water_boxes(b).max_m());
        for (int d = 0; d < 3; ++d)
          if (!(hi[d] > lo[d]))
            throw ConfigError(at(fmt::format("cfd.phases.vof.water_boxes[{}]", b)), "the box's max is not above its min",
                              "max_m > min_m in each direction", "swap or fix the corners");
        for (std::size_t i = 0; i < g.cells(); ++i) {
          const Int3 ijk = g.cell_ijk(i);
          double frac = 1;
          for (int d = 0; d < 3; ++d) {
            const double a = g.origin[d] + ijk[d] * g.h[d];
            frac *= overlap(a, a + g.h[d], lo[d], hi[d]);
          }
          out.initial_alpha[i] = std::min(1.0, out.initial_alpha[i] + frac);
        }
      }
    } else {
      f.surface = SurfaceKind::fixed;
    }
  } else if (ph.has_air()) {
    throw ConfigError(at("phases.air"), "air is set but the surface is `none`",
                      "a single-phase scene has water only; air needs a surface to separate it",
                      "add `static { level_m: ... }` or `vof { level_m: ... }` to phases, or remove air");
  } else {
    f.rho_a = f.rho_w;
    f.mu_a = f.mu_w;
  }

  // Boundaries: an empty direction (one cell) has none; the others default to no-slip walls.
  for (int s = 0; s < 6; ++s) {
    const int d = s / 2;
    const std::string path = fmt::format("cfd.boundaries.{}", side_name(s));
    BoundaryCondition& b = f.bc[s];
    if (g.n[d] == 1) {
      if (has_boundary(c.boundaries(), s))
        throw ConfigError(at(path), fmt::format("{} is set, but the grid has one cell in {}", path, axis[d]),
                          "a direction with one cell is empty: no flow across it and no shear from its faces",
                          fmt::format("remove {}, or use more than one cell in {}", side_name(s), axis[d]));
      b.kind = BcKind::empty;
      continue;
    }
    const auto& bb = boundary_of(c.boundaries(), s);
    switch (bb.kind_case()) {
      case cfg::Boundary::kSlip: b.kind = BcKind::slip; break;
      case cfg::Boundary::kVelocity:
        b.kind = BcKind::velocity;
        b.velocity = r3(bb.velocity().velocity_m_per_s());
        b.water_fraction = bb.velocity().water_fraction();
        break;
      case cfg::Boundary::kPressure:
        b.kind = BcKind::pressure;
        b.pressure_pa = bb.pressure().pressure_pa();
        b.water_fraction = bb.pressure().water_fraction();
        break;
      default: b.kind = BcKind::wall; break;
    }
    if ((b.water_fraction < 0 || b.water_fraction > 1))
      throw ConfigError(at(path), fmt::format("{} has water_fraction {}", path, b.water_fraction),
                        "a fraction is in [0, 1]", "set water_fraction: 1 for water, 0 for air");
  }
  bool any_pressure = false;
  double net_inflow = 0;
  for (int s = 0; s < 6; ++s) {
    const int d = s / 2;
    any_pressure = any_pressure || f.bc[s].kind == BcKind::pressure;
    if (f.bc[s].kind == BcKind::velocity) {
      double area = 1;
      for (int e = 0; e < 3; ++e)
        if (e != d) area *= size[e];
      net_inflow += (s % 2 == 0 ? 1 : -1) * f.bc[s].velocity[d] * area;
    }
  }
  if (!any_pressure && std::abs(net_inflow) > 0)
    throw ConfigError(at("boundaries"), fmt::format("the inlets bring in {:.6g} m^3/s and no boundary lets it out", net_inflow),
                      "an incompressible fluid in a closed box needs as much outflow as inflow",
                      "make one boundary a `pressure { pressure_pa: 0 }` outlet");

  // Equations. The form and the gravity follow the DEM node's report (its fluid forces are written
  // for one form; one scene has one gravity): left out here, they are the partner's; set, they must
  // agree with it.
  const auto& eq = c.equations();
  const std::string& dem_form = ctx.partner_form;
  if (eq.form() != cfg::EQUATION_FORM_UNSPECIFIED && !dem_form.empty() &&
      cfg::EquationForm_Name(eq.form()) != dem_form)
    throw ConfigError(at("equations.form"),
                      fmt::format("cfd.equations.form is {}, but the DEM node writes its fluid forces for {}{}",
                                  cfg::EquationForm_Name(eq.form()), dem_form,
                                  ctx.partner_drag_law.empty() ? "" : fmt::format(" (drag law {})", ctx.partner_drag_law)),
                      "a drag law goes with one pressure force: MODEL_A with -V grad p, MODEL_B with static buoyancy "
                      "(a mismatch is a factor-of-porosity error, docs/cfd.md §2)",
                      fmt::format("remove cfd.equations.form (it follows the DEM node){}",
                                  ctx.partner_drag_law == "di_felice"     ? ", or use di_felice_a for MODEL_A"
                                  : ctx.partner_drag_law == "di_felice_a" ? ", or use di_felice for MODEL_B"
                                                                          : ""));
  if (eq.form() == cfg::MODEL_A || (eq.form() == cfg::EQUATION_FORM_UNSPECIFIED && dem_form == "MODEL_A"))
    f.form = Form::model_a;
  else
    f.form = Form::model_b;
  f.stokes = eq.stokes();
  f.central_advection = eq.advection() == cfg::Equations::CENTRAL;
  f.implicit_viscosity = eq.implicit_viscosity();
  out.initial_velocity = r3(eq.initial_velocity_m_per_s());
  if (eq.has_gravity_m_per_s2()) {
    f.gravity = r3(eq.gravity_m_per_s2());
    if (ctx.partner_gravity && *ctx.partner_gravity != f.gravity)
      throw ConfigError(at("equations.gravity_m_per_s2"),
                        fmt::format("the fluid's gravity ({:g}, {:g}, {:g}) differs from the grains' ({:g}, {:g}, {:g}, "
                                    "the DEM node's)", f.gravity[0], f.gravity[1], f.gravity[2], (*ctx.partner_gravity)[0],
                                    (*ctx.partner_gravity)[1], (*ctx.partner_gravity)[2]),
                        "one scene has one gravity", "remove cfd.equations.gravity_m_per_s2 (it then follows the DEM node's)");
  } else if (ctx.partner_gravity) {
    f.gravity = *ctx.partner_gravity;
  }
  for (int d = 0; d < 3; ++d)
    if (g.n[d] == 1 && f.gravity[d] != 0)
      throw ConfigError(at("equations"), fmt::format("gravity has a component {} m/s^2 along {}, an empty direction", f.gravity[d], axis[d]),
                        "no flow and no pressure variation exist along an empty direction, so it cannot carry a weight",
                        fmt::format("use more than one cell in {}, or point gravity along a resolved direction", axis[d]));

  if (f.implicit_viscosity && any_pressure)
    throw ConfigError(at("equations.implicit_viscosity"), "implicit_viscosity is set in a box with a pressure boundary",
                      "the implicit viscous predictor is stable only without pressure boundaries in this version: with "
                      "one, the incremental projection's outlet faces drift (docs/cfd.md §3)",
                      "remove implicit_viscosity (the explicit step limit then applies)");

  // Porous zones.
  if (c.porous_zones_size() > 127)
    throw ConfigError(at("porous_zones"), "more than 127 porous zones", "zones are indexed by a byte", "merge zones");
  std::vector<int> zone_of(g.cells(), -1);
  for (int z = 0; z < c.porous_zones_size(); ++z) {
    const auto& pz = c.porous_zones(z);
    const std::string p = fmt::format("cfd.porous_zones[{}]", z);
    PorousZoneSpec zs;
    zs.porosity = pz.porosity();
    if (!(zs.porosity > 0 && zs.porosity <= 1))
      throw ConfigError(at(p + ".porosity"), fmt::format("{}.porosity is {}", p, zs.porosity), "a porosity is in (0, 1]",
                        "e.g. porosity: 0.4");
    switch (pz.law_case()) {
      case cfg::PorousZone::kErgun:
        zs.law.kind = PorousLaw::Kind::ergun;
        zs.law.diameter_m = pz.ergun().particle_diameter_m();
        zs.law.sphericity = pz.ergun().sphericity() == 0 ? 1.0 : pz.ergun().sphericity();
        if (!(zs.law.diameter_m > 0) || !(zs.law.sphericity > 0 && zs.law.sphericity <= 1))
          throw ConfigError(at(p + ".ergun"), fmt::format("ergun has particle_diameter_m {} and sphericity {}", zs.law.diameter_m, zs.law.sphericity),
                            "d > 0 and 0 < sphericity <= 1", "e.g. ergun { particle_diameter_m: 1e-3 }");
        break;
      case cfg::PorousZone::kDarcy:
        zs.law.kind = PorousLaw::Kind::darcy;
        zs.law.permeability_m2 = pz.darcy().permeability_m2();
        if (!(zs.law.permeability_m2 > 0))
          throw ConfigError(at(p + ".darcy"), fmt::format("darcy.permeability_m2 is {}", zs.law.permeability_m2),
                            "a permeability is positive", "e.g. darcy { permeability_m2: 1e-9 }");
        break;
      default:
        throw ConfigError(at(p), fmt::format("{} has no law", p), "a porous zone resists the flow by a law",
                          "add ergun { particle_diameter_m: ... } or darcy { permeability_m2: ... }");
    }
    if (zs.porosity == 1 && zs.law.kind == PorousLaw::Kind::ergun) {
      // Ergun's terms vanish at eps = 1, Darcy's do not: allowed, it is a zone without resistance.
    }
    zs.solid_velocity = r3(pz.solid_velocity_m_per_s());
    const Real3 lo = r3(pz.box().min_m()), hi = r3(pz.box().max_m());
    for (std::size_t i = 0; i < g.cells(); ++i) {
      const Real3 x = g.centre(g.cell_ijk(i));
      bool in = true;
      for (int d = 0; d < 3; ++d) in = in && x[d] >= lo[d] && x[d] <= hi[d];
      if (!in) continue;
      if (zone_of[i] >= 0)
        throw ConfigError(at(p + ".box"), fmt::format("{} overlaps porous_zones[{}]", p, zone_of[i]),
                          "a cell belongs to at most one zone", "make the boxes disjoint");
      zone_of[i] = z;
      zs.cells.push_back(i);
    }
    if (zs.cells.empty())
      throw ConfigError(at(p + ".box"), fmt::format("no cell centre lies inside {}'s box", p),
                        "a zone is made of the cells whose centre is in its box", "enlarge the box or refine the grid");
    f.zones.push_back(std::move(zs));
  }

  // Void fraction mapping.
  const auto& vf = c.void_fraction();
  out.mapping = make_void_fraction_mapping(vf, g, at);
  // The centre mapping puts a grain's whole volume into the cell of its centre. In a cell narrower
  // than the grain that is more solid than the cell has room for along that direction: its
  // porosity is clipped at the floor (the grain's volume is lost from it) and jumps by the whole
  // grain as the centre crosses a face. The kernel spreads the grain over the cells it covers. (The
  // divided mapping is not refused, but in cells half a grain wide its parts near the centre
  // overfill a cell too: measured, the porosity at the floor and v(t) 41% below the drag law's
  // ODE, docs/benchmarks.md "Hard cases".)
  if (vf.has_centre() && ctx.partner_largest_diameter_m > 0) {
    int dmin = 0;
    for (int d = 1; d < 3; ++d)
      if (g.h[d] < g.h[dmin]) dmin = d;
    const double dp = ctx.partner_largest_diameter_m;
    if (g.h[dmin] < dp) {
      std::string cells = fmt::format("{:.4g}", g.h[0]), counts;
      for (int d = 1; d < 3; ++d) cells += fmt::format(" x {:.4g}", g.h[d]);
      for (int d = 0; d < 3; ++d)
        if (g.h[d] < dp)
          counts += fmt::format("{}cfd.grid.n{} at most {}", counts.empty() ? "" : ", ", axis[d],
                                static_cast<int>(std::floor(g.h[d] * g.n[d] / dp)));
      throw ConfigError(
          at("void_fraction.centre"),
          fmt::format("the centre mapping with cells of {} m, {:.3g} times the largest grain (d = {:.4g} m, the DEM node's) along {}",
                      cells, g.h[dmin] / dp, dp, axis[dmin]),
          "the centre mapping puts a grain's whole volume into one cell, so a cell must be at least as wide as a grain in "
          "each direction; in a narrower one the porosity is clipped at the floor and jumps by a whole grain as it crosses a "
          "face (docs/cfd.md §5)",
          fmt::format("use void_fraction {{ kernel {{ bandwidth_m: {:.3g} }} }}, which spreads a grain over the cells it "
                      "covers, or cells at least {:.4g} m wide ({}; the paper's rule is 5 to 10 grain diameters)",
                      dp, dp, counts));
    }
  }
  out.porosity_floor = vf.porosity_floor() == 0 ? 0.2 : vf.porosity_floor();
  if (!(out.porosity_floor > 0 && out.porosity_floor < 1))
    throw ConfigError(at("void_fraction.porosity_floor"), fmt::format("porosity_floor is {}", out.porosity_floor),
                      "the floor is in (0, 1)", "leave it out (0.2)");

  // Pressure solver.
  const auto& sv = c.solver();
  f.tolerance = sv.tolerance() == 0 ? 1e-10 : sv.tolerance();
  f.max_iterations = sv.max_iterations() == 0 ? 2000 : sv.max_iterations();
  f.preconditioner = sv.preconditioner() == cfg::PressureSolver::JACOBI                ? Preconditioner::jacobi
                     : sv.preconditioner() == cfg::PressureSolver::INCOMPLETE_CHOLESKY ? Preconditioner::incomplete_cholesky
                                                                                        : Preconditioner::dic;
  if (!(f.tolerance > 0 && f.tolerance <= 1e-2))
    throw ConfigError(at("solver.tolerance"), fmt::format("tolerance is {}", f.tolerance),
                      "the relative residual is in (0, 1e-2]", "leave it out (1e-10)");

  // Sub-steps.
  const auto& ts = c.time_step();
  out.max_courant = ts.max_courant() == 0 ? 0.5 : ts.max_courant();
  out.max_viscous_number = ts.max_viscous_number() == 0 ? 0.35 : ts.max_viscous_number();
  out.min_substeps = ts.min_substeps() == 0 ? 1 : ts.min_substeps();
  if (!(out.max_courant > 0 && out.max_courant <= 1))
    throw ConfigError(at("time_step.max_courant"), fmt::format("max_courant is {}", out.max_courant),
                      "the explicit advection (and the VOF's boundedness) need a Courant number in (0, 1]",
                      "leave it out (0.5)");
  if (!(out.max_viscous_number > 0 && out.max_viscous_number <= 0.375))
    throw ConfigError(at("time_step.max_viscous_number"), fmt::format("max_viscous_number is {}", out.max_viscous_number),
                      "the explicit viscous term is stable up to nu dt sum(1/h^2) = 0.375 (second-order walls)",
                      "leave it out (0.35)");
  out.window_s = ctx.window_s;

  // Output.
  const auto& o = c.output();
  out.output.vtk = !o.no_vtk();
  out.output.probe_every_s = o.probe_every_s();
  std::set<std::string> names;
  auto inside = [&](const Real3& x) {
    for (int d = 0; d < 3; ++d)
      if (!(x[d] >= g.origin[d] && x[d] <= g.origin[d] + size[d])) return false;
    return true;
  };
  for (int i = 0; i < o.points_size(); ++i) {
    const std::string p = fmt::format("cfd.output.points[{}]", i);
    PointProbeSpec s{o.points(i).name(), r3(o.points(i).position_m())};
    if (s.name.empty()) s.name = fmt::format("p{}", i);
    if (!names.insert(s.name).second)
      throw ConfigError(at(p + ".name"), fmt::format("probe name '{}' is used twice", s.name), "probe names are unique", "rename one");
    if (!inside(s.x))
      throw ConfigError(at(p + ".position_m"), fmt::format("probe '{}' is outside the grid", s.name),
                        "a probe samples the fluid inside the box", "move it inside");
    out.output.points.push_back(s);
  }
  for (int i = 0; i < o.lines_size(); ++i) {
    const std::string p = fmt::format("cfd.output.lines[{}]", i);
    LineProbeSpec s{o.lines(i).name(), r3(o.lines(i).from_m()), r3(o.lines(i).to_m()),
                    o.lines(i).points() == 0 ? 50u : o.lines(i).points()};
    if (s.name.empty()) s.name = fmt::format("line{}", i);
    if (!names.insert(s.name).second)
      throw ConfigError(at(p + ".name"), fmt::format("probe name '{}' is used twice", s.name), "probe names are unique", "rename one");
    if (!inside(s.from) || !inside(s.to))
      throw ConfigError(at(p), fmt::format("line '{}' leaves the grid", s.name), "a probe samples the fluid inside the box",
                        "move its ends inside");
    if (s.points < 2)
      throw ConfigError(at(p + ".points"), "a line has fewer than 2 points", "a line probe samples 2 or more points", "points: 50");
    out.output.lines.push_back(s);
  }
  return out;
}

std::unique_ptr<FlowSolver> make_solver(const CfdScene& s) {
  auto solver = std::make_unique<FlowSolver>(s.flow);
  solver->set_alpha(s.initial_alpha);
  const Grid& g = s.flow.grid;
  for (int d = 0; d < 3; ++d) {
    auto& u = solver->velocity(d);
    g.for_each_face(d, [&](const Int3& f, std::size_t ix) {
      const bool boundary = f[d] == 0 || f[d] == g.n[d];
      const BoundaryCondition& b = s.flow.bc[side_index(d, f[d] != 0)];
      double v = s.initial_velocity[d];
      if (boundary && b.kind != BcKind::pressure) v = b.kind == BcKind::velocity ? b.velocity[d] : 0.0;
      if (g.n[d] == 1) v = 0;
      u[ix] = v;
    });
  }
  solver->set_exchange_reference();
  solver->initialize_pressure();
  return solver;
}

std::vector<std::string> describe(const CfdScene& s) {
  const FlowSettings& f = s.flow;
  const Grid& g = f.grid;
  std::vector<std::string> out;
  out.push_back(fmt::format("cfd grid: {} x {} x {} cells of {:.4g} x {:.4g} x {:.4g} m", g.n[0], g.n[1], g.n[2], g.h[0], g.h[1], g.h[2]));
  out.push_back(fmt::format("cfd equations: {}{}, gravity ({:g}, {:g}, {:g}) m/s^2; advection {}, viscosity {}",
                            f.form == Form::model_a ? "MODEL_A (-eps grad p)" : "MODEL_B (-grad p)",
                            f.stokes ? ", Stokes (no advection)" : "", f.gravity[0], f.gravity[1], f.gravity[2],
                            f.central_advection ? "central" : "van Leer-limited", f.implicit_viscosity ? "implicit" : "explicit"));
  const char* surf = f.surface == SurfaceKind::none ? "none (water only)"
                     : f.surface == SurfaceKind::fixed ? "static (fixed water fraction)"
                                                       : "vof (bounded flux-corrected advection)";
  out.push_back(fmt::format("cfd phases: water {:g} kg/m^3, {:g} Pa s; surface {}", f.rho_w, f.mu_w, surf));
  if (f.surface != SurfaceKind::none)
    out.push_back(fmt::format("cfd air: {:g} kg/m^3, {:g} Pa s{}", f.rho_a, f.mu_a,
                              f.surface == SurfaceKind::vof ? fmt::format(", compression {:g}", f.compression) : ""));
  static const char* kinds[] = {"empty", "wall", "slip", "velocity", "pressure"};
  std::string b = "cfd boundaries:";
  static const char* sides[] = {"x_min", "x_max", "y_min", "y_max", "z_min", "z_max"};
  for (int i = 0; i < 6; ++i) b += fmt::format(" {} {}", sides[i], kinds[static_cast<int>(f.bc[i].kind)]);
  out.push_back(b);
  out.push_back(fmt::format("cfd void fraction: {} mapping, porosity floor {:g}", s.mapping->name(), s.porosity_floor));
  for (std::size_t z = 0; z < f.zones.size(); ++z)
    out.push_back(fmt::format("cfd porous zone {}: {} cells, porosity {:g}, {}", z, f.zones[z].cells.size(), f.zones[z].porosity,
                              f.zones[z].law.kind == PorousLaw::Kind::ergun ? "Ergun" : "Darcy"));
  out.push_back(fmt::format("cfd pressure: CG with {}, tolerance {:g}; sub-steps: Courant <= {:g}, viscous number <= {:g}",
                            f.preconditioner == Preconditioner::jacobi ? "Jacobi"
                            : f.preconditioner == Preconditioner::dic  ? "DIC (IC(0), reused)"
                                                                       : "Eigen's incomplete Cholesky (reused)",
                            f.tolerance, s.max_courant, s.max_viscous_number));
  double nu_max = std::max(f.mu_w / f.rho_w, f.surface == SurfaceKind::none ? 0.0 : f.mu_a / f.rho_a);
  double inv_h2 = 0;
  for (int d = 0; d < 3; ++d)
    if (g.n[d] > 1) inv_h2 += 1 / (g.h[d] * g.h[d]);
  if (inv_h2 > 0 && s.window_s > 0)
    out.push_back(fmt::format("cfd viscous step limit {:.4g} s (window {:.4g} s)", s.max_viscous_number / (nu_max * inv_h2), s.window_s));
  return out;
}

}  // namespace qs::cfd
