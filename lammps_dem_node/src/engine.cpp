#include "engine.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

#include <fmt/format.h>
#include <lammps/library.h>

#include "quicksand/config.hpp"
#include "quicksand/error.hpp"

namespace qs::lmp {
namespace fs = std::filesystem;

void Unpack::need(std::size_t n) const {
  if (at_ + n > b_.size()) throw std::runtime_error("lammps_dem_node: a posted operation is shorter than its contents");
}

// ---- Cluster ---------------------------------------------------------------------------------

namespace {
struct Header {
  std::int32_t op = 0;
  std::int32_t pad = 0;
  std::int64_t bytes = 0;
};
}  // namespace

Cluster::Cluster(MPI_Comm comm) : comm_(comm) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

void Cluster::post(Op op, const std::vector<std::uint8_t>& payload) {
  if (size_ == 1) return;
  Header h;
  h.op = static_cast<std::int32_t>(op);
  h.bytes = static_cast<std::int64_t>(payload.size());
  MPI_Request req;
  MPI_Ibcast(&h, sizeof h, MPI_BYTE, 0, comm_, &req);
  MPI_Wait(&req, MPI_STATUS_IGNORE);
  if (h.bytes > 0) MPI_Bcast(const_cast<std::uint8_t*>(payload.data()), static_cast<int>(h.bytes), MPI_BYTE, 0, comm_);
}

Op Cluster::wait(std::vector<std::uint8_t>& payload) {
  Header h;
  MPI_Request req;
  MPI_Ibcast(&h, sizeof h, MPI_BYTE, 0, comm_, &req);
  // Poll with a sleep that grows to 2 ms: an idle rank costs no core while the fluid node runs,
  // and wakes within a few ms of a window's start.
  long sleep_ns = 20000;
  for (;;) {
    int done = 0;
    MPI_Test(&req, &done, MPI_STATUS_IGNORE);
    if (done) break;
    timespec ts{0, sleep_ns};
    nanosleep(&ts, nullptr);
    sleep_ns = std::min(2000000L, sleep_ns * 2);
  }
  payload.assign(static_cast<std::size_t>(h.bytes), 0);
  if (h.bytes > 0) MPI_Bcast(payload.data(), static_cast<int>(h.bytes), MPI_BYTE, 0, comm_);
  return static_cast<Op>(h.op);
}

// ---- Engine ----------------------------------------------------------------------------------

namespace {

// The node's per-grain quantities (fix property/atom qsprops; docs/lammps.md §3):
//   qsf*  the external force fix external applies (kept for a rebuild's first half-kick)
//   qsg*  G (what the fluid receives) and beta at the last step
//   qsi*  this window's sum of G and beta over its half-kicks, times h/2
//   qsu*  the fluid velocity at the grain at the last step; qsa* du/dt for the added mass
//   qse*  the partner's external force
constexpr const char* kProps[] = {"qsfx", "qsfy", "qsfz", "qsgx", "qsgy", "qsgz", "qsgb", "qsix", "qsiy", "qsiz",
                                  "qsib", "qsux", "qsuy", "qsuz", "qsax", "qsay", "qsaz", "qsex", "qsey", "qsez"};
enum Prop { FX, FY, FZ, GX, GY, GZ, GB, IX, IY, IZ, IB, UX, UY, UZ, AX, AY, AZ, EX, EY, EZ, NPROP };

struct Props {
  double* p[NPROP];
  explicit Props(void* lmp) {
    for (int k = 0; k < NPROP; ++k) {
      p[k] = static_cast<double*>(lammps_extract_atom(lmp, (std::string("d_") + kProps[k]).c_str()));
    }
  }
  double& operator()(int k, int i) const { return p[k][i]; }
};

double wall_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string num(double x) { return fmt::format("{:.17g}", x); }

}  // namespace

Engine::Engine(const Cluster& cluster) : cluster_(cluster) {}

Engine::~Engine() {
  if (lmp_) lammps_close(lmp_);
  if (echo_) std::fclose(echo_);
}

void Engine::command(const std::string& c) {
  if (echo_) std::fprintf(echo_, "%s\n", c.c_str());
  lammps_command(lmp_, c.c_str());
}

void Engine::base_commands() {
  command("units si");
  command("atom_style sphere");
  command("atom_modify map array");
  command("boundary f f f");
  const auto& pr = plan_.processors;
  if (pr[0] || pr[1] || pr[2])
    command(fmt::format("processors {} {} {}", pr[0] ? std::to_string(pr[0]) : "*", pr[1] ? std::to_string(pr[1]) : "*",
                        pr[2] ? std::to_string(pr[2]) : "*"));
}

// The fixes, in the same order with the same ids at every build: the per-atom properties, the
// walls (the servo plate's region at the plate's position now), the integrator, and fix external
// last, so that its callback sees the walls' forces of the step.
void Engine::fixes() {
  std::string props = "fix qsprops all property/atom";
  for (const char* p : kProps) props += std::string(" d_") + p;
  command(props + " ghost no");
  for (const auto& w : plan_.walls) {
    if (w.rfind("SERVO ", 0) == 0) {
      const ServoPlan& s = plan_.servo;
      plate_build_position_ = sc_.plate_position;
      double point[3] = {0, 0, 0}, normal[3] = {0, 0, 0};
      point[s.axis] = plate_build_position_;
      normal[s.axis] = s.sign;
      std::string move[3] = {"NULL", "NULL", "NULL"};
      move[s.axis] = "v_qsplated";
      command(fmt::format("variable qsplate string {}", num(sc_.plate_position)));
      command(fmt::format("variable qsplated equal v_qsplate-{}", num(plate_build_position_)));
      command(fmt::format("region qsplate plane {} {} {} {} {} {} side in move {} {} {} units box", num(point[0]), num(point[1]),
                          num(point[2]), num(normal[0]), num(normal[1]), num(normal[2]), move[0], move[1], move[2]));
      command(fmt::format("fix {} all wall/gran/region {} region qsplate contacts", s.fix_id, w.substr(6)));
    } else {
      command(w);
    }
  }
  command("fix qsnve all nve/sphere");
  command("fix qsext all external pf/callback 1 1");
  lammps_set_fix_external_callback(lmp_, "qsext", &Engine::callback, this);
}

void Engine::start(const StartArgs& a) {
  args_ = a;
  quicksand::lammps::v1::LammpsSettings settings;
  SourceMap map;
  parse_textproto(a.settings_text, a.source, &settings, &map);
  plan_ = make_plan(settings, map, a.scene_dir, a.window_s, a.substeps, true);
  if (plan_.fluid) law_ = closures::make_drag_law(plan_.drag_law);
  sc_ = {};
  sc_.plate_position = plan_.servo.position0;
  // LAMMPS writes its log (and, before it ends the process, its error) to lammps.log.
  const std::string log = a.output_dir.empty() ? std::string("none") : (fs::path(a.output_dir) / "lammps.log").string();
  std::vector<std::string> argv_s = {"lammps_dem_node", "-log", log, "-screen", "none", "-nocite"};
  std::vector<char*> argv;
  for (auto& s : argv_s) argv.push_back(s.data());
  lmp_ = lammps_open(static_cast<int>(argv.size()), argv.data(), cluster_.comm(), nullptr);
  if (!lmp_) throw RunError("lammps_dem_node", "LAMMPS did not start", "lammps_open returned no instance", "see lammps.log");
  if (plan_.echo && cluster_.rank() == 0 && !a.output_dir.empty())
    echo_ = std::fopen((fs::path(a.output_dir) / "lammps_commands.in").c_str(), "w");
  base_commands();
  command(fmt::format("region qsbox block {} {} {} {} {} {} units box", num(plan_.box_lo[0]), num(plan_.box_hi[0]), num(plan_.box_lo[1]),
                      num(plan_.box_hi[1]), num(plan_.box_lo[2]), num(plan_.box_hi[2])));
  command(fmt::format("create_box {} qsbox", plan_.materials.size()));
  for (const auto& c : plan_.model) command(c);
  // The grains, with the plan's ids (a file's own, else 1, 2, ... in the settings' order).
  std::vector<int> ids, types;
  std::vector<double> x, v, radius, mass;
  for (const auto& in : plan_.inserts)
    for (const auto& g : in.grains) {
      ids.push_back(static_cast<int>(g.id));
      types.push_back(g.type);
      x.insert(x.end(), g.x, g.x + 3);
      v.insert(v.end(), g.v, g.v + 3);
      const double r = 0.5 * g.diameter;
      radius.push_back(r);
      mass.push_back(plan_.materials[static_cast<std::size_t>(g.type - 1)].density * 4.0 / 3.0 * M_PI * r * r * r);
    }
  if (echo_) std::fprintf(echo_, "# lammps_create_atoms: %zu grains\n", ids.size());
  lammps_create_atoms(lmp_, static_cast<int>(ids.size()), ids.data(), types.data(), x.data(), v.data(), nullptr, 0);
  if (natoms() != static_cast<std::int64_t>(ids.size()))
    throw RunError("lammps_dem_node", fmt::format("LAMMPS created {} of {} grains", natoms(), ids.size()),
                   "every grain starts inside the box", "check box_min_m/box_max_m");
  // create_atoms gives radius 0.5 and mass pi/6: the grains' own, by id (any ids: the subset call).
  lammps_scatter_atoms_subset(lmp_, const_cast<char*>("radius"), 1, 1, static_cast<int>(ids.size()), ids.data(), radius.data());
  lammps_scatter_atoms_subset(lmp_, const_cast<char*>("rmass"), 1, 1, static_cast<int>(ids.size()), ids.data(), mass.data());
  fixes();
  mode_ = Mode::setup_compute;
  run(0, true);
}

void Engine::run(std::uint32_t steps, bool setup) {
  const double t0 = wall_s();
  command(setup ? fmt::format("run {} post no", steps) : fmt::format("run {} pre no post no", steps));
  run_s_ += wall_s() - t0;
}

void Engine::check_atoms(const std::string& where) const {
  if (natoms() != static_cast<std::int64_t>(plan_.grains))
    throw RunError(where, fmt::format("{} of {} grains left the simulation box", static_cast<std::int64_t>(plan_.grains) - natoms(), plan_.grains),
                   "grains stay inside box_min_m .. box_max_m (LAMMPS drops a grain that leaves it)",
                   "close the box with walls, or widen it");
}

std::int64_t Engine::natoms() const { return static_cast<std::int64_t>(lammps_get_natoms(lmp_)); }

std::uint64_t Engine::steps() const { return static_cast<std::uint64_t>(*static_cast<std::int64_t*>(lammps_extract_global(lmp_, "ntimestep"))); }

double Engine::time_s() const { return static_cast<double>(steps()) * plan_.dt; }

void Engine::advance(std::uint32_t substeps, double window_s, const FieldSet* cells, const std::vector<std::int64_t>& ext_ids,
                     const std::vector<double>& ext_force) {
  const int n = *static_cast<int*>(lammps_extract_global(lmp_, "nlocal"));
  const Props pr(lmp_);
  double** x = static_cast<double**>(lammps_extract_atom(lmp_, "x"));
  const int* tag = static_cast<const int*>(lammps_extract_atom(lmp_, "id"));
  if (cells) {
    // du/dt at each grain from the change of the fluid's velocity there between the last fields
    // and these (dem_node's rule); zero for the first fields.
    cells_.set(*cells, plan_.model_a, plan_.drag_law, "CELL_FIELDS");
    for (int i = 0; i < n; ++i) {
      const closures::CellSample s = cells_.sample(x[i][0], x[i][1], x[i][2]);
      for (int c = 0; c < 3; ++c)
        pr(AX + c, i) = sc_.had_fields && window_s > 0 ? (s.velocity[c] - pr(UX + c, i)) * (1.0 / window_s) : 0.0;
    }
    sc_.had_fields = 1;
  }
  std::unordered_map<std::int64_t, std::size_t> at;
  for (std::size_t k = 0; k < ext_ids.size(); ++k) at[ext_ids[k]] = k;
  for (int i = 0; i < n; ++i) {
    for (int c = IX; c <= IB; ++c) pr(c, i) = 0;
    const auto it = at.find(tag[i]);
    for (int c = 0; c < 3; ++c) pr(EX + c, i) = it == at.end() ? 0.0 : ext_force[3 * it->second + static_cast<std::size_t>(c)];
  }
  sc_.window_length = substeps * plan_.dt;
  mode_ = Mode::step;
  run(substeps, false);
  check_atoms("lammps_dem_node");
}

void Engine::callback(void* self, std::int64_t step, int nlocal, int* /*ids*/, double** /*x*/, double** f_ext) {
  auto* e = static_cast<Engine*>(self);
  const double t0 = wall_s();
  e->on_step(step, nlocal, f_ext);
  e->callback_s_ += wall_s() - t0;
}

void Engine::on_step(std::int64_t step, int n, double** f_ext) {
  const Props pr(lmp_);
  if (mode_ == Mode::setup_stored) {
    // After a rebuild: the force of the last step before the checkpoint, as it was.
    for (int i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) f_ext[i][c] = pr(FX + c, i);
    return;
  }
  const bool accumulate = mode_ == Mode::step;
  double** x = static_cast<double**>(lammps_extract_atom(lmp_, "x"));
  double** v = static_cast<double**>(lammps_extract_atom(lmp_, "v"));
  double** f = static_cast<double**>(lammps_extract_atom(lmp_, "f"));
  const double* radius = static_cast<const double*>(lammps_extract_atom(lmp_, "radius"));
  const double* rmass = static_cast<const double*>(lammps_extract_atom(lmp_, "rmass"));
  const double h = plan_.dt;
  const double* g = plan_.gravity;
  const bool fluid = plan_.fluid && cells_.has_fields();
  const double cm = plan_.added_mass_coefficient;
  for (int i = 0; i < n; ++i) {
    const double m = rmass[i], r = radius[i];
    double ftot[3], gflu[3] = {0, 0, 0}, beta = 0;
    if (fluid) {
      const closures::CellSample s = cells_.sample(x[i][0], x[i][1], x[i][2]);
      const double vol = 4.0 / 3.0 * M_PI * r * r * r;
      const double sx = s.velocity[0] - v[i][0], sy = s.velocity[1] - v[i][1], sz = s.velocity[2] - v[i][2];
      closures::DragInput in;
      in.diameter_m = 2 * r;
      in.porosity = s.porosity;
      in.fluid_density = s.density;
      in.viscosity = s.viscosity;
      in.slip_speed = std::sqrt(sx * sx + sy * sy + sz * sz);
      beta = law_->beta(in);
      const double madd = cm * s.density * vol;
      const double inv_me = 1.0 / (m + madd);
      const double kh = beta * inv_me * h;
      // phi = (1 - e^-x)/x: its series below x = 1e-4 (the first term left out is below an ulp).
      const double phi = kh < 1e-4 ? 1 - kh * (0.5 - kh * (1.0 / 6 - kh * (1.0 / 24))) : -std::expm1(-kh) / kh;
      for (int c = 0; c < 3; ++c) {
        const double fp = plan_.model_a ? -vol * s.pressure_gradient[c] : -s.density * vol * g[c];
        const double fpc = plan_.model_a ? fp : 0.0;
        const double fe = pr(EX + c, i);
        const double a = (f[i][c] + m * g[c] + fp + fe + madd * pr(AX + c, i)) * inv_me;
        ftot[c] = m * phi * (a + beta * inv_me * (s.velocity[c] - v[i][c]));
        gflu[c] = ftot[c] - f[i][c] - m * g[c] - fpc - fe;
        pr(UX + c, i) = s.velocity[c];
      }
    } else {
      for (int c = 0; c < 3; ++c) ftot[c] = f[i][c] + m * g[c] + pr(EX + c, i);
    }
    for (int c = 0; c < 3; ++c) {
      f_ext[i][c] = ftot[c] - f[i][c];
      pr(FX + c, i) = f_ext[i][c];
      if (accumulate) pr(IX + c, i) += 0.5 * h * (pr(GX + c, i) + gflu[c]);
      pr(GX + c, i) = gflu[c];
    }
    if (accumulate) pr(IB, i) += 0.5 * h * (pr(GB, i) + beta);
    pr(GB, i) = beta;
  }
  if (plan_.servo.on) {
    // The plate: the grains' force on it along its axis (minus the wall's force on them), its
    // pressure load along its normal and its damper; leapfrog like the grains, so that the new
    // position moves the wall from the next step.
    const ServoPlan& s = plan_.servo;
    auto** cp = static_cast<double**>(lammps_extract_fix(lmp_, s.fix_id.c_str(), 1 /*atom*/, 2 /*array*/, 0, 0));
    double local = 0;
    for (int i = 0; i < n; ++i) local -= cp[i][1 + s.axis];
    double total = 0;
    MPI_Allreduce(&local, &total, 1, MPI_DOUBLE, MPI_SUM, cluster_.comm());
    sc_.plate_force = total;
    if (accumulate) {
      const double t = static_cast<double>(step) * h;
      if (t < s.start) {
        sc_.plate_velocity = 0;
      } else {
        const double p = s.pressure + (t >= s.step_at ? s.step_pressure : 0.0);
        const double force = total + s.sign * p * s.area - s.damping * sc_.plate_velocity;
        sc_.plate_velocity += h * force / s.mass;
        sc_.plate_position += h * sc_.plate_velocity;
      }
      const std::string value = num(sc_.plate_position);
      lammps_set_variable(lmp_, const_cast<char*>("qsplate"), const_cast<char*>(value.c_str()));
    }
  }
}

void Engine::save(const std::string& path) {
  command(fmt::format("write_restart {}", path));
  restore(path, sc_);
}

void Engine::restore(const std::string& path, const Scalars& s) {
  sc_ = s;
  command("clear");
  base_commands();
  command(fmt::format("read_restart {}", path));
  for (const auto& c : plan_.model) command(c);
  fixes();
  mode_ = Mode::setup_stored;
  run(0, true);
}

void Engine::dump(const std::string& dir, std::uint64_t window) {
  command(fmt::format("write_dump all custom {} id type radius x y z vx vy vz omegax omegay omegaz modify sort id",
                      (fs::path(dir) / fmt::format("particles_{:06d}.dump", window)).string()));
}

const Gathered& Engine::gather() {
  const int n = *static_cast<int*>(lammps_extract_global(lmp_, "nlocal"));
  const Props pr(lmp_);
  double** x = static_cast<double**>(lammps_extract_atom(lmp_, "x"));
  double** v = static_cast<double**>(lammps_extract_atom(lmp_, "v"));
  double** w = static_cast<double**>(lammps_extract_atom(lmp_, "omega"));
  const double* radius = static_cast<const double*>(lammps_extract_atom(lmp_, "radius"));
  const double* rmass = static_cast<const double*>(lammps_extract_atom(lmp_, "rmass"));
  const int* tag = static_cast<const int*>(lammps_extract_atom(lmp_, "id"));
  constexpr int kRow = 13;  // id, x3, v3, r, fluid impulse 3, beta dt, (spare)
  std::vector<double> mine(static_cast<std::size_t>(n) * kRow);
  double ke = 0;
  for (int i = 0; i < n; ++i) {
    double* row = mine.data() + static_cast<std::size_t>(i) * kRow;
    row[0] = tag[i];
    for (int c = 0; c < 3; ++c) row[1 + c] = x[i][c], row[4 + c] = v[i][c], row[8 + c] = pr(IX + c, i);
    row[7] = radius[i];
    row[11] = pr(IB, i);
    row[12] = 0;
    const double r = radius[i];
    ke += 0.5 * rmass[i] * (v[i][0] * v[i][0] + v[i][1] * v[i][1] + v[i][2] * v[i][2]) +
          0.5 * 0.4 * rmass[i] * r * r * (w[i][0] * w[i][0] + w[i][1] * w[i][1] + w[i][2] * w[i][2]);
  }
  const int size = cluster_.size();
  std::vector<int> counts(static_cast<std::size_t>(size)), displs(static_cast<std::size_t>(size));
  int count = static_cast<int>(mine.size());
  MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, cluster_.comm());
  std::vector<double> all;
  if (cluster_.rank() == 0) {
    for (int k = 1; k < size; ++k) displs[static_cast<std::size_t>(k)] = displs[static_cast<std::size_t>(k - 1)] + counts[static_cast<std::size_t>(k - 1)];
    all.resize(static_cast<std::size_t>(displs.back() + counts.back()));
  }
  MPI_Gatherv(mine.data(), count, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, 0, cluster_.comm());
  double ke_all = 0;
  MPI_Reduce(&ke, &ke_all, 1, MPI_DOUBLE, MPI_SUM, 0, cluster_.comm());
  Gathered& out = gathered_;
  out = {};
  if (cluster_.rank() != 0) return out;
  const std::size_t total = all.size() / kRow;
  std::vector<std::size_t> order(total);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return all[a * kRow] < all[b * kRow]; });
  const double inv_t = sc_.window_length > 0 ? 1.0 / sc_.window_length : 0.0;
  for (std::size_t k : order) {
    const double* row = all.data() + k * kRow;
    out.ids.push_back(static_cast<std::int64_t>(row[0]));
    out.x.insert(out.x.end(), row + 1, row + 4);
    out.v.insert(out.v.end(), row + 4, row + 7);
    out.radius.push_back(row[7]);
    for (int c = 0; c < 3; ++c) out.fluid_force.push_back(row[8 + c] * inv_t);
    out.drag_beta.push_back(row[11] * inv_t);
  }
  out.kinetic_j = ke_all;
  return out;
}

}  // namespace qs::lmp
