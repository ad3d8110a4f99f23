// The DEM benchmark tests of Chung & Ooi (2011, Granular Matter 13:643-656) that apply to spheres,
// against their closed forms:
//  - elastic normal impact of two equal spheres and of a sphere with a wall: contact time, peak
//    overlap and peak force against Hertz (Johnson 1985, sec. 11.4);
//  - normal impact with a wall at several restitutions: the EXACT mapping rebounds at e, the TSUJI
//    mapping at the restitution its damping law really has (restitution.hpp; 0.5417 for e = 0.5 as
//    measured in LAMMPS, LIGGGHTS and Yade, DEM_BENCH.md);
//  - oblique impact with a wall over a range of incidence angles: rebound tangential velocity and
//    spin against the rigid-body sliding/rolling solution, and at every angle against the contact
//    model's own continuous solution (an independent RK4 integration);
//  - the Hooke law against the damped oscillator;
//  - impact of two spheres of different size and material.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "contact/hertz_normal.hpp"
#include "contact/hooke_normal.hpp"
#include "contact/mindlin_tangential.hpp"
#include "contact/none_models.hpp"
#include "contact/restitution.hpp"
#include "system.hpp"
#include "walls/plane_wall.hpp"

namespace qs::dem {
namespace {

// Glass of Chung & Ooi's tests 1-2: E = 4.8e10 Pa, nu = 0.20, rho = 2800 kg/m^3, R = 0.010 m.
MaterialSpec glass(double e = 1.0, double mu = 0.0) {
  return {"glass", 2800, 4.8e10, 0.20, e, mu, 0};
}

ContactLaw hertz_law(bool exact, bool friction) {
  ContactLaw law;
  law.normal = std::make_unique<HertzNormal>(exact, false);
  if (friction)
    law.tangential = std::make_unique<MindlinTangential>();
  else
    law.tangential = std::make_unique<NoTangential>();
  law.rolling = std::make_unique<NoRolling>();
  return law;
}

struct Hertz {  // closed-form impact of a Hertz contact (no damping)
  double delta_max, f_max, t_contact;
  Hertz(double m_star, double r_star, double e_star, double v) {
    const double k = 4.0 / 3.0 * e_star * std::sqrt(r_star);
    delta_max = std::pow(15.0 * m_star * v * v / (16.0 * e_star * std::sqrt(r_star)), 0.4);
    f_max = k * std::pow(delta_max, 1.5);
    // t_c = 2 int_0^dmax dd / sqrt(v^2 - (4/5)(k/m*) d^(5/2)) = 2.9432 delta_max / v.
    t_contact = 2.94328 * delta_max / v;
  }
};

// Runs until contact ends; records peak overlap, peak force, contact duration.
struct ImpactRecord {
  double delta_max = 0, f_max = 0, t_contact = 0;
};

ImpactRecord run_impact(DemSystem& sys, int steps, bool wall) {
  ImpactRecord r;
  bool in = false;
  double t_in = 0;
  auto& p = sys.particles();
  for (int k = 0; k < steps; ++k) {
    sys.step();
    const double ov = wall ? p.radius[0] - p.x[0].z : p.radius[0] + p.radius[1] - norm(p.x[0] - p.x[1]);
    if (ov > 0) {
      if (!in) t_in = sys.time() - sys.dt() * 0.5;
      in = true;
      r.delta_max = std::max(r.delta_max, ov);
      r.f_max = std::max(r.f_max, norm(p.f[0]));
    } else if (in) {
      r.t_contact = sys.time() - sys.dt() * 0.5 - t_in;
      break;
    }
  }
  return r;
}

// A sphere of radius r of material 0 just above a plane at z = 0 (which has the same material),
// given velocity v, run at step dt to the end of its contact with the plane.
struct WallImpact {
  std::unique_ptr<DemSystem> sys;
  ImpactRecord rec;
};
WallImpact wall_impact(ContactLaw law, const MaterialSpec& mat, double r, const Vec3& v, double dt) {
  std::vector<WallSpec> walls(1);
  walls[0].shape = std::make_unique<PlaneWall>(Vec3{0, 0, 0}, Vec3{0, 0, 1});
  WallImpact w;
  w.sys =
      std::make_unique<DemSystem>(std::move(law), std::vector<MaterialSpec>{mat}, std::vector<PairOverride>{},
                                  std::move(walls), Vec3{0, 0, 0}, 0.1 * r, dt);
  w.sys->add_particle(1, 0, r, {0, 0, r + 1e-9}, v);
  w.sys->compute_forces();
  w.rec = run_impact(*w.sys, 100000, true);
  return w;
}

TEST(DemImpactValidation, ElasticNormalImpactOfTwoSpheresFollowsHertz) {
  // Chung & Ooi test 1: two equal glass spheres approaching at 10 m/s each... their test uses
  // 10 m/s each; we use 0.2 m/s each so that the overlap stays small (Hertz is small-strain).
  const double r = 0.01, v = 0.2;
  for (int steps_per_contact : {50, 200}) {
    std::vector<MaterialSpec> mats{glass()};
    const double m = 2800 * 4.0 / 3.0 * M_PI * r * r * r;
    const double es = 4.8e10 / (2 * (1 - 0.04));
    const Hertz h(0.5 * m, 0.5 * r, es, 2 * v);
    DemSystem sys(hertz_law(false, false), mats, {}, {}, {0, 0, 0}, 0.1 * r, h.t_contact / steps_per_contact);
    sys.add_particle(1, 0, r, {0, 0, 0}, {v, 0, 0});
    sys.add_particle(2, 0, r, {2 * r + 1e-9, 0, 0}, {-v, 0, 0});
    sys.compute_forces();
    const ImpactRecord rec = run_impact(sys, 100000, false);
    // Velocity Verlet is second order: at 50 steps per contact the peak overlap and force are
    // within 0.2% and the duration within one step (2%); at 200 within 0.02% and 0.5%.
    const double tol = steps_per_contact == 50 ? 2e-3 : 2e-4;
    EXPECT_NEAR(rec.delta_max / h.delta_max, 1.0, tol) << steps_per_contact;
    EXPECT_NEAR(rec.f_max / h.f_max, 1.0, 2 * tol) << steps_per_contact;
    EXPECT_NEAR(rec.t_contact / h.t_contact, 1.0, 1.0 / steps_per_contact) << steps_per_contact;
    // Elastic: the spheres leave at the speed they came (energy conserved to O(dt^2)).
    EXPECT_NEAR(sys.particles().v[0].x / -v, 1.0, 1e-3);
  }
}

TEST(DemImpactValidation, ElasticNormalImpactWithWallFollowsHertz) {
  // Chung & Ooi test 2: sphere on a rigid plane (R* = r, m* = m; the wall has the same E, nu).
  const double r = 0.01, v = 0.2;
  const double m = 2800 * 4.0 / 3.0 * M_PI * r * r * r;
  const double es = 4.8e10 / (2 * (1 - 0.04));
  const Hertz h(m, r, es, v);
  const WallImpact w = wall_impact(hertz_law(false, false), glass(), r, {0, 0, -v}, h.t_contact / 200);
  const ImpactRecord& rec = w.rec;
  const DemSystem& sys = *w.sys;
  EXPECT_NEAR(rec.delta_max / h.delta_max, 1.0, 2e-4);  // 200 steps per contact, as above
  EXPECT_NEAR(rec.f_max / h.f_max, 1.0, 4e-4);
  EXPECT_NEAR(rec.t_contact / h.t_contact, 1.0, 5e-3);
  EXPECT_NEAR(sys.particles().v[0].z / v, 1.0, 1e-3);
}

// Chung & Ooi test 3: normal impact with a wall at different restitutions.
class DemRestitutionValidation : public ::testing::TestWithParam<std::tuple<double, bool>> {};

TEST_P(DemRestitutionValidation, WallReboundHasTheRestitutionOfTheMapping) {
  const auto [e, exact] = GetParam();
  const double r = 0.01, v = 0.5;
  const double m = 2800 * 4.0 / 3.0 * M_PI * r * r * r;
  const Hertz h(m, r, 4.8e10 / 1.92, v);
  const WallImpact w = wall_impact(hertz_law(exact, false), glass(e), r, {0, 0, -v}, h.t_contact / 400);
  const DemSystem& sys = *w.sys;
  const double realised = sys.particles().v[0].z / v;
  const double c = sys.pair(0, 0).damping_c;
  // The oracle: the scaled ODE of restitution.hpp (RK4, ~1e-9), for this dashpot constant.
  const double oracle = sys.law().normal->realised_restitution(c);
  // 400 steps per contact: the discrete rebound agrees with the ODE to 1e-3 (the clip ends the
  // contact between two steps, an O(dt) effect on the exit speed of ~0.25/400).
  EXPECT_NEAR(realised, oracle, 1e-3);
  if (exact) {
    EXPECT_NEAR(realised, e, 1e-3);
  }
}

INSTANTIATE_TEST_SUITE_P(Restitutions, DemRestitutionValidation,
                         ::testing::Combine(::testing::Values(0.1, 0.3, 0.5, 0.7, 0.9, 1.0),
                                            ::testing::Values(false, true)));

// The linear (Hooke) normal law against the damped oscillator's closed form (Cundall & Strack
// 1979): a sphere of mass m hits a wall at v; with k the stiffness and gamma = c sqrt(k m), the
// overlap obeys m d'' + gamma d' + k d = 0 while it is positive. With omega0 = sqrt(k / m) and
// zeta = c / 2: contact time pi / (omega0 sqrt(1 - zeta^2)), restitution
// exp(-zeta pi / sqrt(1 - zeta^2)); elastic (zeta = 0): peak overlap v / omega0, peak force v sqrt(k m).
ContactLaw hooke_law(double k, bool exact, bool attraction) {
  ContactLaw law;
  law.normal = std::make_unique<HookeNormal>(k, exact, attraction);
  law.tangential = std::make_unique<NoTangential>();
  law.rolling = std::make_unique<NoRolling>();
  return law;
}

class DemHookeValidation : public ::testing::TestWithParam<double> {};

TEST_P(DemHookeValidation, WallImpactFollowsTheDampedOscillator) {
  const double e = GetParam(), r = 0.01, v = 0.5, k = 1e6;
  const double m = 2800 * 4.0 / 3.0 * M_PI * r * r * r;
  const double omega0 = std::sqrt(k / m);
  const double t_elastic = M_PI / omega0;  // 3.4e-4 s; the overlap peaks at 5.4e-5 m = 0.0054 r
  auto run = [&](bool exact, bool attraction) {
    return wall_impact(hooke_law(k, exact, attraction), glass(e), r, {0, 0, -v}, t_elastic / 400);
  };
  // TSUJI with attraction is the plain linear law, whose mapping c = 2 |beta(e)| gives zeta = |beta|:
  // the closed form, independent of restitution.hpp. At 400 steps per contact the rebound speed is
  // within 1e-3. The contact time is measured from the first to the last step with an overlap, so
  // each end is known to a step, and the dashpot acts on the half-step velocity (an O(dt) lag):
  // within two steps, 2/400 (0.3% measured at e = 0.3, the largest).
  const WallImpact plain = run(false, true);
  const DemSystem* sys = plain.sys.get();
  const ImpactRecord& rec = plain.rec;
  const double zeta = 0.5 * sys->pair(0, 0).damping_c;
  EXPECT_NEAR(zeta, std::fabs(std::log(e)) / std::sqrt(M_PI * M_PI + std::log(e) * std::log(e)), 1e-12);
  EXPECT_NEAR(sys->particles().v[0].z / v, e, 1e-3);
  EXPECT_NEAR(rec.t_contact / (t_elastic / std::sqrt(1 - zeta * zeta)), 1.0, 2.0 / 400);
  if (e == 1.0) {
    EXPECT_NEAR(rec.delta_max / (v / omega0), 1.0, 1e-4);
    EXPECT_NEAR(rec.f_max / (v * std::sqrt(k * m)), 1.0, 1e-4);
  }
  // Without attraction the force is clipped at zero, which ends the push early: TSUJI then rebounds
  // at the clipped law's own restitution (the ODE oracle), EXACT at e.
  const WallImpact clipped = run(false, false);
  EXPECT_NEAR(clipped.sys->particles().v[0].z / v,
              clipped.sys->law().normal->realised_restitution(clipped.sys->pair(0, 0).damping_c), 1e-3);
  const WallImpact exact = run(true, false);
  EXPECT_NEAR(exact.sys->particles().v[0].z / v, e, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Restitutions, DemHookeValidation, ::testing::Values(0.1, 0.3, 0.5, 0.7, 0.9, 1.0));

TEST(DemImpactValidation, TsujiMappingMatchesLammpsLiggghtsYadeAtTheBenchStep) {
  // DEM_BENCH.md section 2: binary impacts at 0.5 m/s, no gravity, d = 1 mm, rho 2650, E 1e7,
  // nu 0.3, e 0.5, dt 8.9098e-6 s (about 13 steps per contact): LAMMPS, LIGGGHTS and Yade all
  // rebound at 0.54166 (pair) and 0.54236 (wall), "identical to 6 digits". The same algorithm
  // (velocity Verlet, damping on the half-step velocity, clip) must give the same digits.
  const double r = 5e-4, v = 0.5, dt = 8.9098e-6;
  for (bool wall : {false, true}) {
    std::vector<MaterialSpec> mats{{"bench", 2650, 1e7, 0.3, 0.5, 0.0, 0}};
    std::vector<WallSpec> walls;
    if (wall) {
      walls.resize(1);
      walls[0].shape = std::make_unique<PlaneWall>(Vec3{0, 0, 0}, Vec3{0, 0, 1});
    }
    DemSystem sys(hertz_law(false, false), mats, {}, std::move(walls), {0, 0, 0}, 0.25 * 2 * r, dt);
    if (wall) {
      sys.add_particle(1, 0, r, {0, 0, r + 2e-5}, {0, 0, -v});
    } else {
      sys.add_particle(1, 0, r, {0, 0, 0}, {0, 0, v / 2});
      sys.add_particle(2, 0, r, {0, 0, 2 * r + 2e-5}, {0, 0, -v / 2});
    }
    sys.compute_forces();
    run_impact(sys, 100000, wall);
    const auto& p = sys.particles();
    const double e = wall ? p.v[0].z / v : (p.v[1].z - p.v[0].z) / v;
    // With 12-14 steps per contact the discrete rebound depends on where the steps fall in the
    // contact (about 1%, against 0.5503 for the converged law): the gap of 2e-5 m is the one of
    // DEM_BENCH's gen_collision.py, and the codes agree to their 6 printed digits: 1e-5.
    EXPECT_NEAR(e, wall ? 0.54236 : 0.54166, 1e-5) << (wall ? "wall" : "pair");
  }
}

// Chung & Ooi tests 4-5: oblique impact on a wall. Rigid-body theory (Maw, Barber & Fawcett 1976
// in the limit of gross sliding; Chung & Ooi eq. 10-13): with normal impulse P = m (1 + e) v_n,
//   tan(theta) > 7/2 mu (1 + e):  v_t' = v_t - mu (1 + e) v_n,  R w' = 5/2 mu (1 + e) v_n  (sliding)
//   otherwise:                    v_t' = 5/7 v_t,  R w' = 5/7 v_t                        (rolling)
class DemObliqueValidation : public ::testing::TestWithParam<double> {};

// The impact of those tests: a glass sphere of radius 10 mm at 0.5 m/s (e 0.5, mu 0.3, EXACT
// mapping) at an incidence angle from the normal, run to the end of the contact at 400 steps per
// contact.
struct ObliqueImpact {
  static constexpr double r = 0.01, speed = 0.5, mu = 0.3, e = 0.5;
  double vn, vt, m, t_contact;
  std::unique_ptr<DemSystem> sys;
};

ObliqueImpact oblique_impact(double angle_deg) {
  ObliqueImpact o;
  const double r = ObliqueImpact::r;
  o.vn = o.speed * std::cos(angle_deg * M_PI / 180), o.vt = o.speed * std::sin(angle_deg * M_PI / 180);
  o.m = 2800 * 4.0 / 3.0 * M_PI * r * r * r;
  o.t_contact = Hertz(o.m, r, 4.8e10 / 1.92, o.vn).t_contact;
  o.sys = wall_impact(hertz_law(true, true), glass(o.e, o.mu), r, {o.vt, 0, -o.vn}, o.t_contact / 400).sys;
  return o;
}

TEST_P(DemObliqueValidation, ReboundFollowsRigidBodySlidingSolution) {
  const double angle_deg = GetParam();
  const ObliqueImpact im = oblique_impact(angle_deg);
  const double r = im.r, mu = im.mu, e = im.e, vn = im.vn, vt = im.vt;
  const DemSystem& sys = *im.sys;
  const auto& p = sys.particles();
  const double e_real = p.v[0].z / vn;
  EXPECT_NEAR(e_real, e, 2e-3);
  const double slide_limit = 3.5 * mu * (1 + e);
  const bool sliding = std::tan(angle_deg * M_PI / 180) > slide_limit;
  const double vt_theory = sliding ? vt - mu * (1 + e) * vn : 5.0 / 7.0 * vt;
  const double rw_theory = sliding ? 2.5 * mu * (1 + e) * vn : 5.0 / 7.0 * vt;
  // The spin about -y for motion along +x: w_y > 0 rolls the sphere towards +x on a floor.
  const double rw = p.w[0].y * r;
  if (sliding && std::tan(angle_deg * M_PI / 180) > 1.3 * slide_limit) {
    // Gross sliding throughout: the tangential impulse is exactly mu times the normal one. The
    // normal impulse uses the realised e (within 2e-3), hence 1% here.
    EXPECT_NEAR(p.v[0].x / vt_theory, 1.0, 1e-2) << angle_deg;
    EXPECT_NEAR(rw / rw_theory, 1.0, 1e-2) << angle_deg;
  } else {
    // Below or near the sliding limit the tangential spring (Mindlin) stores and returns energy:
    // Maw et al. show the rebound departs from the rigid-body value; the contact-point velocity
    // ends smaller than the incident one and the grain spins the right way. Bounds: within 15%
    // of the rigid-body rolling value (Chung & Ooi fig. 9 shows deviations of this size).
    EXPECT_NEAR(p.v[0].x / vt_theory, 1.0, 0.15) << angle_deg;
    EXPECT_GT(rw, 0) << angle_deg;
  }
}

INSTANTIATE_TEST_SUITE_P(Angles, DemObliqueValidation,
                         ::testing::Values(5.0, 15.0, 25.0, 35.0, 50.0, 65.0, 80.0));

// Below the sliding limit the rigid-body solution does not apply (the spring stores tangential
// energy), so the same impacts are checked against the contact model's own continuous solution,
// integrated independently: a sphere on a plane (R* = r, m* = m) in the x-z plane, with spin w about
// y, under the laws as documented (hertz_normal.hpp, tangential_spring.hpp):
//   delta = r - z, a = sqrt(r delta), S_n = 2 E* a, gamma_n = c sqrt(S_n m),
//   F_n = max(0, 4/3 E* a delta - gamma_n v_z),
//   S_t = 8 G* a, gamma_t = c sqrt(S_t m), v_t = v_x - w r, d xi / dt = v_t,
//   F_t = -S_t xi - gamma_t v_t, capped at mu F_n (xi then holds the cap: xi = -F_t / S_t),
//   m dv_x/dt = F_t, m dv_z/dt = F_n, (2/5 m r^2) dw/dt = -r F_t.
// Classic RK4 at 50 times the step of the run (20,000 steps per contact), the cap applied after
// each step as the discrete law applies it: halving its step changes the rebound by at most 4e-5
// of the incident speed.
struct ObliqueRebound {
  double vx, vz, rw;
};

ObliqueRebound oblique_oracle(double r, double m, double e_star, double g_star, double c, double mu,
                              double vx0, double vz0, int steps_per_contact, double t_contact) {
  const double h = t_contact / steps_per_contact, inertia = 0.4 * m * r * r;
  struct S {
    double z, vz, vx, w, xi;
  };
  // The contact forces and the tangential stiffness; true when F_t is at the Coulomb limit.
  auto forces = [&](const S& s, double& fn, double& ft, double& st) {
    const double delta = r - s.z;
    fn = ft = st = 0;
    if (delta <= 0) return false;
    const double a = std::sqrt(r * delta), sn = 2 * e_star * a;
    st = 8 * g_star * a;
    fn = std::max(0.0, 4.0 / 3.0 * e_star * a * delta - c * std::sqrt(sn * m) * s.vz);
    const double trial = -st * s.xi - c * std::sqrt(st * m) * (s.vx - s.w * r);
    ft = std::clamp(trial, -mu * fn, mu * fn);
    return std::fabs(trial) > mu * fn;
  };
  auto rhs = [&](const S& s) {
    double fn, ft, st;
    forces(s, fn, ft, st);
    return S{s.vz, fn / m, ft / m, -r * ft / inertia, r - s.z > 0 ? s.vx - s.w * r : 0.0};
  };
  auto axpy = [](const S& s, double k, const S& d) {
    return S{s.z + k * d.z, s.vz + k * d.vz, s.vx + k * d.vx, s.w + k * d.w, s.xi + k * d.xi};
  };
  S s{r, -vz0, vx0, 0, 0};
  bool touched = false;
  for (long k = 0; k < 100L * steps_per_contact; ++k) {
    const S k1 = rhs(s), k2 = rhs(axpy(s, 0.5 * h, k1)), k3 = rhs(axpy(s, 0.5 * h, k2));
    const S k4 = rhs(axpy(s, h, k3));
    s = axpy(s, h / 6, axpy(axpy(axpy(k1, 2, k2), 2, k3), 1, k4));
    if (r - s.z > 0) {
      touched = true;
      // The cap as the discrete law applies it: a spring beyond the Coulomb limit holds the limit.
      double fn, ft, st;
      if (forces(s, fn, ft, st)) s.xi = -ft / st;
    } else if (touched) {
      break;
    }
  }
  return {s.vx, s.vz, s.w * r};
}

TEST_P(DemObliqueValidation, ReboundFollowsTheContactModelsOwnSolution) {
  const double angle_deg = GetParam();
  const ObliqueImpact im = oblique_impact(angle_deg);
  const double r = im.r, speed = im.speed, mu = im.mu, vn = im.vn, vt = im.vt, m = im.m;
  const DemSystem& sys = *im.sys;
  const PairParams& pp = sys.pair(0, 0);
  const ObliqueRebound o =
      oblique_oracle(r, m, pp.e_star, pp.g_star, pp.damping_c, mu, vt, vn, 20000, im.t_contact);
  const auto& p = sys.particles();
  RecordProperty("vx_over_oracle", fmt::format("{:.6g}", p.v[0].x / o.vx));
  RecordProperty("rw_over_oracle", fmt::format("{:.6g}", p.w[0].y * r / o.rw));
  // Velocity Verlet at 400 steps per contact against the converged solution: measured within
  // 5.3e-4 of the incident speed in each component (largest: the spin at 25 deg, where the cap
  // switches between sticking and sliding within the contact, resolved to a step); the oracle's
  // own step changes it by 4e-5 at most. Bound 2e-3. Below the sliding limit the solution departs
  // from the rigid-body rolling values by 2.5% (v_x) and 6% (spin) at 5 deg, so this is the check
  // that holds the tangential law there.
  EXPECT_NEAR(p.v[0].x, o.vx, 2e-3 * speed) << angle_deg;
  EXPECT_NEAR(p.v[0].z, o.vz, 2e-3 * speed) << angle_deg;
  EXPECT_NEAR(p.w[0].y * r, o.rw, 2e-3 * speed) << angle_deg;
}

TEST(DemImpactValidation, SpheresOfDifferentSizeAndMaterialFollowHertz) {
  // Chung & Ooi tests 7-8 in spirit: aluminium alloy (E 7e10, nu 0.33, rho 2700) of R 0.01 m on
  // magnesium alloy (E 4e10, nu 0.35, rho 1800) of R 0.005 m; E* and R*, m* of the pair.
  const double r1 = 0.01, r2 = 0.005, v = 0.3;
  std::vector<MaterialSpec> mats{{"al", 2700, 7e10, 0.33, 1, 0, 0}, {"mg", 1800, 4e10, 0.35, 1, 0, 0}};
  const double m1 = 2700 * 4.0 / 3.0 * M_PI * r1 * r1 * r1, m2 = 1800 * 4.0 / 3.0 * M_PI * r2 * r2 * r2;
  const double es = 1.0 / ((1 - 0.33 * 0.33) / 7e10 + (1 - 0.35 * 0.35) / 4e10);
  const Hertz h(m1 * m2 / (m1 + m2), r1 * r2 / (r1 + r2), es, v);
  DemSystem sys(hertz_law(false, false), mats, {}, {}, {0, 0, 0}, 0.1 * r2, h.t_contact / 200);
  sys.add_particle(1, 0, r1, {0, 0, 0}, {v, 0, 0});
  sys.add_particle(2, 1, r2, {r1 + r2 + 1e-9, 0, 0}, {0, 0, 0});
  sys.compute_forces();
  const ImpactRecord rec = run_impact(sys, 100000, false);
  EXPECT_NEAR(rec.delta_max / h.delta_max, 1.0, 2e-4);
  EXPECT_NEAR(rec.f_max / h.f_max, 1.0, 4e-4);
  EXPECT_NEAR(rec.t_contact / h.t_contact, 1.0, 5e-3);
  // Elastic collision: momentum and energy give v1' = (m1 - m2)/(m1 + m2) v, v2' = 2 m1/(m1 + m2) v.
  const auto& p = sys.particles();
  EXPECT_NEAR(p.v[0].x, (m1 - m2) / (m1 + m2) * v, 1e-3 * v);
  EXPECT_NEAR(p.v[1].x, 2 * m1 / (m1 + m2) * v, 1e-3 * v);
}

TEST(DemRestitutionUnit, ScaledOdeReproducesKnownValues) {
  // Linear unclipped: e = exp(-pi zeta / sqrt(1 - zeta^2)) with c = 2 zeta (exact).
  const double e = restitution_of_damping(1.0, 2 * 0.2, false);
  EXPECT_NEAR(e, std::exp(-M_PI * 0.2 / std::sqrt(1 - 0.04)), 1e-7);
  // Round trip of the EXACT mapping.
  for (double target : {0.2, 0.5, 0.9})
    EXPECT_NEAR(restitution_of_damping(1.5, damping_for_restitution(1.5, target, true), true), target, 1e-9);
}

}  // namespace
}  // namespace qs::dem
