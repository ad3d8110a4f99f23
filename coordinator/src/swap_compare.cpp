#include "swap_compare.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <set>
#include <unordered_map>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace qs::coord {

namespace {

using json = nlohmann::ordered_json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<double> values_of(const Field& f) {
  if (f.dtype == DType::f64) return f.to_f64();
  const std::vector<std::int64_t> v = f.to_i64();
  return {v.begin(), v.end()};
}

bool usable_ids(const Field* f) {
  return f && f->dtype == DType::i64 && f->components == 1;
}

bool same_grid(const FieldSet& a, const FieldSet& b) {
  if (!a.grid || !b.grid) return a.grid.has_value() == b.grid.has_value();
  return a.grid->dims == b.grid->dims && a.grid->spacing_m == b.grid->spacing_m &&
         a.grid->origin_m == b.grid->origin_m;
}

// A figure for the table: 0 as 0, else three digits.
std::string figure(double v) {
  if (v == 0) return "0";
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return fmt::format("{:.2e}", v);
}

// The relative RMS a window is ranked by: its largest over the fields (NaN ranks worst).
double rank_of(const ReplyDifferences& r) {
  double worst = 0;
  for (const auto& f : r.fields) {
    const double v = f.rel_rms();
    if (std::isnan(v)) return std::numeric_limits<double>::infinity();
    if (f.count > 0) worst = std::max(worst, v);
  }
  return worst;
}

struct Worst {
  const ReplyDifferences* reply = nullptr;
  const FieldDifferences* field = nullptr;
};

// Per field, the row of its largest relative RMS over every reply (the first of equals; NaN first).
std::vector<std::pair<std::string, Worst>> worst_per_field(const std::vector<ReplyDifferences>& rows) {
  std::vector<std::pair<std::string, Worst>> out;
  for (const auto& r : rows)
    for (const auto& f : r.fields) {
      if (f.count == 0) continue;
      auto it = std::find_if(out.begin(), out.end(), [&](const auto& p) { return p.first == f.field; });
      if (it == out.end()) {
        out.push_back({f.field, {&r, &f}});
        continue;
      }
      const double now = it->second.field->rel_rms(), v = f.rel_rms();
      if (!std::isnan(now) && (std::isnan(v) || v > now)) it->second = {&r, &f};
    }
  return out;
}

// The Finished metrics of both nodes: those of the same name side by side, and the rest by name.
struct Metrics {
  std::vector<std::pair<const pb::Metric*, const pb::Metric*>> both;  // (live, recorded)
  std::vector<std::string> only_live, only_recorded;
};
Metrics side_by_side(const pb::Finished& live, const pb::Finished& recorded) {
  Metrics m;
  const auto& rec = recorded.metrics();
  for (const auto& a : live.metrics()) {
    const auto b =
        std::find_if(rec.begin(), rec.end(), [&](const pb::Metric& x) { return x.name() == a.name(); });
    if (b == rec.end())
      m.only_live.push_back(a.name());
    else
      m.both.emplace_back(&a, &*b);
  }
  for (const auto& b : rec)
    if (std::none_of(m.both.begin(), m.both.end(), [&](const auto& p) { return p.second == &b; }))
      m.only_recorded.push_back(b.name());
  return m;
}

std::uint64_t replies_with_other_ids(const std::vector<ReplyDifferences>& rows) {
  return static_cast<std::uint64_t>(std::count_if(
      rows.begin(), rows.end(), [](const auto& r) { return r.live_only > 0 || r.recorded_only > 0; }));
}

std::string csv_figure(double v) {
  return std::isfinite(v) || std::isnan(v) ? fmt::format("{:.9g}", v) : (v > 0 ? "inf" : "-inf");
}

}  // namespace

double FieldDifferences::rms_diff() const {
  return count ? std::sqrt(sum_d2 / static_cast<double>(count)) : 0;
}
double FieldDifferences::rms_recorded() const {
  return count ? std::sqrt(sum_r2 / static_cast<double>(count)) : 0;
}
double FieldDifferences::rel_rms() const {
  const double d = rms_diff(), r = rms_recorded();
  if (std::isnan(d) || std::isnan(r)) return kNaN;
  if (r == 0) return d == 0 ? 0 : std::numeric_limits<double>::infinity();
  return d / r;
}

ReplyDifferences field_differences(const FieldSet& live, const FieldSet& recorded) {
  ReplyDifferences out;
  out.dt_s = live.t_s - recorded.t_s;
  const Field* live_ids = live.find("ids");
  const Field* rec_ids = recorded.find("ids");
  std::vector<std::pair<std::size_t, std::size_t>> pairs;  // (live item, recorded item) of one id
  if (usable_ids(live_ids) && usable_ids(rec_ids)) {
    out.by_id = true;
    const std::vector<std::int64_t> a = live_ids->to_i64(), b = rec_ids->to_i64();
    std::unordered_map<std::int64_t, std::size_t> at;
    at.reserve(b.size());
    for (std::size_t j = 0; j < b.size(); ++j) at.emplace(b[j], j);
    pairs.reserve(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      const auto it = at.find(a[i]);
      if (it == at.end())
        ++out.live_only;
      else
        pairs.emplace_back(i, it->second);
    }
    out.recorded_only = b.size() > pairs.size() ? b.size() - pairs.size() : 0;
  }
  std::vector<std::string> names;
  for (const auto& f : recorded.fields) names.push_back(f.name);
  for (const auto& f : live.fields)
    if (!recorded.find(f.name)) names.push_back(f.name);
  const bool grids_agree = same_grid(live, recorded);
  for (const auto& name : names) {
    if (out.by_id && name == "ids") continue;
    FieldDifferences d;
    d.field = name;
    const Field* a = live.find(name);
    const Field* b = recorded.find(name);
    if (!a || !b) {
      d.note = a ? "live only" : "recorded only";
    } else if (a->components != b->components) {
      d.note = fmt::format("components {} (live) against {} (recorded)", a->components, b->components);
    } else {
      const std::vector<double> va = values_of(*a), vb = values_of(*b);
      const std::size_t c = a->components;
      auto add = [&](double x, double y) {
        const double diff = x - y, ad = std::abs(diff);
        d.max_abs = std::isnan(ad) || std::isnan(d.max_abs) ? kNaN : std::max(d.max_abs, ad);
        d.sum_d2 += diff * diff;
        d.sum_r2 += y * y;
        ++d.count;
      };
      if (out.by_id && a->count == live_ids->count && b->count == rec_ids->count) {
        for (const auto& [i, j] : pairs)
          for (std::size_t k = 0; k < c; ++k) add(va[i * c + k], vb[j * c + k]);
      } else if (a->count == b->count) {
        for (std::size_t n = 0; n < va.size(); ++n) add(va[n], vb[n]);
        if (!grids_agree) d.note = "grids differ; compared cell by cell";
      } else {
        d.note = fmt::format("sizes {} (live) against {} (recorded)", a->count, b->count);
      }
    }
    out.fields.push_back(std::move(d));
  }
  return out;
}

SwapComparator::SwapComparator(const ReplaySetup& setup, std::string swap_scene)
    : RecordedSequence(setup), scene_(std::move(swap_scene)) {
  journal::replies_of(setup.recorded, static_cast<std::uint32_t>(wire::to_wire(setup.live)),
                      &recorded_hello_);
}

void SwapComparator::compare(const NodeSlot& slot, const Reply& live, const pb::Envelope& env,
                             const FieldSet& recorded) {
  live_hello_ = slot.hello;
  if (env.has_configured()) {
    live_report_ = wire::report_from_wire(live.env.configured().report());
    recorded_report_ = wire::report_from_wire(env.configured().report());
    return;
  }
  if (env.has_finished()) {
    live_finished_ = live.env.finished();
    recorded_finished_ = env.finished();
    finished_ = true;
    return;
  }
  if (live.fields.fields.empty() && recorded.fields.empty()) return;  // SaveState, RestoreState, WriteOutput
  ReplyDifferences d = field_differences(live.fields, recorded);
  d.reply = wire::body_name(env);
  d.window = env.window();
  d.iteration = env.iteration();
  const auto key = std::make_tuple(d.reply, d.window, d.iteration);
  if (auto it = row_of_.find(key); it != row_of_.end()) {
    rows_[it->second] = std::move(d);  // --check-determinism: the repeat, the one the run goes on with
  } else {
    row_of_[key] = rows_.size();
    rows_.push_back(std::move(d));
  }
}

std::string SwapComparator::rule() const {
  return "a swapped node is compared with the recorded one reply by reply, in the recorded sequence "
         "(message kind, window, iteration); only its values may differ";
}

std::string SwapComparator::fix() const {
  return "the live node answered another command than the recorded node did; check it against "
         "docs/protocol.md (the differences up to here are in swap_differences.csv)";
}

void SwapComparator::summarise(const std::filesystem::path& out, json& summary) const {
  std::string csv =
      "reply,window,iteration,field,count,max_abs_diff,rms_diff,rms_recorded,rel_rms,live_only_ids,"
      "recorded_only_ids,t_diff_s,note\n";
  for (const auto& r : rows_)
    for (const auto& f : r.fields)
      csv +=
          fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{}\n", r.reply, r.window, r.iteration, f.field,
                      f.count, csv_figure(f.max_abs), csv_figure(f.rms_diff()), csv_figure(f.rms_recorded()),
                      csv_figure(f.rel_rms()), r.live_only, r.recorded_only, csv_figure(r.dt_s), f.note);
  csv_ = (out / "swap_differences.csv").string();
  write_atomically(csv_, csv);

  json worst = json::object();
  for (const auto& [name, w] : worst_per_field(rows_)) {
    const FieldDifferences& f = *w.field;
    worst[name] = {{"rel_rms", f.rel_rms()},    {"max_abs_diff", f.max_abs},
                   {"rms_diff", f.rms_diff()},  {"rms_recorded", f.rms_recorded()},
                   {"count", f.count},          {"reply", w.reply->reply},
                   {"window", w.reply->window}, {"iteration", w.reply->iteration}};
  }
  json finished = json::object();
  const Metrics metrics = side_by_side(live_finished_, recorded_finished_);
  for (const auto& [a, b] : metrics.both) {
    finished[a->name()] = {
        {"live", a->value()}, {"recorded", b->value()}, {"difference", a->value() - b->value()}};
    if (a->machine() || b->machine()) finished[a->name()]["machine"] = true;
  }
  auto node = [](const pb::Hello& h, const NodeReport& rep) {
    return json{{"program", h.name()},
                {"version", h.version()},
                {"model", rep.model},
                {"reads", rep.capabilities.reads},
                {"writes", rep.capabilities.writes}};
  };
  summary["swap"] = {
      {"role", role_name(live_)},
      {"scene", scene_},
      {"live", node(live_hello_, live_report_)},
      {"recorded", node(recorded_hello_, recorded_report_)},
      {"replies", compared()},
      {"csv", csv_},
      {"rows", std::accumulate(rows_.begin(), rows_.end(), std::size_t{0},
                               [](std::size_t n, const ReplyDifferences& r) { return n + r.fields.size(); })},
      {"replies_with_other_ids", replies_with_other_ids(rows_)},
      {"windows_converged_otherwise", windows_converged_otherwise},
      {"worst", worst},
      {"finished", finished},
      {"finished_only_live", metrics.only_live},
      {"finished_only_recorded", metrics.only_recorded}};
}

void SwapComparator::print_result(std::optional<std::uint64_t> up_to) const {
  std::string out = fmt::format(
      "swap: {} node {} {} ({}) against the recorded {} {}: {} replies in the recorded sequence{}\n",
      role_name(live_), live_hello_.name(), live_hello_.version(), scene_, recorded_hello_.name(),
      recorded_hello_.version(), compared(),
      up_to ? fmt::format(", up to window {}", *up_to == 0 ? 0 : *up_to - 1) : std::string());
  if (live_report_.capabilities.reads != recorded_report_.capabilities.reads ||
      live_report_.capabilities.writes != recorded_report_.capabilities.writes)
    out += fmt::format(
        "  the live node reads [{}] and writes [{}]; the recorded one read [{}] and wrote [{}]\n",
        fmt::join(live_report_.capabilities.reads, ", "), fmt::join(live_report_.capabilities.writes, ", "),
        fmt::join(recorded_report_.capabilities.reads, ", "),
        fmt::join(recorded_report_.capabilities.writes, ", "));

  // The table: one line per shown window (its last iteration: the one the run went on with).
  std::vector<std::string> columns;
  for (const auto& r : rows_)
    for (const auto& f : r.fields)
      if (std::find(columns.begin(), columns.end(), f.field) == columns.end()) columns.push_back(f.field);
  std::vector<const ReplyDifferences*> init, last;  // Init's replies; each window's last Advanced
  for (const auto& r : rows_) {
    if (r.reply != "Advanced") {
      init.push_back(&r);
    } else if (!last.empty() && last.back()->window == r.window) {
      last.back() = &r;
    } else {
      last.push_back(&r);
    }
  }
  std::set<std::uint64_t> shown, worst;
  constexpr std::size_t kAll = 12, kWorst = 3;
  std::string which = "every window";
  if (last.size() <= kAll) {
    for (const auto* r : last) shown.insert(r->window);
  } else {
    std::vector<const ReplyDifferences*> ranked = last;
    std::stable_sort(ranked.begin(), ranked.end(),
                     [](const auto* a, const auto* b) { return rank_of(*a) > rank_of(*b); });
    for (std::size_t k = 0; k < kWorst; ++k)
      if (rank_of(*ranked[k]) > 0) worst.insert(ranked[k]->window);
    const std::size_t step = (last.size() + 9) / 10;
    for (std::size_t k = 0; k < last.size(); k += step) shown.insert(last[k]->window);
    shown.insert(last.back()->window);
    shown.insert(worst.begin(), worst.end());
    which = fmt::format("every {}th of {} windows, the last{}", step, last.size(),
                        worst.empty() ? "" : fmt::format(" and the {} worst (*)", worst.size()));
  }
  out += fmt::format(
      "relative RMS of live - recorded (RMS of the difference / RMS of the recorded values), {}; "
      "each window's last iteration:\n",
      which);
  std::vector<std::size_t> width;
  out += fmt::format("{:>7} {:>5}", "window", "iter");
  for (const auto& c : columns) {
    width.push_back(std::max<std::size_t>(9, c.size()));
    out += fmt::format("  {:>{}}", c, width.back());
  }
  out += "\n";
  auto line = [&](const ReplyDifferences& r, const std::string& label) {
    out += fmt::format("{:>7} {:>5}", label, r.iteration);
    for (std::size_t k = 0; k < columns.size(); ++k) {
      const auto f = std::find_if(r.fields.begin(), r.fields.end(),
                                  [&](const auto& x) { return x.field == columns[k]; });
      out += fmt::format("  {:>{}}", f == r.fields.end() || f->count == 0 ? "-" : figure(f->rel_rms()),
                         width[k]);
    }
    if (r.live_only || r.recorded_only)
      out += fmt::format("  ids: {} only live, {} only recorded", r.live_only, r.recorded_only);
    out += "\n";
  };
  for (const auto* r : init) line(*r, "init");
  for (const auto* r : last)
    if (shown.count(r->window)) line(*r, fmt::format("{}{}", r->window, worst.count(r->window) ? "*" : ""));

  const auto worst_fields = worst_per_field(rows_);
  std::size_t fw = 5;
  for (const auto& [name, w] : worst_fields) fw = std::max(fw, name.size());
  out += "worst per field, over every window and iteration:\n";
  out += fmt::format("  {:<{}} {:>9} {:>13} {:>13} {:>11} {:>10} {:>7} {:>5}\n", "field", fw, "count",
                     "max|live-rec|", "rms(live-rec)", "rms(rec)", "rel.rms", "window", "iter");
  for (const auto& [name, w] : worst_fields) {
    const FieldDifferences& f = *w.field;
    out += fmt::format("  {:<{}} {:>9} {:>13} {:>13} {:>11} {:>10} {:>7} {:>5}\n", name, fw, f.count,
                       figure(f.max_abs), figure(f.rms_diff()), figure(f.rms_recorded()), figure(f.rel_rms()),
                       w.reply->reply == "Advanced" ? std::to_string(w.reply->window) : "init",
                       w.reply->iteration);
  }
  std::size_t noted = 0;
  std::string first_note;
  for (const auto& r : rows_)
    for (const auto& f : r.fields)
      if (!f.note.empty() && noted++ == 0)
        first_note = fmt::format("{} in {} of window {}, iteration {}: {}", f.field, r.reply, r.window,
                                 r.iteration, f.note);
  if (noted)
    out += fmt::format("not compared: {} rows (see the CSV's note); the first: {}\n", noted, first_note);
  if (const std::uint64_t n = replies_with_other_ids(rows_))
    out += fmt::format("ids: {} replies had other id sets on the two sides\n", n);
  if (windows_converged_otherwise)
    out += fmt::format(
        "implicit: in {} windows the live node's data would have converged at another iteration; the "
        "recorded "
        "iterations were followed\n",
        windows_converged_otherwise);
  if (finished_) {
    const Metrics metrics = side_by_side(live_finished_, recorded_finished_);
    std::size_t w = 6;
    for (const auto& [a, b] : metrics.both) w = std::max(w, a->name().size());
    out += "finished metrics of both:\n";
    out += fmt::format("  {:<{}} {:>14} {:>14} {:>14}\n", "metric", w, "live", "recorded", "live-recorded");
    for (const auto& [a, b] : metrics.both)
      out += fmt::format("  {:<{}} {:>14.6g} {:>14.6g} {:>14.3g}{}\n", a->name(), w, a->value(), b->value(),
                         a->value() - b->value(), a->machine() || b->machine() ? "  (machine)" : "");
    if (!metrics.only_live.empty() || !metrics.only_recorded.empty())
      out += fmt::format("  only the live node's: [{}]; only the recorded node's: [{}]\n",
                         fmt::join(metrics.only_live, ", "), fmt::join(metrics.only_recorded, ", "));
  }
  out += fmt::format("every row: {}; worst per field and the metrics: summary.json \"swap\"\n", csv_);
  std::fputs(out.c_str(), stdout);
  std::fflush(stdout);  // before the coordinator's last log line on stderr
}

}  // namespace qs::coord
