// The DEM system's machinery: the neighbour list finds every contact (against a brute-force
// O(N^2) search, through list rebuilds and spatial sorts) and holds each pair once, save/restore
// and reruns give the same bits, the springs cross list builds, Newton's third law conserves
// momentum (and what it does to angular momentum), a servo plate settles on its target force, a
// wall with a prescribed velocity moves exactly by it, and walls act only while active.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "contact/constant_rolling.hpp"
#include "contact/elastic_plastic_rolling.hpp"
#include "contact/hertz_normal.hpp"
#include "contact/mindlin_tangential.hpp"
#include "contact/none_models.hpp"
#include "system.hpp"
#include "walls/plane_wall.hpp"
#include "walls/rectangle_wall.hpp"
#include "dem_laws.hpp"

namespace qs::dem {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// Soft grains (E 1e7 Pa, rho 2500 kg/m^3, nu 0.3) of nominal radius 1 mm.
constexpr double kRho = 2500, kE = 1e7, kNu = 0.3, kR0 = 1e-3;

// Rayleigh time of a grain of radius r, s.
double rayleigh_time(double r) {
  return M_PI * r * std::sqrt(kRho / (kE / (2 * (1 + kNu)))) / (0.1631 * kNu + 0.8766);
}

using test::make_law;
using test::Rolling;
using test::Tangential;

// Six planes closing the box [0, l]^3.
std::vector<WallSpec> closed_box(double l) {
  std::vector<WallSpec> walls(6);
  const Vec3 lo{0, 0, 0}, hi{l, l, l};
  walls[0].shape = std::make_unique<PlaneWall>(lo, Vec3{0, 0, 1});
  walls[1].shape = std::make_unique<PlaneWall>(hi, Vec3{0, 0, -1});
  walls[2].shape = std::make_unique<PlaneWall>(lo, Vec3{1, 0, 0});
  walls[3].shape = std::make_unique<PlaneWall>(hi, Vec3{-1, 0, 0});
  walls[4].shape = std::make_unique<PlaneWall>(lo, Vec3{0, 1, 0});
  walls[5].shape = std::make_unique<PlaneWall>(hi, Vec3{0, -1, 0});
  return walls;
}

// A box of grains of mixed sizes (radii log-uniform in [0.5, 2] r0, a factor of 4) on a jittered
// lattice with random velocities and spins, gravity on: they fly, collide, and pile up on the
// floor, so that contacts open and close all the time and the lists are rebuilt every ~10 steps.
constexpr int kSide = 7;                     // 343 grains
constexpr double kPitch = 4.4 * kR0;         // lattice pitch: the largest grains do not overlap
constexpr double kBoxSide = kSide * kPitch;  // m
constexpr double kSkin = 0.1 * kR0;
double cloud_dt() {
  return 0.2 * rayleigh_time(0.5 * kR0);
}

std::unique_ptr<DemSystem> mixed_box(Tangential t, Rolling r, unsigned seed = 1, double restitution = 0.7) {
  std::vector<MaterialSpec> mats{{"grain", kRho, kE, kNu, restitution, 0.5, 0.1}};
  auto s = std::make_unique<DemSystem>(make_law(t, r), mats, std::vector<PairOverride>{},
                                       closed_box(kBoxSide), Vec3{0, 0, -9.81}, kSkin, cloud_dt());
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::int64_t id = 1;
  for (int k = 0; k < kSide; ++k)
    for (int j = 0; j < kSide; ++j)
      for (int i = 0; i < kSide; ++i) {
        const double rad = 0.5 * kR0 * std::pow(4.0, 0.5 * (u(rng) + 1));
        const Vec3 x{(i + 0.5) * kPitch + 0.1 * kR0 * u(rng), (j + 0.5) * kPitch + 0.1 * kR0 * u(rng),
                     (k + 0.5) * kPitch + 0.1 * kR0 * u(rng)};
        s->add_particle(id++, 0, rad, x, {0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng)});
        s->particles().w.back() = {300 * u(rng), 300 * u(rng), 300 * u(rng)};
      }
  s->compute_forces();
  return s;
}

// Touching pairs (by id, smaller first) and touching grain-wall pairs (id, wall).
using PairSet = std::set<std::pair<std::int64_t, std::int64_t>>;

void network_sets(DemSystem& s, PairSet& pairs, PairSet& walls) {
  const auto& p = s.particles();
  for (const ContactInfo& c : s.contact_network()) {
    if (c.j >= 0) {
      const auto a = p.id[c.i], b = p.id[c.j];
      pairs.insert({std::min(a, b), std::max(a, b)});
    } else {
      walls.insert({p.id[c.i], -1 - c.j});
    }
  }
}

void brute_force_sets(const DemSystem& s, PairSet& pairs, PairSet& walls) {
  const auto& p = s.particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double rs = p.radius[i] + p.radius[j];
      if (norm2(p.x[i] - p.x[j]) < rs * rs)
        pairs.insert({std::min(p.id[i], p.id[j]), std::max(p.id[i], p.id[j])});
    }
    for (std::size_t w = 0; w < s.walls().size(); ++w) {
      WallContact wc;
      if (s.walls()[w].shape->probe(p.x[i], p.radius[i], 0.0, wc) && wc.overlap > 0)
        walls.insert({p.id[i], static_cast<std::int64_t>(w)});
    }
  }
}

TEST(DemSystemUnit, NeighbourListFindsEveryContactThroughRebuildsAndSorts) {
  auto s = mixed_box(Tangential::kMindlin, Rolling::kTypeC);
  std::size_t checked_pairs = 0, checked_walls = 0;
  for (int check = 0; check < 15; ++check) {  // every 1200 steps over 0.16 s: falling, then a bed
    for (int k = 0; k < 1200; ++k) s->step();
    PairSet net_pairs, net_walls, bf_pairs, bf_walls;
    network_sets(*s, net_pairs, net_walls);
    brute_force_sets(*s, bf_pairs, bf_walls);
    // The same criterion on the same doubles (|x_i - x_j|^2 < (r_i + r_j)^2, the wall's probe):
    // the sets are equal exactly, not within a tolerance.
    EXPECT_EQ(net_pairs, bf_pairs) << "at step " << s->steps();
    EXPECT_EQ(net_walls, bf_walls) << "at step " << s->steps();
    checked_pairs += bf_pairs.size();
    checked_walls += bf_walls.size();
  }
  RecordProperty("pair_contacts_checked", static_cast<int>(checked_pairs));
  RecordProperty("wall_contacts_checked", static_cast<int>(checked_walls));
  RecordProperty("neighbour_builds", static_cast<int>(s->neighbour_builds()));
  RecordProperty("reorders", static_cast<int>(s->reorders()));
  // The test means something only if the lists were rebuilt and the grains resorted many times
  // and there were contacts to find.
  EXPECT_GT(s->neighbour_builds(), 50u);
  EXPECT_GT(s->reorders(), 50u);
  EXPECT_GT(checked_pairs, 1000u);
  EXPECT_GT(checked_walls, 100u);
}

// The list itself, not only the contacts: a build holds each pair closer than r_i + r_j + skin
// exactly once. Clouds of grains of mixed sizes (radii 0.5 to 2 r0) straddling the origin (negative
// cell coordinates) and, in the sparse cloud, spread over ~60,000 cells for 3000 grains: the
// hashed table has 8192 buckets, so cells share buckets and the search must visit a shared one
// once. Counts are compared with an O(N^2) count on the same doubles: equal, not close.
TEST(DemSystemUnit, NeighbourListHoldsEachPairWithinTheSkinOnce) {
  std::vector<MaterialSpec> mats{{"grain", kRho, kE, kNu, 0.7, 0.5, 0.0}};
  for (const double half_side : {8 * kR0, 80 * kR0}) {  // dense (overlapping), sparse
    DemSystem s(make_law(Tangential::kMindlin, Rolling::kNone), mats, {}, {}, Vec3{}, kSkin, cloud_dt());
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int k = 0; k < 3000; ++k)
      s.add_particle(k + 1, 0, 0.5 * kR0 * std::pow(4.0, 0.5 * (u(rng) + 1)),
                     {half_side * u(rng), half_side * u(rng), half_side * u(rng)}, {});
    s.compute_forces();  // builds the lists at these positions (and sorts the grains)
    const Particles& p = s.particles();
    std::size_t within = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
      for (std::size_t j = 0; j < i; ++j) {
        const double cut = p.radius[i] + p.radius[j] + kSkin;
        within += norm2(p.x[i] - p.x[j]) < cut * cut ? 1 : 0;
      }
    EXPECT_EQ(s.list_pairs(), within) << "cloud of half side " << half_side;
    // The cloud has pairs to find, and the grains were sorted.
    EXPECT_GT(within, half_side < 10 * kR0 ? 20000u : 50u);
    EXPECT_EQ(s.reorders(), 1u);
  }
}

// The step's time breakdown (the node's dem.phase_* metrics): each part that did work has counted
// some time, the parts without work none, and the parts never add up to more than the steps took.
// (Only orderings of the clock are checked, not speeds: timing belongs in bench/.)
TEST(DemSystemUnit, StepTimesCoverTheStepsParts) {
  auto s = mixed_box(Tangential::kMindlin, Rolling::kTypeC);
  const StepTimes before = s->step_times();
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 2000; ++k) s->step();
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const StepTimes& t = s->step_times();
  EXPECT_GT(s->neighbour_builds(), 10u);  // the cloud rebuilds every ~10 steps, and has contacts:
  EXPECT_GT(t.integrate, before.integrate);
  EXPECT_GT(t.neighbour, before.neighbour);
  EXPECT_GT(t.pairs, before.pairs);
  EXPECT_GT(t.walls, before.walls);
  EXPECT_EQ(t.fluid, 0.0) << "a dry scene";
  const double sum = (t.integrate - before.integrate) + (t.neighbour - before.neighbour) +
                     (t.pairs - before.pairs) + (t.walls - before.walls);
  EXPECT_LE(sum, elapsed);
  // The contact network is output: re-evaluating it leaves the times as they were.
  const StepTimes kept = s->step_times();
  (void)s->contact_network();
  EXPECT_EQ(s->step_times().pairs, kept.pairs);
  EXPECT_EQ(s->step_times().neighbour, kept.neighbour);
}

// Bit-for-bit comparison of two systems' grains, matched by id (the spatial sort reorders them).
testing::AssertionResult same_bits(const DemSystem& a, const DemSystem& b) {
  const auto &pa = a.particles(), &pb = b.particles();
  if (pa.size() != pb.size())
    return testing::AssertionFailure() << pa.size() << " vs " << pb.size() << " grains";
  std::map<std::int64_t, std::size_t> where;
  for (std::size_t i = 0; i < pb.size(); ++i) where[pb.id[i]] = i;
  std::size_t differ = 0;
  std::int64_t first = 0;
  for (std::size_t i = 0; i < pa.size(); ++i) {
    const auto it = where.find(pa.id[i]);
    if (it == where.end()) return testing::AssertionFailure() << "id " << pa.id[i] << " missing";
    const std::size_t j = it->second;
    if (std::memcmp(&pa.x[i], &pb.x[j], sizeof(Vec3)) != 0 ||
        std::memcmp(&pa.v[i], &pb.v[j], sizeof(Vec3)) != 0 ||
        std::memcmp(&pa.w[i], &pb.w[j], sizeof(Vec3)) != 0) {
      if (differ++ == 0) first = pa.id[i];
    }
  }
  if (differ == 0) return testing::AssertionSuccess();
  return testing::AssertionFailure() << differ << " grains differ, the first id " << first;
}

TEST(DemSystemUnit, RestoredSystemContinuesBitForBit) {
  // Friction and type C rolling on, so the tangential and rolling springs' history is part of
  // the state; 1500 steps first so that the bed has formed and many contacts carry history.
  auto a = mixed_box(Tangential::kMindlin, Rolling::kTypeC);
  for (int k = 0; k < 1500; ++k) a->step();
  std::vector<std::uint8_t> bytes;
  a->save(bytes);
  auto b = mixed_box(Tangential::kMindlin, Rolling::kTypeC, 99);  // built the same way (other grains)
  const std::uint8_t* cur = bytes.data();
  b->restore(cur, bytes.data() + bytes.size());
  EXPECT_EQ(cur, bytes.data() + bytes.size());
  // The state holds the forces of its last step: b steps on without re-evaluating them.
  ASSERT_TRUE(same_bits(*a, *b));
  const auto builds = a->neighbour_builds(), reorders = a->reorders();
  for (int k = 0; k < 500; ++k) {
    a->step();
    b->step();
  }
  EXPECT_TRUE(same_bits(*a, *b));
  EXPECT_EQ(a->time(), b->time());
  // Rebuilds and spatial sorts happened in the 500 steps (every ~10 steps here).
  EXPECT_GT(a->neighbour_builds(), builds + 10);
  EXPECT_GT(a->reorders(), reorders + 10);
  EXPECT_EQ(a->neighbour_builds(), b->neighbour_builds());
}

TEST(DemSystemUnit, SameSceneRunTwiceGivesTheSameBits) {
  auto a = mixed_box(Tangential::kMindlin, Rolling::kTypeC);
  auto b = mixed_box(Tangential::kMindlin, Rolling::kTypeC);
  for (int k = 0; k < 2000; ++k) {
    a->step();
    b->step();
  }
  // Not only by id: the same run sorts the grains the same way, so the arrays are equal as bytes.
  const auto &pa = a->particles(), &pb = b->particles();
  ASSERT_EQ(pa.size(), pb.size());
  EXPECT_EQ(pa.id, pb.id);
  EXPECT_EQ(std::memcmp(pa.x.data(), pb.x.data(), pa.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(pa.v.data(), pb.v.data(), pa.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(pa.w.data(), pb.w.data(), pa.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(pa.f.data(), pb.f.data(), pa.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(pa.t.data(), pb.t.data(), pa.size() * sizeof(Vec3)), 0);
  EXPECT_GT(a->reorders(), 10u);
}

// A free cloud (no walls, no gravity) of 216 grains of mixed sizes (or all of radius r0) on a
// lattice centred on the origin, with random velocities (components up to 0.3 m/s) plus a
// converging 30/s times the position, and random spins: they crowd together, collide (21000
// contact-steps over the 3000 steps) and fly apart.
std::unique_ptr<DemSystem> free_cloud(Tangential t, Rolling r, bool equal_radii, double restitution,
                                      double skin = kSkin) {
  std::vector<MaterialSpec> mats{{"grain", kRho, kE, kNu, restitution, 0.5, 0.1}};
  auto s = std::make_unique<DemSystem>(make_law(t, r), mats, std::vector<PairOverride>{},
                                       std::vector<WallSpec>{}, Vec3{0, 0, 0}, skin, cloud_dt());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  const int n = 6;
  std::int64_t id = 1;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double rad = equal_radii ? kR0 : 0.5 * kR0 * std::pow(4.0, 0.5 * (u(rng) + 1));
        const Vec3 x{(i - 0.5 * (n - 1)) * kPitch, (j - 0.5 * (n - 1)) * kPitch,
                     (k - 0.5 * (n - 1)) * kPitch};
        s->add_particle(id++, 0, rad, x, Vec3{0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng)} - x * 30.0);
        s->particles().w.back() = {300 * u(rng), 300 * u(rng), 300 * u(rng)};
      }
  s->compute_forces();
  return s;
}

struct Momenta {
  Vec3 p, l;                // sum m v; sum x cross m v + I w (about the origin)
  double p_scale, l_scale;  // sum m |v|; sum m |x| |v| + I |w| (the round-off scales)
};

Momenta momenta(const DemSystem& s) {
  const auto& p = s.particles();
  Momenta m{};
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double inertia = 1.0 / p.inv_inertia[i];
    m.p += p.v[i] * p.mass[i];
    m.l += cross(p.x[i], p.v[i] * p.mass[i]) + p.w[i] * inertia;
    m.p_scale += p.mass[i] * norm(p.v[i]);
    m.l_scale += p.mass[i] * norm(p.x[i]) * norm(p.v[i]) + inertia * norm(p.w[i]);
  }
  return m;
}

// Runs a free cloud for `steps` and returns the momenta before and after, and the bound on the
// change of angular momentum that the tangential forces' lever arms allow (see below): the sum
// over the force evaluations, trapezoidal as Verlet's two half-kicks apply them, of dt times
// sum over contacts of delta mu F_n.
struct CloudRun {
  Momenta before, after;
  double p_scale = 0, l_scale = 0;  // the largest round-off scales over the run
  double lever_bound = 0;           // N m s
  std::size_t contact_steps = 0;
};

CloudRun run_cloud(DemSystem& s, int steps, double mu) {
  CloudRun r;
  r.before = momenta(s);
  r.p_scale = r.before.p_scale;
  r.l_scale = r.before.l_scale;
  auto lever = [&] {
    double b = 0;
    for (const ContactInfo& c : s.contact_network()) {
      b += c.overlap * mu * c.fn;
      ++r.contact_steps;
    }
    return b * s.dt();
  };
  r.lever_bound = 0.5 * lever();
  for (int k = 0; k < steps; ++k) {
    s.step();
    r.lever_bound += (k == steps - 1 ? 0.5 : 1.0) * lever();
    const Momenta m = momenta(s);
    r.p_scale = std::max(r.p_scale, m.p_scale);
    r.l_scale = std::max(r.l_scale, m.l_scale);
  }
  r.after = momenta(s);
  return r;
}

// Round-off: each step rounds each grain's velocity twice (the half-kicks) and its position once,
// and each contact's force is added to two grains' sums, each rounding at most ~eps of the value
// it lands in; the impulses per step are far below sum m |v|. So the momentum moves by at most
// ~4 eps sum m |v| per step (worst case, all errors of one sign), and computing it adds N eps.
// Angular momentum the same, on the scale sum m |x| |v| + I |w|.
constexpr int kCloudSteps = 3000;  // 7 touching contacts per step on average, 21000 in all
double roundoff_bound(std::size_t n) {
  return (4.0 * kCloudSteps + static_cast<double>(n)) * kEps;
}

TEST(DemSystemUnit, FreeCloudConservesMomentumToRoundOff) {
  // Friction (Mindlin, mu 0.5, with its dashpot: e = 0.7) and type C rolling resistance on:
  // every contact force and dashpot acts on both grains with opposite signs (Newton's third law).
  auto s = free_cloud(Tangential::kMindlin, Rolling::kTypeC, false, 0.7);
  const CloudRun r = run_cloud(*s, kCloudSteps, 0.5);
  const double dp = norm(r.after.p - r.before.p) / r.p_scale;
  RecordProperty("relative_momentum_change", fmt::format("{:.3g}", dp));
  RecordProperty("contact_steps", static_cast<int>(r.contact_steps));
  EXPECT_GT(r.contact_steps, 10000u);
  EXPECT_LT(dp, roundoff_bound(s->particles().size()));  // 2.7e-12; measured 2e-16
}

// The springs' history crosses list builds and reorders: each build carries a touching pair's
// tangential and rolling springs to the new list, flipping their sign when the pair's order flips.
// The same colliding cloud with a skin 100 times as large (a handful of builds, against one every
// few steps) computes the same forces in another order, so the two runs differ only by round-off,
// which the collisions amplify. A spring lost or misfiled at a build would change the grains'
// paths by far more.
TEST(DemSystemUnit, SpringsSurviveListBuildsAndReorders) {
  auto a = free_cloud(Tangential::kMindlin, Rolling::kTypeC, false, 0.7);
  auto b = free_cloud(Tangential::kMindlin, Rolling::kTypeC, false, 0.7, 100 * kSkin);
  for (int k = 0; k < kCloudSteps; ++k) a->step(), b->step();
  EXPECT_GT(a->neighbour_builds(), 200u);
  EXPECT_GT(a->reorders(), 100u);
  EXPECT_LT(b->neighbour_builds(), 20u);
  std::map<std::int64_t, std::size_t> at;
  for (std::size_t i = 0; i < b->particles().size(); ++i) at[b->particles().id[i]] = i;
  double dx = 0, dw = 0;
  const auto &pa = a->particles(), &pb = b->particles();
  for (std::size_t i = 0; i < pa.size(); ++i) {
    const std::size_t j = at.at(pa.id[i]);
    dx = std::max(dx, norm(pa.x[i] - pb.x[j]) / kR0);
    dw = std::max(dw, norm(pa.w[i] - pb.w[j]) / (norm(pa.w[i]) + norm(pb.w[j])));
  }
  RecordProperty("max_position_difference_over_r0", fmt::format("{:.3g}", dx));
  RecordProperty("max_relative_spin_difference", fmt::format("{:.3g}", dw));
  // Measured 2.7e-10 r0 and 4.4e-10 (round-off grown by the collisions). With the springs zeroed at
  // each build the paths differ by 8.3 r0 and the spins by 1.0; with the sign flip left out, by
  // 3.3 r0 and 1.0. The bound lies between, 3000 times above the round-off.
  EXPECT_LT(dx, 1e-6);
  EXPECT_LT(dw, 1e-6);
}

// Angular momentum. Normal forces are central, and a rolling torque acts on the two grains with
// opposite signs: both conserve sum x cross m v + I w. The tangential force F_t (on i; -F_t on j)
// gives the torques -r_i n cross F_t on i and -r_j n cross F_t on j (the contact point at each
// grain's full radius, as LAMMPS' classic gran/* pair styles do), while the forces' moment
// about the origin is (x_i - x_j) cross F_t = (r_i + r_j - delta) n cross F_t: the pair's total
// torque is -delta n cross F_t, for equal radii as for unequal ones. The lever arms add up to the
// centre distance only without overlap; so angular momentum changes by up to sum delta |F_t| dt
// <= sum delta mu F_n dt per step (the bound run_cloud sums; exact in Verlet, whose half-kicks
// change L by dt/2 times the total torque and whose drift leaves it alone). It would be conserved
// with lever arms r_i - delta/2 and r_j - delta/2 (LAMMPS' pair granular, granular_model.cpp), and
// the contact velocity taken with the same arms.
TEST(DemSystemUnit, FreeCloudAngularMomentumChangesOnlyByTheOverlapLeverArm) {
  // e = 1: the normal force is then a function of the overlap alone, so the F_n that
  // contact_network() re-evaluates is the one the step used, and |F_t| <= mu F_n holds exactly.
  for (bool equal : {false, true}) {
    auto s = free_cloud(Tangential::kMindlin, Rolling::kTypeC, equal, 1.0);
    const CloudRun r = run_cloud(*s, kCloudSteps, 0.5);
    const double dl = norm(r.after.l - r.before.l);
    const double slack = roundoff_bound(s->particles().size()) * r.l_scale;
    RecordProperty(equal ? "equal_radii_dl_over_bound" : "mixed_radii_dl_over_bound",
                   fmt::format("{:.3g}", dl / r.lever_bound));
    RecordProperty(equal ? "equal_radii_dl_over_l_scale" : "mixed_radii_dl_over_l_scale",
                   fmt::format("{:.3g}", dl / r.l_scale));
    // Measured: |dL| = 0.016 (mixed) and 0.012 (equal radii) of the bound: the torques of the
    // contacts point every way and partly cancel. Not conserved to round-off: |dL| is 5.0e-5 and
    // 3.1e-5 of sum m |x| |v| + I |w|, 1e10 times the round-off of the frictionless cloud below.
    EXPECT_LE(dl, r.lever_bound + slack) << (equal ? "equal radii" : "mixed radii");
    EXPECT_GT(r.contact_steps, 10000u);
  }
}

TEST(DemSystemUnit, FrictionlessCloudWithRollingResistanceConservesAngularMomentum) {
  // No tangential force: only central normal forces (with their dashpot, e = 0.7) and the
  // constant rolling torques, equal and opposite: L is conserved to round-off.
  auto s = free_cloud(Tangential::kNone, Rolling::kConstant, false, 0.7);
  const double spin_energy = s->stats(false).kinetic_rotational;
  const CloudRun r = run_cloud(*s, kCloudSteps, 0.0);
  const double dl = norm(r.after.l - r.before.l) / r.l_scale;
  const double dp = norm(r.after.p - r.before.p) / r.p_scale;
  RecordProperty("relative_angular_momentum_change", fmt::format("{:.3g}", dl));
  EXPECT_LT(dl, roundoff_bound(s->particles().size()));  // 2.7e-12; measured 6e-15
  EXPECT_LT(dp, roundoff_bound(s->particles().size()));
  EXPECT_GT(r.contact_steps, 10000u);
  // The rolling torques did act (nothing else changes a spin here): they took out part of the
  // spins' energy (measured 27%; bound at least 1%).
  const double spin_left = s->stats(false).kinetic_rotational / spin_energy;
  RecordProperty("spin_energy_left", fmt::format("{:.3g}", spin_left));
  EXPECT_LT(spin_left, 0.99);
}

// A bed of 150 grains (radii 0.8..1.0 mm, e 0.3, mu 0.5) falling from a 5 x 5 x 6 lattice of
// pitch 2.1 mm onto a floor between side walls 10.5 mm apart, with an extra wall (a servo plate or
// a piston) given by the caller.
constexpr int kBedSide = 5, kBedLayers = 6;
constexpr double kBedPitch = 2.1 * kR0, kBedBox = kBedSide * kBedPitch;
double bed_dt() {
  return 0.2 * rayleigh_time(0.8 * kR0);
}

// With `box` the x sides are walls at 0 and at the lattice's end; otherwise the bed lies in a
// channel closed at x = 2 x the lattice's length (the caller's wall closes x = 0).
std::unique_ptr<DemSystem> bed_with(WallSpec extra, double dt, bool box) {
  std::vector<MaterialSpec> mats{{"grain", kRho, kE, kNu, 0.3, 0.5, 0.0}};
  std::vector<WallSpec> walls(box ? 5 : 4);
  walls[0].shape = std::make_unique<PlaneWall>(Vec3{0, 0, 0}, Vec3{0, 0, 1});
  walls[1].shape = std::make_unique<PlaneWall>(Vec3{0, 0, 0}, Vec3{0, 1, 0});
  walls[2].shape = std::make_unique<PlaneWall>(Vec3{0, kBedBox, 0}, Vec3{0, -1, 0});
  if (box) {
    walls[3].shape = std::make_unique<PlaneWall>(Vec3{0, 0, 0}, Vec3{1, 0, 0});
    walls[4].shape = std::make_unique<PlaneWall>(Vec3{kBedBox, 0, 0}, Vec3{-1, 0, 0});
  } else {
    walls[3].shape = std::make_unique<PlaneWall>(Vec3{2 * kBedBox, 0, 0}, Vec3{-1, 0, 0});
  }
  walls.push_back(std::move(extra));
  auto s = std::make_unique<DemSystem>(make_law(Tangential::kMindlin, Rolling::kNone), mats,
                                       std::vector<PairOverride>{}, std::move(walls), Vec3{0, 0, -9.81},
                                       0.2 * kR0, dt);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::int64_t id = 1;
  for (int k = 0; k < kBedLayers; ++k)
    for (int j = 0; j < kBedSide; ++j)
      for (int i = 0; i < kBedSide; ++i)
        s->add_particle(id++, 0, 0.9 * kR0 + 0.1 * kR0 * u(rng),
                        {(i + 0.5) * kBedPitch, (j + 0.5) * kBedPitch, (k + 0.5) * kBedPitch},
                        {0.05 * u(rng), 0.05 * u(rng), 0.05 * u(rng)});
  s->compute_forces();
  return s;
}

TEST(DemSystemUnit, ServoPlateSettlesWhereTheGrainsPushWithTheTargetForce) {
  // A plate covering the box's top, normal down into the grains, held above the lattice while the
  // bed settles (0.1 s), then pushed down with 0.05 N (~4.5 times the bed's weight, 780 Pa).
  const double target = 0.05, mass = 1e-3, damping = 1.0;
  WallSpec plate;
  plate.name = "plate";
  plate.shape =
      std::make_unique<RectangleWall>(Vec3{0.5 * kBedBox, 0.5 * kBedBox, (kBedLayers + 0.5) * kBedPitch},
                                      Vec3{0, 0, -1}, Vec3{1, 0, 0}, 0.5 * kBedBox, 0.5 * kBedBox);
  plate.servo = {true, target, mass, damping, 0.1};
  auto s = bed_with(std::move(plate), bed_dt(), true);
  const std::size_t w = s->walls().size() - 1;
  // The grains' push on the plate along its normal, as the servo sees it.
  auto push = [&] { return -dot(s->wall_force()[w], Vec3{0, 0, -1}); };
  const double t_end = 0.3, window = 0.05;
  double sum = 0, max_dev = 0, z0 = 0;
  long n = 0;
  while (s->time() < t_end) {
    s->step();
    if (s->time() >= t_end - window) {
      if (n == 0) z0 = s->wall_displacement()[w].z;
      sum += push();
      max_dev = std::max(max_dev, std::fabs(push() - target));
      ++n;
    }
  }
  const double mean = sum / static_cast<double>(n);
  const double dz = s->wall_displacement()[w].z - z0;
  RecordProperty("mean_push_over_target", fmt::format("{:.6g}", mean / target));
  RecordProperty("max_push_deviation_over_target", fmt::format("{:.3g}", max_dev / target));
  RecordProperty("plate_travel_m", fmt::format("{:.4g}", s->wall_displacement()[w].z));
  RecordProperty("plate_motion_in_window_m", fmt::format("{:.3g}", dz));
  // It came down onto the bed (a lattice gap of ~1 mm or more), and stays there.
  EXPECT_LT(s->wall_displacement()[w].z, -0.5 * kR0);
  // The plate's equation over the window: sum over steps of dt (p A - F - c v) = m (v_end - v_0),
  // so mean F = p A - c dz / T - m dv / T. Settled, the plate moves dz = 1.7e-8 m in T = 0.05 s
  // (bound 1e-6 m): c dz / T = 3.5e-7 N, 7e-6 of the target, and m dv / T of the same order
  // (measured: the mean push is 2e-5 off the target). Bound 1e-3 of the target, 50 times that.
  EXPECT_LT(std::fabs(dz), 1e-3 * kR0);
  EXPECT_NEAR(mean / target, 1.0, 1e-3);
  // Step by step the push fluctuates with the grains' creep and the plate's residual ringing
  // (measured 0.25% of the target at most); bound 2%.
  EXPECT_LT(max_dev / target, 2e-2);
}

// A load step ramped over step_ramp_s (the dense-bed consolidation of configs/stability/): the
// target holds the preload before step_at_s, rises linearly, and holds preload + step after; with
// no ramp it steps at once. Exact values at the ends and the middle of the ramp.
TEST(DemSystemUnit, ServoLoadStepRampsLinearly) {
  ServoSpec s;
  s.force_n = 2.0, s.step_force_n = 0.1, s.step_at_s = 1.0, s.step_ramp_s = 0.01;
  EXPECT_EQ(s.target_n(0.999), 2.0);
  EXPECT_EQ(s.target_n(1.0), 2.0);
  EXPECT_NEAR(s.target_n(1.005), 2.05, 1e-15);
  EXPECT_EQ(s.target_n(1.01), 2.1);
  EXPECT_EQ(s.target_n(5.0), 2.1);
  s.step_ramp_s = 0;
  EXPECT_EQ(s.target_n(0.999), 2.0);
  EXPECT_EQ(s.target_n(1.0), 2.1);
}

TEST(DemSystemUnit, WallWithPrescribedVelocityMovesExactlyByItAndPushesTheGrains) {
  // A piston: a plane at x = 0 facing +x moving at 1/16 m/s into a bed that falls and spreads in
  // a channel (floor, two sides, closed 21 mm ahead). With a step of 2^-17 s and a speed of
  // 2^-4 m/s, each step's displacement 2^-21 m and the time are exact binary fractions, and so
  // are their sums: the displacement must equal velocity * time exactly, not to a tolerance,
  // whatever the grains push back. (With other values each of the n steps rounds, and the
  // displacement would differ from v t by up to ~n eps v t.)
  const double v = 0.0625, dt = std::ldexp(1.0, -17);  // 7.6e-6 s = 0.11 t_R of the smallest grain
  auto piston_bed = [&](double speed) {
    WallSpec piston;
    piston.name = "piston";
    piston.shape = std::make_unique<PlaneWall>(Vec3{0, 0, 0}, Vec3{1, 0, 0});
    piston.velocity = {speed, 0, 0};
    return bed_with(std::move(piston), dt, false);
  };
  auto s = piston_bed(v), still = piston_bed(0);
  const std::size_t w = s->walls().size() - 1;
  const auto& p = s->particles();
  double max_push = 0, min_gap = 1;
  for (int k = 0; k < 16384; ++k) {  // 0.125 s: the piston travels 7.8 mm, 3.7 lattice pitches
    s->step();
    still->step();
    max_push = std::max(max_push, -s->wall_force()[w].x);
    const double xp = s->walls()[w].shape->origin().x;
    for (std::size_t i = 0; i < p.size(); ++i) min_gap = std::min(min_gap, (p.x[i].x - xp) / p.radius[i]);
  }
  const Vec3 d = s->wall_displacement()[w];
  EXPECT_EQ(d.x, v * s->time());
  EXPECT_EQ(d.y, 0.0);
  EXPECT_EQ(d.z, 0.0);
  EXPECT_EQ(s->walls()[w].shape->origin().x, v * s->time());  // the shape moved with it
  auto centre_x = [](const DemSystem& sys) {
    double c = 0;
    for (const auto& x : sys.particles().x) c += x.x / static_cast<double>(sys.particles().size());
    return c;
  };
  const double pushed = centre_x(*s) - centre_x(*still);
  RecordProperty("piston_travel_m", fmt::format("{:.6g}", d.x));
  RecordProperty("centre_of_mass_pushed_m", fmt::format("{:.4g}", pushed));
  RecordProperty("max_push_n", fmt::format("{:.3g}", max_push));
  RecordProperty("min_centre_gap_over_radius", fmt::format("{:.3g}", min_gap));
  // It pushed: the grains pushed back on it, and their centre of mass is ahead of where it is
  // with a still piston by a good part of the piston's travel (the grains it swept, ~1/3 of the
  // bed, moved by up to its travel; the ones ahead of them by less).
  EXPECT_GT(max_push, 0.0);
  EXPECT_GT(pushed, 0.2 * d.x);
  // No grain is left behind it: every centre stays in front, at most a small overlap into it
  // (measured 3.3% of r, the Hertz overlap under the push; bound 10%).
  EXPECT_GT(min_gap, 0.9);
}

// A hopper's opening: a lid that is there until it opens (active_until_s), and walls that are not
// there until later (active_from_s). A grain rests on the lid; once the lid opens it falls freely
// (velocity Verlet is exact for a constant force: z = z0 + v0 t - g t^2 / 2 to round-off),
// through a plane at the lid's place that closes only at 1 s, and lands on a floor 12 mm down that
// closed at 0.05 s, before the grain got there (at ~0.068 s).
TEST(DemSystemUnit, WallsActOnlyWhileTheyAreActive) {
  const double r = 5e-4, dt = 0.2 * rayleigh_time(r), g = 9.81;
  const double t_open = 0.02, t_floor = 0.05, z_floor = -0.012;
  std::vector<WallSpec> walls(3);
  walls[0].name = "lid";
  walls[0].shape = std::make_unique<PlaneWall>(Vec3{0, 0, 0}, Vec3{0, 0, 1});
  walls[0].active_until_s = t_open;
  walls[1].name = "late";  // the same plane, active from 1 s: not during this test
  walls[1].shape = std::make_unique<PlaneWall>(Vec3{0, 0, 0}, Vec3{0, 0, 1});
  walls[1].active_from_s = 1.0;
  walls[2].name = "floor";
  walls[2].shape = std::make_unique<PlaneWall>(Vec3{0, 0, z_floor}, Vec3{0, 0, 1});
  walls[2].active_from_s = t_floor;
  std::vector<MaterialSpec> mats{{"grain", kRho, kE, kNu, 0.3, 0.5, 0.0}};
  DemSystem s(make_law(Tangential::kMindlin, Rolling::kNone), mats, {}, std::move(walls), Vec3{0, 0, -g},
              kSkin, dt);
  s.add_particle(1, 0, r, {0, 0, r}, {});
  s.compute_forces();
  const auto& p = s.particles();
  while (s.time() + 0.5 * dt < t_open) {
    s.step();
    EXPECT_EQ(s.wall_force()[1].z, 0.0);  // the grain touches the inactive plane the whole time
  }
  // On the lid: at rest, its centre within the Hertz overlap of r above it, pressing on it (the
  // wall force is the grains' force on the wall).
  EXPECT_NEAR(p.x[0].z, r, 0.01 * r);
  EXPECT_LT(std::fabs(p.v[0].z), 1e-4);
  EXPECT_NEAR(s.wall_force()[0].z, -p.mass[0] * g, 1e-3 * p.mass[0] * g);
  const double z1 = p.x[0].z, v1 = p.v[0].z, f1 = p.f[0].z, t1 = s.time();
  const std::uint64_t builds = s.neighbour_builds();
  while (s.time() + 0.5 * dt < t_floor) {
    s.step();
    for (int w = 0; w < 3; ++w) EXPECT_EQ(s.wall_force()[w].z, 0.0) << w;
  }
  EXPECT_GT(s.neighbour_builds(), builds);  // the lid's opening rebuilt the wall list
  // The first step after the opening starts with a half-kick by the force of the last step with
  // the lid (velocity Verlet); from its end on, gravity alone.
  const double u = v1 + 0.5 * dt * f1 / p.mass[0], za = z1 + u * dt, va = u - 0.5 * g * dt;
  const double tau = s.time() - t1 - dt;
  EXPECT_NEAR(p.x[0].z, za + va * tau - 0.5 * g * tau * tau, 1e-12);
  EXPECT_LT(p.x[0].z, -r);  // through the plane that is not there yet
  // 0.35 s more: it lands at ~0.068 s and settles.
  for (int k = 0; k < 40000; ++k) s.step();
  EXPECT_NEAR(p.x[0].z, z_floor + r, 0.01 * r);
  EXPECT_NEAR(s.wall_force()[2].z, -p.mass[0] * g, 1e-3 * p.mass[0] * g);
  EXPECT_EQ(s.wall_force()[1].z, 0.0);
}

}  // namespace
}  // namespace qs::dem
