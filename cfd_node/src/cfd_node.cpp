#include "cfd_node.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "cfd_scene.hpp"
#include "output_vti.hpp"
#include "particle_coupling.hpp"
#include "quicksand/bytes.hpp"
#include "quicksand/config.hpp"
#include "quicksand/cfd/v1/cfd.pb.h"
#include "quicksand/error.hpp"
#include "quicksand/log.hpp"
#include "quicksand/output_files.hpp"

namespace qs::cfd {
namespace cfg = ::quicksand::cfd::v1;
namespace fs = std::filesystem;

namespace {

// A read past the end of a saved state.
void state_truncated() {
  throw RunError("cfd_node state", "the state is truncated", "", "restore a state this node saved");
}

class CfdNode final : public Node {
 public:
  NodeInfo info() const override {
    NodeInfo i;
    i.role = Role::cfd;
    i.name = "cfd_node";
    i.version = QS_VERSION;
    return i;
  }

  // The settings are parsed and checked and the solver built here, for the window the coordinator
  // gives (derived from the DEM node's report when the scene has none) and with the DEM node's
  // report (the form its fluid forces are written for, its gravity).
  NodeReport configure(const ConfigureRequest& r) override {
    cfg::CfdSettings settings;
    SourceMap map;
    map.file = r.source;
    parse_settings(r, &settings, &map);
    where_ = r.source;
    if (!has_cfd_physics(settings))
      throw ConfigError(r.source, "the scene's cfd section has no fluid physics (no grid)",
                        "cfd_node solves the fluid on a grid",
                        "add cfd { grid {...} phases { water {...} } }, or run another program in this role");
    CfdContext ctx;
    ctx.window_s = r.window_s;
    if (r.partner) {
      ctx.partner_form = r.partner->fluid_force_form;
      if (auto it = r.partner->names.find("drag_law"); it != r.partner->names.end()) ctx.partner_drag_law = it->second;
      const auto& v = r.partner->values;
      if (v.count("gravity_x_m_per_s2") && v.count("gravity_y_m_per_s2") && v.count("gravity_z_m_per_s2"))
        ctx.partner_gravity = Real3{v.at("gravity_x_m_per_s2"), v.at("gravity_y_m_per_s2"), v.at("gravity_z_m_per_s2")};
      if (auto it = v.find("largest_grain_diameter_m"); it != v.end()) ctx.partner_largest_diameter_m = it->second;
    }
    s_ = build_cfd_scene(settings, map, ctx);
    solver_ = make_solver(s_);
    eps_end_ = solver_->porosity();
    NodeReport rep;
    rep.lines = describe(s_);
    for (const auto& line : rep.lines) log::info("{}", line);
    // The resolved copy says what the run uses: the form and gravity taken from the DEM node too.
    auto* eq = settings.mutable_equations();
    eq->set_form(s_.flow.form == Form::model_a ? cfg::MODEL_A : cfg::MODEL_B);
    eq->mutable_gravity_m_per_s2()->set_x(s_.flow.gravity[0]);
    eq->mutable_gravity_m_per_s2()->set_y(s_.flow.gravity[1]);
    eq->mutable_gravity_m_per_s2()->set_z(s_.flow.gravity[2]);
    rep.resolved_settings = to_textproto(settings);
    rep.model = "cfd_node";
    rep.fluid_force_form = s_.flow.form == Form::model_a ? "MODEL_A" : "MODEL_B";
    rep.capabilities.reads = {"positions", "radii", "fluid_force", "drag_beta"};
    rep.capabilities.writes = {"porosity", "fluid_velocity", "pressure", "pressure_gradient", "mixture_density", "viscosity"};
    if (s_.flow.surface != SurfaceKind::none) rep.capabilities.writes.push_back("water_fraction");
    // The named quantities analyses read (docs/protocol.md §4).
    const FlowSettings& f = s_.flow;
    const Grid& g = solver_->grid();
    rep.values["phase.water.density_kg_per_m3"] = f.rho_w;
    rep.values["phase.water.viscosity_pa_s"] = f.mu_w;
    if (f.surface != SurfaceKind::none) {
      rep.values["phase.air.density_kg_per_m3"] = f.rho_a;
      rep.values["phase.air.viscosity_pa_s"] = f.mu_a;
      const auto& ph = settings.phases();
      rep.values["free_surface_z_m"] = ph.has_vof() ? ph.vof().level_m() : ph.static_().level_m();
    }
    rep.values["grid.origin_z_m"] = g.origin[2];
    rep.values["grid.size_x_m"] = g.h[0] * g.n[0];
    rep.values["grid.size_y_m"] = g.h[1] * g.n[1];
    rep.values["grid.size_z_m"] = g.h[2] * g.n[2];
    rep.values["grid.nz"] = g.n[2];
    // For the pre-flight guard (docs/preflight.md): the grid's cross-section and finest spacing,
    // the sub-step limits, the mapping.
    rep.values["grid.origin_x_m"] = g.origin[0];
    rep.values["grid.origin_y_m"] = g.origin[1];
    rep.values["grid.nx"] = g.n[0];
    rep.values["grid.ny"] = g.n[1];
    rep.values["grid.min_spacing_m"] = std::min({g.h[0], g.h[1], g.h[2]});
    rep.values["time_step.max_courant"] = s_.max_courant;
    rep.values["time_step.max_viscous_number"] = s_.max_viscous_number;
    rep.values["porosity_floor"] = s_.porosity_floor;
    rep.names["void_fraction_mapping"] = s_.mapping->name();
    rep.values["gravity_z_m_per_s2"] = f.gravity[2];
    // Its output per window: porosity, velocity (3), pressure gradient (3), pressure, mixture
    // density, viscosity, and the water fraction with a surface, per cell.
    rep.values["output_bytes_max"] = static_cast<double>(g.cells() * 8 * (10 + (f.surface != SurfaceKind::none ? 1 : 0)));
    // The seepage's superficial velocity: a velocity inlet on a z face (z_max first).
    for (int side : {5, 4})
      if (f.bc[side].kind == BcKind::velocity) {
        rep.values["inlet_velocity_z_m_per_s"] = f.bc[side].velocity[2];
        break;
      }
    return rep;
  }

  FieldSet init(const InitInfo& init) override {
    out_dir_ = init.output_dir;
    if (!solver_)
      throw PeerError("Init", "Init before Configure", "cfd_node is built from the settings Configure sends",
                      "send Configure first (protocol 2)");
    if (s_.window_s != 0 && init.window_s != s_.window_s)
      throw PeerError("Init", fmt::format("Init asks for windows of {} s, Configure gave {} s", init.window_s, s_.window_s),
                      "the fluid's sub-steps and probes are set up for the configured window",
                      "send the window of Configure in Init");
    window_s_ = init.window_s;
    sample_probes(init.t_start_s);
    return fields(init.t_start_s);
  }

  AdvanceResult advance(const AdvanceRequest& r) override {
    const auto t0 = std::chrono::steady_clock::now();
    const Grid& g = solver_->grid();
    // Particles: the porosity they leave at the end of this window and the exchange held over it.
    std::vector<double> eps_start = eps_end_;
    if (r.input) {
      const Field* pos = r.input->find("positions");
      const Field* rad = r.input->find("radii");
      if (pos && rad) {
        if (pos->components != 3 || pos->count != rad->count)
          throw PeerError(fmt::format("window {}", r.window), "positions and radii do not match (3 values and 1 per particle)",
                          "PARTICLE_STATE holds one position (3 values) and one radius per particle", "fix the DEM side's output");
        const std::vector<double> x = pos->to_f64(), rr = rad->to_f64();
        std::vector<double> f, b;
        if (const Field* ff = r.input->find("fluid_force"); ff && ff->count == rad->count && ff->components == 3) f = ff->to_f64();
        if (const Field* fb = r.input->find("drag_beta"); fb && fb->count == rad->count) b = fb->to_f64();
        deposit_particles(g, *s_.mapping, x, rr, f, b, deposit_);
        porosity_from(deposit_, s_.porosity_floor, eps_end_);
        for (double e : eps_end_) porosity_min_ = std::min(porosity_min_, e), porosity_max_ = std::max(porosity_max_, e);
        solver_->set_particle_exchange(deposit_.force_density, deposit_.k_density);
        outside_ = deposit_.outside;
        // The particles' fluid impulse the fluid takes over this window (minus it goes to the fluid).
        for (int d = 0; d < 3; ++d) particle_impulse_[d] += deposit_.total_force[d] * (r.t_end_s - r.t_start_s);
        particles_ = rad->count;
        if (!have_particles_) {
          // The first particle state: the grains were there from the start (the fluid node is
          // initialised before the DEM node), so their volume is no displacement in time.
          solver_->set_porosity(eps_end_);
          solver_->initialize_pressure();
          eps_start = solver_->porosity();
          have_particles_ = true;
        }
      }
    }
    const double w = r.t_end_s - r.t_start_s;
    const double dt_lim = solver_->stable_step(s_.max_courant, s_.max_viscous_number);
    std::uint64_t n = std::max<std::uint64_t>(s_.min_substeps, static_cast<std::uint64_t>(std::ceil(w / dt_lim * (1 - 1e-12))));
    if (n > 1'000'000)
      throw RunError(fmt::format("window {}", r.window),
                     fmt::format("the fluid would need {} sub-steps of {:.3g} s in this window", n, dt_lim),
                     "cfd_node refuses more than 1e6 fluid steps per window (a velocity blew up, or the window is far too long)",
                     "shorten time.window_s, or look at the last fluid output");
    const double dt = w / static_cast<double>(n);
    solver_->refactor_preconditioner();  // a function of the window's state: restores give the same bits
    std::vector<double> eps(eps_start.size());
    std::uint64_t iters = 0, viscous_iters = 0;
    double cmax = 0, dmax = 0;
    for (std::uint64_t k = 1; k <= n; ++k) {
      const double a = static_cast<double>(k) / static_cast<double>(n);
      for (std::size_t c = 0; c < eps.size(); ++c) eps[c] = eps_start[c] + a * (eps_end_[c] - eps_start[c]);
      const StepStats st = solver_->step(dt, eps);
      iters += st.pressure_iterations;
      viscous_iters += st.viscous_iterations;
      cmax = std::max(cmax, st.courant);
      dmax = std::max(dmax, st.max_divergence);
      if (!std::isfinite(st.courant) || st.courant > 2)
        throw RunError(fmt::format("window {}, fluid step {}", r.window, k),
                       fmt::format("the Courant number reached {:.3g}", st.courant), "the explicit advection is stable below 1",
                       "lower cfd.time_step.max_courant, or check the boundary conditions and the particle forces");
    }
    solver_->set_exchange_reference();
    steps_ += n;
    iterations_ += iters;
    viscous_iterations_ += viscous_iters;
    max_courant_ = std::max(max_courant_, cmax);
    max_div_ = std::max(max_div_, dmax);
    compute_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    sample_probes(r.t_end_s);
    AdvanceResult res;
    res.output = fields(r.t_end_s);
    res.diagnostics = {{"cfd_substeps", static_cast<double>(n)},
                       {"courant", cmax},
                       {"pressure_iterations", static_cast<double>(iters) / static_cast<double>(n)},
                       {"max_divergence_per_s", dmax}};
    return res;
  }

  std::vector<std::uint8_t> save_state() override {
    std::vector<std::uint8_t> out;
    solver_->save(out);
    ByteWriter w(out);
    w.vec(eps_end_);
    w.pod(steps_);
    w.pod(iterations_);
    w.pod(viscous_iterations_);
    w.pod(max_courant_);
    w.pod(max_div_);
    w.pod(porosity_min_);
    w.pod(porosity_max_);
    w.pod(particle_impulse_);
    w.pod(static_cast<std::uint64_t>(probe_rows_.size()));
    w.pod(static_cast<std::uint8_t>(have_particles_));
    return out;
  }

  void restore_state(const std::vector<std::uint8_t>& in) override {
    ByteReader r(in, &state_truncated);
    solver_->restore(r);
    r.vec(eps_end_);
    r.pod(steps_);
    r.pod(iterations_);
    r.pod(viscous_iterations_);
    r.pod(max_courant_);
    r.pod(max_div_);
    r.pod(porosity_min_);
    r.pod(porosity_max_);
    r.pod(particle_impulse_);
    std::uint64_t rows = 0;
    r.pod(rows);
    std::uint8_t hp = 0;
    r.pod(hp);
    have_particles_ = hp != 0;
    if (rows <= probe_rows_.size()) probe_rows_.resize(rows);  // rows of undone windows go
    for (auto& l : line_rows_)
      if (rows <= l.size()) l.resize(rows);
  }

  void write_output(const std::string& directory, std::uint64_t window) override {
    const std::string dir = directory.empty() ? out_dir_ : directory;
    if (dir.empty()) return;
    fs::create_directories(dir);
    const double t = last_probe_t_;
    if (s_.output.vtk) {
      const std::string name = fmt::format("fluid_{:06d}.vti", window);
      write_fluid_vti((fs::path(dir) / name).string(), *solver_, t);
      if (!pvd_ || pvd_->path() != (fs::path(dir) / "fluid.pvd").string())
        pvd_ = std::make_unique<PvdSeries>((fs::path(dir) / "fluid.pvd").string());
      pvd_->add(t, name);
      pvd_->write();
    }
    flush_probes(dir);
  }

  std::vector<NodeMetric> finish() override {
    if (!out_dir_.empty()) flush_probes(out_dir_);
    const Grid& g = solver_->grid();
    std::vector<NodeMetric> m;
    m.push_back({"cells", static_cast<double>(g.cells())});
    m.push_back({"cfd_steps", static_cast<double>(steps_)});
    m.push_back({"pressure_iterations_per_step", steps_ ? static_cast<double>(iterations_) / static_cast<double>(steps_) : 0.0});
    m.push_back({"viscous_iterations_per_step", steps_ ? static_cast<double>(viscous_iterations_) / static_cast<double>(steps_) : 0.0});
    m.push_back({"max_courant", max_courant_, NodeMetric::Reduce::max});
    m.push_back({"max_divergence_per_s", max_div_});
    // The particles' porosity over the run (the cells' at each window's end; within a window the
    // fluid goes linearly between two of them): in [porosity_floor, 1] by construction.
    if (have_particles_) {
      m.push_back({"porosity_min", porosity_min_});
      m.push_back({"porosity_max", porosity_max_, NodeMetric::Reduce::max});
    }
    m.push_back({"fluid_volume_m3", solver_->fluid_volume()});
    m.push_back({"water_volume_m3", solver_->total_water()});
    m.push_back({"particles_outside_grid", static_cast<double>(outside_)});
    // The sum over windows of the particles' fluid_force times the window: what the grains said
    // they got from the fluid (the fluid took minus it), N s.
    m.push_back({"particle_impulse_x_n_s", particle_impulse_[0]});
    m.push_back({"particle_impulse_y_n_s", particle_impulse_[1]});
    m.push_back({"particle_impulse_z_n_s", particle_impulse_[2]});
    NodeMetric c{"compute_s", compute_s_};
    c.machine = true;
    m.push_back(c);
    NodeMetric rss{"peak_rss_bytes", peak_rss_bytes()};
    rss.machine = true;
    m.push_back(rss);
    return m;
  }

 private:
  FieldSet fields(double t) const {
    const Grid& g = solver_->grid();
    FieldSet fs;
    fs.kind = FieldSetKind::cell_fields;
    fs.t_s = t;
    fs.grid = qs::Grid{g.origin, g.h, {g.n[0], g.n[1], g.n[2]}};
    std::vector<double> v;
    fs.add_f64("porosity", solver_->porosity());
    solver_->cell_velocity(v);
    fs.add_f64("fluid_velocity", v, 3);
    solver_->cell_pressure_gradient(v);
    fs.add_f64("pressure_gradient", v, 3);
    fs.add_f64("pressure", solver_->pressure());
    fs.add_f64("mixture_density", solver_->density());
    fs.add_f64("viscosity", solver_->viscosity());
    if (s_.flow.surface != SurfaceKind::none) fs.add_f64("water_fraction", solver_->alpha());
    return fs;
  }

  double cell_value(const std::vector<double>& v, const Real3& x, int comps = 1, int comp = 0) const {
    const Grid& g = solver_->grid();
    Int3 c;
    if (!g.locate(x, c)) return std::nan("");
    return v[comps * g.cell(c) + comp];
  }

  void sample_probes(double t) {
    last_probe_t_ = t;
    if (s_.output.points.empty() && s_.output.lines.empty()) return;
    if (s_.output.probe_every_s > 0 && !probe_rows_.empty() &&
        t < next_probe_t_ - 1e-12 * std::max(1.0, std::abs(t)))
      return;
    next_probe_t_ = t + s_.output.probe_every_s;
    std::vector<double> row{t};
    for (const auto& p : s_.output.points) {
      row.push_back(cell_value(solver_->pressure(), p.x));
      row.push_back(cell_value(solver_->alpha(), p.x));
    }
    probe_rows_.push_back(row);
    line_rows_.resize(s_.output.lines.size());
    std::vector<double> uc;
    solver_->cell_velocity(uc);
    for (std::size_t l = 0; l < s_.output.lines.size(); ++l) {
      const auto& ln = s_.output.lines[l];
      std::vector<double> block;
      for (unsigned k = 0; k < ln.points; ++k) {
        const double a = static_cast<double>(k) / (ln.points - 1);
        const Real3 x{ln.from[0] + a * (ln.to[0] - ln.from[0]), ln.from[1] + a * (ln.to[1] - ln.from[1]),
                      ln.from[2] + a * (ln.to[2] - ln.from[2])};
        double len = 0;
        for (int d = 0; d < 3; ++d) len += (ln.to[d] - ln.from[d]) * (ln.to[d] - ln.from[d]);
        block.insert(block.end(), {t, a * std::sqrt(len), x[0], x[1], x[2], cell_value(solver_->pressure(), x),
                                   cell_value(solver_->porosity(), x), cell_value(solver_->alpha(), x), cell_value(uc, x, 3, 0),
                                   cell_value(uc, x, 3, 1), cell_value(uc, x, 3, 2)});
      }
      line_rows_[l].push_back(block);
    }
  }

  void flush_probes(const std::string& dir) {
    // Rows wait in memory until WriteOutput (an implicit iteration may undo a window).
    if (!s_.output.points.empty()) {
      if (!points_csv_) {
        std::vector<std::string> h{"t"};
        for (const auto& pt : s_.output.points) {
          h.push_back("p_" + pt.name);
          h.push_back("alpha_" + pt.name);
        }
        points_csv_ = std::make_unique<CsvWriter>((fs::path(dir) / "probe_points.csv").string(), h);
      }
      for (std::size_t i = written_points_; i < probe_rows_.size(); ++i) points_csv_->row(probe_rows_[i]);
      points_csv_->flush();
      written_points_ = probe_rows_.size();
    }
    written_lines_.resize(s_.output.lines.size(), 0);
    line_csv_.resize(s_.output.lines.size());
    for (std::size_t l = 0; l < s_.output.lines.size() && l < line_rows_.size(); ++l) {
      if (!line_csv_[l])
        line_csv_[l] = std::make_unique<CsvWriter>((fs::path(dir) / fmt::format("line_{}.csv", s_.output.lines[l].name)).string(),
                                                   std::vector<std::string>{"t", "s", "x", "y", "z", "p", "eps", "alpha", "ux", "uy", "uz"});
      for (std::size_t i = written_lines_[l]; i < line_rows_[l].size(); ++i) {
        const auto& b = line_rows_[l][i];
        for (std::size_t k = 0; k < b.size(); k += 11) line_csv_[l]->row(std::vector<double>(b.begin() + k, b.begin() + k + 11));
      }
      line_csv_[l]->flush();
      written_lines_[l] = line_rows_[l].size();
    }
  }

  CfdScene s_;
  std::string where_;
  std::unique_ptr<FlowSolver> solver_;
  std::vector<double> eps_end_;
  ParticleDeposit deposit_;
  std::string out_dir_;
  double window_s_ = 0;
  std::uint64_t steps_ = 0, iterations_ = 0, viscous_iterations_ = 0;
  double max_courant_ = 0, max_div_ = 0, compute_s_ = 0;
  double porosity_min_ = 1, porosity_max_ = 0;  // over the particles' porosity fields
  Real3 particle_impulse_{};
  std::uint64_t outside_ = 0, particles_ = 0;
  bool have_particles_ = false;
  std::unique_ptr<PvdSeries> pvd_;
  std::vector<std::vector<double>> probe_rows_;
  std::vector<std::vector<std::vector<double>>> line_rows_;
  std::size_t written_points_ = 0;
  std::vector<std::size_t> written_lines_;
  std::unique_ptr<CsvWriter> points_csv_;
  std::vector<std::unique_ptr<CsvWriter>> line_csv_;
  double last_probe_t_ = 0, next_probe_t_ = 0;
};

}  // namespace

std::unique_ptr<Node> make_cfd_node(const NodeArgs& args) {
  if (!args.extra.empty())
    throw ConfigError("command line", fmt::format("unknown argument '{}'", args.extra.front()),
                      "cfd_node takes --connect and --role; its settings come in Configure",
                      "remove it from launch.args");
  return std::make_unique<CfdNode>();
}

}  // namespace qs::cfd
