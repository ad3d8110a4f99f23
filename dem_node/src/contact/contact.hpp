// Contacts in flight: the batch the force loop fills and the contact sub-models evaluate, and the
// per-contact history block they update (MercuryDPM's Species/Interaction split: parameters are
// immutable and live in PairParams; what a contact remembers lives in ContactHistory, which the
// neighbour list owns and carries across rebuilds, and which checkpoints as plain bytes).
//
// Sign conventions, for a contact between grain i and partner j (a grain, or a wall):
//   n        unit normal from j to i (the force on i along +n pushes i away)
//   overlap  delta = r_i + r_j - |x_i - x_j| > 0 (wall: r_i - distance to the surface)
//   vn       (v_i,c - v_j,c) . n, the normal relative velocity of the contact points (< 0 closing)
//   vt       tangential relative velocity of the contact points, (v_i,c - v_j,c) - vn n
//   wr       relative rolling angular velocity (w_i - w_j) without its component along n
// Outputs: fn (scalar, force on i is fn n), ft (force on i), mr (rolling torque on i; j gets -mr).
#pragma once

#include <cstdint>

#include "../vec3.hpp"

namespace qs::dem {

// What a contact remembers between steps, zeroed when the contact opens: the accumulated
// tangential displacement xi (m) and the rolling spring's torque (N m; type C keeps the torque
// itself). The neighbour list keeps them in two arrays beside its entries (the rolling one only
// when a rolling model is active), and a contact points into them.
struct ContactHistory {
  Vec3 xi;
  Vec3 theta_r;
};

// Derived, immutable parameters of a pair of materials (derived in system.cpp, derive_pair).
struct PairParams {
  double e_star = 0;       // effective Young's modulus E*, Pa
  double g_star = 0;       // effective shear modulus G*, Pa
  double damping_c = 0;    // gamma = damping_c sqrt(S m*) for the normal and tangential dashpots
  double friction = 0;     // Coulomb mu
  double rolling_friction = 0;  // mu_r
  double restitution = 1;  // the input e (for reports)
  double mindlin_damping_ratio = 0;  // sqrt(S_t/S_n) = sqrt(4 G*/E*) for Hertz-Mindlin (a constant)
};

struct Contact {
  std::int32_t i = 0, j = 0;  // j < 0: wall number -1 - j
  Vec3 n;
  double overlap = 0;
  double vn = 0;
  Vec3 vt;
  Vec3 wr;
  double r_star = 0;    // effective radius, m
  double m_star = 0;    // effective mass, kg
  double i_roll = 0;    // effective rolling inertia (Ai et al. 2011), kg m^2
  const PairParams* pair = nullptr;
  Vec3* xi = nullptr;       // tangential history
  Vec3* theta_r = nullptr;  // rolling history
  // outputs
  double fn = 0;        // normal force on i (along n), N
  double sn = 0;        // normal contact stiffness dF/d(delta), N/m
  double gamma_n = 0;   // normal dashpot, N s/m
  double a = 0;         // sqrt(R* delta), m (Hertz contact radius; 0 when the normal model is not Hertz)
  double st = 0;        // tangential stiffness, N/m (0 without a tangential model)
  Vec3 ft;              // tangential force on i, N
  Vec3 mr;              // rolling torque on i, N m
  bool sliding = false;
};

// 32 x ~270 B = 8.6 kB of the core's 48 kB L1. 64 took a third of it and pushed the partners'
// lines out: 32 is 2% faster at 50k grains, the same at 1k and 10k (docs/decisions.md §15).
constexpr int kContactBatch = 32;

// Per-category interfaces; one implementation per file, listed in contact/registry.cpp. Each
// evaluates a batch, so that the dispatch is one virtual call per category per batch.
class NormalModel {
 public:
  virtual ~NormalModel() = default;
  // Fills fn and sn.
  virtual void evaluate(Contact* c, int n) const = 0;
  virtual const char* keyword() const = 0;
  // The dashpot constant c (gamma_n = c sqrt(S_n m*)) that this model pairs with restitution e.
  virtual double damping_constant(double restitution) const = 0;
  // The restitution a binary impact really has with dashpot constant c (independent of the
  // impact speed for both models, see restitution.hpp).
  virtual double realised_restitution(double damping_c) const = 0;
  // Energy stored in the normal springs of the batch, J (for energy diagnostics).
  virtual double elastic_energy(const Contact* c, int n) const = 0;
};

class TangentialModel {
 public:
  virtual ~TangentialModel() = default;
  // Updates *xi and fills ft, st and sliding; reads fn, sn.
  virtual void evaluate(Contact* c, int n, double dt) const = 0;
  virtual const char* keyword() const = 0;
  virtual bool active() const { return true; }
  // Energy stored in the tangential springs, J: S_t |xi|^2 / 2.
  virtual double elastic_energy(const Contact* c, int n) const {
    double e = 0;
    for (int k = 0; k < n; ++k) e += 0.5 * c[k].st * norm2(*c[k].xi);
    return e;
  }
};

class RollingModel {
 public:
  virtual ~RollingModel() = default;
  // Updates *theta_r and fills mr; reads fn, sn and the tangential stiffness's inputs.
  virtual void evaluate(Contact* c, int n, double dt) const = 0;
  virtual const char* keyword() const = 0;
  virtual bool active() const { return true; }
  virtual double elastic_energy(const Contact*, int) const { return 0; }
};

}  // namespace qs::dem
