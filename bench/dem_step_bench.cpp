// The DEM step loop of a scene, driven block by block from standard input, for A/B timing of two
// builds on a shared, noisy machine (bench/dem_ab.py runs two of these, one block at a time each,
// alternating, so that both see the same load).
//
//   build/bin/dem_step_bench SCENE [--set dem.KEY=VALUE ...]
//
// Builds the scene's DEM side as dem_node does (build_dem_scene; the grains due at t = 0 are
// inserted, later insertions are not run), then reads commands, one a line:
//   run K   steps K times; prints `ok <seconds> <particles> <steps so far>` (steady clock, the steps only)
//   state   prints `state <fingerprint> <neighbour builds> <list pairs>`: FNV-1a (64 bit) of the
//           grains' id, x, v and w bits in id order, so two builds can be checked for the same bits
//   dump F  writes the grains (id x y z vx vy vz wx wy wz, 17 digits, in id order) to file F
// and exits at end of input. Exit codes: 0 ok, 2 usage or a bad scene (the message on stderr).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include "dem_scene.hpp"
#include "quicksand/config.hpp"
#include "quicksand/dem/v1/dem.pb.h"
#include "quicksand/error.hpp"
#include "quicksand/hash.hpp"
#include "quicksand/node.hpp"

namespace {

// The grains' indices in id order (indices change at every list build; ids do not).
std::vector<std::size_t> id_order(const qs::dem::Particles& p) {
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return p.id[a] < p.id[b]; });
  return order;
}

std::uint64_t fingerprint(const qs::dem::Particles& p) {
  std::vector<unsigned char> bytes;
  auto put = [&](const void* data, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(data);
    bytes.insert(bytes.end(), c, c + n);
  };
  for (std::size_t i : id_order(p)) put(&p.id[i], sizeof p.id[i]), put(&p.x[i], sizeof p.x[i]), put(&p.v[i], sizeof p.v[i]), put(&p.w[i], sizeof p.w[i]);
  return qs::fnv1a64(bytes.data(), bytes.size());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0) {
    std::fprintf(stderr, "usage: dem_step_bench SCENE [--set dem.KEY=VALUE ...]   (commands on stdin: run K | state | dump FILE)\n");
    return 2;
  }
  const std::string path = argv[1];
  qs::dem::DemScene s;
  try {
    // The scene's dem section, cut out and parsed as the coordinator and dem_node do (--set
    // dem.X=V reaches the setting X; the time section gives the window and sub-steps).
    std::vector<std::string> overrides;
    for (int a = 2; a < argc; ++a) {
      if (std::strcmp(argv[a], "--set") != 0 || a + 1 >= argc) {
        std::fprintf(stderr, "dem_step_bench: unexpected argument '%s' (give --set dem.KEY=VALUE)\n", argv[a]);
        return 2;
      }
      overrides.push_back(argv[++a]);
    }
    qs::ConfigureRequest r = qs::configure_request_for(qs::read_file(path), "dem", path, overrides);
    r.scene_dir = std::filesystem::absolute(path).parent_path().string();
    quicksand::dem::v1::DemSettings settings;
    qs::SourceMap map;
    map.file = path;
    qs::parse_settings(r, &settings, &map);
    const qs::dem::StepTime t = qs::dem::derived_step_time(settings, map, r.scene_dir, {r.window_s, r.dem_substeps});
    s = qs::dem::build_dem_scene(settings, map, r.scene_dir, t);
  } catch (const qs::ConfigError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  qs::dem::DemSystem& sys = *s.system;
  qs::dem::insert_due(s, 0.0);
  sys.compute_forces();
  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    std::string cmd;
    in >> cmd;
    if (cmd == "run") {
      long k = 0;
      in >> k;
      const auto t0 = std::chrono::steady_clock::now();
      for (long i = 0; i < k; ++i) sys.step();
      const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf("ok %.9f %zu %llu\n", sec, sys.particles().size(), static_cast<unsigned long long>(sys.steps()));
    } else if (cmd == "state") {
      std::printf("state %016llx %llu %zu\n", static_cast<unsigned long long>(fingerprint(sys.particles())),
                  static_cast<unsigned long long>(sys.neighbour_builds()), sys.list_pairs());
    } else if (cmd == "dump") {
      std::string file;
      in >> file;
      const auto& p = sys.particles();
      FILE* f = std::fopen(file.c_str(), "w");
      if (!f) {
        std::printf("error cannot write %s\n", file.c_str());
        continue;
      }
      for (std::size_t i : id_order(p))
        std::fprintf(f, "%lld %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", static_cast<long long>(p.id[i]),
                     p.x[i].x, p.x[i].y, p.x[i].z, p.v[i].x, p.v[i].y, p.v[i].z, p.w[i].x, p.w[i].y, p.w[i].z);
      std::fclose(f);
      std::printf("ok 0 %zu %llu\n", p.size(), static_cast<unsigned long long>(sys.steps()));
    } else if (!cmd.empty()) {
      std::printf("error unknown command '%s' (run K | state | dump FILE)\n", cmd.c_str());
    }
    std::fflush(stdout);
  }
  return 0;
}
