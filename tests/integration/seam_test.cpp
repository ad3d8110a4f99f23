// The seam (docs/decisions.md §48): the coordinator and replay_node link no solver code. Their link
// lines (from the build's own files) name no solver library or node schema, and their binaries
// define no symbol of dem_node's, cfd_node's or the oscillator's code or schemas. Would fail if
// coordinator/CMakeLists.txt linked qs_dem or qs_cfd again, or if a coordinator source included a
// node's header and used it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "run_helpers.hpp"

namespace qs::test {
namespace {

namespace fs = std::filesystem;

// The libraries a target is linked with, as the build system will pass them to the linker:
// Ninja's build.ninja (LINK_LIBRARIES of the target's link edge), or Make's link.txt.
std::string link_line(const std::string& target) {
  const fs::path build = fs::path(QS_BIN_DIR).parent_path();
  if (std::ifstream ninja(build / "build.ninja"); ninja) {
    const std::string head = "build bin/" + target + ":";
    bool in_block = false;
    for (std::string line; std::getline(ninja, line);) {
      if (line.rfind("build ", 0) == 0) in_block = line.rfind(head, 0) == 0;
      if (in_block && line.find("LINK_LIBRARIES =") != std::string::npos) return line;
    }
    return "";
  }
  for (const char* dir : {"coordinator"}) {
    std::ifstream txt(build / dir / "CMakeFiles" / (target + ".dir") / "link.txt");
    if (txt) return std::string((std::istreambuf_iterator<char>(txt)), {});
  }
  return "";
}

class Seam : public ::testing::TestWithParam<const char*> {};

TEST_P(Seam, LinkLineHoldsNoSolverLibrary) {
  const std::string line = link_line(GetParam());
  ASSERT_FALSE(line.empty()) << "no link line found for " << GetParam();
  EXPECT_NE(line.find("libqs_common.a"), std::string::npos) << line;  // the test reads the right line
  for (const char* lib : {"libqs_dem.a", "libqs_cfd.a", "libqs_dem_proto.a", "libqs_cfd_proto.a", "libqs_oscillator.a",
                          "libqs_oscillator_proto.a", "libqs_lammps_plan.a", "libqs_lammps_proto.a", "lammps"})
    EXPECT_EQ(line.find(lib), std::string::npos) << GetParam() << " links " << lib << ":\n" << line;
}

// The lines of `nm -C --defined-only` of a program that name a node's namespace (at most 10).
std::vector<std::string> node_symbols(const std::string& program) {
  const auto r = run_command("nm -C --defined-only " + bin(program) + " 2>&1");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("qs::"), std::string::npos) << "nm lists no qs:: symbol in " << program;
  std::istringstream in(r.output);
  std::vector<std::string> found;
  for (std::string line; std::getline(in, line) && found.size() < 10;)
    for (const char* ns : {"qs::dem::", "qs::cfd::", "qs::oscillator::", "quicksand::dem::", "quicksand::cfd::",
                           "quicksand::oscillator::", "qs::lmp::", "quicksand::lammps::"})
      if (line.find(ns) != std::string::npos) {
        found.push_back(line);
        break;
      }
  return found;
}

TEST_P(Seam, BinaryDefinesNoSymbolOfANode) {
  const auto found = node_symbols(GetParam());
  EXPECT_TRUE(found.empty()) << GetParam() << " carries node code, e.g.:\n" << (found.empty() ? "" : found.front());
}

// The check above sees node code where there is some.
TEST(SeamControl, TheSymbolCheckFindsDemNodesCode) { EXPECT_FALSE(node_symbols("dem_node").empty()); }

INSTANTIATE_TEST_SUITE_P(CoordinatorAndReplayNode, Seam, ::testing::Values("coordinator", "replay_node"));

}  // namespace
}  // namespace qs::test
