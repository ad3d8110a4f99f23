// dem_node behind the node SDK's hooks, without a transport: the fields it writes, and the
// external force it reads from the coupling (held over the window, acting from its start, each
// grain's through the spatial sort's reorders).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dem_node.hpp"
#include "run_helpers.hpp"
#include "vec3.hpp"

namespace qs::dem {
namespace {

const char* kScene = R"(
name: "one grain"
time { window_s: 1e-3 t_end_s: 1e-2 dem_substeps: 100 }
dem {
  launch { program: "dem_node" }
  materials { name: "sand" density_kg_per_m3: 2650 youngs_modulus_pa: 1e7 poisson_ratio: 0.3 restitution: 0.5 friction: 0.5 }
  insertion { lattice { origin_m { x: 0 y: 0 z: 0 } spacing_m: 2e-3 nx: 1 ny: 1 nz: 1 } size { monodisperse { diameter_m: 1e-3 } } }
  gravity { acceleration_m_per_s2 {} }
  output { no_vtk: true no_bulk: true }
}
)";

// The node of a scene, initialised for 1 ms windows of 100 steps up to 10 ms; f0: init's fields.
std::unique_ptr<Node> started_node(const qs::test::TempDir& dir, const char* scene, FieldSet& f0) {
  NodeArgs args;
  args.role = "dem";
  auto node = make_dem_node(args);
  ConfigureRequest request = configure_request_for(scene, "dem", dir / "scene.textproto");
  request.scene_dir = dir.path.string();
  node->configure(request);
  InitInfo init;
  init.t_end_s = 1e-2;
  init.window_s = 1e-3;
  init.dem_substeps = 100;
  init.output_dir = dir.path.string();
  f0 = node->init(init);
  return node;
}

TEST(DemNodeUnit, ExternalForceActsFromTheWindowStartAndOutputNamesTheReservedFields) {
  qs::test::TempDir dir;
  FieldSet f0;
  auto node = started_node(dir, kScene, f0);
  ASSERT_NE(f0.find("ids"), nullptr);
  ASSERT_NE(f0.find("positions"), nullptr);
  ASSERT_NE(f0.find("velocities"), nullptr);
  ASSERT_NE(f0.find("radii"), nullptr);
  EXPECT_EQ(f0.find("positions")->count, 1u);

  // F = 1e-6 N along x on a grain of m = 2650 pi/6 1e-9 kg, over one window T = 1e-3 s.
  FieldSet in;
  const double force[3] = {1e-6, 0, 0};
  in.add_f64("external_force", force, 3);
  AdvanceRequest r;
  r.window = 0;
  r.t_start_s = 0;
  r.t_end_s = 1e-3;
  r.substeps = 100;
  r.input = &in;
  const AdvanceResult res = node->advance(r);
  const double m = 2650 * M_PI / 6 * 1e-9, a = 1e-6 / m, T = 1e-3;
  const std::vector<double> x = res.output.find("positions")->to_f64();
  const std::vector<double> v = res.output.find("velocities")->to_f64();
  // Velocity Verlet integrates a constant force exactly: x = a T^2 / 2, v = a T (round-off over
  // 100 steps: 1e-12 relative).
  EXPECT_NEAR(x[0] / (0.5 * a * T * T), 1.0, 1e-12);
  EXPECT_NEAR(v[0] / (a * T), 1.0, 1e-12);
  EXPECT_EQ(x[1], 0.0);
  EXPECT_EQ(res.output.t_s, 1e-3);  // the coordinator's t_end, not the running sum of steps

  // Without the field the force is gone from the next window's start: the velocity stays.
  r.window = 1;
  r.t_start_s = 1e-3;
  r.t_end_s = 2e-3;
  r.input = nullptr;
  const AdvanceResult res2 = node->advance(r);
  EXPECT_NEAR(res2.output.find("velocities")->to_f64()[0] / (a * T), 1.0, 1e-12);
}

// The force is per grain, by the order of the ids the node sent last, and stays with its grain when
// the spatial sort reorders the grains during the window. Three grains 2 mm apart along x; grain 1
// is pushed 3 mm along +y within the window, past two cells, so the list builds sort it behind the
// others; grains 2 and 3 get small forces along x and z. Each must move by its own a T^2 / 2.
TEST(DemNodeUnit, ExternalForcesFollowTheirGrainsThroughReorders) {
  const std::string scene = std::string(kScene).replace(std::string(kScene).find("nx: 1"), 5, "nx: 3");
  qs::test::TempDir dir;
  FieldSet f0;
  auto node = started_node(dir, scene.c_str(), f0);
  const std::vector<std::int64_t> ids0 = f0.find("ids")->to_i64();
  ASSERT_EQ(ids0.size(), 3u);
  const double m = 2650 * M_PI / 6 * 1e-9, T = 1e-3;
  const std::map<std::int64_t, Vec3> accel{{1, {0, 6e3, 0}}, {2, {0.5, 0, 0}}, {3, {0, 0, -0.25}}};
  std::vector<double> force;
  std::map<std::int64_t, Vec3> x0;
  const std::vector<double> pos0 = f0.find("positions")->to_f64();
  for (std::size_t k = 0; k < ids0.size(); ++k) {
    const Vec3 a = accel.at(ids0[k]);
    force.insert(force.end(), {a.x * m, a.y * m, a.z * m});
    x0[ids0[k]] = {pos0[3 * k], pos0[3 * k + 1], pos0[3 * k + 2]};
  }
  FieldSet in;
  in.add_f64("external_force", force, 3);
  AdvanceRequest r;
  r.window = 0;
  r.t_start_s = 0;
  r.t_end_s = T;
  r.substeps = 100;
  r.input = &in;
  const AdvanceResult res = node->advance(r);
  const std::vector<std::int64_t> ids = res.output.find("ids")->to_i64();
  const std::vector<double> x = res.output.find("positions")->to_f64();
  EXPECT_NE(ids, ids0);  // the grains were reordered within the window
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const Vec3 d = Vec3{x[3 * k], x[3 * k + 1], x[3 * k + 2]} - x0.at(ids[k]);
    const Vec3 want = accel.at(ids[k]) * (0.5 * T * T);
    // Velocity Verlet integrates a constant force exactly (round-off: 1e-12 of the largest, 3 mm).
    EXPECT_NEAR(d.x, want.x, 3e-15) << ids[k];
    EXPECT_NEAR(d.y, want.y, 3e-15) << ids[k];
    EXPECT_NEAR(d.z, want.z, 3e-15) << ids[k];
  }
}

}  // namespace
}  // namespace qs::dem
