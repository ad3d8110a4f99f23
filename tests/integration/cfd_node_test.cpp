// cfd_node under the coordinator, as a user runs it: a coupled scene with grains (their volume
// sets the fluid's porosity), its outputs, determinism and replay, and the error a bad fluid scene
// gets (exit 2, file:line:col of the user's scene, the rule and the fix).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "run_helpers.hpp"

namespace fs = std::filesystem;
using namespace qs::test;  // NOLINT(google-build-using-namespace)

namespace {

const std::string kScene = source("configs/still_water/scene.textproto");

TEST(CfdNodeIntegration, StillWaterRunsDeterministicallyAndReplays) {
  TempDir dir;
  const auto r = coordinator_run(kScene, dir / "out", "--check-determinism");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = read_json(dir / "out/summary.json");
  EXPECT_EQ(s["metrics"]["cfd.cells"].get<double>(), 1250);
  EXPECT_EQ(s["metrics"]["dem.particles"].get<double>(), 32);
  // Water still: the grains only settle into their contacts (micrometres).
  EXPECT_LT(s["metrics"]["cfd.max_courant"].get<double>(), 0.01);
  // The fluid volume is the box minus the grains (32 spheres of 1 mm), to round-off.
  const double grains = 32 * 4.0 / 3.0 * 3.141592653589793 * 1.25e-10;
  EXPECT_NEAR(s["metrics"]["cfd.fluid_volume_m3"].get<double>(), 1e-5 - grains, 1e-17);
  for (const char* f : {"fluid.pvd", "fluid_000009.vti", "fluid_000019.vti", "probe_points.csv", "line_centre.csv"})
    EXPECT_TRUE(fs::exists(dir / ("out/cfd/" + std::string(f)))) << f;
  const auto rep = run_command(bin("coordinator") + " replay " + dir / "out/journal.qsj" + " --role cfd --out " + dir / "replay");
  EXPECT_EQ(rep.exit_code, 0) << rep.output;
  EXPECT_NE(rep.output.find("bit for bit"), std::string::npos) << rep.output;
}

TEST(CfdNodeIntegration, BadFluidSceneNamesTheLine) {
  TempDir dir;
  std::ifstream in(kScene);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  // A 2D slice (one cell in y) keeps no boundary in y.
  text.replace(text.find("nx: 10 ny: 5 nz: 25"), std::string("nx: 10 ny: 5 nz: 25").size(), "nx: 10 ny: 1 nz: 25");
  text.replace(text.find("boundaries { z_max"), std::string("boundaries { z_max").size(), "boundaries { y_min { slip {} } z_max");
  const std::string path = dir / "bad.textproto";
  std::ofstream(path) << text;
  const auto r = run_command(bin("coordinator") + " validate " + path);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(path + ":"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("empty"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("fix"), std::string::npos) << r.output;
}

// The fluid's equation form follows the DEM node's drag law (its report's fluid_force_form); a
// contradicting form is refused by cfd_node at its line, naming both.
TEST(CfdNodeIntegration, DragLawSetsTheFormAndRefusesAContradiction) {
  TempDir dir;
  std::ifstream in(kScene);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  text.replace(text.find("dem {\n"), 6, "dem {\n  fluid_forces { drag { di_felice {} } }\n");  // dem_node's setting
  const std::string ok = dir / "ok.textproto";
  std::ofstream(ok) << text;
  const auto v = run_command(bin("coordinator") + " validate " + ok);
  EXPECT_EQ(v.exit_code, 0) << v.output;
  EXPECT_NE(v.output.find("form: MODEL_B"), std::string::npos) << v.output;
  EXPECT_NE(v.output.find("drag di_felice (MODEL_B"), std::string::npos) << v.output;
  text.replace(text.find("  grid { size_m"), std::string("  grid { size_m").size(), "  equations { form: MODEL_A }\n  grid { size_m");
  const std::string bad = dir / "bad.textproto";
  std::ofstream(bad) << text;
  const auto r = run_command(bin("coordinator") + " validate " + bad);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(bad + ":"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("di_felice_a"), std::string::npos) << r.output;  // the fix names the A variant
  EXPECT_NE(r.output.find("cfd.equations.form is MODEL_A, but the DEM node writes"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("writes its fluid forces for MODEL_B (drag law di_felice)"), std::string::npos) << r.output;
}

}  // namespace
