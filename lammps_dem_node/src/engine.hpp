// LAMMPS on every MPI rank of lammps_dem_node (docs/lammps.md). Rank 0 speaks the protocol and
// posts each operation to the other ranks (Cluster), then all ranks run it on their LAMMPS
// instance (Engine): LAMMPS's commands and gathers are collective.
//
// The grains' fluid forces, gravity and the partner's external force come from the node's fix
// external callback, on each rank for its own grains, at every step (docs/lammps.md §3):
//   F_tot = m phi (a + k (u - v)),  a = (F_c + m g + F_p + F_e + m_a du/dt) / (m + m_a),
//   k = beta / (m + m_a),  phi = (1 - e^(-k h)) / (k h),
// with F_c the contact and wall forces LAMMPS has summed when the callback runs and v the
// half-step velocity: the two half-kicks around the step then take v(n-1/2) to v(n+1/2) exactly for
// the step's frozen forces, beta and u (stable for any k h), as dem_node's half-kicks do. What the
// fluid receives is G = F_tot - F_c - m g - F_pc - F_e (F_pc: the pressure force the fluid's
// equations carry, -V grad p in MODEL_A), summed over the window's half-kicks per grain.
// Per-grain quantities live in LAMMPS per-atom properties (fix property/atom), so they move with
// the grains between ranks and are in the restart files.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "plan.hpp"
#include "quicksand/closures/cell_fields.hpp"
#include "quicksand/closures/drag.hpp"
#include "quicksand/fields.hpp"

namespace qs::lmp {

// A byte buffer for what rank 0 posts.
class Pack {
 public:
  template <class T>
  void put(const T& v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof(T));
  }
  void put_string(const std::string& s) {
    put<std::uint64_t>(s.size());
    bytes.insert(bytes.end(), s.begin(), s.end());
  }
  template <class T>
  void put_vector(const std::vector<T>& v) {
    put<std::uint64_t>(v.size());
    const auto* p = reinterpret_cast<const std::uint8_t*>(v.data());
    bytes.insert(bytes.end(), p, p + v.size() * sizeof(T));
  }
  std::vector<std::uint8_t> bytes;
};

class Unpack {
 public:
  explicit Unpack(const std::vector<std::uint8_t>& b) : b_(b) {}
  template <class T>
  T get() {
    T v;
    need(sizeof(T));
    std::memcpy(&v, b_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::string get_string() {
    const auto n = get<std::uint64_t>();
    need(n);
    std::string s(reinterpret_cast<const char*>(b_.data() + at_), n);
    at_ += n;
    return s;
  }
  template <class T>
  std::vector<T> get_vector() {
    const auto n = get<std::uint64_t>();
    need(n * sizeof(T));
    std::vector<T> v(n);
    if (n) std::memcpy(v.data(), b_.data() + at_, n * sizeof(T));
    at_ += n * sizeof(T);
    return v;
  }
  std::size_t left() const { return b_.size() - at_; }

 private:
  void need(std::size_t n) const;
  const std::vector<std::uint8_t>& b_;
  std::size_t at_ = 0;
};

enum class Op : std::int32_t { start = 1, advance, save, restore, dump, finish, quit };

// Rank 0 posts operations; the others wait for them without spinning (they sleep between polls,
// so that idle ranks leave the cores to the fluid node).
class Cluster {
 public:
  explicit Cluster(MPI_Comm comm);
  int rank() const { return rank_; }
  int size() const { return size_; }
  MPI_Comm comm() const { return comm_; }
  void post(Op op, const std::vector<std::uint8_t>& payload);  // rank 0
  Op wait(std::vector<std::uint8_t>& payload);                 // the other ranks

 private:
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
};

// The node's state that is not in LAMMPS's restart file (the same on every rank).
struct Scalars {
  double plate_position = 0, plate_velocity = 0;  // servo plate: coordinate, half-step velocity
  double plate_force = 0;                         // the grains' force on it at the last step
  std::uint8_t had_fields = 0;                    // a window's fluid fields came before (du/dt)
  double window_length = 0;                       // the last window's length
};

// What rank 0 gathers after a window: every grain, ordered by id.
struct Gathered {
  std::vector<std::int64_t> ids;
  std::vector<double> x, v, radius, fluid_force, drag_beta;  // fluid_force: window average, N
  double kinetic_j = 0;
};

struct StartArgs {
  std::string settings_text, source, scene_dir, output_dir;
  double window_s = 0;
  std::uint32_t substeps = 0;
  std::int64_t tag = 0;  // names the restart files
};

class Engine {
 public:
  explicit Engine(const Cluster& cluster);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  const Plan& plan() const { return plan_; }
  // Builds LAMMPS from the settings and computes the first forces (a `run 0`).
  void start(const StartArgs& a);
  // One window: the fluid fields (cells may be empty: none), the partner's external force (by
  // id; may be empty), then `run N pre no post no`.
  void advance(std::uint32_t substeps, double window_s, const FieldSet* cells, const std::vector<std::int64_t>& ext_ids,
               const std::vector<double>& ext_force);
  // write_restart to `path`, then a rebuild from it (so that a first attempt and a redo both start
  // from a restart, and the walls' tsuji coefficients are converted once per fix).
  void save(const std::string& path);
  void restore(const std::string& path, const Scalars& s);
  void dump(const std::string& dir, std::uint64_t window);
  // Collective: every grain to rank 0, ordered by id (empty on the other ranks).
  const Gathered& gather();
  const Gathered& gather_result() const { return gathered_; }
  std::int64_t natoms() const;
  double time_s() const;  // the DEM clock (steps x dt)
  std::uint64_t steps() const;
  const Scalars& scalars() const { return sc_; }
  // Seconds spent in LAMMPS's run commands (the callback included) and in the callback.
  double run_s() const { return run_s_; }
  double callback_s() const { return callback_s_; }

 private:
  static void callback(void* self, std::int64_t step, int nlocal, int* ids, double** x, double** f_ext);
  void on_step(std::int64_t step, int nlocal, double** f_ext);
  void command(const std::string& c);
  void base_commands();
  void fixes();
  void run(std::uint32_t steps, bool setup);
  void check_atoms(const std::string& where) const;

  const Cluster& cluster_;
  void* lmp_ = nullptr;
  Plan plan_;
  StartArgs args_;
  std::unique_ptr<closures::DragLaw> law_;
  closures::CellFields cells_;
  Scalars sc_;
  enum class Mode { setup_compute, setup_stored, step } mode_ = Mode::setup_compute;
  double plate_build_position_ = 0;
  double run_s_ = 0, callback_s_ = 0;
  std::FILE* echo_ = nullptr;
  Gathered gathered_;
};

}  // namespace qs::lmp
