// replay --swap (docs/journal.md §6b): a recorded dem_node run replayed with the DEM (or CFD) node
// taken from a swap scene, against the recorded partner. The same node with one setting changed
// gives small, non-zero differences; the same settings give none; a swap scene that would change
// the message sequence is refused before anything runs.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <map>
#include <sstream>

#include "run_helpers.hpp"

namespace qs::test {
namespace {

const std::string kStokes = source("configs/settling/stokes.textproto");
// 50 windows (tau / 20 each: 2.5 tau) of four grains 0.1 mm apart, so that ids are matched among
// several. The same --set go to the recording and to every replay: they apply to both scenes.
const std::string kShort =
    "--set time.t_end_s=1.75e-4 --set dem.insertion[0].lattice.nx=2 --set dem.insertion[0].lattice.ny=2 "
    "--set dem.insertion[0].lattice.spacing_m=1e-4";

// The rows of swap_differences.csv, each a map column -> value.
std::vector<std::map<std::string, std::string>> read_csv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::map<std::string, std::string>> rows;
  std::string line;
  std::vector<std::string> head;
  auto split = [](const std::string& s) {
    std::vector<std::string> v;
    std::stringstream ss(s);
    for (std::string c; std::getline(ss, c, ',');) v.push_back(c);
    if (!s.empty() && s.back() == ',') v.emplace_back();
    return v;
  };
  if (std::getline(in, line)) head = split(line);
  while (std::getline(in, line)) {
    const auto v = split(line);
    std::map<std::string, std::string> row;
    for (std::size_t k = 0; k < head.size() && k < v.size(); ++k) row[head[k]] = v[k];
    rows.push_back(row);
  }
  return rows;
}

class Swap : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    const auto r = coordinator_run(kStokes, *dir_ / "rec", kShort);
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() { delete dir_; }
  static CommandResult swap(const std::string& role, const std::string& scene, const std::string& out,
                            const std::string& extra = "") {
    return run_command(bin("coordinator") + " replay " + (*dir_ / "rec/journal.qsj") + " --role " + role +
                       " --swap " + scene + " --out " + (*dir_ / out) + " " + kShort + " " + extra);
  }
  static TempDir* dir_;
};
TempDir* Swap::dir_ = nullptr;

TEST_F(Swap, OneChangedSettingGivesSmallNonZeroDifferences) {
  // Grains 1 part in 2650 denser: the buoyant weight (rho_p - rho) grows 1 part in 1650, and with it
  // the Stokes velocity and drag (6.1e-4 relative at terminal velocity).
  const auto r = swap("dem", kStokes, "denser", "--set dem.materials[0].density_kg_per_m3=2651");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("54 replies in the recorded sequence"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("worst per field"), std::string::npos) << r.output;
  const auto rows = read_csv(*dir_ / "denser/swap_differences.csv");
  // Init and 50 windows, five fields each (positions, velocities, radii, fluid_force, drag_beta).
  EXPECT_EQ(rows.size(), 51u * 5) << r.output;
  const auto s = read_json(*dir_ / "denser/summary.json");
  ASSERT_TRUE(s.contains("swap")) << s.dump(2);
  const auto& worst = s["swap"]["worst"];
  const double v = worst["velocities"]["rel_rms"].get<double>();
  // The transient reaches 1 - exp(-2.5) of terminal velocity: its relative change is between half
  // and all of the terminal one, 6.1e-4.
  EXPECT_GT(v, 3e-4);
  EXPECT_LT(v, 7e-4);
  EXPECT_EQ(worst["velocities"]["window"], 49);
  EXPECT_EQ(worst["velocities"]["count"], 12);  // 4 grains x 3 components, matched by id
  EXPECT_GT(worst["positions"]["rel_rms"].get<double>(), 0.0);
  EXPECT_EQ(worst["radii"]["rel_rms"].get<double>(), 0.0);  // the size did not change
  EXPECT_EQ(s["swap"]["replies_with_other_ids"], 0);
  // Finished, side by side: both report 4 particles; the kinetic energy differs.
  EXPECT_EQ(s["swap"]["finished"]["particles"]["live"], 4.0);
  EXPECT_EQ(s["swap"]["finished"]["particles"]["recorded"], 4.0);
  EXPECT_NE(s["swap"]["finished"]["kinetic_energy_j"]["difference"].get<double>(), 0.0);
  EXPECT_EQ(s["status"], "ok");
}

TEST_F(Swap, TheSameSettingsGiveNoDifferenceAtAll) {
  const auto r = swap("dem", kStokes, "same");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = read_csv(*dir_ / "same/swap_differences.csv");
  ASSERT_EQ(rows.size(), 51u * 5);
  for (const auto& row : rows) {
    EXPECT_EQ(row.at("max_abs_diff"), "0") << row.at("window") << " " << row.at("field");
    EXPECT_EQ(row.at("rel_rms"), "0") << row.at("window") << " " << row.at("field");
    EXPECT_EQ(row.at("note"), "");
  }
  const auto s = read_json(*dir_ / "same/summary.json");
  for (const auto& [field, w] : s["swap"]["worst"].items())
    EXPECT_EQ(w["max_abs_diff"].get<double>(), 0.0) << field;
}

TEST_F(Swap, ADifferentIdSetIsReportedNotACrash) {
  // Six grains live against four recorded: the four common ids are compared.
  const auto r = swap("dem", kStokes, "six", "--set dem.insertion[0].lattice.nx=3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("ids: 2 only live, 0 only recorded"), std::string::npos) << r.output;
  const auto s = read_json(*dir_ / "six/summary.json");
  EXPECT_EQ(s["swap"]["replies_with_other_ids"], 51);
  EXPECT_EQ(s["swap"]["worst"]["velocities"]["count"], 12);
  for (const auto& row : read_csv(*dir_ / "six/swap_differences.csv"))
    EXPECT_EQ(row.at("live_only_ids"), "2");
}

TEST_F(Swap, TheCfdNodeIsComparedCellByCell) {
  // Water 0.1% more viscous: the viscosity field differs by exactly that in every cell. The flow
  // the grain drives (about 1e-11 m/s) is inertial over the run (a cell's viscous time, h^2 / nu,
  // is 6 s against 0.7 ms), so its velocity changes, but by far less than 0.1%.
  const auto r = swap("cfd", kStokes, "cfd", "--set cfd.phases.water.viscosity_pa_s=1.001e-3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = read_json(*dir_ / "cfd/summary.json");
  EXPECT_EQ(s["swap"]["worst"]["porosity"]["count"], 64);  // 4 x 4 x 4 cells
  EXPECT_NEAR(s["swap"]["worst"]["viscosity"]["rel_rms"].get<double>(), 1e-3, 1e-9);
  EXPECT_EQ(s["swap"]["worst"]["fluid_velocity"]["count"], 192);
  const double u = s["swap"]["worst"]["fluid_velocity"]["rel_rms"].get<double>();
  EXPECT_GT(u, 0.0);
  EXPECT_LT(u, 1e-3);
}

TEST_F(Swap, ASwapSceneWithAnotherWindowIsRefusedNamingTheField) {
  std::ifstream in(kStokes);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const std::string from = "window_s: 3.5e-6";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "window_s: 7e-6");
  const std::string scene = *dir_ / "window.textproto";
  std::ofstream(scene) << text;
  const auto r = swap("dem", scene, "window");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(scene + ":12:3: time.window_s is 7e-06"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the recording's is 3.5e-06"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(*dir_ / "window")) << "nothing is written";
}

TEST_F(Swap, AnOverrideThatChangesTheSequenceOrAMissingSectionIsRefused) {
  const auto r = swap("dem", kStokes, "longer", "--set time.t_end_s=3.5e-4");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--set time.t_end_s=3.5e-4: it makes time.t_end_s"), std::string::npos) << r.output;
  const auto m = swap("cfd", source("configs/oscillators/dry.textproto"), "nocfd");
  EXPECT_EQ(m.exit_code, 2) << m.output;
  EXPECT_NE(m.output.find("has no cfd section"), std::string::npos) << m.output;
}

// An implicit recording: a stiffer live spring converges in other iterations than the recorded one
// in some windows; the replay follows the recorded ones to the end.
TEST(SwapIntegration, AnImplicitSwapFollowsTheRecordedIterations) {
  TempDir dir;
  const std::string scene = source("configs/oscillators/scene.textproto");
  const std::string implicit =
      " --set coupling.scheme=SERIAL_IMPLICIT --set coupling.waveform=LINEAR "
      "--set coupling.implicit.rel_tolerance=1e-10 --set coupling.implicit.aitken.initial_omega=0.5";
  const auto rec = coordinator_run(scene, dir / "rec", implicit);
  ASSERT_EQ(rec.exit_code, 0) << rec.output;
  const auto r = run_command(bin("coordinator") + " replay " + (dir / "rec/journal.qsj") +
                             " --role dem --swap " + scene + " --out " + (dir / "swap") + implicit +
                             " --set dem.oscillator.stiffness_n_per_m=4.4");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = read_json(dir / "swap/summary.json");
  EXPECT_EQ(s["iterations"]["total"], read_json(dir / "rec/summary.json")["iterations"]["total"]);
  // The premise: without following the recording, the sequence would have been another.
  EXPECT_GT(s["swap"]["windows_converged_otherwise"].get<int>(), 0) << r.output;
  EXPECT_NE(r.output.find("the recorded iterations were followed"), std::string::npos) << r.output;
  EXPECT_GT(s["swap"]["worst"]["displacement"]["rel_rms"].get<double>(), 0.0);
}

}  // namespace
}  // namespace qs::test
