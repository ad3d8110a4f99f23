#include "analysis.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <tuple>
#include <vector>

#include <fmt/format.h>

#include "quicksand/closures/drag.hpp"
#include "quicksand/closures/hertz.hpp"
#include "quicksand/error.hpp"
#include "quicksand/output_files.hpp"

namespace qs::analysis {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A quantity a node reports (docs/protocol.md §4), or an error naming it and who should report it.
double value_of(const Context& c, Role r, const std::string& key, const std::string& field) {
  if (auto it = c.reports.find(r); it != c.reports.end())
    if (auto v = it->second.values.find(key); v != it->second.values.end()) return v->second;
  throw ConfigError(c.where.where(field), fmt::format("the {} node reports no '{}'", role_name(r), key),
                    "the analysis takes its parameters from what the nodes report (docs/protocol.md §4), never "
                    "from their settings",
                    fmt::format("use a {} node that reports '{}' (dem_node and cfd_node do when the scene has it)",
                                role_name(r), key));
}
double value_or(const Context& c, Role r, const std::string& key, double fallback) {
  if (auto it = c.reports.find(r); it != c.reports.end())
    if (auto v = it->second.values.find(key); v != it->second.values.end()) return v->second;
  return fallback;
}
std::string name_of(const Context& c, Role r, const std::string& key) {
  if (auto it = c.reports.find(r); it != c.reports.end())
    if (auto v = it->second.names.find(key); v != it->second.names.end()) return v->second;
  return {};
}

struct Phase {
  double rho = 0, mu = 0;
};

// One grain settling, or rising when it is lighter than the water (scene.proto SettlingAnalysis),
// from its first state (its release, with the velocity it has then). The reference is
//  - the analytic free fall to the water surface, h = v0 t + g t^2 / 2 (h: the grain's lowest point
//    above the surface, v0 its downward release velocity);
//  - the ODE of the same drag law for the whole path, (m + C_m rho V) dv/dt = -(m - rho V) g - beta v,
//    with rho and mu those of the fluid mixture the grain is in: the volume fraction of the sphere
//    below a flat surface (the spherical cap), the sharp-surface counterpart of the paper's
//    rho = alpha rho_w + (1 - alpha) rho_a at the grain; eps = 1 (an isolated grain); RK4 with at
//    most 1e-5 s or 1/200 of the Stokes relaxation time per step;
//  - for the Stokes law, the closed form v(t) = -v_t + (v0 + v_t) exp(-t / tau),
//    tau = (rho_p + C_m rho) d^2 / (18 mu) (Stokes 1851, with the added mass; +v_t rising).
// A settling grain's path ends at the floor, a rising grain's when its top reaches the surface (or
// the grid's top without one). The kinetic energy's bound is the reference's largest.
class SettlingAnalysis final : public Analysis {
 public:
  explicit SettlingAnalysis(const Context& c) {
    const auto& a = c.scene.analysis().settling();
    id_ = a.particle_id() != 0 ? a.particle_id() : 1;
    if (!c.has_cfd)
      throw ConfigError(c.where.where("analysis.settling"), "a settling analysis in a scene without fluid",
                        "the reference is a grain settling in the fluid of the cfd section", "add cfd { ... }");
    law_name_ = name_of(c, Role::dem, "drag_law");
    law_ = law_name_.empty() ? nullptr : closures::make_drag_law(law_name_);
    if (!law_)
      throw ConfigError(c.where.where("analysis.settling"),
                        law_name_.empty() ? std::string("the DEM node reports no drag law")
                                          : fmt::format("the DEM node's drag law '{}' is not one of the closures library's", law_name_),
                        "the reference integrates the DEM node's drag law (its report's drag_law)",
                        "add dem { fluid_forces { drag { <law> {} } } }");
    cm_ = value_or(c, Role::dem, "added_mass_coefficient", 0.0);
    // The tracked grain's material: the analysis names it, or the DEM node's grain material.
    const std::string mat = !a.material().empty() ? a.material() : name_of(c, Role::dem, "grain_material");
    rho_p_ = value_of(c, Role::dem, "material." + mat + ".density_kg_per_m3", "analysis.settling.material");
    const double gx = value_or(c, Role::dem, "gravity_x_m_per_s2", 0.0);
    const double gy = value_or(c, Role::dem, "gravity_y_m_per_s2", 0.0);
    const double gz = value_or(c, Role::dem, "gravity_z_m_per_s2", -9.81);
    if (gx != 0 || gy != 0 || !(gz < 0))
      throw ConfigError(c.where.where("analysis.settling"), "a settling analysis with gravity not along -z",
                        "the reference measures heights along z", "point the DEM node's gravity along -z");
    g_ = -gz;
    water_ = {value_of(c, Role::cfd, "phase.water.density_kg_per_m3", "analysis.settling"),
              value_of(c, Role::cfd, "phase.water.viscosity_pa_s", "analysis.settling")};
    air_ = {value_or(c, Role::cfd, "phase.air.density_kg_per_m3", 0.0),
            value_or(c, Role::cfd, "phase.air.viscosity_pa_s", 0.0)};
    level_ = value_or(c, Role::cfd, "free_surface_z_m", kNaN);
    floor_ = a.has_floor_z_m() ? a.floor_z_m() : value_of(c, Role::cfd, "grid.origin_z_m", "analysis.settling");
    // A rising grain without a surface stops at the grid's top.
    ceiling_ = value_or(c, Role::cfd, "grid.origin_z_m", kNaN) + value_or(c, Role::cfd, "grid.size_z_m", kNaN);
    window_ = c.window_s;
  }

  void record(const FieldSet& st) override {
    const Field* ids = st.find("ids");
    const Field* x = st.find("positions");
    const Field* v = st.find("velocities");
    const Field* r = st.find("radii");
    if (!ids || !x || !v || !r) return;
    const std::vector<std::int64_t> id = ids->to_i64();
    for (std::size_t i = 0; i < id.size(); ++i) {
      if (id[i] != id_) continue;
      if (samples_.empty()) {
        t0_ = st.t_s;  // the references start when the grain is first seen
        radius_ = r->f64_at(i);
        z0_ = x->f64_at(3 * i + 2);
        v0_ = v->f64_at(3 * i + 2);
      }
      samples_.push_back({st.t_s - t0_, x->f64_at(3 * i + 2), v->f64_at(3 * i + 2)});
      return;
    }
  }

  void finish(const std::filesystem::path& out, nlohmann::ordered_json& metrics,
              nlohmann::ordered_json& parameters) override {
    if (samples_.size() < 2)
      throw RunError("analysis.settling", fmt::format("grain {} was seen in {} states", id_, samples_.size()),
                     "the analysis follows one grain from the start", "set analysis.settling.particle_id to a grain's id");
    const double d = 2 * radius_;
    const double vol = std::numbers::pi / 6 * d * d * d;
    const double m = rho_p_ * vol;
    const bool surface = !std::isnan(level_);
    // A grain lighter than water rises: to the surface, or to the grid's top without one.
    const bool rising = m < water_.rho * vol;
    const double dir = rising ? 1.0 : -1.0;  // the sign of the terminal vz
    const double top = surface ? level_ : ceiling_;
    // Released above the surface: free fall (with its release velocity) to it.
    const bool above = surface && !rising && z0_ - radius_ > level_;
    // Terminal velocity of the law in water (bisection on the force balance; the drag rises with speed).
    auto excess = [&](double u) {
      return law_->beta({d, 1.0, water_.rho, water_.mu, u}) * u - std::abs(m - water_.rho * vol) * g_;
    };
    double lo = 0, hi = 1e-9;
    while (excess(hi) < 0 && hi < 1e6) lo = hi, hi *= 2;
    for (int k = 0; k < 200; ++k) {
      const double mid = 0.5 * (lo + hi);
      (excess(mid) < 0 ? lo : hi) = mid;
    }
    const double v_t = 0.5 * (lo + hi);
    const double tau_stokes = (rho_p_ + cm_ * water_.rho) * d * d / (18 * water_.mu);

    // The ODE along the sample times (t = k window).
    auto fluid_at = [&](double z) {
      double alpha = 1;
      if (surface) {
        const double zeta = std::clamp((level_ - (z - radius_)) / d, 0.0, 1.0);
        alpha = zeta * zeta * (3 - 2 * zeta);
      }
      return Phase{alpha * water_.rho + (1 - alpha) * air_.rho, alpha * water_.mu + (1 - alpha) * air_.mu};
    };
    auto accel = [&](double z, double v) {
      const Phase f = fluid_at(z);
      const double beta = law_->beta({d, 1.0, f.rho, f.mu, std::abs(v)});
      return (-(m - f.rho * vol) * g_ - beta * v) / (m + cm_ * f.rho * vol);
    };
    // The end of the path: a falling grain's lowest point at the floor; a rising grain's top at
    // the surface (or the grid's top).
    auto ended = [&](double z) { return rising ? z + radius_ >= top : z - radius_ <= floor_; };
    auto end_gap = [&](double z) { return rising ? top - (z + radius_) : z - radius_ - floor_; };
    const double h_max = std::min(1e-5, tau_stokes / 200);
    const int sub = std::max(1, static_cast<int>(std::ceil(window_ / h_max)));
    const double h = window_ / sub;
    const double t_last = samples_.back().t;
    std::vector<double> z_ode, v_ode;
    double z = z0_, v = v0_, t = 0;
    double t_entry_ode = kNaN, t_end_ode = kNaN;
    z_ode.push_back(z), v_ode.push_back(v);
    while (t < t_last - 0.5 * window_ && std::isnan(t_end_ode)) {
      for (int k = 0; k < sub && std::isnan(t_end_ode); ++k) {
        const double k1z = v, k1v = accel(z, v);
        const double k2z = v + 0.5 * h * k1v, k2v = accel(z + 0.5 * h * k1z, v + 0.5 * h * k1v);
        const double k3z = v + 0.5 * h * k2v, k3v = accel(z + 0.5 * h * k2z, v + 0.5 * h * k2v);
        const double k4z = v + h * k3v, k4v = accel(z + h * k3z, v + h * k3v);
        const double zn = z + h / 6 * (k1z + 2 * k2z + 2 * k3z + k4z);
        const double vn = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
        if (above && std::isnan(t_entry_ode) && zn - radius_ <= level_)
          t_entry_ode = t + h * (z - radius_ - level_) / (z - zn);
        if (ended(zn)) t_end_ode = t + h * end_gap(z) / std::abs(z - zn);
        z = zn, v = vn, t += h;
      }
      z_ode.push_back(std::isnan(t_end_ode) ? z : kNaN);
      v_ode.push_back(std::isnan(t_end_ode) ? v : kNaN);
    }

    // The run: the end of the path (the floor or the surface is reached, or the grain turns
    // back), timed from the last sample before it at that sample's velocity.
    std::size_t contact = samples_.size();
    for (std::size_t i = 1; i < samples_.size(); ++i)
      if (ended(samples_[i].z) || (dir * samples_[i].vz < 0 && dir * samples_[i - 1].vz > 0)) {
        contact = i;
        break;
      }
    const std::size_t before = contact == samples_.size() ? samples_.size() - 1 : contact - 1;
    const Sample& pre = samples_[before];
    const double t_end = contact < samples_.size() && dir * pre.vz > 0 ? pre.t + end_gap(pre.z) / std::abs(pre.vz) : kNaN;
    double t_entry = kNaN;
    if (above)
      for (std::size_t i = 1; i <= before; ++i)
        if (samples_[i - 1].z - radius_ > level_ && samples_[i].z - radius_ <= level_) {
          const Sample& a = samples_[i - 1];
          const Sample& b = samples_[i];
          t_entry = a.t + (b.t - a.t) * (a.z - radius_ - level_) / (a.z - b.z);
          break;
        }
    // Free fall through the air from the release velocity: h = v0 t + g t^2 / 2 (downwards).
    const double v_down = -v0_;
    const double t_free_fall =
        above ? (-v_down + std::sqrt(v_down * v_down + 2 * g_ * (z0_ - radius_ - level_))) / g_ : kNaN;
    const bool stokes = law_name_ == "stokes" && fluid_at(z0_).rho == water_.rho;
    auto stokes_v = [&](double tt) { return dir * v_t + (v0_ - dir * v_t) * std::exp(-tt / tau_stokes); };

    // Velocity errors before the end: against the closed form (Stokes) or the ODE.
    double num = 0, den = 0, dev = 0, vmax = 0, rebound = 0, run_min = INFINITY;
    for (std::size_t i = 0; i <= before; ++i) {
      const Sample& smp = samples_[i];
      const std::size_t k = static_cast<std::size_t>(std::llround(smp.t / window_));
      const double ref = stokes ? stokes_v(smp.t) : (k < v_ode.size() ? v_ode[k] : kNaN);
      if (std::isnan(ref)) continue;
      num += (smp.vz - ref) * (smp.vz - ref);
      den += ref * ref;
      dev = std::max(dev, std::abs(smp.vz - ref));
      vmax = std::max(vmax, std::abs(ref));
      if (above && !std::isnan(t_entry) && smp.t > t_entry) {
        // In the water the reference speed only falls: a rise is an oscillation the surface caused.
        rebound = std::max(rebound, std::abs(smp.vz) - run_min);
        run_min = std::min(run_min, std::abs(smp.vz));
      }
    }
    // The terminal velocity: a falling grain's at the last sample before the floor; a rising
    // grain's largest before the surface (near it the grain feels the air above it, in the run
    // over a cell of smeared interface, so the last sample is slower).
    double v_end = std::abs(pre.vz);
    if (rising) {
      v_end = 0;
      for (std::size_t i = 0; i <= before; ++i) v_end = std::max(v_end, samples_[i].vz);
    }
    double bounce = 0;
    for (std::size_t i = contact; i < samples_.size(); ++i) bounce = std::max(bounce, -dir * samples_[i].vz);
    // Energy bound: the grain's kinetic energy over the whole run (after the end too: bounces, a
    // grain floating at the surface) against the largest of the reference's. Drag and contacts
    // only take energy, so a ratio above 1 is energy the numerics made.
    double v2_run = 0, v2_ref = 0;
    for (const Sample& smp : samples_) v2_run = std::max(v2_run, smp.vz * smp.vz);
    for (std::size_t k = 0; k < v_ode.size(); ++k)
      if (!std::isnan(v_ode[k])) v2_ref = std::max(v2_ref, v_ode[k] * v_ode[k]);
    if (stokes) v2_ref = std::max({v2_ref, v0_ * v0_, v_t * v_t});

    auto put = [&](const char* key, double value) {
      if (std::isfinite(value)) metrics[key] = value;
    };
    // Times in the metrics are from the release (the grain's first state).
    put("terminal_velocity_rel_error", std::abs(v_end - v_t) / v_t);
    put("terminal_velocity_m_per_s", v_end);
    put("terminal_velocity_reference_m_per_s", v_t);
    put("velocity_rel_l2_error", den > 0 ? std::sqrt(num / den) : kNaN);
    put("velocity_max_deviation_rel", vmax > 0 ? dev / vmax : kNaN);
    put("kinetic_energy_max_over_reference", v2_ref > 0 ? v2_run / v2_ref : kNaN);
    if (above) {
      put("entry_time_rel_error", std::abs(t_entry - t_free_fall) / t_free_fall);
      put("entry_time_s", t_entry);
      put("entry_time_free_fall_s", t_free_fall);
      put("entry_time_ode_s", t_entry_ode);  // with the air's drag
      put("surface_speed_rise_rel", rebound / v_t);
    }
    if (rising && (!std::isnan(t_end_ode) || !std::isnan(t_end))) {
      put("surface_time_rel_error", std::abs(t_end - t_end_ode) / t_end_ode);
      put("surface_time_s", t_end);
      put("surface_time_ode_s", t_end_ode);
    }
    if (!rising && (!std::isnan(t_end_ode) || !std::isnan(t_end))) {
      put("bottom_time_rel_error", std::abs(t_end - t_end_ode) / t_end_ode);
      put("bottom_time_s", t_end);
      put("bottom_time_ode_s", t_end_ode);
      if (above)
        put("water_travel_time_rel_error",
            std::abs((t_end - t_entry) - (t_end_ode - t_entry_ode)) / (t_end_ode - t_entry_ode));
      put("bounce_velocity_m_per_s", bounce);
      metrics["bounce_present"] = bounce > 0 ? 1 : 0;
    }
    parameters["drag_law"] = law_name_;
    parameters["particle_diameter"] = d;
    parameters["particle_density"] = rho_p_;
    parameters["fluid_density"] = water_.rho;
    parameters["fluid_viscosity"] = water_.mu;
    parameters["gravity"] = g_;
    parameters["release_height"] = z0_;
    parameters["release_velocity"] = v0_;
    parameters["added_mass_coefficient"] = cm_;
    parameters["floor_z"] = floor_;
    parameters["direction"] = rising ? "rising" : "settling";
    if (surface) {
      parameters["water_level"] = level_;
      parameters["air_density"] = air_.rho;
      parameters["air_viscosity"] = air_.mu;
    } else if (rising) {
      parameters["ceiling_z"] = ceiling_;
    }
    if (stokes) parameters["relaxation_time"] = tau_stokes;

    // The compared series.
    std::vector<std::string> header{"t", "z", "vz", "z_ode", "vz_ode"};
    if (stokes) header.push_back("vz_stokes");
    if (surface) header.push_back("z_free_fall");
    CsvWriter csv((out / "trace.csv").string(), header);
    for (const Sample& smp : samples_) {
      const std::size_t k = static_cast<std::size_t>(std::llround(smp.t / window_));
      std::vector<double> row{smp.t + t0_, smp.z, smp.vz, k < z_ode.size() ? z_ode[k] : kNaN,
                              k < v_ode.size() ? v_ode[k] : kNaN};
      if (stokes) row.push_back(stokes_v(smp.t));
      if (surface)
        row.push_back(above && smp.t <= t_free_fall ? z0_ + v0_ * smp.t - 0.5 * g_ * smp.t * smp.t : kNaN);
      csv.row(row);
    }
    csv.flush();
  }

 private:
  struct Sample {
    double t, z, vz;
  };
  std::int64_t id_ = 1;
  std::string law_name_;
  std::unique_ptr<closures::DragLaw> law_;
  double cm_ = 0, rho_p_ = 0, g_ = 9.81, level_ = kNaN, floor_ = 0, ceiling_ = kNaN, window_ = 0;
  Phase water_, air_;
  double radius_ = 0, z0_ = 0, v0_ = 0, t0_ = 0;
  std::vector<Sample> samples_;
};


// A measured value that must be a finite number (a degenerate run gives 0/0 or x/0).
double finite(double v, const char* what, const char* why) {
  if (!std::isfinite(v))
    throw RunError("analysis", fmt::format("{} came out as {}", what, v), why, "look at the run's outputs");
  return v;
}

// Helpers shared by the column analyses.
struct Column {
  std::vector<double> z, r;  // grains sorted by height
  double bottom = 0, top = 0;
};

Column column_of(const FieldSet& st) {
  Column c;
  const Field* x = st.find("positions");
  const Field* rad = st.find("radii");
  if (!x || !rad) return c;
  std::vector<std::pair<double, double>> zr;
  for (std::size_t i = 0; i < rad->count; ++i) zr.push_back({x->f64_at(3 * i + 2), rad->f64_at(i)});
  std::sort(zr.begin(), zr.end());
  c.bottom = INFINITY, c.top = -INFINITY;
  for (const auto& [z, r] : zr) {
    c.z.push_back(z), c.r.push_back(r);
    c.bottom = std::min(c.bottom, z - r), c.top = std::max(c.top, z + r);
  }
  return c;
}

// The load step of the servo wall `name`, as the DEM node reports it.
struct Servo {
  double pressure_pa = 0, step_pressure_pa = 0, step_at_s = 0, step_ramp_s = 0;
};
Servo servo_of(const Context& c, const std::string& name, const std::string& field) {
  const std::string k = "wall." + name + ".servo.";
  if (name.empty() || std::isnan(value_or(c, Role::dem, k + "step_at_s", kNaN)))
    throw ConfigError(c.where.where(field), fmt::format("the DEM node reports no servo wall named '{}'", name),
                      "the analysis follows the load step of a servo plate (servo.step_pressure_pa, step_at_s)",
                      "name the plate's wall");
  return {value_or(c, Role::dem, k + "pressure_pa", 0.0), value_or(c, Role::dem, k + "step_pressure_pa", 0.0),
          value_or(c, Role::dem, k + "step_at_s", 0.0), value_or(c, Role::dem, k + "step_ramp_s", 0.0)};
}

// Fixed-bed seepage (scene.proto PermeabilityAnalysis): K = -mu U_z / (dp/dz - rho g_z), g_z < 0,
// with the superficial velocity U_z of the velocity inlet (in 1D continuity eps u = U everywhere).
class PermeabilityAnalysis final : public Analysis {
 public:
  explicit PermeabilityAnalysis(const Context& c) {
    if (!c.has_cfd)
      throw ConfigError(c.where.where("analysis.permeability"), "a permeability analysis without a fluid",
                        "the seepage is the fluid node's", "add cfd { ... }");
    u_ = value_or(c, Role::cfd, "inlet_velocity_z_m_per_s", kNaN);
    if (std::isnan(u_))
      throw ConfigError(c.where.where("analysis.permeability"), "a permeability analysis without a velocity inlet",
                        "the seepage is driven through the bed by a velocity inlet on z_max or z_min (the fluid "
                        "node reports inlet_velocity_z_m_per_s)",
                        "add cfd.boundaries.z_max { velocity { velocity_m_per_s { z: -1e-5 } } } and a pressure outlet at z_min");
    mu_ = value_of(c, Role::cfd, "phase.water.viscosity_pa_s", "analysis.permeability");
    rho_ = value_of(c, Role::cfd, "phase.water.density_kg_per_m3", "analysis.permeability");
    g_ = value_or(c, Role::cfd, "gravity_z_m_per_s2", -9.81);
    margin_ = c.scene.analysis().permeability().margin_m();
    if (margin_ < 0)
      throw ConfigError(c.where.where("analysis.permeability.margin_m"), fmt::format("margin_m is {}", margin_),
                        "the cells within margin_m of the bed's ends are left out (0: one cell)", "set it >= 0");
    const std::string law = name_of(c, Role::dem, "drag_law");
    if (!law.empty()) law_ = closures::make_drag_law(law);
  }
  void record(const FieldSet& st) override { col_ = column_of(st); }
  void record_fluid(const FieldSet& cells) override { cells_ = cells; }

  void finish(const std::filesystem::path& /*out*/, nlohmann::ordered_json& metrics,
              nlohmann::ordered_json& parameters) override {
    const Field* gp = cells_.find("pressure_gradient");
    const Field* eps = cells_.find("porosity");
    if (!cells_.grid || !gp || !eps || col_.z.empty())
      throw RunError("analysis.permeability", "no fluid fields or no grains at the end", "the analysis needs both", "");
    const Grid& g = *cells_.grid;
    const double h = g.spacing_m[2];
    const double margin = margin_ > 0 ? margin_ : h;
    const std::int64_t nxy = g.dims[0] * g.dims[1];
    double sum = 0, sum_eps = 0;
    int n = 0;
    for (std::int64_t k = 0; k < g.dims[2]; ++k) {
      const double lo = g.origin_m[2] + static_cast<double>(k) * h, hi = lo + h;
      if (lo < col_.bottom + margin || hi > col_.top - margin) continue;
      for (std::int64_t c = 0; c < nxy; ++c) {
        const std::size_t cell = static_cast<std::size_t>(c + nxy * k);
        sum += gp->f64_at(3 * cell + 2) - rho_ * g_;
        sum_eps += eps->f64_at(cell);
        ++n;
      }
    }
    if (n == 0)
      throw RunError("analysis.permeability", "no cell lies inside the bed", "the bed spans at least one cell plus the margins",
                     "refine the grid along z or lower analysis.permeability.margin_m");
    const double grad = sum / n, e = sum_eps / n;
    const double k = finite(-mu_ * u_ / grad, "the permeability",
                            "the seepage must drive a pressure gradient through the bed (a velocity inlet != 0)");
    metrics["permeability_m2"] = k;
    metrics["seepage_gradient_pa_per_m"] = grad;
    metrics["bed_porosity"] = e;
    if (law_ && !col_.r.empty()) {
      // What the drag law implies for this porosity (Di Felice's beta at Re -> 0 inverted for K, docs/benchmarks.md): per unit volume the grains
      // take n beta w, n = (1 - eps) / V_p, w = U / eps.
      const double d = 2 * col_.r[0];
      const double vp = std::numbers::pi / 6 * d * d * d;
      const double w = std::abs(u_) / e;
      const double beta = law_->beta({d, e, rho_, mu_, w});
      metrics["permeability_law_m2"] = mu_ * e * vp / ((1 - e) * beta);
      metrics["permeability_rel_difference_from_law"] = k / (mu_ * e * vp / ((1 - e) * beta)) - 1;
    }
    parameters["superficial_velocity"] = u_;
    parameters["fluid_viscosity"] = mu_;
    parameters["cells_used"] = n;
  }

 private:
  double u_ = 0, mu_ = 0, rho_ = 0, g_ = -9.81, margin_ = 0;
  std::unique_ptr<closures::DragLaw> law_;
  Column col_;
  FieldSet cells_;
};

// A dry load step (scene.proto LoadStepAnalysis): M = dp H / ds.
class LoadStepAnalysis final : public Analysis {
 public:
  explicit LoadStepAnalysis(const Context& c) {
    const auto& a = c.scene.analysis().load_step();
    const Servo w = servo_of(c, a.plate(), "analysis.load_step.plate");
    dp_ = w.step_pressure_pa;
    t_step_ = w.step_at_s;
    const double t_end = static_cast<double>(c.windows) * c.window_s;
    avg_ = a.average_s() > 0 ? a.average_s() : 0.05 * (t_end - t_step_);
    const double window = c.window_s;
    if (a.average_s() < 0 || avg_ < window || !(dp_ != 0) || !(t_step_ > avg_) || !(t_end > t_step_ + avg_))
      throw ConfigError(c.where.where("analysis.load_step"),
                        fmt::format("load step {} Pa at {} s, run to {} s, averaged over {} s", dp_, t_step_, t_end, avg_),
                        "the plate's servo steps its pressure (step_pressure_pa != 0) after one averaging time and "
                        "the run goes on for more than one after it; the averaging time spans at least one window",
                        "set servo.step_pressure_pa and step_at_s, and time.t_end_s");
  }
  void record(const FieldSet& st) override {
    const Column c = column_of(st);
    if (c.z.empty()) return;
    if (st.t_s < t_step_ && st.t_s >= t_step_ - avg_) before_.push_back({c.top, c.bottom});
    last_.push_back({st.t_s, c.top});
  }
  void finish(const std::filesystem::path& /*out*/, nlohmann::ordered_json& metrics,
              nlohmann::ordered_json& parameters) override {
    if (before_.empty() || last_.empty())
      throw RunError("analysis.load_step", "no column state before the step", "", "");
    double top0 = 0, bottom0 = 0, top1 = 0;
    for (const auto& [t, b] : before_) top0 += t, bottom0 += b;
    top0 /= static_cast<double>(before_.size()), bottom0 /= static_cast<double>(before_.size());
    int n = 0;
    const double t_end = last_.back().first;
    for (const auto& [t, z] : last_)
      if (t >= t_end - avg_) top1 += z, ++n;
    top1 /= n;
    const double h = top0 - bottom0, ds = top0 - top1;
    metrics["constrained_modulus_pa"] = finite(dp_ * h / ds, "the constrained modulus", "the load step must settle the column");
    metrics["settlement_m"] = ds;
    metrics["column_height_m"] = h;
    parameters["load_step_pa"] = dp_;
    parameters["step_at_s"] = t_step_;
    parameters["average_s"] = avg_;
  }

 private:
  double dp_ = 0, t_step_ = 0, avg_ = 0;
  std::vector<std::pair<double, double>> before_, last_;
};

// Terzaghi's series (Terzaghi 1943), Z = z / H_dr from the drained face.
double terzaghi_u(double zz, double tv) {
  double u = 0;
  for (int m = 0; m < 400; ++m) {
    const double mm = (2 * m + 1) * std::numbers::pi / 2;
    u += 2 / mm * std::sin(mm * zz) * std::exp(-mm * mm * tv);
  }
  return u;
}
double terzaghi_degree(double tv) {
  double s = 0;
  for (int m = 0; m < 400; ++m) {
    const double mm = (2 * m + 1) * std::numbers::pi / 2;
    s += 2 / (mm * mm) * std::exp(-mm * mm * tv);
  }
  return 1 - s;
}

// One-way drained consolidation (scene.proto ConsolidationAnalysis).
class ConsolidationAnalysis final : public Analysis {
 public:
  explicit ConsolidationAnalysis(const Context& c) {
    const auto& a = c.scene.analysis().consolidation();
    const Servo w = servo_of(c, a.plate(), "analysis.consolidation.plate");
    p0_ = w.step_pressure_pa;
    preload_ = w.pressure_pa;
    t_step_ = w.step_at_s;
    ramp_ = w.step_ramp_s;
    if (!(p0_ > 0) || !(t_step_ >= c.window_s))
      throw ConfigError(c.where.where("analysis.consolidation.plate"),
                        fmt::format("the plate's load step is {} Pa at {} s", p0_, t_step_),
                        "p0 is the plate's servo.step_pressure_pa (> 0) at servo.step_at_s (at least one window "
                        "in: the state before the step is the reference)",
                        "set them");
    if (!c.has_cfd || value_or(c, Role::cfd, "grid.nz", 0) < 2)
      throw ConfigError(c.where.where("analysis.consolidation"), "a consolidation analysis needs a fluid column",
                        "the pore pressure is read along z from the fluid node's cells (nz >= 2)",
                        "add cfd { grid { nz: ... } }");
    // c_v = K M / mu from two measurements made first (tools/consolidation.sh runs them): a
    // fixed-bed flow (permeability) and a dry load step (modulus).
    k_ = a.permeability_m2();
    m_ = a.constrained_modulus_pa();
    eps_ = a.bed_porosity() > 0 ? a.bed_porosity() : NAN;
    for (const auto& [v, field] : {std::pair{k_, "analysis.consolidation.permeability_m2"},
                                   std::pair{m_, "analysis.consolidation.constrained_modulus_pa"}})
      if (!(v > 0) || !std::isfinite(v))
        throw ConfigError(c.where.where(field), fmt::format("{} is {}", field, v),
                          "c_v = K M / mu comes from two runs made first: a fixed-bed flow (its metric "
                          "permeability_m2) and a dry load step (constrained_modulus_pa)",
                          "run tools/consolidation.sh, which makes both and passes them with --set");
    for (double t : a.tv()) tv_.push_back(t);
    if (tv_.empty()) tv_ = {0.05, 0.1, 0.2, 0.5, 0.8};
    std::sort(tv_.begin(), tv_.end());
    mu_ = value_of(c, Role::cfd, "phase.water.viscosity_pa_s", "analysis.consolidation");
    // The contact law for the effective stress: Hertz between equal grains of the grain material.
    if (name_of(c, Role::dem, "normal_model") != "hertz")
      throw ConfigError(c.where.where("analysis.consolidation"), "a consolidation analysis needs Hertz contacts",
                        "the effective stress is read from the grains' overlaps through the Hertz law",
                        "use dem { contact { normal { hertz {} } } }");
    const std::string mat = "material." + name_of(c, Role::dem, "grain_material") + ".";
    const double e = value_of(c, Role::dem, mat + "youngs_modulus_pa", "analysis.consolidation");
    const double nu = value_of(c, Role::dem, mat + "poisson_ratio", "analysis.consolidation");
    e_star_ = closures::hertz_effective_modulus(e, nu, e, nu);
    area_ = value_of(c, Role::cfd, "grid.size_x_m", "analysis.consolidation") *
            value_of(c, Role::cfd, "grid.size_y_m", "analysis.consolidation");
    window_ = c.window_s;
  }

  void record(const FieldSet& st) override { col_ = column_of(st); }

  void record_fluid(const FieldSet& cells) override {
    const Field* p = cells.find("pressure");
    if (!p || !cells.grid || col_.z.empty()) return;
    const double t = cells.t_s;
    if (t < t_step_) {
      base_p_ = p->to_f64();
      base_col_ = col_;
      base_sigma_ = contact_stress(col_);
      return;
    }
    if (base_p_.empty()) return;
    // The largest excess pore pressure of any cell in any window after the step: Terzaghi's is p0
    // at the step and falls from there. A stable run overshoots it only by the plate's own
    // dynamics: stepped at once, the plate rings on the column (configs/stability/dense_bed/).
    for (std::size_t cell = 0; cell < base_p_.size() && cell < p->count; ++cell)
      excess_max_ = std::max(excess_max_, (p->f64_at(cell) - base_p_[cell]) / p0_);
    const double h = base_col_.top - base_col_.bottom;
    const double cv = k_ * m_ / mu_;
    // A load ramped over t_r is, once t >> t_r, the step applied at the ramp's middle.
    const double tv = cv * (t - t_step_ - 0.5 * ramp_) / (h * h);
    const double half = 0.5 * cv * window_ / (h * h);
    while (next_ < tv_.size() && tv >= tv_[next_] - half) {
      take_sample(*cells.grid, p->to_f64(), tv, tv_[next_]);
      ++next_;
    }
  }

  void finish(const std::filesystem::path& out, nlohmann::ordered_json& metrics,
              nlohmann::ordered_json& parameters) override {
    if (samples_.size() != tv_.size())
      throw RunError("analysis.consolidation", fmt::format("{} of {} T_v sampled", samples_.size(), tv_.size()),
                     "the run must go on to the largest T_v", "raise time.t_end_s");
    const double h = base_col_.top - base_col_.bottom;
    CsvWriter csv((out / "pore_pressure.csv").string(), {"Tv", "z_over_H", "p_over_p0", "p_over_p0_terzaghi", "Tv_sampled"});
    CsvWriter deg((out / "consolidation.csv").string(),
                  {"Tv", "U", "U_terzaghi", "U_settlement", "pore_pressure_rms_error", "effective_stress_balance_max_error"});
    double rms_max = 0, u_err = 0, bal_max = 0, us_err = 0;
    for (const Sample& smp : samples_) {
      double se = 0, mean_u = 0;
      for (std::size_t i = 0; i < smp.z_over_h.size(); ++i) {
        const double ref = terzaghi_u(smp.z_over_h[i], smp.tv);
        se += (smp.u[i] - ref) * (smp.u[i] - ref);
        mean_u += smp.u[i];
        csv.row({smp.tv_target, smp.z_over_h[i], smp.u[i], ref, smp.tv});
      }
      const double n = static_cast<double>(smp.u.size());
      const double rms = std::sqrt(se / n);
      const double degree = 1 - mean_u / n, ref_degree = terzaghi_degree(smp.tv);
      const double s_inf = p0_ * h / m_;
      const double degree_s = smp.settlement / s_inf;
      rms_max = std::max(rms_max, rms);
      u_err = std::max(u_err, std::abs(degree - ref_degree));
      us_err = std::max(us_err, std::abs(degree_s - ref_degree));
      bal_max = std::max(bal_max, smp.balance);
      deg.row({smp.tv_target, degree, ref_degree, degree_s, rms, smp.balance});
    }
    csv.flush();
    deg.flush();
    metrics["pore_pressure_rms_error"] = rms_max;
    metrics["degree_of_consolidation_max_error"] = u_err;
    metrics["degree_of_consolidation_settlement_max_error"] = us_err;
    metrics["effective_stress_balance_max_error"] = bal_max;
    metrics["pore_pressure_max_over_p0"] = excess_max_;
    parameters["cv"] = k_ * m_ / mu_;
    parameters["H"] = h;
    parameters["p0"] = p0_;
    parameters["preload_pa"] = preload_;
    parameters["fluid_viscosity"] = mu_;
    parameters["permeability_m2"] = k_;
    parameters["constrained_modulus_pa"] = m_;
    parameters["porosity"] = eps_;
    parameters["load_step_at_s"] = t_step_;
    parameters["load_step_ramp_s"] = ramp_;
    parameters["consolidation_time_s"] = h * h * mu_ / (k_ * m_);
  }

 private:
  struct Sample {
    double tv_target = 0, tv = 0, settlement = 0, balance = 0;
    std::vector<double> z_over_h, u;
  };

  // The contact stress between consecutive grains (Hertz: F = 4/3 E* sqrt(R*) delta^1.5), Pa,
  // and the height of each contact.
  std::vector<std::pair<double, double>> contact_stress(const Column& c) const {
    std::vector<std::pair<double, double>> out;
    for (std::size_t i = 0; i + 1 < c.z.size(); ++i) {
      const double delta = c.r[i] + c.r[i + 1] - (c.z[i + 1] - c.z[i]);
      const double rs = closures::hertz_effective_radius(c.r[i], c.r[i + 1]);
      const double f = closures::hertz_force_of_overlap(e_star_, rs, delta);
      out.push_back({c.z[i] + c.r[i] - 0.5 * delta, f / area_});
    }
    return out;
  }

  void take_sample(const Grid& g, const std::vector<double>& p, double tv, double target) {
    Sample smp;
    smp.tv_target = target;
    smp.tv = tv;
    const double h = base_col_.top - base_col_.bottom;
    const std::int64_t nxy = g.dims[0] * g.dims[1];
    std::vector<double> zc, ue;  // excess pressure per layer of cells, for interpolation
    for (std::int64_t k = 0; k < g.dims[2]; ++k) {
      double sum = 0;
      for (std::int64_t c = 0; c < nxy; ++c) {
        const std::size_t cell = static_cast<std::size_t>(c + nxy * k);
        sum += p[cell] - base_p_[cell];
      }
      const double z = g.origin_m[2] + (static_cast<double>(k) + 0.5) * g.spacing_m[2];
      zc.push_back(z), ue.push_back(sum / static_cast<double>(nxy) / p0_);
      const double zz = (base_col_.top - z) / h;
      if (zz >= 0 && zz <= 1) smp.z_over_h.push_back(zz), smp.u.push_back(ue.back());
    }
    // Effective stress + pore pressure against the load, at each contact between grains.
    const auto sigma = contact_stress(col_);
    for (std::size_t i = 0; i < sigma.size() && i < base_sigma_.size(); ++i) {
      const double z = sigma[i].first;
      std::size_t k = 0;
      while (k + 2 < zc.size() && zc[k + 1] < z) ++k;
      const double a = std::clamp((z - zc[k]) / (zc[k + 1] - zc[k]), 0.0, 1.0);
      const double u = ue[k] + a * (ue[k + 1] - ue[k]);
      smp.balance = std::max(smp.balance, std::abs((sigma[i].second - base_sigma_[i].second) / p0_ + u - 1));
    }
    smp.settlement = base_col_.top - col_.top;
    samples_.push_back(std::move(smp));
  }

  double p0_ = 0, preload_ = 0, t_step_ = 0, ramp_ = 0, mu_ = 0, e_star_ = 0, area_ = 0, window_ = 0;
  double k_ = NAN, m_ = NAN, eps_ = NAN;
  double excess_max_ = -INFINITY;  // the largest (p - p_base) / p0 after the step
  std::vector<double> tv_;
  std::size_t next_ = 0;
  Column col_, base_col_;
  std::vector<double> base_p_;
  std::vector<std::pair<double, double>> base_sigma_;
  std::vector<Sample> samples_;
};

}  // namespace

std::unique_ptr<Analysis> make_analysis(const Context& c) {
  const auto& a = c.scene.analysis();
  if (a.has_settling()) return std::make_unique<SettlingAnalysis>(c);
  if (a.has_permeability()) return std::make_unique<PermeabilityAnalysis>(c);
  if (a.has_load_step()) return std::make_unique<LoadStepAnalysis>(c);
  if (a.has_consolidation()) return std::make_unique<ConsolidationAnalysis>(c);
  return nullptr;
}

}  // namespace qs::analysis
