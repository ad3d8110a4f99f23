// Only what a scene needs (ARCHITECTURE §5, issue 18): for every shipped scene, what `coordinator
// validate` reports the nodes run matches what the scene asks for, and nothing more — no CFD node
// for a dry scene, no VOF for one fluid, no rolling torque without a rolling model, no field on
// the wire that no active model reads. The nodes' reports are what the run builds (each node
// builds only its active terms from the same settings), so a node that started computing a model
// the scene did not ask for, or sending a field nobody reads, fails here.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "run_helpers.hpp"

namespace fs = std::filesystem;
using namespace qs::test;

namespace {

std::vector<std::string> shipped_scenes() {
  std::vector<std::string> out;
  for (const char* dir : {"configs", "bench"})
    for (const auto& e : fs::recursive_directory_iterator(source(dir)))
      if (e.is_regular_file() && e.path().extension() == ".textproto") out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// The scene's text without comments (so that a comment naming a model does not count).
std::string uncommented(const std::string& text) {
  std::istringstream in(text);
  std::string line, out;
  while (std::getline(in, line)) {
    bool quoted = false;
    std::size_t cut = line.size();
    for (std::size_t i = 0; i < line.size(); ++i) {
      if (line[i] == '"') quoted = !quoted;
      if (line[i] == '#' && !quoted) {
        cut = i;
        break;
      }
    }
    out += line.substr(0, cut) + "\n";
  }
  return out;
}

// The line of `out` that starts with `prefix` ("" when none).
std::string line_of(const std::string& out, const std::string& prefix) {
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(prefix, 0) == 0) return line;
  return "";
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The field names of a "<role> sends: a, b, c" line.
std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  const auto colon = line.find(':');
  if (colon == std::string::npos) return out;
  std::istringstream in(line.substr(colon + 1));
  std::string f;
  while (std::getline(in, f, ',')) {
    f.erase(0, f.find_first_not_of(' '));
    out.push_back(f);
  }
  return out;
}

// The consolidation scenes need c_v's two measured inputs before they validate (their analysis
// refuses zeros); any positive values do for what is checked here.
std::string extra_sets(const std::string& text) {
  return has(text, "consolidation {") ? " --set analysis.consolidation.permeability_m2=1e-9"
                                        " --set analysis.consolidation.constrained_modulus_pa=1e5"
                                      : "";
}

TEST(ActiveModels, EveryShippedSceneRunsOnlyWhatItAsksFor) {
  const auto scenes = shipped_scenes();
  ASSERT_GT(scenes.size(), 20u);
  int checked_dem = 0, checked_cfd = 0;
  for (const auto& path : scenes) {
    SCOPED_TRACE(path);
    const std::string text = uncommented(read_text(path));
    if (has(text, "lammps_dem_node") && !fs::exists(bin("lammps_dem_node"))) continue;  // built without LAMMPS
    const auto r = run_command("cd " + fs::path(path).parent_path().string() + " && " + bin("coordinator") +
                               " validate " + fs::path(path).filename().string() + extra_sets(text));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const std::string& out = r.output;
    const bool wet = has(text, "\ncfd {");
    // A dry scene launches no CFD node and sends nothing.
    EXPECT_EQ(has(out, "cfd: none (dry scene: no CFD node is launched)"), !wet) << out;
    if (!wet) {
      EXPECT_FALSE(has(out, "dem sends:")) << out;
      EXPECT_FALSE(has(out, "cfd sends:")) << out;
    }
    const bool dem_node = has(out, "(program dem_node)"), lammps = has(out, "(program lammps_dem_node)");
    const bool cfd_node = has(out, "(program cfd_node)");
    // No rolling torque without a rolling model (dem_node: `rolling none` unless one is chosen;
    // lammps_dem_node: `no rolling` unless `rolling sds`).
    if (dem_node) {
      ++checked_dem;
      const std::string models = line_of(out, "dem models:");
      // The contact section's rolling model: `rolling { <model> { ... } }`, none unless named.
      std::smatch m;
      const bool rolling = std::regex_search(text, m, std::regex(R"(rolling\s*\{\s*([a-z_]+)\s*\{)")) && m[1] != "none";
      EXPECT_EQ(has(models, "rolling none"), !rolling) << models;
      // Fluid forces only with a fluid.
      EXPECT_EQ(has(out, "dem fluid forces:"), has(text, "fluid_forces {")) << out;
    }
    if (lammps) {
      ++checked_dem;
      EXPECT_EQ(has(line_of(out, "lammps: "), "no rolling"), !has(text, "sds {")) << line_of(out, "lammps: ");
    }
    if (cfd_node) {
      ++checked_cfd;
      // No VOF for one fluid: the surface is named only when the scene has one, and its water
      // fraction goes on the wire only then (and only if the DEM node reads it).
      const std::string phases = line_of(out, "cfd phases:");
      const bool vof = has(text, "vof {"), fixed = has(text, "static {");
      EXPECT_EQ(has(phases, "surface none (water only)"), !vof && !fixed) << phases;
      EXPECT_EQ(has(phases, "surface vof"), vof) << phases;
      const std::string cfd_sends = line_of(out, "cfd sends:"), dem_sends = line_of(out, "dem sends:");
      const auto sent = fields(cfd_sends);
      EXPECT_EQ(std::count(sent.begin(), sent.end(), "water_fraction"), 0) << cfd_sends;  // no DEM model reads it
      EXPECT_EQ(std::count(sent.begin(), sent.end(), "pressure"), 0) << cfd_sends;        // nor the pressure
      // The pressure gradient only for a MODEL_A drag law (its -V grad p force reads it).
      const bool model_a = has(out, "(MODEL_A)");
      EXPECT_EQ(std::count(sent.begin(), sent.end(), "pressure_gradient"), model_a ? 1 : 0) << cfd_sends << "\n" << out;
      // The fluid reads positions and radii (its porosity), and the fluid force with its
      // coefficient only when the DEM node has fluid forces; never the grains' velocities or ids.
      EXPECT_EQ(dem_sends, has(out, "fluid forces: drag") || has(out, "lammps fluid forces")
                               ? "dem sends: positions, radii, fluid_force, drag_beta"
                               : "dem sends: positions, radii")
          << out;
    }
  }
  // Every node kind was looked at (a build without LAMMPS skips its twins).
  EXPECT_GT(checked_dem, 15);
  EXPECT_GT(checked_cfd, 10);
}

}  // namespace
