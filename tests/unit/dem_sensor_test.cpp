// Wall force sensors: the normal force of the grains on a wall, binned by radius or by position.
// A resting layer of grains on a floor: the binned forces add up to the layer's weight, and a
// grain lands in the bin of its contact point.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

#include "contact/hertz_normal.hpp"
#include "contact/mindlin_tangential.hpp"
#include "contact/none_models.hpp"
#include "system.hpp"
#include "walls/plane_wall.hpp"

namespace qs::dem {
namespace {

ContactLaw law() {
  ContactLaw l;
  l.normal = std::make_unique<HertzNormal>(false, false);
  l.tangential = std::make_unique<MindlinTangential>();
  l.rolling = std::make_unique<NoRolling>();
  return l;
}

DemSystem resting_layer(bool by_radius) {
  std::vector<MaterialSpec> mats{{"sand", 2650, 1e7, 0.3, 0.3, 0.5, 0}};
  std::vector<WallSpec> walls(1);
  walls[0].name = "floor";
  walls[0].shape = std::make_unique<PlaneWall>(Vec3{0, 0, 0}, Vec3{0, 0, 1});
  SensorSpec& s = walls[0].sensor;
  s.enabled = true;
  s.by_radius = by_radius;
  s.bins = 4;
  s.min_m = by_radius ? 0.0 : -0.004;
  s.max_m = 0.004;
  s.centre = {0, 0, 0};
  s.axis = {1, 0, 0};
  s.every_s = 1e-3;
  s.average_s = 0;
  const double r = 5e-4, dt = 8.9e-6;
  DemSystem sys(law(), mats, {}, std::move(walls), {0, 0, -9.81}, 0.25 * 2 * r, dt);
  // A row of 7 separated grains along x at x = -3 ... 3 mm, resting on the floor.
  for (int k = -3; k <= 3; ++k) sys.add_particle(k + 4, 0, r, {1e-3 * k, 0, r}, {0, 0, 0});
  sys.compute_forces();
  return sys;
}

TEST(WallSensorUnit, BinnedForcesAddUpToTheWeightOfARestingLayer) {
  for (bool by_radius : {true, false}) {
    DemSystem sys = resting_layer(by_radius);
    for (int k = 0; k < 20000; ++k) sys.step();  // 0.18 s: the grains come to rest
    const auto& samples = sys.sensor_samples()[0];
    ASSERT_FALSE(samples.empty());
    const auto& last = samples.back();
    const double total = std::accumulate(last.force.begin(), last.force.end(), 0.0);
    const double weight = 7 * sys.particles().mass[0] * 9.81;
    // At rest the floor carries the weight; the residual bounce (e = 0.3, 0.18 s) is < 1e-6 of it.
    EXPECT_NEAR(total / weight, 1.0, 1e-6) << by_radius;
    const double one = weight / 7;
    if (by_radius) {
      // Radii 0 | 1 | 2 | 3 mm in bins of 1 mm: the grain at 0 in bin 0; 1 mm is the edge of bins 0
      // and 1 (the floor contact point is at |x|, exactly on it: it goes to bin 1); 2 mm -> bin 2;
      // 3 mm -> bin 3. So 1, 2, 2, 2 grains.
      EXPECT_NEAR(last.force[0] / one, 1.0, 1e-6);
      EXPECT_NEAR(last.force[1] / one, 2.0, 1e-6);
      EXPECT_NEAR(last.force[2] / one, 2.0, 1e-6);
      EXPECT_NEAR(last.force[3] / one, 2.0, 1e-6);
    } else {
      // x in [-4, -2), [-2, 0), [0, 2), [2, 4) mm: grains at -3 | -2, -1 | 0, 1 | 2, 3.
      EXPECT_NEAR(last.force[0] / one, 1.0, 1e-6);
      EXPECT_NEAR(last.force[1] / one, 2.0, 1e-6);
      EXPECT_NEAR(last.force[2] / one, 2.0, 1e-6);
      EXPECT_NEAR(last.force[3] / one, 2.0, 1e-6);
    }
  }
}

// A restore undoes steps, and with them the samples those steps took: samples not yet taken by the
// caller (dem_node takes them at its probe times, which may be windows apart) must not survive a
// restore to an earlier time, or the repeated steps would add them a second time. A run with a
// save, an excursion and a restore gives the samples of a straight run, bit for bit.
TEST(WallSensorUnit, RestoreDropsTheSamplesOfTheUndoneSteps) {
  DemSystem straight = resting_layer(true), again = resting_layer(true);
  for (int k = 0; k < 1000; ++k) straight.step();
  for (int k = 0; k < 500; ++k) again.step();
  std::vector<std::uint8_t> state;
  again.save(state);
  const std::size_t kept = again.sensor_samples()[0].size();
  for (int k = 0; k < 500; ++k) again.step();  // the excursion takes samples of its own
  ASSERT_GT(again.sensor_samples()[0].size(), kept);
  const std::uint8_t* cur = state.data();
  again.restore(cur, state.data() + state.size());
  EXPECT_EQ(again.sensor_samples()[0].size(), kept);
  for (int k = 0; k < 500; ++k) again.step();
  const auto &a = straight.sensor_samples()[0], &b = again.sensor_samples()[0];
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GE(a.size(), 8u);  // every 1e-3 s over 8.9e-3 s
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].t_s, b[k].t_s) << k;
    EXPECT_EQ(a[k].force, b[k].force) << k;
  }
}

}  // namespace
}  // namespace qs::dem
