#include "swap_scene.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include <fmt/format.h>
#include <google/protobuf/descriptor.h>
#include <google/protobuf/text_format.h>

#include "process.hpp"
#include "quicksand/config.hpp"
#include "quicksand/error.hpp"

namespace qs::coord {

namespace {

namespace gp = google::protobuf;

struct Mismatch {
  std::string path;      // "coupling.implicit.max_iterations"
  std::string value;     // in the scene checked
  std::string recorded;  // in the recording
};

// The same time within printing's round trip: 1e-12 relative, as the scene's own time checks.
bool same_time(double a, double b) {
  return std::abs(a - b) <= 1e-12 * std::max(std::abs(a), std::abs(b));
}

std::string value_text(const gp::Message& m, const gp::FieldDescriptor* f, int index) {
  std::string out;
  gp::TextFormat::PrintFieldValueToString(m, f, index, &out);
  return out;
}

bool same_value(const gp::Message& a, const gp::Message& b, const gp::FieldDescriptor* f, int index) {
  if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_DOUBLE) {
    const auto* ra = a.GetReflection();
    const auto* rb = b.GetReflection();
    const double x = index < 0 ? ra->GetDouble(a, f) : ra->GetRepeatedDouble(a, f, index);
    const double y = index < 0 ? rb->GetDouble(b, f) : rb->GetRepeatedDouble(b, f, index);
    return x == y || same_time(x, y);
  }
  return value_text(a, f, index) == value_text(b, f, index);
}

// The first field, in declaration order, in which `a` differs from `b` (an unset field counts as
// its default; of a oneof, which member is set first).
std::optional<Mismatch> first_mismatch(const gp::Message& a, const gp::Message& b,
                                       const std::string& prefix) {
  const gp::Descriptor* d = a.GetDescriptor();
  const gp::Reflection* ra = a.GetReflection();
  const gp::Reflection* rb = b.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const gp::FieldDescriptor* f = d->field(i);
    const std::string path = prefix + "." + f->name();
    if (const gp::OneofDescriptor* o = f->real_containing_oneof()) {
      const gp::FieldDescriptor* fa = ra->GetOneofFieldDescriptor(a, o);
      const gp::FieldDescriptor* fb = rb->GetOneofFieldDescriptor(b, o);
      if (fa != fb)
        return Mismatch{prefix + "." + (fa ? fa->name() : fb->name()), fa ? fa->name() : "none",
                        fb ? fb->name() : "none"};
      if (f != fa) continue;
    }
    if (f->is_repeated()) {
      const int na = ra->FieldSize(a, f), nb = rb->FieldSize(b, f);
      for (int k = 0; k < std::max(na, nb); ++k) {
        const std::string at = fmt::format("{}[{}]", path, k);
        if (k >= na || k >= nb)
          return Mismatch{k < na ? at : path, k < na ? value_text(a, f, k) : "(none)",
                          k < nb ? value_text(b, f, k) : "(none)"};
        if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_MESSAGE) {
          if (auto m = first_mismatch(ra->GetRepeatedMessage(a, f, k), rb->GetRepeatedMessage(b, f, k), at))
            return m;
        } else if (!same_value(a, b, f, k)) {
          return Mismatch{at, value_text(a, f, k), value_text(b, f, k)};
        }
      }
      continue;
    }
    if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_MESSAGE) {
      if (auto m = first_mismatch(ra->GetMessage(a, f), rb->GetMessage(b, f), path)) return m;
    } else if (!same_value(a, b, f, -1)) {
      return Mismatch{path, value_text(a, f, -1), value_text(b, f, -1)};
    }
  }
  return std::nullopt;
}

// The coupling section with each default written out (scene.proto's "0 means ..."), and the sends
// as sets (the fields go out in the output's order whatever order names them).
cfg::Coupling normalised(cfg::Coupling c) {
  if (c.scheme() == cfg::SCHEME_UNSPECIFIED) c.set_scheme(cfg::SERIAL_EXPLICIT);
  if (c.waveform() == cfg::WAVEFORM_UNSPECIFIED) c.set_waveform(cfg::CONSTANT);
  if (c.scheme() == cfg::SERIAL_IMPLICIT) {
    cfg::Implicit* im = c.mutable_implicit();
    if (im->min_iterations() == 0) im->set_min_iterations(1);
    if (im->max_iterations() == 0) im->set_max_iterations(50);
    if (im->divergence_factor() == 0) im->set_divergence_factor(1e8);
    switch (im->acceleration_case()) {
      case cfg::Implicit::kAitken:
        if (im->aitken().initial_omega() == 0) im->mutable_aitken()->set_initial_omega(0.5);
        break;
      case cfg::Implicit::kAnderson:
        if (im->anderson().depth() == 0) im->mutable_anderson()->set_depth(10);
        if (im->anderson().initial_omega() == 0) im->mutable_anderson()->set_initial_omega(0.5);
        break;
      default:
        if (im->constant().omega() == 0) im->mutable_constant()->set_omega(1);
    }
  }
  std::sort(c.mutable_dem_sends()->begin(), c.mutable_dem_sends()->end());
  std::sort(c.mutable_cfd_sends()->begin(), c.mutable_cfd_sends()->end());
  return c;
}

std::uint32_t substeps(const cfg::Time& t) {
  return t.dem_substeps() == 0 ? 100 : t.dem_substeps();
}

// The time section against the recording's, which is resolved (its window set). A window the scene
// leaves out (to be derived from the DEM node's preferred step) is the recording's; t_end_s is
// compared as a number of windows, rounded up as derive_window rounds it.
std::optional<Mismatch> time_mismatch(const cfg::Time& t, const cfg::Time& rec) {
  const auto num = [](double v) { return fmt::format("{:g}", v); };
  if (substeps(t) != substeps(rec))
    return Mismatch{"time.dem_substeps", std::to_string(substeps(t)), std::to_string(substeps(rec))};
  if (t.window_s() != 0 && !same_time(t.window_s(), rec.window_s()))
    return Mismatch{"time.window_s", num(t.window_s()), num(rec.window_s())};
  const double rec_step = rec.window_s() / substeps(rec);
  if (t.dem_dt_s() != 0 && !same_time(t.dem_dt_s(), rec_step))
    return Mismatch{"time.dem_dt_s", num(t.dem_dt_s()), num(rec_step) + " (window_s / dem_substeps)"};
  if (t.t_end_s() != 0) {
    const double n = t.t_end_s() / rec.window_s();
    const double windows = t.window_s() != 0 ? std::round(n) : std::ceil(n * (1 - 1e-12));
    const double recorded = std::round(rec.t_end_s() / rec.window_s());
    if (windows != recorded)
      return Mismatch{"time.t_end_s", fmt::format("{:g} ({:g} windows)", t.t_end_s(), windows),
                      fmt::format("{:g} ({:g} windows)", rec.t_end_s(), recorded)};
  }
  return std::nullopt;
}

// The first field of `sc`'s time, coupling and output sections (those it has) that would change the
// message sequence of the recording `rec`.
std::optional<Mismatch> sequence_mismatch(const cfg::Scene& sc, const cfg::Scene& rec, bool has_time,
                                          bool has_coupling, bool has_output) {
  if (has_time)
    if (auto m = time_mismatch(sc.time(), rec.time())) return m;
  if (has_coupling)
    if (auto m = first_mismatch(normalised(sc.coupling()), normalised(rec.coupling()), "coupling")) return m;
  if (has_output)
    if (auto m = first_mismatch(sc.output(), rec.output(), "output")) return m;
  return std::nullopt;
}

constexpr const char* kRule =
    "replay --swap follows the recorded message sequence: the time, coupling and output of the run "
    "are the recording's, and a swap scene's time, coupling or output section, where it has one, "
    "must equal the recording's (a section it leaves out is the recording's)";

}  // namespace

void swap_section(ResolvedScene& s, const cfg::Scene& recorded, Role live, const std::string& scene_path) {
  // 1. The replay's own --set must leave the recorded sequence alone (it applies to both scenes).
  if (auto m = sequence_mismatch(s.scene, recorded, true, true, true)) {
    std::string where = "--set";
    for (const auto& o : s.overrides)
      if (o.rfind(m->path, 0) == 0 || m->path.rfind(o.substr(0, o.find('=')), 0) == 0) where = "--set " + o;
    throw ConfigError(where,
                      fmt::format("it makes {} {}; the recording's is {}", m->path, m->value, m->recorded),
                      kRule, "leave the override out (--set applies to the recording's scene as well)");
  }
  // 2. The swap scene: which sections the file itself has, then its coordinator part with the --set.
  const std::string text = read_file(scene_path);
  const cfg::Scene as_written = read_scene_text(text, scene_path, {}).scene;
  const ResolvedScene swap = read_scene_text(text, scene_path, s.overrides);
  const std::string role = role_name(live);
  const bool has_section = live == Role::dem ? as_written.has_dem() : as_written.has_cfd();
  if (!has_section)
    throw ConfigError(
        swap.where.where(""), fmt::format("the swap scene has no {} section", role),
        fmt::format("replay --swap runs the {} node that {} describes (its launch block and settings)", role,
                    scene_path),
        fmt::format("add {} {{ launch {{ program: \"...\" }} ... }} to {}, or swap with a scene that has one",
                    role, scene_path));
  const cfg::NodeSection& section = live == Role::dem ? swap.scene.dem() : swap.scene.cfd();
  check_launch(section.launch(), role, swap.where);
  resolve_program(section.launch().program(), swap.where.where(role + ".launch.program"));
  // 3. Its time, coupling and output against the recording's.
  if (auto m = sequence_mismatch(swap.scene, recorded, as_written.has_time(), as_written.has_coupling(),
                                 as_written.has_output())) {
    const std::string part = m->path.substr(0, m->path.find('.'));
    throw ConfigError(
        swap.where.where(m->path),
        fmt::format("{} is {} in {}; the recording's is {}", m->path, m->value, scene_path, m->recorded),
        kRule,
        fmt::format("set {} to {} in {}, or remove its {} section", m->path, m->recorded, scene_path, part));
  }
  // 4. The live role's node from the swap scene; everything else stays the recording's.
  (live == Role::dem ? s.scene.mutable_dem() : s.scene.mutable_cfd())->CopyFrom(section);
  s.settings_text[live] = swap.settings_text.at(live);
  s.section_source[live] = {scene_path, swap.dir};
}

}  // namespace qs::coord
