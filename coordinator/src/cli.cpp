// The coordinator's command line: run, validate, replay, analyse.
#include <algorithm>
#include <filesystem>
#include <cstdio>
#include <cstring>

#include <fmt/format.h>

#include "quicksand/error.hpp"
#include "quicksand/journal.hpp"
#include "quicksand/log.hpp"
#include "analyse.hpp"
#include "run.hpp"
#include "scene.hpp"

namespace qs::coord {

namespace {

const char* kUsage = R"(usage:
  coordinator run SCENE [--out DIR] [--set PATH=VALUE]... [--journal FILE|none]
                        [--journal-mode full|headers|window:K] [--attach ROLE=ENDPOINT]...
                        [--check-determinism] [--no-progress] [--no-shm]
  coordinator validate SCENE [--set PATH=VALUE]... [--write-scene FILE]
  coordinator replay JOURNAL --role dem|cfd [--swap SCENE] [--set PATH=VALUE]... [--out DIR]
                             [--attach ROLE=ENDPOINT]
                        (--swap: run SCENE's node for the role and report how far its replies are
                         from the recorded ones, window by window)
  coordinator analyse JOURNAL [--out DIR]      (the scene's analysis again, from a full journal)

exit codes: 0 ok, 1 run failed (diverged, not converged, not deterministic, replay diverged,
            interrupted), 2 usage or config error (nothing written),
            3 a node failed (error, crash, hang) or broke the protocol
)";

Role parse_role(const std::string& r, const std::string& where) {
  if (r == "dem") return Role::dem;
  if (r == "cfd") return Role::cfd;
  throw ConfigError(where, fmt::format("'{}' is not a role", r), "the roles are dem and cfd",
                    "write dem or cfd");
}

struct Args {
  std::string command, target;
  RunOptions run;
  std::string role, write_scene, swap;
};

Args parse(int argc, char** argv) {
  Args a;
  if (argc < 2) throw ConfigError("command line", "no command", "see usage", kUsage);
  a.command = argv[1];
  if (a.command == "--help" || a.command == "-h" || a.command == "help") {
    std::fputs(kUsage, stdout);
    std::exit(0);
  }
  const std::vector<std::string> commands{"run", "validate", "replay", "analyse"};
  if (std::find(commands.begin(), commands.end(), a.command) == commands.end())
    throw ConfigError("command line", fmt::format("unknown command '{}'", a.command),
                      "the commands are run, validate, replay and analyse",
                      nearest(a.command, commands).empty() ? std::string("see coordinator --help")
                                                           : fmt::format("did you mean '{}'?", nearest(a.command, commands)));
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc)
        throw ConfigError("command line", fmt::format("{} needs a value", arg), "see usage", kUsage);
      return argv[++i];
    };
    if (arg == "--out")
      a.run.out_dir = value();
    else if (arg == "--set")
      a.run.overrides.push_back(value());
    else if (arg == "--journal")
      a.run.journal_path = value();
    else if (arg == "--journal-mode")
      a.run.journal_options = journal::parse_mode(value());
    else if (arg == "--attach") {
      const std::string v = value();
      const auto eq = v.find('=');
      if (eq == std::string::npos)
        throw ConfigError("--attach " + v, "no '=' in the value", "--attach takes ROLE=ENDPOINT",
                          "write e.g. --attach dem=tcp://127.0.0.1:5555");
      a.run.attach[parse_role(v.substr(0, eq), "--attach " + v)] = v.substr(eq + 1);
    } else if (arg == "--check-determinism")
      a.run.check_determinism = true;
    else if (arg == "--no-progress")
      a.run.progress = false;
    else if (arg == "--no-shm")
      a.run.shared_memory = false;
    else if (arg == "--role")
      a.role = value();
    else if (arg == "--write-scene")
      a.write_scene = value();
    else if (arg == "--swap")
      a.swap = value();
    else if (!arg.empty() && arg[0] == '-') {
      const std::vector<std::string> flags{
          "--out",         "--set",    "--journal", "--journal-mode", "--attach", "--check-determinism",
          "--no-progress", "--no-shm", "--role",    "--write-scene",  "--swap"};
      const std::string n = nearest(arg, flags);
      throw ConfigError(
          "command line", fmt::format("unknown option '{}'", arg), "see usage",
          n.empty() ? std::string("see coordinator --help") : fmt::format("did you mean '{}'?", n));
    } else if (a.target.empty())
      a.target = arg;
    else
      throw ConfigError("command line", fmt::format("unexpected argument '{}'", arg), "see usage", kUsage);
  }
  if (a.target.empty())
    throw ConfigError("command line",
                      fmt::format("'{}' needs a {}", a.command,
                                  a.command == "replay" || a.command == "analyse" ? "JOURNAL" : "SCENE"),
                      "see usage", kUsage);
  return a;
}

// validate launches the nodes (or waits for attached ones) to have them check their settings and
// report, prints the resolved scene, the active models and the derived numbers, and stops them.
int validate(const Args& a) {
  RunOptions o = a.run;
  o.scene_path = a.target;
  o.validate_only = true;
  o.write_scene = a.write_scene;
  return run(o);
}

int replay(Args a) {
  if (a.role.empty())
    throw ConfigError("command line", "replay needs --role dem|cfd", "replay runs one role live",
                      "add --role dem or --role cfd");
  ReplaySetup setup;
  setup.journal_path = a.target;
  setup.live = parse_role(a.role, "--role " + a.role);
  setup.recorded = journal::read(a.target);
  if (!a.swap.empty()) setup.swap_scene = a.swap;
  const auto& h = setup.recorded.header;
  if (h.mode() != journal::pb::FULL)
    throw ConfigError(a.target,
                      "the journal holds no payloads (it was recorded with --journal-mode "
                      "headers or window:K)",
                      "replay serves the recorded outputs of the partner, so it needs a full journal",
                      "record the run with --journal-mode full (the default)");
  if (setup.recorded.truncated || !setup.recorded.finished || setup.recorded.status != "ok") {
    // Replay the windows the recording holds whole: all but the last one it reached.
    std::uint64_t last = 0;
    bool any = false;
    for (const auto& r : setup.recorded.records)
      if (r.direction() == journal::pb::FROM_NODE) {
        last = std::max<std::uint64_t>(last, r.window());
        any = true;
      }
    if (!any || last == 0)
      throw ConfigError(a.target, "the journal holds no complete window",
                        "replay needs at least one window recorded whole", "record a longer run");
    setup.windows = last;
    log::warn(
        "the recorded run did not end in order ({}); replaying windows 0..{}, before the one it "
        "stopped in",
        setup.recorded.status.empty() ? "no trailer" : "status " + setup.recorded.status, last - 1);
  }
  for (const auto& r : setup.recorded.records)
    if (r.direction() == journal::pb::FROM_NODE) {
      if (r.window() >= setup.iterations.size()) setup.iterations.resize(r.window() + 1, 0);
      setup.iterations[r.window()] = std::max(setup.iterations[r.window()], r.iteration() + 1);
    }
  RunOptions o = a.run;
  o.scene_path = h.scene_path() + " (from " + a.target + ")";
  o.scene_text = h.scene_text();
  o.scene_dir = std::filesystem::absolute(h.scene_path()).parent_path().string();
  o.check_determinism = h.check_determinism();
  if (o.journal_path.empty()) o.journal_path = "none";
  if (o.out_dir.empty()) o.out_dir = a.target + ".replay";
  o.replay = std::move(setup);
  return run(o);
}

}  // namespace

int coordinator_main(int argc, char** argv) {
  log::set_program("coordinator");
  try {
    Args a = parse(argc, argv);
    if (!a.swap.empty() && a.command != "replay")
      throw ConfigError("--swap " + a.swap, fmt::format("'{}' takes no --swap", a.command),
                        "--swap is an option of replay: a swapped node against a recording",
                        fmt::format("coordinator replay JOURNAL --role dem --swap {}", a.swap));
    if (a.command == "validate") return validate(a);
    if (a.command == "replay") return replay(std::move(a));
    if (a.command == "analyse") return analyse(a.target, a.run.out_dir);
    a.run.scene_path = a.target;
    return run(a.run);
  } catch (const Error& e) {
    log::error("{}", format_error(e));
    return static_cast<int>(e.code());
  } catch (const std::exception& e) {
    log::error("internal error: {}", e.what());
    return static_cast<int>(ExitCode::run_failed);
  }
}

}  // namespace qs::coord
