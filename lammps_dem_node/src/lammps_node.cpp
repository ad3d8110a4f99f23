// lammps_dem_node's protocol side (rank 0): the node SDK's hooks, each posting its operation to the
// other ranks and running it on rank 0's LAMMPS (engine.hpp).
#include "lammps_node.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "lammps.pb.h"
#include "quicksand/config.hpp"
#include "quicksand/error.hpp"
#include "quicksand/log.hpp"
#include "quicksand/output_files.hpp"

namespace qs::lmp {
namespace fs = std::filesystem;

namespace {

constexpr std::uint64_t kStateMagic = 0x31764c4d4d41u;  // "AMMLv1": a lammps_dem_node state

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

void put_scalars(Pack& p, const Scalars& s) {
  p.put(s.plate_position);
  p.put(s.plate_velocity);
  p.put(s.plate_force);
  p.put(s.had_fields);
  p.put(s.window_length);
}

Scalars get_scalars(Unpack& u) {
  Scalars s;
  s.plate_position = u.get<double>();
  s.plate_velocity = u.get<double>();
  s.plate_force = u.get<double>();
  s.had_fields = u.get<std::uint8_t>();
  s.window_length = u.get<double>();
  return s;
}

// One CELL_FIELDS set as posted: grid, then the fields the drag law reads.
void put_cells(Pack& p, const FieldSet& c) {
  const bool grid = c.grid.has_value();
  p.put<std::uint8_t>(grid);
  if (grid) {
    for (int d = 0; d < 3; ++d) p.put(c.grid->origin_m[d]);
    for (int d = 0; d < 3; ++d) p.put(c.grid->spacing_m[d]);
    for (int d = 0; d < 3; ++d) p.put<std::int64_t>(c.grid->dims[d]);
  }
  p.put(c.t_s);
  std::vector<const Field*> fs;
  for (const char* name : {"porosity", "mixture_density", "viscosity", "fluid_velocity", "pressure_gradient"})
    if (const Field* f = c.find(name)) fs.push_back(f);
  p.put<std::uint32_t>(static_cast<std::uint32_t>(fs.size()));
  for (const Field* f : fs) {
    p.put_string(f->name);
    p.put<std::uint32_t>(f->components);
    p.put_vector(f->to_f64());
  }
}

}  // namespace

FieldSet get_cells(Unpack& u) {
  FieldSet c;
  c.kind = FieldSetKind::cell_fields;
  if (u.get<std::uint8_t>()) {
    Grid g;
    for (int d = 0; d < 3; ++d) g.origin_m[d] = u.get<double>();
    for (int d = 0; d < 3; ++d) g.spacing_m[d] = u.get<double>();
    for (int d = 0; d < 3; ++d) g.dims[d] = u.get<std::int64_t>();
    c.grid = g;
  }
  c.t_s = u.get<double>();
  const auto n = u.get<std::uint32_t>();
  for (std::uint32_t k = 0; k < n; ++k) {
    const std::string name = u.get_string();
    const auto comps = u.get<std::uint32_t>();
    const auto vals = u.get_vector<double>();
    c.add_f64(name, vals, comps);
  }
  return c;
}

// Runs one posted operation on this rank's engine (every rank, rank 0 included).
void execute(Engine& e, Op op, const std::vector<std::uint8_t>& payload) {
  Unpack u(payload);
  switch (op) {
    case Op::start: {
      StartArgs a;
      a.settings_text = u.get_string();
      a.source = u.get_string();
      a.scene_dir = u.get_string();
      a.output_dir = u.get_string();
      a.window_s = u.get<double>();
      a.substeps = u.get<std::uint32_t>();
      a.tag = u.get<std::int64_t>();
      e.start(a);
      e.gather();
      break;
    }
    case Op::advance: {
      const auto substeps = u.get<std::uint32_t>();
      const double window = u.get<double>();
      const bool has_cells = u.get<std::uint8_t>() != 0;
      FieldSet cells;
      if (has_cells) cells = get_cells(u);
      const auto ids = u.get_vector<std::int64_t>();
      const auto force = u.get_vector<double>();
      e.advance(substeps, window, has_cells ? &cells : nullptr, ids, force);
      e.gather();
      break;
    }
    case Op::save:
      e.save(u.get_string());
      break;
    case Op::restore: {
      const std::string path = u.get_string();
      const Scalars s = get_scalars(u);
      e.restore(path, s);
      e.gather();
      break;
    }
    case Op::dump: {
      const std::string dir = u.get_string();
      e.dump(dir, u.get<std::uint64_t>());
      break;
    }
    case Op::finish:
      e.gather();
      break;
    case Op::quit:
      break;
  }
}

namespace {

class LammpsNode final : public Node {
 public:
  LammpsNode(Cluster& cluster, Engine& engine) : cluster_(cluster), engine_(engine) {}

  NodeInfo info() const override {
    NodeInfo i;
    i.role = Role::dem;
    i.name = "lammps_dem_node";
    i.version = QS_VERSION;
    return i;
  }

  NodeReport configure(const ConfigureRequest& r) override {
    parse_settings(r, &settings_, &map_);
    map_.file = r.source;
    source_ = r.source;
    scene_dir_ = r.scene_dir;
    const Plan p = make_plan(settings_, map_, scene_dir_, r.window_s, r.dem_substeps, false);
    NodeReport rep;
    rep.lines = p.lines;
    rep.lines.push_back(fmt::format("lammps ranks: {}", cluster_.size()));
    for (const auto& line : rep.lines) log::info("{}", line);
    rep.resolved_settings = to_textproto(settings_);
    rep.model = "lammps";
    rep.max_stable_step_s = p.step_limit_s;
    rep.preferred_step_s = p.preferred_step_s;
    rep.capabilities.reads = {"external_force"};
    rep.capabilities.writes = {"ids", "positions", "velocities", "radii"};
    if (p.fluid) {
      for (const char* f : {"porosity", "fluid_velocity", "mixture_density", "viscosity"}) rep.capabilities.reads.push_back(f);
      if (p.model_a) rep.capabilities.reads.push_back("pressure_gradient");
      rep.capabilities.writes.push_back("fluid_force");
      rep.capabilities.writes.push_back("drag_beta");
      rep.fluid_force_form = p.model_a ? "MODEL_A" : "MODEL_B";
      rep.names["drag_law"] = p.drag_law;
      rep.names["fluid_force_update"] = "exponential";  // the callback's exact update over the step (docs/lammps.md)
      rep.values["added_mass_coefficient"] = p.added_mass_coefficient;
    }
    rep.values["gravity_x_m_per_s2"] = p.gravity[0];
    rep.values["gravity_y_m_per_s2"] = p.gravity[1];
    rep.values["gravity_z_m_per_s2"] = p.gravity[2];
    for (const auto& m : p.materials) {
      rep.values["material." + m.name + ".density_kg_per_m3"] = m.density;
      rep.values["material." + m.name + ".youngs_modulus_pa"] = m.youngs_modulus;
      rep.values["material." + m.name + ".poisson_ratio"] = m.poisson_ratio;
    }
    rep.names["grain_material"] = p.materials[static_cast<std::size_t>(p.grain_material)].name;
    rep.names["normal_model"] = "hertz";
    rep.values["largest_grain_diameter_m"] = p.largest_diameter;
    // Each insertion is a particle class, and every grain is created at the start: the bed the
    // pre-flight guard reads (docs/protocol.md §4, as dem_node's).
    double bed_lo[3] = {INFINITY, INFINITY, INFINITY}, bed_hi[3] = {-INFINITY, -INFINITY, -INFINITY}, solid = 0;
    std::uint64_t bed_grains = 0;
    for (std::size_t k = 0; k < p.inserts.size(); ++k) {
      const auto& gs = p.inserts[k].grains;
      if (gs.empty()) continue;
      double dlo = INFINITY, dhi = 0;
      for (const auto& g : gs) {
        dlo = std::min(dlo, g.diameter);
        dhi = std::max(dhi, g.diameter);
        solid += M_PI / 6 * g.diameter * g.diameter * g.diameter;
        for (int d = 0; d < 3; ++d) {
          bed_lo[d] = std::min(bed_lo[d], g.x[d] - g.diameter / 2);
          bed_hi[d] = std::max(bed_hi[d], g.x[d] + g.diameter / 2);
        }
      }
      bed_grains += gs.size();
      const auto& m = p.materials.at(static_cast<std::size_t>(gs.front().type - 1));
      const std::string c = "class." + std::to_string(k) + ".";
      rep.values[c + "density_kg_per_m3"] = m.density;
      rep.values[c + "diameter_min_m"] = dlo;
      rep.values[c + "diameter_max_m"] = dhi;
      rep.values[c + "count"] = static_cast<double>(gs.size());
      rep.names[c + "material"] = m.name;
    }
    if (bed_grains > 0) {
      rep.values["bed.grains"] = static_cast<double>(bed_grains);
      rep.values["bed.solid_volume_m3"] = solid;
      const char* axis[3] = {"x", "y", "z"};
      for (int d = 0; d < 3; ++d) {
        rep.values[std::string("bed.min_") + axis[d] + "_m"] = bed_lo[d];
        rep.values[std::string("bed.max_") + axis[d] + "_m"] = bed_hi[d];
      }
    }
    rep.values["output_bytes_max"] = static_cast<double>(p.grains * ((1 + 3 + 3 + 1) * 8 + (p.fluid ? (3 + 1) * 8 : 0)));
    if (p.servo.on) {
      const std::string k = "wall." + p.servo.wall + ".servo.";
      rep.values[k + "pressure_pa"] = p.servo.pressure;
      rep.values[k + "step_pressure_pa"] = p.servo.step_pressure;
      rep.values[k + "step_at_s"] = p.servo.step_at;
    }
    return rep;
  }

  FieldSet init(const InitInfo& init) override {
    Pack p;
    p.put_string(to_textproto(settings_));
    p.put_string(source_);
    p.put_string(scene_dir_);
    p.put_string(init.output_dir);
    p.put(init.window_s);
    p.put(init.dem_substeps);
    p.put<std::int64_t>(getpid());
    tag_ = getpid();
    run(Op::start, p.bytes);
    return output(init.t_start_s);
  }

  AdvanceResult advance(const AdvanceRequest& r) override {
    const double t0 = now_s();
    const double run0 = engine_.run_s();
    const bool timed = engine_.steps() >= engine_.plan().untimed_steps;
    Pack p;
    p.put(r.substeps);
    p.put(r.t_end_s - r.t_start_s);
    const bool fluid = engine_.plan().fluid;
    if (fluid && (!r.input || r.input->kind != FieldSetKind::cell_fields))
      throw PeerError(fmt::format("window {} iteration {}", r.window, r.iteration), "a scene with fluid forces got no CELL_FIELDS for the window",
                      "lammps_dem_node interpolates the fluid's fields to the grains on every step", "run the scene with a fluid node (cfd { ... })");
    p.put<std::uint8_t>(fluid);
    if (fluid) put_cells(p, *r.input);
    std::vector<std::int64_t> ids;
    std::vector<double> force;
    if (const Field* ext = r.input ? r.input->find("external_force") : nullptr) {
      if (ext->count != last_.ids.size() || ext->components != 3)
        throw PeerError(fmt::format("window {} iteration {}", r.window, r.iteration),
                        fmt::format("input field external_force has {} x {} values, the DEM has {} grains", ext->count, ext->components,
                                    last_.ids.size()),
                        "external_force holds one 3-vector per grain, in the order of the last ids sent", "send a force for each grain");
      ids = last_.ids;
      force = ext->to_f64();
    }
    p.put_vector(ids);
    p.put_vector(force);
    run(Op::advance, p.bytes);
    const double t_end = std::abs(engine_.time_s() - r.t_end_s) <= 1e-6 * engine_.plan().dt ? r.t_end_s : engine_.time_s();
    AdvanceResult res;
    res.output = output(t_end);
    for (std::size_t i = 0; i < last_.x.size(); ++i)
      if (!std::isfinite(last_.x[i]))
        throw RunError(fmt::format("window {} iteration {}", r.window, r.iteration),
                       fmt::format("grain {} has a non-finite position", last_.ids[i / 3]), "DEM states stay finite",
                       "reduce time.window_s (the DEM step) or check the forces given");
    if (fluid) {
      last_impulse_z_ = 0;
      for (std::size_t i = 2; i < last_.fluid_force.size(); i += 3) last_impulse_z_ += last_.fluid_force[i] * (r.t_end_s - r.t_start_s);
    }
    const double lammps = engine_.run_s() - run0;
    outside_s_ += now_s() - t0 - lammps;
    ++windows_;
    if (timed) timed_run_s_ += lammps, timed_steps_ += r.substeps, timed_outside_s_ += now_s() - t0 - lammps, ++timed_windows_;
    res.diagnostics = {{"lammps_run_s", lammps}};
    return res;
  }

  std::vector<std::uint8_t> save_state() override {
    const std::string path = restart_path();
    Pack p;
    p.put_string(path);
    run(Op::save, p.bytes);
    std::ifstream in(path, std::ios::binary);
    const std::vector<std::uint8_t> file((std::istreambuf_iterator<char>(in)), {});
    fs::remove(path);
    if (file.empty()) throw RunError("lammps_dem_node", fmt::format("LAMMPS wrote no restart file {}", path), "save needs /dev/shm", "free memory");
    if (saves_ == 1)
      log::info("checkpoint: a LAMMPS restart file of {} bytes ({:.0f} per grain)", file.size(),
                static_cast<double>(file.size()) / std::max<double>(1.0, static_cast<double>(last_.ids.size())));
    Pack out;
    out.put(kStateMagic);
    put_scalars(out, engine_.scalars());
    out.put(last_impulse_z_);
    out.put_vector(file);
    return out.bytes;
  }

  void restore_state(const std::vector<std::uint8_t>& bytes) override {
    Unpack u(bytes);
    if (u.get<std::uint64_t>() != kStateMagic)
      throw RunError("lammps_dem_node", "not a lammps_dem_node state", "RestoreState takes what SaveState returned", "");
    const Scalars s = get_scalars(u);
    last_impulse_z_ = u.get<double>();
    const auto file = u.get_vector<std::uint8_t>();
    const std::string path = restart_path();
    {
      std::ofstream o(path, std::ios::binary);
      o.write(reinterpret_cast<const char*>(file.data()), static_cast<std::streamsize>(file.size()));
      if (!o) throw RunError(path, "cannot write the restart file", "restore needs /dev/shm", "free memory");
    }
    Pack p;
    p.put_string(path);
    put_scalars(p, s);
    run(Op::restore, p.bytes);
    fs::remove(path);
  }

  void write_output(const std::string& dir, std::uint64_t window) override {
    if (!engine_.plan().dump) return;
    Pack p;
    p.put_string(dir);
    p.put(window);
    run(Op::dump, p.bytes);
  }

  std::vector<NodeMetric> finish() override {
    run(Op::finish, {});
    const Gathered& g = last_;
    const double n = static_cast<double>(g.ids.size());
    double zmax = -INFINITY, zsum = 0, top = -INFINITY;
    for (std::size_t i = 0; i < g.ids.size(); ++i) {
      zmax = std::max(zmax, g.x[3 * i + 2]);
      top = std::max(top, g.x[3 * i + 2] + g.radius[i]);
      zsum += g.x[3 * i + 2];
    }
    using R = NodeMetric::Reduce;
    std::vector<NodeMetric> m{
        {"particles", n, R::none},
        {"steps", static_cast<double>(engine_.steps()), R::none},
        {"ranks", static_cast<double>(cluster_.size()), R::none},
        {"max_z_m", zmax, R::none},
        {"mean_z_m", n > 0 ? zsum / n : 0.0, R::none},
        {"bed_top_m", top, R::none},
        {"kinetic_energy_j", g.kinetic_j, R::none},
        {"lammps_run_s", engine_.run_s(), R::none, true},
        {"callback_s", engine_.callback_s(), R::none, true},
        {"outside_lammps_s", outside_s_, R::none, true},
        {"outside_lammps_per_window_s", windows_ > 0 ? outside_s_ / windows_ : 0.0, R::none, true},
        {"timed_steps", static_cast<double>(timed_steps_), R::none},
        {"timed_compute_s", timed_run_s_, R::none, true},
        {"timed_outside_lammps_per_window_s", timed_windows_ > 0 ? timed_outside_s_ / timed_windows_ : 0.0, R::none, true},
        {"peak_rss_bytes", peak_rss_bytes(), R::none, true},
    };
    if (engine_.plan().servo.on) m.push_back({"plate_position_m", engine_.scalars().plate_position, R::none});
    if (engine_.plan().fluid) m.push_back({"last_window_fluid_impulse_z_n_s", last_impulse_z_, R::none});
    return m;
  }

 private:
  void run(Op op, const std::vector<std::uint8_t>& payload) {
    cluster_.post(op, payload);
    execute(engine_, op, payload);
    if (op == Op::start || op == Op::advance || op == Op::restore || op == Op::finish) last_ = engine_.gather_result();
  }

  std::string restart_path() const { return fmt::format("/dev/shm/qs-lammps-{}-{}.restart", tag_, ++saves_); }

  FieldSet output(double t) const {
    FieldSet f;
    f.kind = FieldSetKind::particle_state;
    f.t_s = t;
    f.add_i64("ids", last_.ids);
    f.add_f64("positions", last_.x, 3);
    f.add_f64("velocities", last_.v, 3);
    f.add_f64("radii", last_.radius);
    if (engine_.plan().fluid) {
      f.add_f64("fluid_force", last_.fluid_force, 3);
      f.add_f64("drag_beta", last_.drag_beta);
    }
    return f;
  }

  Cluster& cluster_;
  Engine& engine_;
  quicksand::lammps::v1::LammpsSettings settings_;
  SourceMap map_;
  std::string source_, scene_dir_;
  std::int64_t tag_ = 0;
  mutable std::uint64_t saves_ = 0;
  Gathered last_;
  double last_impulse_z_ = 0, outside_s_ = 0, timed_run_s_ = 0, timed_outside_s_ = 0;
  std::uint64_t windows_ = 0, timed_steps_ = 0, timed_windows_ = 0;
};

}  // namespace

std::unique_ptr<Node> make_lammps_node(Cluster& cluster, Engine& engine) { return std::make_unique<LammpsNode>(cluster, engine); }

}  // namespace qs::lmp
