#include "scene.hpp"

#include <filesystem>

#include <google/protobuf/descriptor.h>

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "quicksand/config.hpp"
#include "quicksand/error.hpp"
#include "quicksand/hash.hpp"
#include "preflight/preflight.hpp"

namespace qs::coord {
namespace gp = google::protobuf;

std::string ResolvedScene::scheme_name() const {
  return cfg::Scheme_Name(scheme);
}

std::string ResolvedScene::acceleration_name() const {
  if (scheme != cfg::SERIAL_IMPLICIT) return "none";
  const auto& im = scene.coupling().implicit();
  switch (im.acceleration_case()) {
    case cfg::Implicit::kConstant:
      return "constant";
    case cfg::Implicit::kAitken:
      return "aitken";
    case cfg::Implicit::kAnderson:
      return "anderson";
    default:
      return "constant";
  }
}

std::string ResolvedScene::model_of(Role r) const {
  auto it = reports.find(r);
  return it == reports.end() || it->second.model.empty() ? "none" : it->second.model;
}

namespace {

// The rules that need no node: the nodes, the coupling scheme.
void check_coordination(ResolvedScene& s) {
  const auto& sc = s.scene;
  const auto& w = s.where;
  if (!sc.has_dem())
    throw ConfigError(w.where(""), "the scene has no dem section",
                      "every scene has a DEM node (a dry scene has no cfd section)",
                      "add dem { launch { program: \"dem_node\" } ... }");
  check_launch(sc.dem().launch(), "dem", w);
  s.has_cfd = sc.has_cfd();
  if (s.has_cfd) check_launch(sc.cfd().launch(), "cfd", w);
  // ---- the pre-flight guard's accepted risks name its checks
  for (int k = 0; k < sc.preflight().accept_size(); ++k) {
    const std::string& name = sc.preflight().accept(k);
    const auto& names = preflight::check_names();
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      const std::string near = nearest(name, names);
      throw ConfigError(w.where(fmt::format("preflight.accept[{}]", k)),
                        fmt::format("preflight.accept names '{}', which is no check of the guard", name),
                        fmt::format("the checks are {}", fmt::join(names, ", ")),
                        near.empty() ? "name one of them (docs/preflight.md)" : fmt::format("did you mean '{}'?", near));
    }
  }
  // ---- coupling
  const auto& c = sc.coupling();
  s.scheme = c.scheme() == cfg::SCHEME_UNSPECIFIED ? cfg::SERIAL_EXPLICIT : c.scheme();
  s.linear_waveform = c.waveform() == cfg::LINEAR;
  const bool implicit = s.scheme == cfg::SERIAL_IMPLICIT;
  if (c.has_implicit() && !implicit)
    throw ConfigError(w.where("coupling.implicit"),
                      fmt::format("an implicit section with scheme {}", s.scheme_name()),
                      "coupling.implicit applies to SERIAL_IMPLICIT only",
                      "set coupling.scheme: SERIAL_IMPLICIT, or remove the implicit section");
  if (s.linear_waveform && !implicit)
    throw ConfigError(w.where("coupling.waveform"),
                      fmt::format("waveform LINEAR with scheme {}", s.scheme_name()),
                      "a linear waveform needs the partner's value at the window's end, which only "
                      "an implicit scheme has when a node advances",
                      "set coupling.scheme: SERIAL_IMPLICIT, or waveform: CONSTANT");
  if (!s.has_cfd && (implicit || s.scheme == cfg::PARALLEL_EXPLICIT))
    throw ConfigError(w.where("coupling.scheme"),
                      fmt::format("scheme {} in a scene without a cfd node", s.scheme_name()),
                      "a dry scene runs the DEM node alone", "remove coupling.scheme");
  if (implicit) {
    const auto& im = c.implicit();
    s.min_iterations = std::max<std::uint32_t>(1, im.min_iterations());
    s.max_iterations = im.max_iterations() == 0 ? 50 : im.max_iterations();
    s.divergence_factor = im.divergence_factor() == 0 ? 1e8 : im.divergence_factor();
    if (s.min_iterations > s.max_iterations)
      throw ConfigError(
          w.where("coupling.implicit.min_iterations"),
          fmt::format("min_iterations {} > max_iterations {}", s.min_iterations, s.max_iterations),
          "min_iterations <= max_iterations", "lower min_iterations");
    for (const auto& [name, v] :
         {std::pair{"abs_tolerance", im.abs_tolerance()}, std::pair{"rel_tolerance", im.rel_tolerance()}})
      if (!(v >= 0) || !std::isfinite(v))
        throw ConfigError(w.where(std::string("coupling.implicit.") + name),
                          fmt::format("coupling.implicit.{} is {}", name, v),
                          "a tolerance is a finite number >= 0 (0 turns that measure off)",
                          "give a small positive number such as 1e-8");
    const bool global_measure = im.abs_tolerance() != 0 || im.rel_tolerance() != 0;
    if (!global_measure && im.data_size() == 0)
      throw ConfigError(w.where("coupling.implicit"), "no convergence measure is on",
                        "SERIAL_IMPLICIT needs abs_tolerance > 0 or rel_tolerance > 0 (or both)",
                        "add rel_tolerance: 1e-8 to coupling.implicit");
    std::set<std::string> seen;
    for (int k = 0; k < im.data_size(); ++k) {
      const auto& d = im.data(k);
      const std::string p = fmt::format("coupling.implicit.data[{}]", k);
      if (d.name().empty())
        throw ConfigError(w.where(p), fmt::format("{} has no name", p), "a datum is a field of the DEM node's output",
                          "add name: \"fluid_force\"");
      if (!seen.insert(d.name()).second)
        throw ConfigError(w.where(p + ".name"), fmt::format("datum '{}' is named twice", d.name()),
                          "each field is iterated on once", "remove one");
      for (const auto& [v, name] : {std::pair{d.abs_tolerance(), "abs_tolerance"}, std::pair{d.rel_tolerance(), "rel_tolerance"}})
        if (!(v >= 0) || !std::isfinite(v))
          throw ConfigError(w.where(p + "." + name), fmt::format("{}.{} is {}", p, name, v),
                            "a tolerance is a finite number >= 0 (0: the implicit section's)", "give a small positive number");
      if (!global_measure && d.abs_tolerance() == 0 && d.rel_tolerance() == 0)
        throw ConfigError(w.where(p), fmt::format("datum '{}' has no convergence measure", d.name()),
                          "each datum needs abs_tolerance or rel_tolerance, its own or the implicit section's",
                          "add rel_tolerance: 1e-8 to it or to coupling.implicit");
    }
    if (!(s.divergence_factor > 1))
      throw ConfigError(w.where("coupling.implicit.divergence_factor"),
                        fmt::format("divergence_factor {}", s.divergence_factor),
                        "a residual this many times the window's first is divergence; > 1",
                        "leave it 0 for the default 1e8");
    if (im.has_constant() && im.constant().omega() < 0)
      throw ConfigError(w.where("coupling.implicit.constant.omega"),
                        fmt::format("omega {}", im.constant().omega()),
                        "omega >= 0 (0 means 1; above 1 over-relaxes)", "remove the sign");
    if (im.has_aitken() && (im.aitken().initial_omega() < 0 || im.aitken().max_omega() < 0))
      throw ConfigError(w.where("coupling.implicit.aitken"), "a negative relaxation factor",
                        "initial_omega and max_omega are >= 0 (0 means the default)", "remove the sign");
    if (im.has_anderson() && im.anderson().initial_omega() < 0)
      throw ConfigError(w.where("coupling.implicit.anderson.initial_omega"), "a negative relaxation factor",
                        "initial_omega >= 0 (0 means 0.5)", "remove the sign");
  }
}

}  // namespace

void check_launch(const cfg::Launch& l, const std::string& role, const SourceMap& where) {
  if (l.program().empty())
    throw ConfigError(where.where(role + ".launch"), fmt::format("{}.launch.program is empty", role),
                      "every node of the scene names the program that runs it",
                      fmt::format("add {} {{ launch {{ program: \"{}_node\" }} }}", role, role));
  if (l.reply_timeout_s() < 0 || l.startup_timeout_s() < 0)
    throw ConfigError(where.where(role + ".launch"), "a timeout is negative",
                      "timeouts are >= 0 (0 means the default)", "remove the sign");
}

// A scene without time.window_s: the window is dem_substeps DEM steps, and the step is
// time.dem_dt_s, or else the step the DEM node prefers (dem_node: dem.time_step.rayleigh_fraction,
// 0.2, of the Rayleigh time of the smallest grain), from its report. t_end_s is then rounded up to
// whole windows (docs/decisions.md).
void derive_window(ResolvedScene& s) {
  if (!s.scene.has_time() || s.scene.time().window_s() != 0) return;
  auto* t = s.scene.mutable_time();
  const std::uint32_t substeps = t->dem_substeps() == 0 ? 100 : t->dem_substeps();
  double dt = t->dem_dt_s();
  if (dt == 0) {
    const auto it = s.reports.find(Role::dem);
    dt = it == s.reports.end() ? 0 : it->second.preferred_step_s;
    if (!(dt > 0)) return;  // the time checks below say what is missing
    s.derived_step = true;
  }
  t->set_window_s(dt * substeps);
  if (t->t_end_s() > 0 && std::isfinite(t->t_end_s()))
    t->set_t_end_s(std::ceil(t->t_end_s() / t->window_s() * (1 - 1e-12)) * t->window_s());
}

namespace {

// Refuses a scene setting (`path`, in `field`) that names a field the node `from` does not write
// (its report's writes; a node that lists none is taken at its word).
void require_written(const ResolvedScene& s, const std::string& name, Role from, const std::vector<std::string>& writes,
                     const std::string& path, const std::string& field) {
  if (writes.empty() || std::find(writes.begin(), writes.end(), name) != writes.end()) return;
  const std::string near = nearest(name, writes);
  const std::string node = from == Role::dem ? "DEM" : "CFD";
  throw ConfigError(s.where.where(path), fmt::format("the {} node does not write '{}'", node, name),
                    fmt::format("{} names fields of the {} node's output (it reports: {})", field, node, fmt::join(writes, ", ")),
                    near.empty() ? std::string("name one of those") : fmt::format("did you mean '{}'?", near));
}

// What each node's partner is sent (coupling.dem_sends / cfd_sends, or the partner's reads).
void resolve_sends(ResolvedScene& s) {
  s.sends.clear();
  if (!s.has_cfd) {
    if (s.scene.coupling().dem_sends_size() > 0 || s.scene.coupling().cfd_sends_size() > 0)
      throw ConfigError(s.where.where(s.scene.coupling().dem_sends_size() > 0 ? "coupling.dem_sends" : "coupling.cfd_sends"),
                        "the scene has no cfd node to send to", "a dry scene exchanges nothing",
                        "remove coupling.dem_sends and cfd_sends, or add a cfd section");
    return;
  }
  for (Role from : {Role::dem, Role::cfd}) {
    const Role to = from == Role::dem ? Role::cfd : Role::dem;
    const auto& named = from == Role::dem ? s.scene.coupling().dem_sends() : s.scene.coupling().cfd_sends();
    const std::string field = from == Role::dem ? "coupling.dem_sends" : "coupling.cfd_sends";
    const auto fr = s.reports.find(from), tr = s.reports.find(to);
    const std::vector<std::string> writes = fr == s.reports.end() ? std::vector<std::string>{} : fr->second.capabilities.writes;
    std::vector<std::string> out;
    if (!named.empty()) {
      for (int k = 0; k < named.size(); ++k) {
        const std::string& n = named[k];
        require_written(s, n, from, writes, fmt::format("{}[{}]", field, k), field);
        out.push_back(n);
      }
      s.sends[from] = out;
      continue;
    }
    const std::vector<std::string> reads = tr == s.reports.end() ? std::vector<std::string>{} : tr->second.capabilities.reads;
    if (reads.empty() || writes.empty()) {
      s.sends[from] = std::nullopt;  // all of it
      continue;
    }
    for (const auto& w : writes)
      if (std::find(reads.begin(), reads.end(), w) != reads.end()) out.push_back(w);
    // Nothing in common is one-way coupling (dem_node without fluid forces reads nothing of the
    // fluid's): validate says so.
    s.sends[from] = out;
  }
}

}  // namespace

namespace {

// The pre-flight guard on the nodes' reports: its lines for validate, and the first refusal the
// scene does not accept thrown (exit 2), at the scene's coupling section.
void run_preflight(ResolvedScene& s) {
  preflight::Input in;
  in.scheme = s.scheme == cfg::SERIAL_IMPLICIT     ? preflight::Scheme::serial_implicit
              : s.scheme == cfg::PARALLEL_EXPLICIT ? preflight::Scheme::parallel_explicit
                                                   : preflight::Scheme::serial_explicit;
  in.window_s = s.scene.time().window_s();
  in.dem_substeps = s.dem_substeps;
  in.reports = &s.reports;
  const preflight::Result r = preflight::check(in);
  s.preflight_lines = r.lines;
  s.preflight_warnings = r.warnings;
  s.preflight_accepted.clear();
  const auto& accept = s.scene.preflight().accept();
  for (const auto& ref : r.refusals) {
    if (std::find(accept.begin(), accept.end(), ref.check) != accept.end()) {
      s.preflight_accepted.push_back(fmt::format("{} (accepted by preflight.accept): {}", ref.check, ref.what));
      continue;
    }
    throw ConfigError(s.where.where(s.scene.has_coupling() ? "coupling" : "time.window_s"),
                      "the pre-flight guard refuses the scene (" + ref.check + "): " + ref.what, ref.why, ref.fix);
  }
}

}  // namespace

void complete_scene(ResolvedScene& s, std::map<Role, NodeReport> reports) {
  s.reports = std::move(reports);
  derive_window(s);
  resolve_sends(s);
  // The data an implicit scheme judges convergence on are fields the DEM node writes.
  if (const auto it = s.reports.find(Role::dem); it != s.reports.end() && s.scheme == cfg::SERIAL_IMPLICIT) {
    const auto& writes = it->second.capabilities.writes;
    const auto& im = s.scene.coupling().implicit();
    for (int k = 0; k < im.data_size(); ++k)
      require_written(s, im.data(k).name(), Role::dem, writes, fmt::format("coupling.implicit.data[{}].name", k),
                      "coupling.implicit.data");
  }
  if (const auto it = s.reports.find(Role::dem); !s.has_cfd && it != s.reports.end() && !it->second.fluid_force_form.empty()) {
    const auto law = it->second.names.find("drag_law");
    throw ConfigError(s.where.where("dem"),
                      fmt::format("the DEM node has fluid forces{} but the scene has no fluid",
                                  law == it->second.names.end() ? "" : " (drag law " + law->second + ")"),
                      "fluid forces act between the grains and a cfd node",
                      "add a cfd section, or remove dem.fluid_forces");
  }
  const auto& sc = s.scene;
  const auto& w = s.where;
  // ---- time and the sub-cycling contract
  const auto& t = sc.time();
  if (!sc.has_time())
    throw ConfigError(w.where(""), "the scene has no time section",
                      "a scene says how long to run and how long a coupling window is",
                      "add time { t_end_s: 1.0 window_s: 0.01 }");
  if (!(t.window_s() > 0) || !std::isfinite(t.window_s()))
    throw ConfigError(w.where("time.window_s"), fmt::format("time.window_s is {}", t.window_s()),
                      "the coupling window is a positive time in seconds", "set time.window_s > 0");
  if (!(t.t_end_s() > 0) || !std::isfinite(t.t_end_s()))
    throw ConfigError(w.where("time.t_end_s"), fmt::format("time.t_end_s is {}", t.t_end_s()),
                      "the end time is a positive time in seconds", "set time.t_end_s > 0");
  const double n = t.t_end_s() / t.window_s();
  if (!std::isfinite(n) || n > 1e12)
    throw ConfigError(w.where("time.window_s"), fmt::format("t_end_s / window_s = {:g} windows", n),
                      "a run has at most 1e12 windows", "use a longer window or a shorter run");
  const double nr = std::round(n);
  if (nr < 1 || std::abs(n - nr) > 1e-9 * nr)
    throw ConfigError(w.where("time.t_end_s"),
                      fmt::format("t_end_s = {} is {:.12g} windows of {} s", t.t_end_s(), n, t.window_s()),
                      "the run is a whole number of coupling windows",
                      nr < 1 || std::floor(n) < 1
                          ? fmt::format("set time.t_end_s to at least {:.12g} (one window)", t.window_s())
                          : fmt::format("set time.t_end_s to {:.12g} or {:.12g}",
                                        std::floor(n) * t.window_s(), std::ceil(n) * t.window_s()));
  s.windows = static_cast<std::uint64_t>(nr);
  s.dem_substeps = t.dem_substeps() == 0 ? 100 : t.dem_substeps();
  if (t.dem_dt_s() < 0 || !std::isfinite(t.dem_dt_s()))
    throw ConfigError(w.where("time.dem_dt_s"), fmt::format("time.dem_dt_s is {}", t.dem_dt_s()),
                      "the DEM step is a positive time in seconds (0: derived from the window)",
                      "set time.dem_dt_s > 0 or leave it out");
  if (t.dem_dt_s() != 0) {
    const double dt = t.window_s() / s.dem_substeps;
    if (std::abs(dt - t.dem_dt_s()) > 1e-12 * dt)
      throw ConfigError(
          w.where("time.dem_dt_s"),
          fmt::format("a window of {} s is {:.12g} DEM steps of {} s, not {} steps of {:.12g} s",
                      t.window_s(), t.window_s() / t.dem_dt_s(), t.dem_dt_s(), s.dem_substeps, dt),
          "one coupling window (one CFD step) is exactly dem_substeps DEM steps",
          fmt::format("set time.dem_substeps to {}, or time.dem_dt_s to {:.12g}",
                      std::max(1.0, std::round(t.window_s() / t.dem_dt_s())), dt));
  }
  // ---- the DEM step against the DEM node's limit (its report), at the user's time section
  if (auto it = s.reports.find(Role::dem); it != s.reports.end() && it->second.max_stable_step_s > 0) {
    const double dt = t.window_s() / s.dem_substeps, limit = it->second.max_stable_step_s;
    if (dt > limit * (1 + 1e-12))
      throw ConfigError(
          w.where(t.dem_dt_s() != 0 ? "time.dem_dt_s" : "time.window_s"),
          fmt::format("the DEM step {:.4g} s (window {:.4g} s / {} sub-steps) is {:.3g} times the largest step "
                      "the DEM node accepts, {:.4g} s",
                      dt, t.window_s(), s.dem_substeps, dt / limit, limit),
          fmt::format("the DEM node resolves contacts only below its stable step (dem_node: "
                      "dem.time_step.max_rayleigh_fraction of the Rayleigh time, or of the linear contact time / 5); "
                      "the DEM node reports:\n    {}",
                      fmt::join(it->second.lines, "\n    ")),
          fmt::format("set time.window_s to at most {:.4g} s, or raise time.dem_substeps to at least {}",
                      limit * s.dem_substeps, static_cast<std::uint64_t>(std::ceil(t.window_s() / limit))));
  }
  run_preflight(s);
  s.text = assemble_text(s);
  s.hash = config_hash_string(s.text);
}

std::string assemble_text(const ResolvedScene& s) {
  // The coordinator's part as resolved, with each node's resolved settings in its section.
  cfg::Scene top = s.scene;
  top.clear_dem();
  top.clear_cfd();
  std::string out = to_textproto(top);
  for (Role r : {Role::dem, Role::cfd}) {
    if (r == Role::cfd && !s.has_cfd) continue;
    const cfg::NodeSection& sec = r == Role::dem ? s.scene.dem() : s.scene.cfd();
    std::string body = to_textproto(sec);
    if (auto it = s.reports.find(r); it != s.reports.end()) body += it->second.resolved_settings;
    out += std::string(role_name(r)) + " {\n";
    std::size_t a = 0;
    while (a < body.size()) {
      std::size_t b = body.find('\n', a);
      if (b == std::string::npos) b = body.size();
      if (b > a) out += "  " + body.substr(a, b - a) + "\n";
      a = b + 1;
    }
    out += "}\n";
  }
  return out;
}

ResolvedScene read_scene_text(const std::string& text, const std::string& path,
                              const std::vector<std::string>& overrides, const std::string& dir) {
  ResolvedScene s;
  s.path = path;
  s.dir = dir.empty() ? std::filesystem::absolute(path).parent_path().string() : dir;
  const SceneSections parts = split_sections(text, path, {"dem", "cfd"});
  s.where.file = path;
  parse_textproto(parts.coordinator_text, path, &s.scene, &s.where);
  for (Role r : {Role::dem, Role::cfd}) s.settings_text[r] = parts.settings.at(role_name(r));
  // --set dem.X=V goes to the DEM node as X=V (its settings), except dem.launch.*, which is ours.
  for (const auto& o : overrides) {
    bool node = false;
    for (Role r : {Role::dem, Role::cfd}) {
      const std::string prefix = std::string(role_name(r)) + ".";
      if (o.rfind(prefix, 0) == 0 && o.rfind(prefix + "launch.", 0) != 0) {
        s.node_overrides[r].push_back(o.substr(prefix.size()));
        node = true;
      }
    }
    if (!node) apply_override(&s.scene, o, &s.where);
    s.overrides.push_back(o);
  }
  return s;
}

ResolvedScene resolve_scene_text(const std::string& text, const std::string& path,
                                 const std::vector<std::string>& overrides, const std::string& dir) {
  ResolvedScene s = read_scene_text(text, path, overrides, dir);
  check_coordination(s);
  if (!s.has_cfd)
    for (const auto& o : s.overrides)
      if (o.rfind("cfd.", 0) == 0)
        throw ConfigError("--set " + o, "the scene has no cfd node", "a dry scene runs the DEM node alone",
                          "remove the override, or add a cfd section to the scene");
  return s;
}

ResolvedScene resolve_scene(const std::string& path, const std::vector<std::string>& overrides) {
  return resolve_scene_text(read_file(path), path, overrides);
}

std::string describe(const ResolvedScene& s) {
  const auto& t = s.scene.time();
  std::string out = "# resolved scene (" + s.path + ", " + s.hash + ")\n" + s.text;
  out += "\n# active models\n";
  out += fmt::format("dem: {} (program {})\n", s.model_of(Role::dem), s.scene.dem().launch().program());
  if (s.has_cfd)
    out += fmt::format("cfd: {} (program {})\n", s.model_of(Role::cfd), s.scene.cfd().launch().program());
  else
    out += "cfd: none (dry scene: no CFD node is launched)\n";
  out += fmt::format("coupling: {}, waveform {}, acceleration {}\n", s.scheme_name(),
                     s.linear_waveform ? "LINEAR" : "CONSTANT", s.acceleration_name());
  for (const auto& [from, fields] : s.sends)
    out += fmt::format("{} sends: {}\n", role_name(from),
                       !fields ? std::string("its whole output")
                       : fields->empty() ? std::string("nothing (its partner reads none of the fields it writes)")
                                         : fmt::format("{}", fmt::join(*fields, ", ")));
  out += "\n# derived\n";
  out += fmt::format("windows: {} of {} s (t_end {} s)\n", s.windows, t.window_s(), t.t_end_s());
  out += fmt::format("dem sub-steps per window: {} (DEM step {} s)\n", s.dem_substeps,
                     t.window_s() / s.dem_substeps);
  if (s.derived_step)
    out += fmt::format("window derived: {} DEM steps of {:.4g} s, the step the DEM node prefers (time.window_s was "
                       "not set)\n",
                       s.dem_substeps, s.reports.at(Role::dem).preferred_step_s);
  for (Role r : {Role::dem, Role::cfd})
    if (auto it = s.reports.find(r); it != s.reports.end())
      for (const auto& line : it->second.lines) out += line + "\n";
  if (s.scheme == cfg::SERIAL_IMPLICIT) {
    const auto& im = s.scene.coupling().implicit();
    out += fmt::format(
        "iterations per window: {}..{}; abs_tolerance {}, rel_tolerance {}; "
        "divergence at {:g} x the first residual\n",
        s.min_iterations, s.max_iterations, im.abs_tolerance(), im.rel_tolerance(), s.divergence_factor);
  }
  out += "\n# pre-flight (docs/preflight.md)\n";
  for (const auto& line : s.preflight_lines) out += line + "\n";
  for (const auto& line : s.preflight_warnings) out += "warning: " + line + "\n";
  for (const auto& line : s.preflight_accepted) out += "accepted risk: " + line + "\n";
  return out;
}

}  // namespace qs::coord
