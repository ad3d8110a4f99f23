// The coordinator with real node processes over ZeroMQ: summary, validate, config errors,
// --attach, --check-determinism, journal modes.
#include <gtest/gtest.h>

#include <signal.h>

#include <cstring>
#include <filesystem>
#include <thread>

#include "quicksand/journal.hpp"
#include "quicksand/wire_codec.hpp"
#include "run_helpers.hpp"

namespace qs::test {
namespace {

namespace fs = std::filesystem;
const std::string kScene = source("configs/oscillators/scene.textproto");

TEST(CoordinatorIntegration, RunWritesACompleteSummary) {
  TempDir dir;
  const auto r = coordinator_run(kScene, dir / "out");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = read_json(dir / "out/summary.json");
  EXPECT_EQ(s["scene"], "oscillators");
  EXPECT_EQ(s["status"], "ok");
  EXPECT_EQ(s["models"]["dem"], "oscillator");
  EXPECT_EQ(s["models"]["coupling"], "SERIAL_EXPLICIT");
  EXPECT_EQ(s["windows"], 200);
  EXPECT_EQ(s["dem_substeps"], 100);
  for (const char* k : {"total", "max", "mean"}) EXPECT_TRUE(s["iterations"].contains(k)) << k;
  for (const char* k : {"dem_compute", "cfd_compute", "serialize", "transport_wait", "coordinator", "total"})
    EXPECT_GE(s["timings_s"][k].get<double>(), 0.0) << k;
  const double err = s["metrics"]["max_abs_error"];
  EXPECT_GT(err, 0.0);
  EXPECT_LT(err, 0.05);  // first-order coupling error at a 0.02 s window: ~0.01 (docs/benchmarks.md)
  EXPECT_TRUE(fs::exists(dir / "out/journal.qsj"));
  EXPECT_TRUE(fs::exists(dir / "out/scene.textproto"));
}

TEST(CoordinatorIntegration, SameSceneSameBits) {
  TempDir dir;
  ASSERT_EQ(coordinator_run(kScene, dir / "a").exit_code, 0);
  ASSERT_EQ(coordinator_run(kScene, dir / "b").exit_code, 0);
  const auto a = read_json(dir / "a/summary.json")["metrics"];
  const auto b = read_json(dir / "b/summary.json")["metrics"];
  for (const auto& [k, v] : a.items()) {
    const double x = v.get<double>(), y = b[k].get<double>();
    EXPECT_EQ(std::memcmp(&x, &y, 8), 0) << k;
  }
}

TEST(CoordinatorIntegration, ValidatePrintsModelsAndRunsNothing) {
  TempDir dir;
  const auto r =
      run_command(bin("coordinator") + " validate " + source("configs/oscillators/strong.textproto") +
                  " --write-scene " + (dir / "resolved.textproto"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("# active models"), std::string::npos);
  EXPECT_NE(r.output.find("acceleration anderson"), std::string::npos);
  EXPECT_NE(r.output.find("DEM step 0.001 s"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "resolved.textproto"));
  EXPECT_FALSE(fs::exists("out/oscillators-strong"));
}

struct BadCase {
  std::string name, text, where, fix;
};

TEST(CoordinatorIntegration, MalformedScenesExitTwoAndWriteNothing) {
  TempDir dir;
  const std::vector<BadCase> cases{
      {"misspelt", "name: \"x\"\ntime {\n  t_end_s: 1\n  windw_s: 0.1\n}\n", ":4:3",
       "did you mean 'window_s'?"},
      {"enum", "coupling { scheme: SERIAL_EXPLICT }\n", ":1:20", "did you mean 'SERIAL_EXPLICIT'?"},
      {"syntax", "name: \"x\"\ntime {\n", ":2:6", "close the block"},
      {"unfit",
       "time { t_end_s: 1 window_s: 0.3 }\n"
       "dem { launch { program: \"oscillator_node\" } oscillator { mass_kg: 1 stiffness_n_per_m: 1 } }\n",
       ":1:8", "set time.t_end_s to 0.9 or 1.2"},
      // A node's own setting, misspelt: the node's parser, at the line and column of this file.
      {"node",
       "time { t_end_s: 1 window_s: 0.1 }\n"
       "dem {\n  launch { program: \"oscillator_node\" }\n  oscillator { mass_kg: 1 stifness_n_per_m: 1 }\n}\n",
       ":4:27", "did you mean 'stiffness_n_per_m'?"},
  };
  for (const auto& c : cases) {
    const std::string scene = dir / (c.name + ".textproto");
    std::ofstream(scene) << c.text;
    const auto r = coordinator_run(scene, dir / ("out-" + c.name));
    EXPECT_EQ(r.exit_code, 2) << c.name << "\n" << r.output;
    EXPECT_NE(r.output.find(scene + c.where), std::string::npos) << c.name << "\n" << r.output;
    if (!c.fix.empty()) {
      EXPECT_NE(r.output.find(c.fix), std::string::npos) << c.name << "\n" << r.output;
    }
    EXPECT_FALSE(fs::exists(dir / ("out-" + c.name))) << c.name;
  }
  const auto r = coordinator_run(kScene, dir / "out-set", "--set coupling.schem=SERIAL_IMPLICIT");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("did you mean 'scheme'?"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out-set"));
  const auto u = run_command(bin("coordinator") + " rnu " + kScene);
  EXPECT_EQ(u.exit_code, 2);
  EXPECT_NE(u.output.find("did you mean 'run'?"), std::string::npos) << u.output;
}

// Field sets of every Advanced reply of `role`, in order.
std::vector<FieldSet> advanced_outputs(const std::string& journal, std::uint32_t role) {
  std::vector<FieldSet> out;
  const auto c = journal::read(journal);
  for (const auto& r : c.records) {
    if (r.direction() != journal::pb::FROM_NODE || r.role() != role) continue;
    const Frames f = journal::frames_of(r);
    const auto env = wire::decode_envelope(f, "journal");
    if (env.has_advanced()) out.push_back(wire::decode_fields(env.advanced().output(), f, "journal"));
  }
  return out;
}

TEST(CoordinatorIntegration, AttachedNodeMatchesLaunchedRunBitForBit) {
  TempDir dir;
  const std::string implicit =
      "--set coupling.scheme=SERIAL_IMPLICIT --set coupling.implicit.rel_tolerance=1e-10 "
      "--set coupling.implicit.anderson.depth=4";
  ASSERT_EQ(coordinator_run(kScene, dir / "launched", implicit).exit_code, 0);
  const std::string ep = "ipc://" + (dir / "attach.sock");
  // The coordinator waits for the DEM node; we start it by hand, as a user would under a debugger.
  std::string cmd = bin("coordinator") + " run " + kScene + " --out " + (dir / "attached") +
                    " --no-progress --attach dem=" + ep + " " + implicit + " > " + (dir / "coord.log") +
                    " 2>&1";
  std::thread coord([&] { EXPECT_EQ(std::system(cmd.c_str()), 0); });
  // The coordinator prints the node's start command once its endpoint is bound; the node's
  // settings then come over the protocol (Configure), not from a file.
  ASSERT_TRUE(wait_for_text(dir / "coord.log", "start it with:"));
  const auto node = run_command(bin("oscillator_node") + " --connect " + ep + " --role dem");
  coord.join();
  EXPECT_EQ(node.exit_code, 0) << node.output;
  const auto a = advanced_outputs(dir / "launched/journal.qsj", wire::pb::DEM);
  const auto b = advanced_outputs(dir / "attached/journal.qsj", wire::pb::DEM);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 200u);  // implicit: more than one iteration per window
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_FALSE(first_difference(a[i], b[i])) << "reply " << i;
  EXPECT_TRUE(read_json(dir / "attached/summary.json")["nodes"]["dem"]["attached"].get<bool>());
}

// An attached node that says Hello in the other role is refused, naming both.
TEST(CoordinatorIntegration, AttachedNodeOfTheOtherRoleIsRefused) {
  TempDir dir;
  const std::string ep = "ipc://" + (dir / "attach.sock");
  std::string cmd = bin("coordinator") + " run " + kScene + " --out " + (dir / "out") +
                    " --no-progress --attach dem=" + ep + " > " + (dir / "coord.log") + " 2>&1";
  int code = -1;
  std::thread coord([&] { code = WEXITSTATUS(std::system(cmd.c_str())); });
  ASSERT_TRUE(wait_for_text(dir / "coord.log", "start it with:"));
  run_command(bin("oscillator_node") + " --connect " + ep + " --role cfd");
  coord.join();
  EXPECT_EQ(code, 3);
  std::ifstream log(dir / "coord.log");
  const std::string text((std::istreambuf_iterator<char>(log)), {});
  EXPECT_NE(text.find("a second node claims this role"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(dir / "out")) << text;
}

// The data an implicit scheme judges convergence on are checked against what the DEM node writes
// (its report) before anything is written.
TEST(CoordinatorIntegration, AMisspeltIteratedDatumIsAConfigError) {
  TempDir dir;
  const auto r = coordinator_run(kScene, dir / "out",
                                 "--set coupling.scheme=SERIAL_IMPLICIT --set coupling.implicit.rel_tolerance=1e-8 "
                                 "--set coupling.implicit.data[0].name=displacment");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("the DEM node does not write 'displacment'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("did you mean 'displacement'?"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(CoordinatorIntegration, DeterminismCheckPassesAndCatchesALeak) {
  TempDir dir;
  auto r = coordinator_run(kScene, dir / "ok",
                           "--check-determinism --set coupling.scheme=SERIAL_IMPLICIT "
                           "--set coupling.implicit.rel_tolerance=1e-10");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  r = coordinator_run(kScene, dir / "bad",
                      "--check-determinism --set dem.oscillator.fault.kind=NONDETERMINISTIC "
                      "--set dem.oscillator.fault.at_window=7");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("window 7"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("displacement[0]"), std::string::npos) << r.output;
  EXPECT_EQ(read_json(dir / "bad/summary.json")["status"], "not_deterministic");
}

TEST(CoordinatorIntegration, JournalModes) {
  TempDir dir;
  ASSERT_EQ(coordinator_run(kScene, dir / "full").exit_code, 0);
  ASSERT_EQ(coordinator_run(kScene, dir / "headers", "--journal-mode headers").exit_code, 0);
  const auto full = journal::read(dir / "full/journal.qsj");
  const auto heads = journal::read(dir / "headers/journal.qsj");
  EXPECT_EQ(full.records.size(), heads.records.size());
  EXPECT_TRUE(heads.finished);
  EXPECT_EQ(heads.header.mode(), journal::pb::HEADERS);
  // Replay needs payloads: a headers journal is refused with a usage error.
  const auto r = run_command(bin("coordinator") + " replay " + (dir / "headers/journal.qsj") + " --role dem");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--journal-mode full"), std::string::npos);
}

TEST(CoordinatorIntegration, DrySceneLaunchesNoCfdNode) {
  TempDir dir;
  const auto r = coordinator_run(source("configs/oscillators/dry.textproto"), dir / "out");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = read_json(dir / "out/summary.json");
  EXPECT_EQ(s["models"]["cfd"], "none");
  EXPECT_FALSE(s["nodes"].contains("cfd"));
  // Velocity Verlet alone, step h = 1e-4 s, w = 2 rad/s over 2 s: global error
  // ~ (w h)^2 w t |x0| / 24 ~ 3e-9; nothing from coupling.
  EXPECT_LT(s["metrics"]["max_abs_error"].get<double>(), 1e-8);
  EXPECT_FALSE(fs::exists(dir / "out/logs/cfd.log"));
}

// dem_node given the oscillator's settings: its own parser refuses them at their line, listing
// the settings it has (the coordinator never reads a node's schema).
TEST(CoordinatorIntegration, DemNodeRefusesOscillatorSettingsAtTheirLine) {
  TempDir dir;
  const auto r = coordinator_run(kScene, dir / "out", "--set dem.launch.program=dem_node");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("scene.textproto:21:3: unknown field 'oscillator' in quicksand.dem.v1.DemSettings"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("valid fields here: materials"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

// Large frames (8192 samples per window: 64 KiB) go through shared memory between launched
// nodes; the run is the same, bit for bit, as over the sockets, and its journal replays.
TEST(CoordinatorIntegration, SharedMemoryRunMatchesSocketRun) {
  TempDir dir;
  const std::string big =
      "--set time.t_end_s=0.06 --set time.window_s=0.02 --set time.dem_substeps=8192 "
      "--set cfd.oscillator.substeps=8192 --set dem.oscillator.samples_per_window=8192 "
      "--set cfd.oscillator.samples_per_window=8192 --set coupling.scheme=SERIAL_IMPLICIT "
      "--set coupling.implicit.rel_tolerance=1e-10 --set coupling.implicit.anderson.depth=4";
  ASSERT_EQ(coordinator_run(kScene, dir / "shm", big).exit_code, 0);
  const auto sock = coordinator_run(kScene, dir / "sock", big + " --no-shm");
  ASSERT_EQ(sock.exit_code, 0) << sock.output;
  const auto a = advanced_outputs(dir / "shm/journal.qsj", wire::pb::DEM);
  const auto b = advanced_outputs(dir / "sock/journal.qsj", wire::pb::DEM);
  const auto c = advanced_outputs(dir / "shm/journal.qsj", wire::pb::CFD);
  const auto d = advanced_outputs(dir / "sock/journal.qsj", wire::pb::CFD);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(c.size(), d.size());
  ASSERT_GE(a.size(), 6u);                    // 3 windows, at least 2 iterations each
  ASSERT_EQ(a[0].fields[0].values(), 8192u);  // 64 KiB: the shared-memory threshold
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_FALSE(first_difference(a[i], b[i])) << "dem reply " << i;
  for (std::size_t i = 0; i < c.size(); ++i) ASSERT_FALSE(first_difference(c[i], d[i])) << "cfd reply " << i;
  const auto r = run_command(bin("coordinator") + " replay " + (dir / "shm/journal.qsj") +
                             " --role dem --out " + (dir / "replay"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("reproduced"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace qs::test
