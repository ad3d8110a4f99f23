#include "scene.hpp"

#include <filesystem>

#include <google/protobuf/descriptor.h>

#include <cmath>

#include <fmt/format.h>

#include "cfd_scene.hpp"
#include "dem_scene.hpp"
#include "quicksand/closures/drag.hpp"
#include "quicksand/error.hpp"
#include "quicksand/hash.hpp"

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

std::string ResolvedScene::model_of(const gp::Message& node) const {
  const auto* refl = node.GetReflection();
  std::vector<const gp::FieldDescriptor*> fields;
  refl->ListFields(node, &fields);
  std::string out;
  for (const auto* f : fields) {
    if (f->name() == "launch") continue;
    out += (out.empty() ? "" : "+") + f->name();
  }
  return out.empty() ? "none" : out;
}

namespace {

void check_launch(const cfg::Launch& l, const std::string& role, const SourceMap& where) {
  if (l.program().empty())
    throw ConfigError(where.where(role + ".launch"), fmt::format("{}.launch.program is empty", role),
                      "every node of the scene names the program that runs it",
                      fmt::format("add {} {{ launch {{ program: \"{}_node\" }} }}", role, role));
  if (l.reply_timeout_s() < 0 || l.startup_timeout_s() < 0)
    throw ConfigError(where.where(role + ".launch"), "a timeout is negative",
                      "timeouts are >= 0 (0 means the default)", "remove the sign");
}

// A DEM scene without time.window_s: the window is dem_substeps DEM steps, and the step is
// time.dem_dt_s, or else dem.time_step.rayleigh_fraction (0.2) of the Rayleigh time of the
// smallest grain. t_end_s is then rounded up to whole windows (docs/decisions.md).
void derive_window(ResolvedScene& s) {
  if (!s.scene.has_time() || s.scene.time().window_s() != 0 || !dem::has_dem_physics(s.scene)) return;
  auto* t = s.scene.mutable_time();
  const std::uint32_t substeps = t->dem_substeps() == 0 ? 100 : t->dem_substeps();
  double dt = t->dem_dt_s();
  if (dt == 0) {
    cfg::Scene probe = s.scene;
    probe.mutable_time()->set_window_s(1e-30 * substeps);  // any step the Rayleigh check accepts
    const dem::DemScene d = dem::build_dem_scene(probe, s.where, s.dir);
    const double f = s.scene.dem().time_step().rayleigh_fraction();
    dt = (f > 0 ? f : 0.2) * d.reference_step_s;  // Hertz: the Rayleigh time; Hooke: t_c / 5
    s.derived_step = true;
  }
  t->set_window_s(dt * substeps);
  if (t->t_end_s() > 0 && std::isfinite(t->t_end_s()))
    t->set_t_end_s(std::ceil(t->t_end_s() / t->window_s() * (1 - 1e-12)) * t->window_s());
}

ResolvedScene finish(ResolvedScene s) {
  derive_window(s);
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
  // ---- nodes
  if (!sc.has_dem())
    throw ConfigError(w.where(""), "the scene has no dem section",
                      "every scene has a DEM node (a dry scene has no cfd section)",
                      "add dem { launch { program: \"dem_node\" } ... }");
  check_launch(sc.dem().launch(), "dem", w);
  s.has_cfd = sc.has_cfd();
  if (s.has_cfd) check_launch(sc.cfd().launch(), "cfd", w);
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
    if (im.abs_tolerance() == 0 && im.rel_tolerance() == 0)
      throw ConfigError(w.where("coupling.implicit"), "no convergence measure is on",
                        "SERIAL_IMPLICIT needs abs_tolerance > 0 or rel_tolerance > 0 (or both)",
                        "add rel_tolerance: 1e-8 to coupling.implicit");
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
  // ---- DEM physics: checked here too, so that errors point into the user's file (the node reads
  // the resolved copy), and so that validate can show the derived numbers (Rayleigh time, ...).
  if (dem::has_dem_physics(sc)) {
    const dem::DemScene d = dem::build_dem_scene(sc, w, s.dir);
    s.dem_lines = dem::describe(d);
  }
  if (s.scene.fluid_forces().drag().law_case() != cfg::DragModel::LAW_NOT_SET) {
    // The fluid's equation form follows the drag law (docs/decisions.md §25): set it in the
    // resolved scene the nodes read, or refuse a contradicting one.
    const auto* law_field = s.scene.fluid_forces().drag().GetDescriptor()->FindFieldByNumber(
        static_cast<int>(s.scene.fluid_forces().drag().law_case()));
    const auto law = closures::make_drag_law(law_field->name());
    QS_ASSERT(law != nullptr);
    if (!s.has_cfd)
      throw ConfigError(w.where("fluid_forces.drag"), fmt::format("a drag law ({}) is set in a scene without a fluid", law_field->name()),
                        "fluid forces act between the grains and a cfd node", "add a cfd section, or remove fluid_forces");
    const cfg::EquationForm form = law->form() == closures::DragForm::model_a ? cfg::MODEL_A : cfg::MODEL_B;
    auto* eq = s.scene.mutable_cfd()->mutable_equations();
    if (eq->form() != cfg::EQUATION_FORM_UNSPECIFIED && eq->form() != form)
      throw ConfigError(w.where("cfd.equations.form"),
                        fmt::format("cfd.equations.form is {}, but the drag law {} is written for {}",
                                    cfg::EquationForm_Name(eq->form()), law_field->name(), cfg::EquationForm_Name(form)),
                        "a drag law goes with one pressure force: MODEL_A with -V grad p, MODEL_B with static buoyancy "
                        "(a mismatch is a factor-of-porosity error, formulas.md §1.4)",
                        fmt::format("remove cfd.equations.form (it follows the drag law){}",
                                    law_field->name() == "di_felice" ? ", or use di_felice_a for MODEL_A"
                                    : law_field->name() == "di_felice_a" ? ", or use di_felice for MODEL_B" : ""));
    eq->set_form(form);
    s.fluid_lines.push_back(fmt::format("fluid forces: drag {} ({}; the fluid's form follows it)", law_field->name(),
                                        cfg::EquationForm_Name(form)));
  }
  if (cfd::has_cfd_physics(sc)) {
    const cfd::CfdScene c = cfd::build_cfd_scene(sc, w);
    s.cfd_lines = cfd::describe(c);
  }
  s.text = to_textproto(s.scene);
  s.hash = config_hash_string(s.text);
  return s;
}

}  // namespace

ResolvedScene resolve_scene_text(const std::string& text, const std::string& path,
                                 const std::vector<std::string>& overrides, const std::string& dir) {
  ResolvedScene s;
  s.path = path;
  s.dir = dir.empty() ? std::filesystem::absolute(path).parent_path().string() : dir;
  s.overrides = overrides;
  parse_textproto(text, path, &s.scene, &s.where);
  for (const auto& o : overrides) apply_override(&s.scene, o, &s.where);
  return finish(std::move(s));
}

ResolvedScene resolve_scene(const std::string& path, const std::vector<std::string>& overrides) {
  return resolve_scene_text(read_file(path), path, overrides);
}

std::string describe(const ResolvedScene& s) {
  const auto& t = s.scene.time();
  std::string out = "# resolved scene (" + s.path + ", " + s.hash + ")\n" + s.text;
  out += "\n# active models\n";
  out += fmt::format("dem: {} (program {})\n", s.model_of(s.scene.dem()), s.scene.dem().launch().program());
  if (s.has_cfd)
    out += fmt::format("cfd: {} (program {})\n", s.model_of(s.scene.cfd()), s.scene.cfd().launch().program());
  else
    out += "cfd: none (dry scene: no CFD node is launched)\n";
  out += fmt::format("coupling: {}, waveform {}, acceleration {}\n", s.scheme_name(),
                     s.linear_waveform ? "LINEAR" : "CONSTANT", s.acceleration_name());
  out += "\n# derived\n";
  out += fmt::format("windows: {} of {} s (t_end {} s)\n", s.windows, t.window_s(), t.t_end_s());
  out += fmt::format("dem sub-steps per window: {} (DEM step {} s)\n", s.dem_substeps,
                     t.window_s() / s.dem_substeps);
  if (s.derived_step)
    out += fmt::format("window derived: {} DEM steps of {} of the {} (time.window_s was not set)\n",
                       s.dem_substeps,
                       s.scene.dem().time_step().rayleigh_fraction() > 0 ? s.scene.dem().time_step().rayleigh_fraction() : 0.2,
                       s.scene.dem().contact().normal().model_case() == cfg::NormalModel::kHooke
                           ? "linear contact time / 5"
                           : "Rayleigh time");
  for (const auto& line : s.dem_lines) out += line + "\n";
  for (const auto& line : s.cfd_lines) out += line + "\n";
  for (const auto& line : s.fluid_lines) out += line + "\n";
  if (s.scheme == cfg::SERIAL_IMPLICIT) {
    const auto& im = s.scene.coupling().implicit();
    out += fmt::format(
        "iterations per window: {}..{}; abs_tolerance {}, rel_tolerance {}; "
        "divergence at {:g} x the first residual\n",
        s.min_iterations, s.max_iterations, im.abs_tolerance(), im.rel_tolerance(), s.divergence_factor);
  }
  return out;
}

}  // namespace qs::coord
