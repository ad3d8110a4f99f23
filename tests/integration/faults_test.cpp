// A node that fails, is killed, or hangs: exit 3 within seconds, the node named, its stderr
// shown, a readable journal, no processes left behind.
#include <gtest/gtest.h>

#include <signal.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "quicksand/journal.hpp"
#include "quicksand/wire_codec.hpp"
#include "run_helpers.hpp"

namespace qs::test {
namespace {

struct FaultCase {
  const char* kind;
  const char* expect;  // a phrase of the report
};

class Faults : public ::testing::TestWithParam<FaultCase> {};

TEST_P(Faults, CoordinatorStopsNamesTheNodeAndCleansUp) {
  const auto c = GetParam();
  TempDir dir;
  const auto r =
      coordinator_run(source("configs/oscillators/scene.textproto"), dir / "out",
                      std::string("--set cfd.oscillator.fault.kind=") + c.kind +
                          " --set cfd.oscillator.fault.at_window=3 --set cfd.launch.reply_timeout_s=2");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  // "Within a few seconds": the hang is declared after the 2 s timeout; the rest at once.
  EXPECT_LT(r.seconds, 8.0) << r.output;
  EXPECT_NE(r.output.find("cfd node (oscillator_node"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("window 3"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(c.expect), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("last lines of its output"), std::string::npos) << r.output;
  const auto s = read_json(dir / "out/summary.json");
  EXPECT_EQ(s["status"], "node_failed");
  // The journal is readable and ends with a trailer that records the failure.
  const auto j = journal::read(dir / "out/journal.qsj");
  EXPECT_FALSE(j.records.empty());
  EXPECT_TRUE(j.finished);
  EXPECT_EQ(j.status, "node_failed");
  // No orphans: both node processes are gone.
  for (const char* role : {"dem", "cfd"}) {
    const long pid = s["nodes"][role].value("pid", 0L);
    EXPECT_GT(pid, 0);
    EXPECT_FALSE(process_alive(pid)) << role << " pid " << pid;
  }
}

INSTANTIATE_TEST_SUITE_P(FaultKinds, Faults,
                         ::testing::Values(FaultCase{"ERROR", "injected fault"},
                                           FaultCase{"EXIT", "exited with code 1"},
                                           FaultCase{"KILL", "killed by SIGKILL"},
                                           FaultCase{"HANG", "the node hangs"}),
                         [](const auto& info) { return std::string(info.param.kind); });

TEST(FaultsIntegration, IncompatibleProtocolIsRefusedWithBothRanges) {
  TempDir dir;
  const auto r = coordinator_run(source("configs/oscillators/scene.textproto"), dir / "out",
                                 "--set dem.launch.args[0]=--fault=WRONG_PROTOCOL");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("dem node (oscillator_node"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("speaks protocol versions 99..99; this coordinator speaks 2..2"), std::string::npos)
      << r.output;
}

TEST(FaultsIntegration, AMissingProgramIsAConfigError) {
  TempDir dir;
  const auto r = coordinator_run(source("configs/oscillators/scene.textproto"), dir / "out",
                                 "--set cfd.launch.program=no_such_solver");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("program 'no_such_solver' not found"), std::string::npos) << r.output;
}

TEST(FaultsIntegration, WindowJournalKeepsTheTailOfAFailedRun) {
  TempDir dir;
  const auto r = coordinator_run(source("configs/oscillators/scene.textproto"), dir / "out",
                                 "--journal-mode window:2 --set dem.oscillator.fault.kind=EXIT "
                                 "--set dem.oscillator.fault.at_window=10");
  EXPECT_EQ(r.exit_code, 3);
  const auto j = journal::read(dir / "out/journal.qsj");
  int tail = 0;
  for (const auto& rec : j.records)
    if (rec.replayed_tail()) {
      ++tail;
      EXPECT_GE(rec.window(), 9u);
    }
  EXPECT_GT(tail, 0);
}

// The coordinator itself killed with SIGKILL mid-run: the journal is readable up to its last
// complete record and the launched nodes die with it (PR_SET_PDEATHSIG).
// Starts a long run in the background and returns the coordinator's pid once it has run some
// windows: the journal's header is about 13 kB, a window's records about 0.5 kB. (Polling the size,
// not sleeping a fixed time: under sanitizers and load the start is slow.)
long start_long_run(const TempDir& dir, const std::string& env = "") {
  const std::string cmd = env + bin("coordinator") + " run " + source("configs/oscillators/scene.textproto") +
                          " --out " + (dir / "out") + " --no-progress --set time.t_end_s=400 > " +
                          (dir / "log") + " 2>&1 & echo $!";
  const long pid = std::stol(run_command(cmd).output);
  std::error_code ec;
  for (int i = 0; i < 2000 && !(std::filesystem::file_size(dir / "out/journal.qsj", ec) > 40000 && !ec); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return pid;
}

// The private folders the coordinator had (its socket's under $TMPDIR, here the test's own, and
// the shared-memory one under /dev/shm) outlive it; the next run removes them.
std::vector<std::string> run_dirs_of(const std::string& parent, long pid) {
  std::vector<std::string> found;
  std::error_code ec;
  const std::string prefix = pid < 0 ? "quicksand-" : "quicksand-" + std::to_string(pid) + "-";  // -1: any
  for (const auto& e : std::filesystem::directory_iterator(parent, ec))
    if (e.path().filename().string().rfind(prefix, 0) == 0) found.push_back(e.path().string());
  return found;
}

TEST(FaultsIntegration, KilledCoordinatorLeavesAReadableJournalAndNoNodes) {
  TempDir dir;
  const std::string env = "TMPDIR=" + dir.path.string() + " ";
  const long pid = start_long_run(dir, env);
  ASSERT_EQ(::kill(static_cast<pid_t>(pid), SIGKILL), 0);
  for (int i = 0; i < 100 && process_alive(pid); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_FALSE(process_alive(pid));
  EXPECT_EQ(run_dirs_of(dir.path.string(), pid).size(), 1u) << "the killed coordinator's run folder";
  const bool shm = std::filesystem::is_directory("/dev/shm");
  // The next run, in the same places, removes what the killed one left (and its own).
  const auto next =
      run_command(env + bin("coordinator") + " run " + source("configs/oscillators/scene.textproto") +
                  " --out " + (dir / "out2") + " --no-progress --journal none");
  EXPECT_EQ(next.exit_code, 0) << next.output;
  EXPECT_TRUE(run_dirs_of(dir.path.string(), pid).empty());
  if (shm) {
    EXPECT_TRUE(run_dirs_of("/dev/shm", pid).empty());
  }
  EXPECT_TRUE(run_dirs_of(dir.path.string(), -1).empty()) << "the second run's own folder";
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto j = journal::read(dir / "out/journal.qsj");
  EXPECT_FALSE(j.finished);
  ASSERT_GT(j.records.size(), 10u);
  // The node pids are in their Hello records.
  int hellos = 0;
  for (const auto& r : j.records) {
    wire::pb::Envelope env;
    if (r.direction() != journal::pb::FROM_NODE || !env.ParseFromString(r.envelope()) || !env.has_hello())
      continue;
    ++hellos;
    long node = env.hello().pid();
    for (int i = 0; i < 100 && process_alive(node); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_FALSE(process_alive(node)) << "node pid " << node;
  }
  EXPECT_EQ(hellos, 2);
}

// Ctrl-C (SIGINT) stops the run in order: exit 1, status interrupted in summary.json and in the
// journal's trailer, no node left.
TEST(FaultsIntegration, InterruptStopsTheRunInOrder) {
  TempDir dir;
  const long pid = start_long_run(dir);
  ASSERT_EQ(::kill(static_cast<pid_t>(pid), SIGINT), 0);
  for (int i = 0; i < 500 && process_alive(pid); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_FALSE(process_alive(pid));
  const auto s = read_json(dir / "out/summary.json");
  EXPECT_EQ(s["status"], "interrupted");
  EXPECT_EQ(s["exit_code"], 1);
  const auto j = journal::read(dir / "out/journal.qsj");
  EXPECT_TRUE(j.finished);
  EXPECT_EQ(j.status, "interrupted");
  for (const char* role : {"dem", "cfd"})
    EXPECT_FALSE(process_alive(s["nodes"][role].value("pid", 0L))) << role;
}

// Failures found after the scene was read still leave --out alone when they come before the run.
TEST(FaultsIntegration, AnUnusableJournalPathWritesNothing) {
  TempDir dir;
  const auto r = coordinator_run(source("configs/oscillators/scene.textproto"), dir / "out",
                                 "--journal " + (dir / "no/such/folder/j.qsj"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

// An attached node has no parent to die with: when the coordinator vanishes (SIGKILL), the node
// notices the lost connection and stops within about 10 s (exit 3).
TEST(FaultsIntegration, AttachedNodeStopsWhenTheCoordinatorVanishes) {
  TempDir dir;
  const std::string ep = "ipc://" + (dir / "attach.sock");
  const long coord = std::stol(
      run_command(bin("coordinator") + " run " + source("configs/oscillators/scene.textproto") + " --out " +
                  (dir / "out") + " --no-progress --set time.t_end_s=4000 --attach dem=" + ep + " > " +
                  (dir / "log") + " 2>&1 & echo $!")
          .output);
  ASSERT_TRUE(wait_for_text(dir / "log", "start it with:"));
  const long node = std::stol(
      run_command(bin("oscillator_node") + " --connect " + ep + " --role dem > " + (dir / "node.log") + " 2>&1 & echo $!")
          .output);
  std::error_code ec;
  for (int i = 0; i < 2000 && !(std::filesystem::file_size(dir / "out/journal.qsj", ec) > 40000 && !ec); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(::kill(static_cast<pid_t>(coord), SIGKILL), 0);
  // 10 s of grace, checked every second by the node: 15 s is ample.
  for (int i = 0; i < 150 && process_alive(node); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_FALSE(process_alive(node));
  std::ifstream log(dir / "node.log");
  const std::string text((std::istreambuf_iterator<char>(log)), {});
  EXPECT_NE(text.find("the coordinator is gone"), std::string::npos) << text;
}

}  // namespace
}  // namespace qs::test
