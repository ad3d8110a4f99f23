// lammps_dem_node's translation of its settings into LAMMPS commands (lammps_dem_node/src/plan.cpp):
// the tsuji coefficient that gives a damping constant, the wall modulus that gives E*, ids, and
// refusals at file:line:col. Physics against dem_node: lammps_node_test.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>

#include "plan.hpp"
#include "quicksand/closures/restitution.hpp"
#include "quicksand/error.hpp"
#include "run_helpers.hpp"

namespace qs::lmp {
namespace {

Plan plan_of(const std::string& text, const std::string& dir = "/tmp") {
  cfg::LammpsSettings s;
  SourceMap map;
  parse_textproto(text, "test.textproto", &s, &map);
  return make_plan(s, map, dir, 1e-3, 100, true);
}

const std::string kBase = R"(
materials { name: "sand" density_kg_per_m3: 2650 youngs_modulus_pa: 1e7 poisson_ratio: 0.3 restitution: 0.5 friction: 0.5 }
materials { name: "steel" density_kg_per_m3: 7800 youngs_modulus_pa: 2e8 poisson_ratio: 0.25 restitution: 0.8 friction: 0.3 }
contact { normal { hertz {} } tangential { mindlin {} } }
insertion { size { monodisperse { diameter_m: 0.001 } } lattice { origin_m { x: 0.005 y: 0.005 z: 0.005 } spacing_m: 0.0011 nx: 3 ny: 2 nz: 2 } }
walls { name: "floor" material: "steel" plane { point_m { z: 0 } normal { z: 1 } } }
box_min_m { x: 0 y: 0 z: -0.001 }
box_max_m { x: 0.02 y: 0.02 z: 0.02 }
)";

// LAMMPS's fit falls monotonically on [0, 1], so the coefficient is unique.
TEST(LammpsPlan, TsujiFitIsMonotone) {
  for (int k = 0; k < 10000; ++k) EXPECT_GT(lammps_tsuji_alpha(k * 1e-4), lammps_tsuji_alpha((k + 1) * 1e-4)) << k;
}

// The coefficient reproduces the damping constant: P(e_in) = c sqrt(1.5) to round-off, and for
// e = 0.5 with dem_node's TSUJI mapping it is DEM_BENCH's measured LAMMPS setting 0.36665.
TEST(LammpsPlan, TsujiCoefficientGivesTheDampingConstant) {
  for (double e : {0.2, 0.3, 0.5, 0.7, 0.9, 0.99}) {
    const double c = 2.0 * std::sqrt(5.0 / 6.0) * std::fabs(closures::tsuji_beta(e));
    const double in = lammps_tsuji_coefficient(c);
    EXPECT_NEAR(lammps_tsuji_alpha(in), c * std::sqrt(1.5), 1e-12) << e;
  }
  const double c05 = 2.0 * std::sqrt(5.0 / 6.0) * std::fabs(closures::tsuji_beta(0.5));
  EXPECT_NEAR(lammps_tsuji_coefficient(c05), 0.36665, 1e-5);
  EXPECT_THROW(lammps_tsuji_coefficient(1.2728 / std::sqrt(1.5) * 1.001), std::domain_error);
}

// The wall fix gets E = 2 (1 - nu) E* (LAMMPS 2021's wall uses 4/3 E / (2 (1 - nu))), E* of the
// grain's and the wall's materials; the pair gets the grain's own E.
TEST(LammpsPlan, WallModulusGivesTheHertzStiffness) {
  const Plan p = plan_of(kBase);
  ASSERT_EQ(p.walls.size(), 1u);
  const double es = 1.0 / ((1 - 0.09) / 1e7 + (1 - 0.0625) / 2e8);
  const std::string want = fmt::format("hertz/material {:.17g} ", 2 * (1 - 0.3) * es);
  EXPECT_NE(p.walls[0].find(want), std::string::npos) << p.walls[0] << "\nwant " << want;
  EXPECT_NE(p.walls[0].find("zplane 0 NULL"), std::string::npos) << p.walls[0];
  EXPECT_NE(p.model[1].find("hertz/material 10000000 "), std::string::npos) << p.model[1];
  // The wall's restitution is the smaller (0.5) and its friction the smaller (0.5 vs 0.3).
  EXPECT_NE(p.walls[0].find(" 0.29999999999999999 damping tsuji"), std::string::npos) << p.walls[0];
}

TEST(LammpsPlan, LatticeIdsFollowDemNodesOrder) {
  const Plan p = plan_of(kBase);
  ASSERT_EQ(p.inserts.size(), 1u);
  const auto& g = p.inserts[0].grains;
  ASSERT_EQ(g.size(), 12u);
  EXPECT_EQ(g[0].id, 1);
  EXPECT_EQ(g[1].id, 2);
  EXPECT_NEAR(g[1].x[0] - g[0].x[0], 0.0011, 1e-15);  // x fastest
  EXPECT_NEAR(g[3].x[1] - g[0].x[1], 0.0011, 1e-15);  // then y
  EXPECT_EQ(p.grains, 12u);
}

TEST(LammpsPlan, FileKeepsItsIdsAndRefusesBadLines) {
  test::TempDir dir;
  std::ofstream(dir / "p.txt") << "# id x y z vx vy vz\n7 0.005 0.005 0.005 0 0 -1\n3 0.005 0.005 0.007 0 0 0\n";
  std::string text = kBase;
  const auto at = text.find("insertion {");
  const auto end = text.find('\n', at);
  text.replace(at, end - at, R"(insertion { size { monodisperse { diameter_m: 0.001 } } file { path: "p.txt" } })");
  const Plan p = plan_of(text, dir.path.string());
  ASSERT_EQ(p.inserts[0].grains.size(), 2u);
  EXPECT_EQ(p.inserts[0].grains[0].id, 7);
  EXPECT_EQ(p.inserts[0].grains[1].id, 3);
  EXPECT_EQ(p.inserts[0].grains[0].v[2], -1);
  std::ofstream(dir / "p.txt") << "1 0.005 0.005 0.005\n2 0.005 0.005 zz\n";
  try {
    plan_of(text, dir.path.string());
    ADD_FAILURE() << "a bad particle line was taken";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'zz' is not a number"), std::string::npos) << e.what();
    EXPECT_NE(e.where().find("p.txt:2:"), std::string::npos) << e.where();
  }
}

TEST(LammpsPlan, RefusesAStepAboveTheRayleighLimit) {
  cfg::LammpsSettings s;
  SourceMap map;
  parse_textproto(kBase, "test.textproto", &s, &map);
  // Rayleigh time of a 1 mm sand grain at E = 1e7: 4.455e-5 s; the limit is half of it.
  EXPECT_NO_THROW(make_plan(s, map, "/tmp", 2.2e-5 * 100, 100, true));
  EXPECT_THROW(make_plan(s, map, "/tmp", 2.3e-5 * 100, 100, true), ConfigError);
}

}  // namespace
}  // namespace qs::lmp
