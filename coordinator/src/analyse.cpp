// `coordinator analyse JOURNAL`: a scene's analysis run again from a FULL journal, without any node.
// The analysis is fed what it was fed live (analysis/analysis.hpp): the nodes' reports from their
// recorded Configured replies, the outputs of Init (Ready) and each window's accepted outputs (the
// last Advanced of each role in the window: the converged iteration of an implicit scheme, the
// repeat of --check-determinism). The metrics are the live run's, bit for bit.
#include "analyse.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "analysis/analysis.hpp"
#include "quicksand/error.hpp"
#include "quicksand/journal.hpp"
#include "quicksand/log.hpp"
#include "quicksand/wire_codec.hpp"
#include "run.hpp"
#include "scene.hpp"

namespace qs::coord {

namespace fs = std::filesystem;
namespace pb = wire::pb;

namespace {

struct Recorded {
  std::map<Role, NodeReport> reports;
  std::map<Role, FieldSet> initial;                          // Init's Ready
  std::map<Role, std::map<std::uint64_t, FieldSet>> accepted;  // window -> last Advanced
};

Recorded recorded_outputs(const journal::Contents& c, const std::string& path) {
  Recorded out;
  std::map<Role, bool> init_sent;
  for (const auto& rec : c.records) {
    const Role role = wire::from_wire(static_cast<pb::Role>(rec.role()));
    const Frames frames = journal::frames_of(rec);
    const pb::Envelope env = wire::decode_envelope(frames, path);
    if (rec.direction() == journal::pb::TO_NODE) {
      if (env.has_init()) init_sent[role] = true;
      continue;
    }
    if (env.has_configured()) {
      out.reports[role] = wire::report_from_wire(env.configured().report());
    } else if (env.has_ready() && init_sent[role] && !out.initial.count(role)) {
      out.initial[role] = wire::decode_fields(env.ready().output(), frames, path);
    } else if (env.has_advanced()) {
      out.accepted[role][rec.window()] = wire::decode_fields(env.advanced().output(), frames, path);
    }
  }
  return out;
}

}  // namespace

int analyse(const std::string& journal_path, const std::string& out_dir) {
  const journal::Contents c = journal::read(journal_path);
  const auto& h = c.header;
  if (h.mode() != journal::pb::FULL)
    throw ConfigError(journal_path, "the journal holds no payloads (it was recorded with --journal-mode headers or window:K)",
                      "an analysis reads the exchanged outputs of every window, so it needs a full journal",
                      "record the run with --journal-mode full (the default)");
  if (!c.finished || c.status != "ok")
    throw ConfigError(journal_path,
                      fmt::format("the recorded run did not end in order ({})",
                                  c.finished ? "status " + c.status : std::string("no trailer")),
                      "an analysis compares a whole run with its reference",
                      "analyse the journal of a run that finished with status ok");
  // The scene as the run resolved it, completed with the nodes' recorded reports.
  ResolvedScene s = resolve_scene_text(h.scene_text(), h.scene_path() + " (from " + journal_path + ")", {},
                                       fs::absolute(h.scene_path()).parent_path().string());
  Recorded r = recorded_outputs(c, journal_path);
  for (Role role : {Role::dem, Role::cfd}) {
    if (role == Role::cfd && !s.has_cfd) continue;
    if (!r.reports.count(role) || !r.initial.count(role))
      throw ConfigError(journal_path, fmt::format("the journal holds no Configured or Init reply of the {} node", role_name(role)),
                        "an analysis starts from the nodes' reports and their initial outputs (protocol 2)",
                        "analyse a journal recorded by this version");
  }
  complete_scene(s, r.reports);
  auto a = analysis::make_analysis({s.scene, s.where, s.windows, s.scene.time().window_s(), s.has_cfd, s.reports});
  if (!a)
    throw ConfigError(journal_path, "the recorded scene has no analysis section",
                      "analyse runs the scene's benchmark analysis (analysis { ... })",
                      "record a scene with an analysis");
  for (Role role : {Role::dem, Role::cfd}) {
    if (role == Role::cfd && !s.has_cfd) continue;
    if (r.accepted[role].size() != s.windows || (s.windows > 0 && !r.accepted[role].count(s.windows - 1)))
      throw ConfigError(journal_path,
                        fmt::format("the journal holds {} windows of the {} node, the scene {}", r.accepted[role].size(),
                                    role_name(role), s.windows),
                        "an analysis needs every window", "analyse the journal of a whole run");
  }
  a->record(r.initial.at(Role::dem));
  if (s.has_cfd) a->record_fluid(r.initial.at(Role::cfd));
  for (std::uint64_t w = 0; w < s.windows; ++w) {
    a->record(r.accepted[Role::dem].at(w));
    if (s.has_cfd) a->record_fluid(r.accepted[Role::cfd].at(w));
  }
  // Written only now that everything was read and checked.
  const fs::path out = out_dir.empty() ? fs::path(journal_path + ".analysis") : fs::path(out_dir);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec)
    throw ConfigError("--out " + out.string(), fmt::format("cannot create the folder: {}", ec.message()),
                      "analyse writes its CSV files and analysis.json there", "pick another folder");
  nlohmann::ordered_json metrics = nlohmann::ordered_json::object(), parameters = nlohmann::ordered_json::object();
  a->finish(out, metrics, parameters);
  nlohmann::ordered_json doc;
  doc["journal"] = journal_path;
  doc["scene"] = h.scene_path();
  doc["windows"] = s.windows;
  doc["metrics"] = metrics;
  doc["parameters"] = parameters;
  const fs::path file = out / "analysis.json";
  write_atomically(file, doc.dump(2) + "\n");
  for (const auto& [k, v] : metrics.items()) std::printf("%s = %s\n", k.c_str(), v.dump().c_str());
  log::info("analysis of {} in {}", journal_path, file.string());
  return 0;
}

}  // namespace qs::coord
