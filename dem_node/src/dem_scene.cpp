#include "dem_scene.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include <fmt/format.h>

#include "contact/registry.hpp"
#include "fluid_coupling.hpp"
#include "insertion/registry.hpp"
#include "quicksand/config.hpp"
#include "quicksand/dem/v1/dem.pb.h"
#include "quicksand/error.hpp"
#include "walls/registry.hpp"

namespace qs::dem {
namespace cfg = ::quicksand::dem::v1;
namespace fs = std::filesystem;

namespace {

Vec3 v3(const cfg::Vec3& a) {
  return {a.x(), a.y(), a.z()};
}

int material_index(const std::vector<MaterialSpec>& mats, const std::string& name, const std::string& where,
                   const std::string& what) {
  if (name.empty()) return 0;
  std::vector<std::string> names;
  for (std::size_t k = 0; k < mats.size(); ++k) {
    if (mats[k].name == name) return static_cast<int>(k);
    names.push_back(mats[k].name);
  }
  const std::string near = nearest(name, names);
  throw ConfigError(where, fmt::format("{} names material '{}', which is not defined", what, name),
                    "materials are referred to by the name given in dem.materials",
                    near.empty() ? fmt::format("define it, or use one of: {}", fmt::join(names, ", "))
                                 : fmt::format("did you mean '{}'?", near));
}

// Rayleigh time step of a sphere (Li, Xu & Thornton 2005): pi r sqrt(rho/G) / (0.1631 nu + 0.8766).
double rayleigh_time(double r, const MaterialSpec& m) {
  const double g = m.youngs_modulus / (2 * (1 + m.poisson_ratio));
  return M_PI * r * std::sqrt(m.density / g) / (0.1631 * m.poisson_ratio + 0.8766);
}

}  // namespace

bool insert_due(DemScene& s, double t_s) {
  DemSystem& sys = *s.system;
  bool added = false;
  for (std::size_t k = 0; k < s.inserters.size(); ++k) {
    Inserter& in = s.inserters[k];
    if (in.done()) continue;
    const Particles& p = sys.particles();
    for (const NewParticle& q : in.due(t_s, p.x, p.radius)) {
      sys.add_particle(q.id >= 0 ? q.id : sys.next_id(), s.insert_material[k], q.radius, q.x, q.v);
      added = true;
    }
  }
  return added;
}

StepTime derived_step_time(const cfg::DemSettings& d, const SourceMap& map, const std::string& scene_dir,
                           StepTime t) {
  if (t.window_s > 0) return t;
  if (t.substeps == 0) t.substeps = 100;
  // Any positive window builds the scene; the step limits do not depend on it.
  const DemScene probe = build_dem_scene(d, map, scene_dir, {1e-30 * t.substeps, t.substeps}, false);
  t.window_s = probe.preferred_step_s * t.substeps;
  return t;
}

bool has_dem_physics(const cfg::DemSettings& d) {
  return d.materials_size() > 0 || d.insertion_size() > 0 || d.walls_size() > 0 || !d.restart_file().empty();
}

DemScene build_dem_scene(const cfg::DemSettings& d, const SourceMap& map, const std::string& scene_dir,
                         StepTime time, bool check_step) {
  DemScene out;
  // `map` holds paths relative to the section ("materials[0]"); messages name the user's
  // ("dem.materials[0]").
  auto at = [&](const std::string& path) { return map.where(path.rfind("dem.", 0) == 0 ? path.substr(4) : path); };
  auto resolve = [&](const std::string& p) {
    if (p.empty()) return std::string();
    const fs::path path(p);
    return (path.is_absolute() ? path : fs::path(scene_dir) / path).lexically_normal().string();
  };

  // Time step: one DEM step = window / substeps (the coordinator's sub-cycling contract).
  out.window_s = time.window_s;
  out.substeps = time.substeps == 0 ? 100 : time.substeps;
  out.dt_s = out.window_s / out.substeps;
  if (!(out.dt_s > 0))
    throw ConfigError(at("time.window_s"), fmt::format("time.window_s is {}", out.window_s),
                      "the DEM step is window_s / dem_substeps and must be positive",
                      "set time.window_s > 0");

  // Materials.
  if (d.materials_size() == 0)
    throw ConfigError(at("dem"), "dem has no materials", "grains and walls are made of a material",
                      "add dem { materials { name: \"sand\" density_kg_per_m3: 2650 youngs_modulus_pa: 1e7 "
                      "poisson_ratio: 0.3 restitution: 0.5 friction: 0.5 } }");
  std::vector<MaterialSpec> mats;
  std::set<std::string> names;
  for (int k = 0; k < d.materials_size(); ++k) {
    const auto& m = d.materials(k);
    const std::string p = fmt::format("dem.materials[{}]", k);
    MaterialSpec s{m.name(),        m.density_kg_per_m3(), m.youngs_modulus_pa(), m.poisson_ratio(),
                   m.restitution(), m.friction(),          m.rolling_friction()};
    if (s.name.empty()) s.name = fmt::format("material{}", k);
    if (!names.insert(s.name).second)
      throw ConfigError(at(p + ".name"), fmt::format("material name '{}' is used twice", s.name),
                        "material names are unique", "rename one of them");
    auto need = [&](bool ok, const char* field, double value, const char* rule, const char* fix) {
      if (!ok) throw ConfigError(at(p + "." + field), fmt::format("{}.{} is {}", p, field, value), rule, fix);
    };
    need(s.density > 0, "density_kg_per_m3", s.density, "a grain's density is positive",
         "set density_kg_per_m3 > 0, e.g. 2650 for quartz sand");
    need(s.youngs_modulus > 0, "youngs_modulus_pa", s.youngs_modulus, "Young's modulus is positive",
         "set youngs_modulus_pa > 0");
    need(s.poisson_ratio > -1 && s.poisson_ratio < 0.5, "poisson_ratio", s.poisson_ratio,
         "an isotropic solid has -1 < nu < 0.5", "set poisson_ratio, e.g. 0.3");
    need(s.restitution > 0 && s.restitution <= 1, "restitution", s.restitution,
         "the coefficient of restitution is in (0, 1]", "set restitution, e.g. 0.5");
    need(s.friction >= 0, "friction", s.friction, "the friction coefficient is not negative",
         "set friction >= 0");
    need(s.rolling_friction >= 0, "rolling_friction", s.rolling_friction,
         "the rolling friction coefficient is not negative", "set rolling_friction >= 0");
    mats.push_back(s);
  }
  std::vector<PairOverride> overrides;
  for (int k = 0; k < d.pairs_size(); ++k) {
    const auto& q = d.pairs(k);
    const std::string p = fmt::format("dem.pairs[{}]", k);
    PairOverride o;
    o.a = material_index(mats, q.a(), at(p + ".a"), p);
    o.b = material_index(mats, q.b(), at(p + ".b"), p);
    o.has_restitution = q.has_restitution();
    o.restitution = q.restitution();
    o.has_friction = q.has_friction();
    o.friction = q.friction();
    o.has_rolling = q.has_rolling_friction();
    o.rolling_friction = q.rolling_friction();
    if (o.has_restitution && !(o.restitution > 0 && o.restitution <= 1))
      throw ConfigError(at(p + ".restitution"), fmt::format("{}.restitution is {}", p, o.restitution),
                        "the coefficient of restitution is in (0, 1]", "set it in (0, 1]");
    if (o.has_friction && !(o.friction >= 0))
      throw ConfigError(at(p + ".friction"), fmt::format("{}.friction is {}", p, o.friction),
                        "the friction coefficient is not negative", "set friction >= 0");
    if (o.has_rolling && !(o.rolling_friction >= 0))
      throw ConfigError(at(p + ".rolling_friction"), fmt::format("{}.rolling_friction is {}", p, o.rolling_friction),
                        "the rolling friction coefficient is not negative", "set rolling_friction >= 0");
    overrides.push_back(o);
  }

  ContactLaw law = make_contact_law(d.contact(), at("contact"));
  const bool hooke = d.contact().normal().model_case() == cfg::NormalModel::kHooke;
  const double hooke_k = hooke ? d.contact().normal().hooke().stiffness_n_per_m() : 0.0;

  // Walls.
  std::vector<WallSpec> walls;
  std::set<std::string> wall_names;
  for (int k = 0; k < d.walls_size(); ++k) {
    const auto& w = d.walls(k);
    const std::string p = fmt::format("dem.walls[{}]", k);
    WallSpec s;
    s.name = w.name().empty() ? fmt::format("wall{}", k) : w.name();
    if (!wall_names.insert(s.name).second)
      throw ConfigError(at(p + ".name"), fmt::format("wall name '{}' is used twice", s.name),
                        "wall names are unique (they name output files)", "rename one of them");
    s.material = material_index(mats, w.material(), at(p + ".material"), p);
    s.shape = make_wall_shape(w, at(p));
    s.velocity = v3(w.velocity_m_per_s());
    s.active_from_s = w.active_from_s();
    s.active_until_s = w.active_until_s();
    if (s.active_until_s != 0 && s.active_until_s <= s.active_from_s)
      throw ConfigError(
          at(p + ".active_until_s"),
          fmt::format("wall '{}' is active from {} s until {} s", s.name, s.active_from_s, s.active_until_s),
          "active_until_s is 0 (forever) or after active_from_s", "fix the two times");
    if (w.has_servo()) {
      const auto& sv = w.servo();
      const std::string kw = s.shape->keyword();
      if (kw != "plane" && kw != "rectangle" && kw != "disk")
        throw ConfigError(at(p + ".servo"), fmt::format("wall '{}' is a {} with a servo", s.name, kw),
                          "a pressure-driven plate is a plane, rectangle or disk",
                          "make the wall a rectangle or disk");
      const double area = sv.area_m2() > 0 ? sv.area_m2() : s.shape->area();
      if (!(area > 0))
        throw ConfigError(at(p + ".servo.area_m2"), fmt::format("wall '{}': servo area is {}", s.name, area),
                          "the load is pressure times area",
                          "set servo.area_m2 > 0 (an infinite plane has no area)");
      if (!(sv.mass_kg() > 0))
        throw ConfigError(at(p + ".servo.mass_kg"),
                          fmt::format("wall '{}': servo mass_kg is {}", s.name, sv.mass_kg()),
                          "the plate is a rigid body with a mass", "set servo.mass_kg > 0");
      if (!(sv.step_ramp_s() >= 0))
        throw ConfigError(at(p + ".servo.step_ramp_s"),
                          fmt::format("wall '{}': servo step_ramp_s is {}", s.name, sv.step_ramp_s()),
                          "the load step rises over a duration >= 0", "leave it out (a step at once) or set it > 0");
      s.servo = {true,         sv.pressure_pa() * area,      sv.mass_kg(), sv.damping_n_s_per_m(),
                 sv.start_s(), sv.step_pressure_pa() * area, sv.step_at_s(), sv.step_ramp_s()};
    }
    if (w.has_sensor()) {
      const auto& ss = w.sensor();
      SensorSpec t;
      t.enabled = true;
      t.by_radius = ss.binning() != cfg::WallSensor::POSITION;
      t.bins = ss.bins() == 0 ? 20 : static_cast<int>(ss.bins());
      t.min_m = ss.min_m();
      t.max_m = ss.max_m();
      t.centre = ss.has_centre_m() ? v3(ss.centre_m()) : s.shape->origin();
      t.axis = ss.has_axis() ? normalized(v3(ss.axis())) : SensorSpec{}.axis;
      t.every_s = ss.every_s() > 0 ? ss.every_s() : out.window_s;
      t.average_s = ss.average_s();
      if (!(t.max_m > t.min_m))
        throw ConfigError(at(p + ".sensor"),
                          fmt::format("wall '{}': sensor range [{}, {}]", s.name, t.min_m, t.max_m),
                          "the bins span min_m < max_m", "set sensor.min_m and sensor.max_m");
      s.sensor = t;
    }
    walls.push_back(std::move(s));
  }

  // Gravity, skin.
  const Vec3 g = d.has_gravity() ? v3(d.gravity().acceleration_m_per_s2()) : Vec3{0, 0, -9.81};
  double dmax = 0, dmin = INFINITY;
  // Insertion (built before the system so the sizes of file grains are known).
  std::vector<std::pair<double, double>> ranges;
  for (int k = 0; k < d.insertion_size(); ++k) {
    const auto& ins = d.insertion(k);
    const std::string p = fmt::format("dem.insertion[{}]", k);
    const int mat = material_index(mats, ins.material(), at(p + ".material"), p);
    InsertionSpec spec = insertion_from_config(ins, at(p), scene_dir, mat);
    if (spec.interval_s == 0) spec.interval_s = out.window_s;  // "0 means one window"
    const auto [lo, hi] = spec.diameter_range();
    dmin = std::min(dmin, lo);
    dmax = std::max(dmax, hi);
    ranges.push_back({lo, hi});
    out.inserters.emplace_back(std::move(spec));
    out.insert_material.push_back(mat);
  }
  if (!(dmax > 0))
    throw ConfigError(at("insertion"), "the scene inserts no grains",
                      "a DEM scene needs grains (a restart runs the scene that wrote the state file, insertions included)",
                      "add dem { insertion { ... } } (lattice, box, cylinder or file)");
  out.largest_diameter_m = dmax;
  const double skin = d.neighbor().skin_m() > 0 ? d.neighbor().skin_m() : 0.25 * dmax;

  // Time step against the Rayleigh limit (Hertz) or the contact time (Hooke).
  const double frac = d.time_step().max_rayleigh_fraction() > 0 ? d.time_step().max_rayleigh_fraction() : 0.5;
  out.rayleigh_s = INFINITY;
  double m_min = INFINITY;
  for (int k = 0; k < d.insertion_size(); ++k) {
    const MaterialSpec& m = mats[out.insert_material[k]];
    const double r = 0.5 * ranges[k].first;
    out.rayleigh_s = std::min(out.rayleigh_s, rayleigh_time(r, m));
    m_min = std::min(m_min, m.density * 4.0 / 3.0 * M_PI * r * r * r);
  }
  if (hooke) {
    out.contact_time_s = M_PI * std::sqrt(0.5 * m_min / hooke_k);
    out.reference_step_s = out.contact_time_s / 5.0;
    out.step_limit_s = frac * out.reference_step_s;  // frac 0.5 -> 10 steps per contact
  } else {
    out.reference_step_s = out.rayleigh_s;
    out.step_limit_s = frac * out.rayleigh_s;
    // Hertz contact time of two equal smallest grains at 1 m/s (Johnson 1985): 2.87 (m*^2/(R* E*^2 v))^(1/5).
    const MaterialSpec& m = mats[out.insert_material.empty() ? 0 : out.insert_material[0]];
    const double r = 0.5 * dmin, es = m.youngs_modulus / (2 * (1 - m.poisson_ratio * m.poisson_ratio));
    const double ms = 0.5 * m.density * 4.0 / 3.0 * M_PI * r * r * r;
    out.contact_time_s = 2.868 * std::pow(ms * ms / (0.5 * r * es * es * 1.0), 0.2);
  }
  const double pf = d.time_step().rayleigh_fraction();
  out.preferred_step_s = (pf > 0 ? pf : 0.2) * out.reference_step_s;  // Hertz: Rayleigh time; Hooke: t_c / 5
  if (check_step && out.dt_s > out.step_limit_s)
    throw ConfigError(
        at("time.window_s"),
        hooke
            ? fmt::format(
                  "the DEM step {:.4g} s (window {:.4g} s / {} sub-steps) is {:.3g} times the linear contact "
                  "time {:.4g} s of the lightest grains",
                  out.dt_s, out.window_s, out.substeps, out.dt_s / out.contact_time_s, out.contact_time_s)
            : fmt::format(
                  "the DEM step {:.4g} s (window {:.4g} s / {} sub-steps) is {:.3g} times the Rayleigh time "
                  "{:.4g} s of the smallest grain (d = {:.4g} m)",
                  out.dt_s, out.window_s, out.substeps, out.dt_s / out.rayleigh_s, out.rayleigh_s, dmin),
        fmt::format(
            "the step must not exceed {:.3g} of that time (dem.time_step.max_rayleigh_fraction), or contacts "
            "are not resolved and the run blows up",
            hooke ? frac / 5 : frac),
        fmt::format("set time.window_s to at most {:.4g} s, or raise time.dem_substeps to at least {}",
                    out.step_limit_s * out.substeps,
                    static_cast<std::uint64_t>(std::ceil(out.window_s / out.step_limit_s))));

  out.system = std::make_unique<DemSystem>(std::move(law), std::move(mats), overrides, std::move(walls), g,
                                           skin, out.dt_s);

  // Fluid forces (the law's name is its field's name in DragModel).
  if (d.fluid_forces().drag().law_case() != cfg::DragModel::LAW_NOT_SET) {
    const auto& ff = d.fluid_forces();
    FluidSpec spec;
    spec.law = ff.drag().GetDescriptor()->FindFieldByNumber(static_cast<int>(ff.drag().law_case()))->name();
    spec.added_mass_coefficient = ff.added_mass_coefficient();
    if (!(spec.added_mass_coefficient >= 0) || !std::isfinite(spec.added_mass_coefficient))
      throw ConfigError(at("fluid_forces.added_mass_coefficient"),
                        fmt::format("added_mass_coefficient is {}", spec.added_mass_coefficient),
                        "the added mass C_m rho V is a mass (C_m >= 0; 0.5 for an isolated sphere)",
                        "set it to 0 (off) or 0.5");
    const auto& up = ff.update();
    if (up.once_a_window() && up.every_steps() > 1)
      throw ConfigError(at("fluid_forces.update"),
                        fmt::format("update sets both once_a_window and every_steps: {}", up.every_steps()),
                        "the fluid terms are updated by one policy", "keep one of the two");
    spec.update_every_steps = up.once_a_window() ? 0 : std::max<std::uint32_t>(up.every_steps(), 1);
    out.fluid = std::make_shared<FluidCoupling>(spec);
    out.system->set_fluid(out.fluid);
  } else if (d.fluid_forces().added_mass_coefficient() != 0) {
    throw ConfigError(at("fluid_forces.added_mass_coefficient"), "an added mass without a drag law",
                      "the fluid forces act only with a drag law", "add fluid_forces { drag { <law> {} } }");
  }

  // Outputs.
  const auto& o = d.output();
  out.output.vtk = !o.no_vtk();
  out.output.contacts = !o.no_contacts();
  out.output.bulk = !o.no_bulk();
  out.output.state_file = o.state_file();
  out.output.probe_every_s = o.probe_every_s();
  for (const auto& t : o.trace()) out.output.traces.push_back(static_cast<std::int64_t>(t.id()));
  out.output.untimed_steps = o.untimed_steps();
  out.restart_file = resolve(d.restart_file());
  return out;
}

std::vector<std::string> describe(const DemScene& s) {
  std::vector<std::string> lines;
  const auto& law = s.system->law();
  lines.push_back(fmt::format("dem models: normal {}, tangential {}, rolling {}", law.normal->keyword(),
                              law.tangential->keyword(), law.rolling->keyword()));
  const auto& mats = s.system->materials();
  for (std::size_t a = 0; a < mats.size(); ++a)
    for (std::size_t b = a; b < mats.size(); ++b) {
      const PairParams& p = s.system->pair(static_cast<int>(a), static_cast<int>(b));
      // Rolling friction only where a rolling model uses it.
      const std::string rolling =
          law.rolling->active() ? fmt::format(", rolling friction {}", p.rolling_friction) : std::string();
      lines.push_back(fmt::format("dem pair {}-{}: E* {:.4g} Pa, G* {:.4g} Pa, restitution {} (realised {:.4f}), "
                                  "friction {}{}",
                                  mats[a].name, mats[b].name, p.e_star, p.g_star, p.restitution,
                                  law.normal->realised_restitution(p.damping_c), p.friction, rolling));
    }
  if (std::string(law.normal->keyword()) == "hooke")
    lines.push_back(fmt::format("dem step {:.4g} s = {:.3g} x the linear contact time {:.4g} s of the lightest grains "
                                "(limit {:.4g} s; preferred step {:.4g} s)",
                                s.dt_s, s.dt_s / s.contact_time_s, s.contact_time_s, s.step_limit_s, s.preferred_step_s));
  else
    lines.push_back(
        fmt::format("dem step {:.4g} s = {:.3g} x Rayleigh time {:.4g} s (limit {:.4g} s; preferred step {:.4g} s = "
                    "{:.3g} x Rayleigh time); contact time {:.4g} s ({:.0f} steps)",
                    s.dt_s, s.dt_s / s.rayleigh_s, s.rayleigh_s, s.step_limit_s, s.preferred_step_s,
                    s.preferred_step_s / s.rayleigh_s, s.contact_time_s, s.contact_time_s / s.dt_s));
  lines.push_back(fmt::format("dem walls: {}, insertions: {}, skin {:.4g} m", s.system->walls().size(),
                              s.inserters.size(), s.system->skin()));
  if (s.fluid)
    lines.push_back(fmt::format("dem fluid forces: drag {} ({}), {}, added mass C_m = {}", s.fluid->law().name(),
                                s.fluid->form() == DragForm::model_a ? "MODEL_A" : "MODEL_B",
                                s.fluid->form() == DragForm::model_a ? "pressure-gradient force -V grad p"
                                                                     : "static buoyancy -rho V g",
                                s.fluid->added_mass_coefficient()));
  if (s.fluid && s.fluid->update_every_steps() != 1)
    lines.push_back(s.fluid->update_every_steps() == 0
                        ? std::string("dem fluid terms (sample, beta): once a window, at its start")
                        : fmt::format("dem fluid terms (sample, beta): every {} steps", s.fluid->update_every_steps()));
  return lines;
}

}  // namespace qs::dem
