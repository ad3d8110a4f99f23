#include "dem_node.hpp"

#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include <fmt/format.h>
#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include "dem_scene.hpp"
#include "output_vtk.hpp"
#include "quicksand/config.hpp"
#include "quicksand/dem/v1/dem.pb.h"
#include "quicksand/error.hpp"
#include "quicksand/log.hpp"

namespace qs::dem {
namespace cfg = ::quicksand::dem::v1;
namespace fs = std::filesystem;

namespace {

// CPU time of this thread, s (less disturbed than wall time by other processes on a shared machine).
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The grains present when the run starts (a restart state and what the insertions place at t = 0),
// for the pre-flight guard's bed porosity (docs/preflight.md): their number, solid volume and the
// box around the spheres. Copies of the inserters are asked, so the scene itself is not changed.
struct StartBed {
  std::uint64_t grains = 0;
  double solid_m3 = 0;
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  void add(const Vec3& x, double r) {
    ++grains;
    solid_m3 += 4.0 / 3.0 * M_PI * r * r * r;
    lo = {std::min(lo.x, x.x - r), std::min(lo.y, x.y - r), std::min(lo.z, x.z - r)};
    hi = {std::max(hi.x, x.x + r), std::max(hi.y, x.y + r), std::max(hi.z, x.z + r)};
  }
};

StartBed start_bed(const DemScene& s) {
  StartBed b;
  const Particles& p = s.system->particles();
  std::vector<Vec3> x = p.x;
  std::vector<double> r = p.radius;
  for (std::size_t i = 0; i < x.size(); ++i) b.add(x[i], r[i]);
  for (const Inserter& in : s.inserters) {
    Inserter copy = in;
    for (const NewParticle& q : copy.due(0.0, x, r)) {
      b.add(q.x, q.radius);
      x.push_back(q.x);
      r.push_back(q.radius);
    }
  }
  return b;
}

struct Probe {
  std::string file;
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;  // not yet written
  std::unique_ptr<CsvWriter> writer;
};

class DemNode final : public Node {
 public:
  NodeInfo info() const override {
    NodeInfo i;
    i.role = Role::dem;
    i.name = "dem_node";
    i.version = QS_VERSION;
    return i;
  }

  // The settings are parsed and checked, and the solver built for the window the scene gives (or,
  // when the window is derived from this report, for its preferred step; init() rebuilds it then).
  NodeReport configure(const ConfigureRequest& r) override {
    map_.file = r.source;
    parse_settings(r, &settings_, &map_);
    where_ = r.source;
    scene_dir_ = r.scene_dir;
    if (!has_dem_physics(settings_))
      throw ConfigError(r.source, "the scene's dem section has no DEM physics (materials, insertion, walls)",
                        "dem_node simulates grains",
                        "add dem { materials {...} insertion {...} }, or run another program in this role");
    // No window yet: built for the preferred step (init() rebuilds if the run's differs).
    s_ = build_dem_scene(settings_, map_, scene_dir_, derived_step_time(settings_, map_, scene_dir_, {r.window_s, r.dem_substeps}), false);
    // A restart file is checked here, before the coordinator writes anything: restored into the
    // solver just built (init() restores it again into the solver of the run).
    if (!s_.restart_file.empty()) restore_restart_file();
    NodeReport rep;
    rep.lines = describe(s_);
    for (const auto& line : rep.lines) log::info("{}", line);
    rep.resolved_settings = to_textproto(settings_);
    rep.model = model_name();
    rep.max_stable_step_s = s_.step_limit_s;
    rep.preferred_step_s = s_.preferred_step_s;
    rep.capabilities.reads = {"external_force"};
    rep.capabilities.writes = {"ids", "positions", "velocities", "radii"};
    if (s_.fluid) {
      for (const char* f2 : {"porosity", "fluid_velocity", "mixture_density", "viscosity"})
        rep.capabilities.reads.push_back(f2);
      if (s_.fluid->form() == DragForm::model_a) rep.capabilities.reads.push_back("pressure_gradient");
      rep.capabilities.writes.push_back("fluid_force");
      rep.capabilities.writes.push_back("drag_beta");
      rep.fluid_force_form = s_.fluid->form() == DragForm::model_a ? "MODEL_A" : "MODEL_B";
      rep.names["drag_law"] = s_.fluid->law().name();
      // The drag is integrated exactly over each step (exponential update): stable for any
      // relaxation time (docs/coupling.md §2); the pre-flight guard reads this.
      rep.names["fluid_force_update"] = "exponential";
      rep.values["added_mass_coefficient"] = s_.fluid->added_mass_coefficient();
    }
    // The named quantities analyses read (docs/protocol.md §4).
    const bool g_set = settings_.has_gravity();
    const auto& g = settings_.gravity().acceleration_m_per_s2();
    rep.values["gravity_x_m_per_s2"] = g_set ? g.x() : 0.0;
    rep.values["gravity_y_m_per_s2"] = g_set ? g.y() : 0.0;
    rep.values["gravity_z_m_per_s2"] = g_set ? g.z() : -9.81;
    // By the names the solver gives them (an unnamed material is "material<k>").
    const auto& mats = s_.system->materials();
    for (const auto& m : mats) {
      rep.values["material." + m.name + ".density_kg_per_m3"] = m.density;
      rep.values["material." + m.name + ".youngs_modulus_pa"] = m.youngs_modulus;
      rep.values["material." + m.name + ".poisson_ratio"] = m.poisson_ratio;
    }
    // The grains' material: the first insertion's (the grains of a one-material scene).
    if (!s_.insert_material.empty()) rep.names["grain_material"] = mats.at(s_.insert_material.front()).name;
    rep.names["normal_model"] = s_.system->law().normal->keyword();
    // Each insertion is a particle class: its material's density and its diameters (the
    // pre-flight guard's relaxation times), and the grains present at the start (its bed porosity).
    for (std::size_t k = 0; k < s_.inserters.size(); ++k) {
      const auto& spec = s_.inserters[k].spec();
      const auto [dlo, dhi] = spec.diameter_range();
      const std::string c = "class." + std::to_string(k) + ".";
      rep.values[c + "density_kg_per_m3"] = mats.at(s_.insert_material[k]).density;
      rep.values[c + "diameter_min_m"] = dlo;
      rep.values[c + "diameter_max_m"] = dhi;
      rep.values[c + "count"] = static_cast<double>(spec.total());
      rep.names[c + "material"] = mats.at(s_.insert_material[k]).name;
    }
    if (const StartBed b = start_bed(s_); b.grains > 0) {
      rep.values["bed.grains"] = static_cast<double>(b.grains);
      rep.values["bed.solid_volume_m3"] = b.solid_m3;
      const char* axis[3] = {"x", "y", "z"};
      for (int d = 0; d < 3; ++d) {
        rep.values[fmt::format("bed.min_{}_m", axis[d])] = b.lo[d];
        rep.values[fmt::format("bed.max_{}_m", axis[d])] = b.hi[d];
      }
    }
    // The largest grain, for the fluid node's check of its cells against the grains (docs/cfd.md §5).
    rep.values["largest_grain_diameter_m"] = s_.largest_diameter_m;
    // The largest output it will send (every grain of every insertion, or of the restart state):
    // ids, positions, velocities, radii, and the fluid force and drag coefficient with a fluid.
    std::uint64_t grains = s_.system->particles().size();
    for (const auto& ins : s_.inserters) grains += ins.spec().total() - ins.inserted();
    rep.values["output_bytes_max"] = static_cast<double>(grains * ((1 + 3 + 3 + 1) * 8 + (s_.fluid ? (3 + 1) * 8 : 0)));
    for (int i = 0; i < settings_.walls_size(); ++i)
      if (const auto& w = settings_.walls(i); w.has_servo()) {
        // By the name the solver gives it (an unnamed wall is "wall<k>").
        const std::string k = "wall." + s_.system->walls().at(static_cast<std::size_t>(i)).name + ".servo.";
        rep.values[k + "pressure_pa"] = w.servo().pressure_pa();
        rep.values[k + "step_pressure_pa"] = w.servo().step_pressure_pa();
        rep.values[k + "step_at_s"] = w.servo().step_at_s();
        rep.values[k + "step_ramp_s"] = w.servo().step_ramp_s();
      }
    return rep;
  }

  FieldSet init(const InitInfo& init) override {
    out_dir_ = init.output_dir;
    // The window may have been derived from the report: build the solver for the run's step (and
    // check it against the stable limit, which the coordinator checked first).
    if (init.window_s != s_.window_s || init.dem_substeps != s_.substeps)
      s_ = build_dem_scene(settings_, map_, scene_dir_, {init.window_s, init.dem_substeps}, true);
    else if (s_.dt_s > s_.step_limit_s)
      s_ = build_dem_scene(settings_, map_, scene_dir_, {init.window_s, init.dem_substeps}, true);  // refuses it
    DemSystem& sys = *s_.system;
    if (!s_.restart_file.empty()) {
      restore_restart_file();  // the state holds the forces of its last step: no re-evaluation
    } else {
      insert_due(0.0);
      sys.compute_forces();
    }
    sys.track_energy(s_.output.bulk);
    for (auto id : s_.output.traces) {
      Probe p;
      p.file = fmt::format("trace_{}.csv", id);
      p.header = {"t", "x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "fx", "fy", "fz"};
      traces_.push_back(std::move(p));
    }
    if (s_.output.bulk) {
      bulk_.file = "bulk.csv";
      bulk_.header = {"t",
                      "particles",
                      "kinetic_translational_j",
                      "kinetic_rotational_j",
                      "potential_gravity_j",
                      "elastic_j",
                      "total_energy_j",
                      "coordination_number",
                      "wall_contacts",
                      "max_overlap_ratio"};
    }
    for (const auto& w : sys.walls())
      if (w.sensor.enabled) {
        Probe p;
        p.file = "wall_" + w.name + ".csv";
        p.header = {"t"};
        const double width = (w.sensor.max_m - w.sensor.min_m) / w.sensor.bins;
        for (int b = 0; b < w.sensor.bins; ++b)
          p.header.push_back(fmt::format("force_n_{:.6g}", w.sensor.min_m + (b + 0.5) * width));
        if (w.sensor.by_radius)
          for (int b = 0; b < w.sensor.bins; ++b)
            p.header.push_back(fmt::format("pressure_pa_{:.6g}", w.sensor.min_m + (b + 0.5) * width));
        sensors_.push_back(std::move(p));
      } else {
        sensors_.emplace_back();
      }
    next_probe_ = 0;
    sample_probes();
    report_t_ = sys.time();
    return output();
  }

  AdvanceResult advance(const AdvanceRequest& r) override {
    DemSystem& sys = *s_.system;
    Particles& p = sys.particles();
    // External force held over the window. The current forces (the first half-kick's) get the
    // change too, so the new force acts from the window's start.
    const Field* ext = r.input ? r.input->find("external_force") : nullptr;
    if (ext) {
      if (ext->count != p.size() || ext->components != 3 || ext->dtype != DType::f64)
        throw PeerError(fmt::format("window {} iteration {}", r.window, r.iteration),
                        fmt::format("input field external_force has {} x {} values, the DEM has {} grains",
                                    ext->count, ext->components, p.size()),
                        "external_force holds one 3-vector per grain, in the order of the last ids sent",
                        "send a force for each grain");
      const std::vector<double> f = ext->to_f64();
      for (std::size_t i = 0; i < p.size(); ++i) {
        const Vec3 fe{f[3 * i], f[3 * i + 1], f[3 * i + 2]};
        p.f[i] += fe - p.f_ext[i];
        p.f_ext[i] = fe;
      }
    } else {
      for (std::size_t i = 0; i < p.size(); ++i) {
        p.f[i] -= p.f_ext[i];
        p.f_ext[i] = {};
      }
    }
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_s();
    if (s_.fluid) take_fluid_fields(r);
    for (std::uint32_t k = 0; k < r.substeps; ++k) {
      // New grains start with their weight as force (add_particle) and touch nobody; the others
      // keep the forces of their last step. No re-evaluation: it would advance every contact's
      // spring history once more.
      if (!all_inserted_) insert_due(sys.time() + 0.5 * sys.dt());
      if (sys.steps() == s_.output.untimed_steps) {
        timed_start_ = std::chrono::steady_clock::now();
        timed_cpu_start_ = thread_cpu_s();
      }
      sys.step();
      if (sys.time() + 0.5 * sys.dt() >= next_probe_) sample_probes();
    }
    window_length_s_ = static_cast<double>(r.substeps) * sys.dt();
    if (s_.fluid) {
      last_fluid_impulse_ = {};
      for (const Vec3& imp : p.fluid_impulse) last_fluid_impulse_ += imp;
      fluid_impulse_ += last_fluid_impulse_;
    }
    const auto t1 = std::chrono::steady_clock::now();
    // The DEM clock is a running sum of steps; the output carries the coordinator's t_end when it
    // is that time up to round-off (protocol.md §5: a set whose t_s is t_end covers this window).
    // After a restart the clock continues the saved one and is reported as it is.
    report_t_ = std::abs(sys.time() - r.t_end_s) <= 1e-6 * sys.dt() ? r.t_end_s : sys.time();
    if (sys.steps() > s_.output.untimed_steps) {
      const auto from = std::max(t0, timed_start_);
      timed_s_ += std::chrono::duration<double>(t1 - from).count();
      timed_cpu_s_ += thread_cpu_s() - std::max(c0, timed_cpu_start_);
      timed_steps_ = sys.steps() - s_.output.untimed_steps;
    }
    compute_s_ += std::chrono::duration<double>(t1 - t0).count();
    check_sane(r);
    AdvanceResult res;
    res.output = output();
    const Stats st = sys.stats(false);
    res.diagnostics = {{"max_overlap_ratio", st.max_overlap_ratio},
                       {"pair_contacts", static_cast<double>(st.pair_contacts)},
                       {"neighbour_builds", static_cast<double>(sys.neighbour_builds())}};
    return res;
  }

  std::vector<std::uint8_t> save_state() override {
    std::vector<std::uint8_t> out;
    s_.system->save(out);
    ByteWriter w(out);
    for (const auto& in : s_.inserters) w.vec(in.save());
    w.pod(next_probe_);
    w.pod(static_cast<std::uint8_t>(all_inserted_));
    w.pod(fluid_impulse_);
    w.pod(static_cast<std::uint8_t>(had_fields_));
    return out;
  }

  void restore_state(const std::vector<std::uint8_t>& bytes) override {
    const std::uint8_t* cur = bytes.data();
    const std::uint8_t* end = cur + bytes.size();
    s_.system->restore(cur, end);
    ByteReader r = dem_state_reader(cur, end);
    for (auto& in : s_.inserters) {
      std::vector<std::uint8_t> b;
      r.vec(b);
      in.restore(b);
    }
    r.pod(next_probe_);
    std::uint8_t all = 0;
    r.pod(all);
    all_inserted_ = all != 0;
    r.pod(fluid_impulse_);
    std::uint8_t had = 0;
    r.pod(had);
    had_fields_ = had != 0;
    // Drop the probe rows of the undone steps.
    const double t = s_.system->time();
    auto drop = [t](Probe& p) {
      while (!p.rows.empty() && p.rows.back()[0] > t) p.rows.pop_back();
    };
    for (auto& p : traces_) drop(p);
    drop(bulk_);
    for (auto& p : sensors_) drop(p);
  }

  void write_output(const std::string& dir, std::uint64_t window) override {
    DemSystem& sys = *s_.system;
    if (s_.output.vtk) {
      const std::string pf = fmt::format("particles_{:06d}.vtp", window);
      write_particles_vtp((fs::path(dir) / pf).string(), sys.particles(), sys.time());
      if (!particles_pvd_)
        particles_pvd_ = std::make_unique<PvdSeries>((fs::path(dir) / "particles.pvd").string());
      particles_pvd_->add(sys.time(), pf);
      particles_pvd_->write();
      if (s_.output.contacts) {
        const std::string cf = fmt::format("contacts_{:06d}.vtp", window);
        std::vector<ContactRecord> recs;
        const auto& p = sys.particles();
        for (const auto& c : sys.contact_network()) {
          ContactRecord rec;
          rec.a = p.x[c.i];
          rec.b = c.j >= 0 ? p.x[c.j] : c.point;
          rec.normal_force = c.fn;
          rec.tangential_force = c.ft;
          rec.overlap = c.overlap;
          rec.id_a = p.id[c.i];
          rec.id_b = c.j >= 0 ? p.id[c.j] : -1 - static_cast<std::int64_t>(-1 - c.j);
          recs.push_back(rec);
        }
        write_contacts_vtp((fs::path(dir) / cf).string(), recs, sys.time());
        if (!contacts_pvd_)
          contacts_pvd_ = std::make_unique<PvdSeries>((fs::path(dir) / "contacts.pvd").string());
        contacts_pvd_->add(sys.time(), cf);
        contacts_pvd_->write();
      }
    }
    if (s_.output.state_file) {
      const std::vector<std::uint8_t> b = save_state();
      const fs::path path = fs::path(dir) / fmt::format("state_{:06d}.qsdem", window);
      const fs::path tmp = path.string() + ".tmp";
      {
        std::ofstream o(tmp, std::ios::binary);
        o.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
        if (!o)
          throw RunError(path.string(), "cannot write the state file", "the output folder must be writable",
                         "free disk space");
      }
      fs::rename(tmp, path);
    }
    flush_probes(dir);
  }

  std::vector<NodeMetric> finish() override {
    if (!out_dir_.empty()) flush_probes(out_dir_);
    DemSystem& sys = *s_.system;
    const Particles& p = sys.particles();
    const Stats st = sys.stats(true);
    double zmax = -INFINITY, zsum = 0, top = -INFINITY;
    for (std::size_t i = 0; i < p.size(); ++i) {
      zmax = std::max(zmax, p.x[i].z);
      top = std::max(top, p.x[i].z + p.radius[i]);
      zsum += p.x[i].z;
    }
    const double n = static_cast<double>(p.size());
    using R = NodeMetric::Reduce;
    std::vector<NodeMetric> m{
        {"particles", n, R::none},
        {"steps", static_cast<double>(sys.steps()), R::none},
        {"compute_s", compute_s_, R::none, true},
        {"timed_steps", static_cast<double>(timed_steps_), R::none},
        {"timed_compute_s", timed_s_, R::none, true},
        {"timed_cpu_s", timed_cpu_s_, R::none, true},
        {"coordination_number", n > 0 ? 2.0 * static_cast<double>(st.pair_contacts) / n : 0.0, R::none},
        {"wall_contacts_per_particle", n > 0 ? static_cast<double>(st.wall_contacts) / n : 0.0, R::none},
        {"max_z_m", zmax, R::none},
        {"mean_z_m", n > 0 ? zsum / n : 0.0, R::none},
        {"bed_top_m", top, R::none},
        {"kinetic_energy_j", st.kinetic_translational + st.kinetic_rotational, R::none},
        {"max_overlap_ratio", st.max_overlap_ratio, R::none},
        {"neighbour_builds", static_cast<double>(sys.neighbour_builds()), R::none},
        {"list_pairs_per_particle", n > 0 ? static_cast<double>(sys.list_pairs()) / n : 0.0, R::none},
        {"peak_rss_bytes", peak_rss_bytes(), R::none, true},
        {"phase_integrate_s", sys.step_times().integrate, R::none, true},
        {"phase_neighbour_s", sys.step_times().neighbour, R::none, true},
        {"phase_pairs_s", sys.step_times().pairs, R::none, true},
        {"phase_walls_s", sys.step_times().walls, R::none, true},
        {"phase_fluid_s", sys.step_times().fluid, R::none, true},
    };
    if (s_.fluid) {
      // What the grains got from the fluid and handed back (fluid_force times the window), summed
      // over the windows, and the last window's (which no fluid step has taken yet), N s.
      m.push_back({"fluid_impulse_x_n_s", fluid_impulse_.x, R::none});
      m.push_back({"fluid_impulse_y_n_s", fluid_impulse_.y, R::none});
      m.push_back({"fluid_impulse_z_n_s", fluid_impulse_.z, R::none});
      m.push_back({"last_window_fluid_impulse_z_n_s", last_fluid_impulse_.z, R::none});
    }
    return m;
  }

  void restore_restart_file() {
    std::ifstream in(s_.restart_file, std::ios::binary);
    if (!in)
      throw ConfigError(map_.where("restart_file"), fmt::format("cannot read restart_file {}", s_.restart_file),
                        "a restart file is written by output.state_file", "check the path");
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), {});
    try {
      restore_state(bytes);
    } catch (const std::runtime_error& e) {
      throw ConfigError(map_.where("restart_file"), fmt::format("cannot restore restart_file {}: {}", s_.restart_file, e.what()),
                        "a restart file is a state written by output.state_file of this dem_node and scene",
                        "give a state file written by this version from this scene");
    }
  }

 private:
  // Inserts the grains due by t; true when any were added.
  bool insert_due(double t) {
    auto done = [](const Inserter& i) { return i.done(); };
    const bool open = !std::all_of(s_.inserters.begin(), s_.inserters.end(), done);
    const bool added = qs::dem::insert_due(s_, t);
    all_inserted_ = added ? std::all_of(s_.inserters.begin(), s_.inserters.end(), done) : !open;
    return added;
  }

  FieldSet output() const {
    const Particles& p = s_.system->particles();
    FieldSet f;
    f.kind = FieldSetKind::particle_state;
    f.t_s = report_t_;
    f.add_i64("ids", p.id);
    // Vec3 is three packed doubles (no padding): the arrays are 3 n doubles (possibly none).
    static_assert(sizeof(Vec3) == 3 * sizeof(double));
    f.add_f64("positions", {reinterpret_cast<const double*>(p.x.data()), 3 * p.size()}, 3);
    f.add_f64("velocities", {reinterpret_cast<const double*>(p.v.data()), 3 * p.size()}, 3);
    f.add_f64("radii", p.radius);
    if (s_.fluid) {
      // The window's average of what the grains got from the fluid (fluid_coupling.hpp); zero before
      // the first window.
      const double inv_t = window_length_s_ > 0 ? 1.0 / window_length_s_ : 0.0;
      std::vector<double> ff(3 * p.size()), beta(p.size());
      for (std::size_t i = 0; i < p.size(); ++i) {
        ff[3 * i] = p.fluid_impulse[i].x * inv_t;
        ff[3 * i + 1] = p.fluid_impulse[i].y * inv_t;
        ff[3 * i + 2] = p.fluid_impulse[i].z * inv_t;
        beta[i] = p.fluid_beta_dt[i] * inv_t;
      }
      f.add_f64("fluid_force", ff, 3);
      f.add_f64("drag_beta", beta);
    }
    return f;
  }

  // A window's fluid fields: the fluid's acceleration at each grain (for the added mass) from the
  // change of its velocity there between the last fields and these, then the grains' fluid terms.
  void take_fluid_fields(const AdvanceRequest& r) {
    const std::string where = fmt::format("window {} iteration {}", r.window, r.iteration);
    if (!r.input || r.input->kind != FieldSetKind::cell_fields)
      throw PeerError(where, "a scene with fluid forces got no CELL_FIELDS for the window",
                      "dem_node interpolates the fluid's fields to the grains on every step",
                      "run the scene with a fluid node (cfd { ... })");
    DemSystem& sys = *s_.system;
    Particles& p = sys.particles();
    // Part of the state (saved): a repeated or restored window sees the same "first fields".
    const bool had = had_fields_;
    had_fields_ = true;
    const double window = r.t_end_s - r.t_start_s;
    const std::vector<Vec3> u_old = p.fluid_u;  // the last fields, at the grains' current positions
    s_.fluid->set_fields(*r.input, where);
    for (std::size_t i = 0; i < p.size(); ++i) {
      p.fluid_a[i] = had && window > 0 ? (s_.fluid->sample(p.x[i]).velocity - u_old[i]) * (1.0 / window) : Vec3{};
      p.fluid_impulse[i] = {};
      p.fluid_beta_dt[i] = 0;
    }
    sys.refresh_fluid();
  }

  void sample_probes() {
    DemSystem& sys = *s_.system;
    const Particles& p = sys.particles();
    const double t = sys.time();
    if (!traces_.empty()) {
      if (index_of_.size() != p.size() || indexed_at_ != sys.reorders()) {
        indexed_at_ = sys.reorders();
        index_of_.clear();
        for (std::size_t i = 0; i < p.size(); ++i) index_of_[p.id[i]] = i;
      }
      for (std::size_t k = 0; k < traces_.size(); ++k) {
        auto it = index_of_.find(s_.output.traces[k]);
        if (it == index_of_.end()) continue;
        const std::size_t i = it->second;
        traces_[k].rows.push_back({t, p.x[i].x, p.x[i].y, p.x[i].z, p.v[i].x, p.v[i].y, p.v[i].z, p.w[i].x,
                                   p.w[i].y, p.w[i].z, p.f[i].x, p.f[i].y, p.f[i].z});
      }
    }
    if (s_.output.bulk) {
      const Stats st = sys.stats(true);
      const double n = static_cast<double>(p.size());
      bulk_.rows.push_back(
          {t, n, st.kinetic_translational, st.kinetic_rotational, st.potential_gravity, st.elastic,
           st.kinetic_translational + st.kinetic_rotational + st.potential_gravity + st.elastic,
           n > 0 ? 2.0 * static_cast<double>(st.pair_contacts) / n : 0.0,
           static_cast<double>(st.wall_contacts), st.max_overlap_ratio});
    }
    auto& samples = sys.sensor_samples();
    for (std::size_t w = 0; w < samples.size(); ++w) {
      const auto& spec = sys.walls()[w].sensor;
      for (const auto& smp : samples[w]) {
        std::vector<double> row{smp.t_s};
        row.insert(row.end(), smp.force.begin(), smp.force.end());
        if (spec.by_radius) {
          const double width = (spec.max_m - spec.min_m) / spec.bins;
          for (int b = 0; b < spec.bins; ++b) {
            const double r0 = spec.min_m + b * width, r1 = r0 + width;
            row.push_back(smp.force[b] / (M_PI * (r1 * r1 - r0 * r0)));
          }
        }
        sensors_[w].rows.push_back(std::move(row));
      }
      samples[w].clear();
    }
    const double every = s_.output.probe_every_s > 0 ? s_.output.probe_every_s : s_.window_s;
    while (next_probe_ <= t + 0.5 * sys.dt()) next_probe_ += every;
  }

  void flush_probes(const std::string& dir) {
    auto flush = [&](Probe& p) {
      if (p.file.empty()) return;
      if (!p.writer) p.writer = std::make_unique<CsvWriter>((fs::path(dir) / p.file).string(), p.header);
      for (const auto& r : p.rows) p.writer->row(r);
      p.rows.clear();
      p.writer->flush();
    };
    for (auto& p : traces_) flush(p);
    flush(bulk_);
    for (auto& p : sensors_) flush(p);
  }

  void check_sane(const AdvanceRequest& r) const {
    // A blown-up run (NaN, or grains overlapping by more than their radius) fails with the numbers.
    const Stats st = s_.system->stats(false);
    const Particles& p = s_.system->particles();
    for (std::size_t i = 0; i < p.size(); ++i)
      if (!std::isfinite(p.x[i].x + p.x[i].y + p.x[i].z))
        throw RunError(fmt::format("window {} iteration {}", r.window, r.iteration),
                       fmt::format("grain {} has a non-finite position", p.id[i]), "DEM states stay finite",
                       "reduce time.window_s (the DEM step) or check the forces given");
    if (st.max_overlap_ratio > 1.0)
      throw RunError(fmt::format("window {} iteration {}", r.window, r.iteration),
                     fmt::format("two grains overlap by {:.3g} of the smaller radius", st.max_overlap_ratio),
                     "contacts must be resolved by the DEM step (overlaps of a few percent)",
                     "reduce the DEM step, stiffen the material, or slow the grains");
  }

  // "materials+insertion+walls": the set sections of the settings.
  std::string model_name() const {
    std::vector<const google::protobuf::FieldDescriptor*> fields;
    settings_.GetReflection()->ListFields(settings_, &fields);
    std::string out;
    for (const auto* f : fields) out += (out.empty() ? "" : "+") + f->name();
    return out.empty() ? "none" : out;
  }

  cfg::DemSettings settings_;
  SourceMap map_;
  std::string scene_dir_;
  DemScene s_;
  std::string where_;
  std::string out_dir_;
  bool all_inserted_ = false;
  double report_t_ = 0;  // the time the output belongs to
  double window_length_s_ = 0;               // the last window's length, s (its fluid impulses are averaged over it)
  Vec3 fluid_impulse_, last_fluid_impulse_;  // run total, last window
  bool had_fields_ = false;                  // a window's fluid fields came before (for du/dt)
  double next_probe_ = 0;
  std::vector<Probe> traces_, sensors_;
  Probe bulk_;
  std::map<std::int64_t, std::size_t> index_of_;
  std::uint64_t indexed_at_ = ~0ull;
  std::unique_ptr<PvdSeries> particles_pvd_, contacts_pvd_;
  double compute_s_ = 0, timed_s_ = 0, timed_cpu_s_ = 0, timed_cpu_start_ = 0;
  std::uint64_t timed_steps_ = 0;
  std::chrono::steady_clock::time_point timed_start_{};
};

}  // namespace

std::unique_ptr<Node> make_dem_node(const NodeArgs& args) {
  if (!args.extra.empty())
    throw ConfigError("command line", fmt::format("unknown argument '{}'", args.extra.front()),
                      "dem_node takes --connect and --role; its settings come in Configure",
                      "remove it from launch.args");
  return std::make_unique<DemNode>();
}

}  // namespace qs::dem
