// A node that is not ours (issue 15 §5): examples/python_oscillator/oscillator.py, the oscillator
// written in Python without the C++ SDK and with a settings schema of its own
// (quicksand.pyoscillator.v1), plays either role against the C++ oscillator_node. It gives the C++
// pair's metrics bit for bit, launched and attached, explicit and implicit; its journal replays
// against either node; and it refuses a wrong protocol version and a misspelt setting as the C++
// node does (docs/protocol.md §15).
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "run_helpers.hpp"

#ifndef QS_PYTHON_NODE
#define QS_PYTHON_NODE 0
#endif

namespace qs::test {
namespace {

namespace fs = std::filesystem;
const std::string kScene = source("configs/oscillators/scene.textproto");
const std::string kPython = source("examples/python_oscillator/oscillator.py");
const std::string kImplicit =
    "--set coupling.scheme=SERIAL_IMPLICIT --set coupling.implicit.rel_tolerance=1e-10 "
    "--set coupling.implicit.anderson.depth=4";

std::string in_role(const std::string& role) {
  return "--set " + role + ".launch.program=" + kPython;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// The metrics of two runs, compared bit for bit (memcmp: -0.0 is not 0.0 here).
void expect_same_metrics(const nlohmann::json& a, const nlohmann::json& b, const std::string& what) {
  for (const char* k : {"max_abs_error", "dem.max_abs_error", "cfd.max_abs_error", "dem.final_x", "cfd.final_x"}) {
    const double x = summary_metric(a, k), y = summary_metric(b, k);
    EXPECT_EQ(std::memcmp(&x, &y, sizeof x), 0)
        << what << ": " << k << " = " << x << " (Python node) against " << y << " (C++ pair)";
  }
}

class PythonNode : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // The build's bindings (examples/python_oscillator/CMakeLists.txt), whatever the build folder;
    // the coordinator passes its environment on to the nodes it launches.
    ::setenv("QS_PYTHON_GEN", (std::string(QS_BIN_DIR) + "/../gen-python").c_str(), 1);
  }
  void SetUp() override {
    if (!QS_PYTHON_NODE)
      GTEST_SKIP() << "the Python node needs Debian's python3, python3-zmq and python3-protobuf "
                      "(tools/deps.sh installs them); install them and re-run cmake";
  }

  // summary.json of the C++ pair on `scene` with `extra`, run once each in this program.
  static const nlohmann::json& cpp_pair(const std::string& extra, const std::string& scene = kScene) {
    static TempDir dir;
    static std::map<std::string, nlohmann::json> runs;
    auto it = runs.find(scene + " " + extra);
    if (it != runs.end()) return it->second;
    const std::string out = dir / ("cpp-" + std::to_string(runs.size()));
    const auto r = coordinator_run(scene, out, extra);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return runs[scene + " " + extra] = read_json(out + "/summary.json");
  }

  // Runs `scene` with the Python node in `role` (the C++ node in the other).
  static nlohmann::json python_run(const std::string& role, const std::string& out, const std::string& extra = "",
                                   const std::string& scene = kScene) {
    const auto r = coordinator_run(scene, out, in_role(role) + " " + extra);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    const auto s = read_json(out + "/summary.json");
    EXPECT_EQ(s["nodes"][role]["program"], "oscillator.py") << "the Python node did not run in the " << role << " role";
    EXPECT_EQ(s["nodes"][role == "dem" ? "cfd" : "dem"]["program"], "oscillator_node");
    return s;
  }
};

TEST_F(PythonNode, LaunchedInEitherRoleMatchesTheCppPairBitForBit) {
  TempDir dir;
  for (const std::string role : {"dem", "cfd"}) {
    const auto s = python_run(role, dir / role);
    expect_same_metrics(s, cpp_pair(""), "Python in the " + role + " role");
  }
  // Masses 1 and 2 divide exactly; this scene's 0.01 kg, its 10 samples per window and its
  // implicit scheme leave no operation order unseen.
  const std::string strong = source("configs/oscillators/strong-waveform.textproto");
  for (const std::string role : {"dem", "cfd"}) {
    const auto s = python_run(role, dir / ("strong-" + role), "", strong);
    expect_same_metrics(s, cpp_pair("", strong), "strong-waveform, Python in the " + role + " role");
  }
}

// Implicit coupling needs SaveState/RestoreState; --check-determinism repeats every Advance after
// a restore and compares the bits.
TEST_F(PythonNode, ImplicitWithTheDeterminismCheckMatchesTheCppPairBitForBit) {
  TempDir dir;
  for (const std::string role : {"dem", "cfd"}) {
    const auto s = python_run(role, dir / role, kImplicit + " --check-determinism");
    EXPECT_GT(s["iterations"]["total"].get<double>(), 200.0) << "implicit: more than one iteration per window";
    expect_same_metrics(s, cpp_pair(kImplicit + " --check-determinism"), "implicit, Python in the " + role + " role");
  }
}

// The coordinator prints a start command with launch.program; any program that speaks the
// protocol may be started there instead (docs/protocol.md §6).
TEST_F(PythonNode, AttachedByHandMatchesTheLaunchedRun) {
  TempDir dir;
  const std::string ep = "ipc://" + (dir / "attach.sock");
  const std::string cmd = bin("coordinator") + " run " + kScene + " --out " + (dir / "out") +
                          " --no-progress --attach cfd=" + ep + " > " + (dir / "coord.log") + " 2>&1";
  int code = -1;
  std::thread coord([&] { code = WEXITSTATUS(std::system(cmd.c_str())); });
  ASSERT_TRUE(wait_for_text(dir / "coord.log", "start it with:")) << read_text(dir / "coord.log");
  const auto node = run_command(kPython + " --connect " + ep + " --role cfd");
  coord.join();
  EXPECT_EQ(node.exit_code, 0) << node.output;
  ASSERT_EQ(code, 0) << read_text(dir / "coord.log");
  const auto s = read_json(dir / "out/summary.json");
  EXPECT_TRUE(s["nodes"]["cfd"]["attached"].get<bool>());
  EXPECT_EQ(s["nodes"]["cfd"]["program"], "oscillator.py");
  expect_same_metrics(s, cpp_pair(""), "Python attached in the cfd role");
}

// A journal the Python node recorded replays with the C++ node live (the Python node's outputs
// played back by replay_node) and with the Python node live (the program the recorded scene
// names); a journal of the C++ pair replays with the Python node in place of the C++ one, in
// either role.
TEST_F(PythonNode, JournalsReplayAgainstEitherNode) {
  TempDir dir;
  python_run("dem", dir / "py");
  const std::string journal = dir / "py/journal.qsj";
  const auto cfd = run_command(bin("coordinator") + " replay " + journal + " --role cfd --out " + (dir / "cfd"));
  EXPECT_EQ(cfd.exit_code, 0) << cfd.output;
  EXPECT_NE(cfd.output.find("bit for bit"), std::string::npos) << cfd.output;
  const auto dem = run_command(bin("coordinator") + " replay " + journal + " --role dem --out " + (dir / "dem"));
  EXPECT_EQ(dem.exit_code, 0) << dem.output;
  EXPECT_NE(dem.output.find("bit for bit"), std::string::npos) << dem.output;
  EXPECT_EQ(read_json(dir / "dem/summary.json")["nodes"]["dem"]["program"], "oscillator.py");

  // Every reply of the Python node equals the C++ node's recorded one, not only the metrics.
  ASSERT_EQ(coordinator_run(kScene, dir / "cpp").exit_code, 0);
  for (const std::string role : {"dem", "cfd"}) {
    const auto swapped = run_command(bin("coordinator") + " replay " + (dir / "cpp/journal.qsj") + " --role " + role +
                                     " --out " + (dir / ("swapped-" + role)) + " " + in_role(role));
    EXPECT_EQ(swapped.exit_code, 0) << swapped.output;
    EXPECT_NE(swapped.output.find("bit for bit"), std::string::npos) << swapped.output;
    EXPECT_EQ(read_json(dir / ("swapped-" + role + "/summary.json"))["nodes"][role]["program"], "oscillator.py");
  }
}

TEST_F(PythonNode, AWrongProtocolVersionIsRefusedWithBothRanges) {
  TempDir dir;
  const auto r = coordinator_run(kScene, dir / "out", in_role("dem") + " --set dem.launch.args[0]=--fault=WRONG_PROTOCOL");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("dem node (oscillator.py"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("speaks protocol versions 99..99; this coordinator speaks 2..2"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

// The Python node parses its section with its own schema; the line:col it reports are the user's
// file's (Configure.settings_text keeps the file's lines), and nothing is written.
TEST_F(PythonNode, BadSettingsAreRefusedAtTheirPlaceInTheScene) {
  TempDir dir;
  // The scene, with the DEM role's stiffness misspelt and the CFD role's mass negative.
  std::string text = read_text(kScene);
  const std::string dem_line = "oscillator { mass_kg: 1.0 stiffness_n_per_m: 4.0";
  const auto at = text.find(dem_line);
  ASSERT_NE(at, std::string::npos) << "the shipped scene changed: update this test";
  text.replace(at + dem_line.find("stiffness"), 9, "stifness");
  const std::string scene = dir / "misspelt.textproto";
  std::ofstream(scene) << text;
  // Where the misspelt name starts: line and column, from 1.
  std::istringstream lines(text);
  std::string line;
  int line_no = 0;
  std::size_t col = std::string::npos;
  while (std::getline(lines, line) && (++line_no, (col = line.find("stifness_n_per_m")) == std::string::npos)) {
  }
  ASSERT_NE(col, std::string::npos);
  const std::string where = scene + ":" + std::to_string(line_no) + ":" + std::to_string(col + 1) + ": ";

  const auto r = coordinator_run(scene, dir / "out", in_role("dem"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(where + "unknown field 'stifness_n_per_m' in quicksand.pyoscillator.v1.PyOscillator"),
            std::string::npos)
      << where << "\n" << r.output;
  EXPECT_NE(r.output.find("fix:  did you mean 'stiffness_n_per_m'?"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));

  // A misspelt --set reaches the node, which names it.
  const auto o = coordinator_run(kScene, dir / "out", in_role("cfd") + " --set cfd.oscillator.mas_kg=3");
  EXPECT_EQ(o.exit_code, 2) << o.output;
  EXPECT_NE(o.output.find("--set cfd.oscillator.mas_kg=3: no field 'mas_kg'"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("did you mean 'mass_kg'?"), std::string::npos) << o.output;
  EXPECT_FALSE(fs::exists(dir / "out"));

  // A rule checked after parsing: at the field's place, as the C++ node says it.
  std::string neg = read_text(kScene);
  const std::string cfd_mass = "mass_kg: 2.0";
  const auto m = neg.find(cfd_mass);
  ASSERT_NE(m, std::string::npos) << "the shipped scene changed: update this test";
  neg.replace(m, cfd_mass.size(), "mass_kg: -2.0");
  const std::string negative = dir / "negative.textproto";
  std::ofstream(negative) << neg;
  const auto py = coordinator_run(negative, dir / "out", in_role("cfd"));
  const auto cpp = coordinator_run(negative, dir / "out");
  EXPECT_EQ(py.exit_code, 2) << py.output;
  EXPECT_EQ(cpp.exit_code, 2) << cpp.output;
  EXPECT_NE(py.output.find(negative + ":"), std::string::npos) << py.output;
  EXPECT_NE(py.output.find("cfd.oscillator.mass_kg is -2\n  rule: a mass is positive"), std::string::npos)
      << py.output;
  EXPECT_EQ(py.output, cpp.output) << "the Python node and the C++ node word the refusal alike";
  EXPECT_FALSE(fs::exists(dir / "out"));
}

}  // namespace
}  // namespace qs::test
