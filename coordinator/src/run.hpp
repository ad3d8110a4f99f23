// `coordinator run` and `coordinator replay`: the time loop, the coupling schemes, outputs.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "quicksand/journal.hpp"
#include "quicksand/node.hpp"

namespace qs::coord {

struct ReplaySetup {
  std::string journal_path;
  Role live = Role::dem;  // the role run live; the other is served by replay_node
  journal::Contents recorded;
  // A recording that did not end in order (crash, failure) is replayed up to the window before
  // its last one, then stopped without Shutdown.
  std::optional<std::uint64_t> windows;
  // The iterations each window took in the recording (index: window): an implicit scheme follows
  // them (scheme.hpp), whatever the live node's data would converge to.
  std::vector<std::uint32_t> iterations;
  // --swap SCENE: the live role's node from SCENE's section, compared field by field with figures
  // instead of bit for bit (docs/journal.md §6b).
  std::optional<std::string> swap_scene;
};

struct RunOptions {
  std::string scene_path;
  std::optional<std::string> scene_text;  // replay: the journal's scene instead of the file
  std::string scene_dir;                  // replay: the folder of the recorded scene
  std::vector<std::string> overrides;
  std::string out_dir;       // "" = out/<scene name>
  std::string journal_path;  // "" = <out>/journal.qsj, "none" = no journal
  journal::Options journal_options;
  std::map<Role, std::string> attach;  // role -> endpoint to wait on
  bool check_determinism = false;
  bool progress = true;  // the progress line, when stderr is a terminal
  bool shared_memory = true;              // large frames of launched nodes through /dev/shm
  std::optional<ReplaySetup> replay;
  bool validate_only = false;  // `coordinator validate`: configure the nodes, print, stop
  std::string write_scene;     // validate: write the resolved scene here
};

// Writes `text` to `path` through a temporary file and a rename: never a half-written file.
void write_atomically(const std::filesystem::path& path, const std::string& text);

// Runs a scene; returns the exit code. Errors are printed once, here.
int run(const RunOptions& options);

// Parses the command line of `run` / `replay` / `validate` and dispatches.
int coordinator_main(int argc, char** argv);

}  // namespace qs::coord
