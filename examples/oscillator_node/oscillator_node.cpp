#include "oscillator_node.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <optional>

#include <fmt/format.h>

#include "quicksand/config.hpp"
#include "oscillator.pb.h"
#include "quicksand/error.hpp"
#include "quicksand/log.hpp"
#include "two_mass.hpp"

namespace qs::oscillator {
namespace cfg = ::quicksand::oscillator::v1;

namespace {

// The solver's own parameters: what the adapter below takes from its settings.
struct Params {
  Role role = Role::dem;
  double m = 1, k = 1, kc = 0, x0 = 0, v0 = 0;
  double partner_x0 = 0;  // for the initial spring force
  std::uint32_t substeps = 1;
  std::uint32_t samples = 1;  // values sent per window
  cfg::Fault::Kind fault = cfg::Fault::NONE;
  std::uint64_t fault_window = 0;
};

// What a node reports of its mass, so that its partner can build the exact solution of both.
void report_mass(const Params& p, NodeReport& rep) {
  rep.values["mass_kg"] = p.m;
  rep.values["stiffness_n_per_m"] = p.k;
  rep.values["x0_m"] = p.x0;
  rep.values["v0_m_per_s"] = p.v0;
  if (p.role == Role::cfd) rep.values["coupling_stiffness_n_per_m"] = p.kc;
}

// The partner's mass from its report. Throws ConfigError when the partner is not an oscillator.
struct Mass {
  double m = 1, k = 1, x0 = 0, v0 = 0, kc = 0;
};
Mass partner_mass(const NodeReport& r, Role partner) {
  auto get = [&](const char* name) {
    auto it = r.values.find(name);
    if (it == r.values.end())
      throw ConfigError(fmt::format("the {} node's report", role_name(partner)),
                        fmt::format("the {} node ({}) reports no {}", role_name(partner), r.model, name),
                        "an oscillator node integrates one mass of a two-mass problem, the partner the other",
                        "pair it with an oscillator node (oscillator_node, or examples/python_oscillator/oscillator.py)");
    return it->second;
  };
  Mass m{get("mass_kg"), get("stiffness_n_per_m"), get("x0_m"), get("v0_m_per_s"), 0.0};
  if (partner == Role::cfd) m.kc = get("coupling_stiffness_n_per_m");
  return m;
}

class OscillatorNode final : public Node {
 public:
  // `wrong_protocol`: the launch argument --fault=WRONG_PROTOCOL (Hello comes before the settings).
  OscillatorNode(Role role, bool wrong_protocol) : wrong_protocol_(wrong_protocol) { p_.role = role; }

  NodeInfo info() const override {
    NodeInfo i;
    i.role = p_.role;
    i.name = "oscillator_node";
    i.version = QS_VERSION;
    if (wrong_protocol_) i.protocol_min = i.protocol_max = 99;
    return i;
  }

  NodeReport configure(const ConfigureRequest& r) override {
    cfg::OscillatorSettings settings;
    SourceMap map;
    map.file = r.source;
    parse_settings(r, &settings, &map);
    const std::string sec = role_name(p_.role);
    if (!settings.has_oscillator())
      throw ConfigError(map.where(""), fmt::format("oscillator_node needs an 'oscillator' section in {}", sec),
                        "each node integrates its own mass", fmt::format("add {} {{ oscillator {{ ... }} }}", sec));
    const auto& me = settings.oscillator();
    p_.m = me.mass_kg();
    p_.k = me.stiffness_n_per_m();
    p_.kc = me.coupling_stiffness_n_per_m();
    p_.x0 = me.x0_m();
    p_.v0 = me.v0_m_per_s();
    p_.substeps = p_.role == Role::dem ? std::max<std::uint32_t>(1, r.dem_substeps) : std::max<std::uint32_t>(1, me.substeps());
    p_.samples = std::max<std::uint32_t>(1, me.samples_per_window());
    p_.fault = me.fault().kind();
    p_.fault_window = me.fault().at_window();
    if (!(p_.m > 0))
      throw ConfigError(map.where("oscillator.mass_kg"), fmt::format("{}.oscillator.mass_kg is {}", sec, p_.m),
                        "a mass is positive", "set mass_kg > 0");
    if (p_.k < 0 || p_.kc < 0)
      throw ConfigError(map.where(p_.k < 0 ? "oscillator.stiffness_n_per_m" : "oscillator.coupling_stiffness_n_per_m"),
                        "a stiffness is negative", "stiffnesses are >= 0", "set it >= 0");
    if (p_.role == Role::dem && p_.kc != 0)
      throw ConfigError(map.where("oscillator.coupling_stiffness_n_per_m"), "the DEM-role oscillator has a coupling spring",
                        "the CFD-role node holds the spring between the masses (it sends the force)",
                        "move coupling_stiffness_n_per_m to cfd { oscillator { ... } }");
    if (p_.substeps % p_.samples != 0)
      throw ConfigError(map.where("oscillator.samples_per_window"),
                        fmt::format("{} samples per window do not divide {} sub-steps", p_.samples, p_.substeps),
                        "each sample falls on a sub-step", "make the sub-steps a multiple of the samples");
    if (p_.role == Role::cfd) {
      if (!r.partner)
        throw ConfigError(map.where(""), "a CFD-role oscillator without a DEM-role partner",
                          "the CFD role's spring joins its mass to the DEM role's", "run it with a DEM-role oscillator_node");
      const Mass o = partner_mass(*r.partner, Role::dem);
      p_.partner_x0 = o.x0;
      build_exact(o, map.where("oscillator"));
    }
    NodeReport rep;
    rep.model = "oscillator";
    rep.lines.push_back(fmt::format("{} oscillator: m {:g} kg, k {:g} N/m, x0 {:g} m, v0 {:g} m/s{}", sec, p_.m, p_.k,
                                    p_.x0, p_.v0, p_.role == Role::cfd ? fmt::format(", coupling kc {:g} N/m", p_.kc) : ""));
    rep.resolved_settings = to_textproto(settings);
    rep.capabilities.reads = {p_.role == Role::dem ? "force" : "displacement"};
    rep.capabilities.writes = {p_.role == Role::dem ? "displacement" : "force"};
    report_mass(p_, rep);
    rep.values["output_bytes_max"] = 8.0 * p_.samples;  // one value per sample (the fault GROW adds one)
    return rep;
  }

  FieldSet init(const InitInfo& init) override {
    t_ = init.t_start_s;
    linear_ = init.linear_waveform;
    x_ = p_.x0;
    v_ = p_.v0;
    if (p_.role == Role::dem) {
      if (init.dem_substeps != 0 && std::max<std::uint32_t>(1, init.dem_substeps) != p_.substeps)
        throw PeerError("Init", "Init's dem_substeps differ from Configure's", "the samples were checked against them",
                        "send the same sub-steps");
      // A dry scene (no partner) runs the DEM-role mass alone: an uncoupled stand-in (kc = 0).
      const Mass o = init.partner ? partner_mass(*init.partner, Role::cfd) : Mass{1.0, 1.0, 0.0, 0.0, 0.0};
      p_.kc = o.kc;
      p_.partner_x0 = o.x0;
      build_exact(o, "the scene");
    }
    // Initial output: the DEM role's position, the CFD role's spring force at the initial
    // positions, at every sample time (they all stand for t_start).
    const double value = p_.role == Role::dem ? x_ : p_.kc * (x_ - p_.partner_x0);
    return output(std::vector<double>(p_.samples, value), t_);
  }

  AdvanceResult advance(const AdvanceRequest& r) override {
    if (stops_the_node(p_.fault) && r.window == p_.fault_window && r.iteration == 0) fire_fault();
    const char* in_name = p_.role == Role::dem ? "force" : "displacement";
    const double span = r.t_end_s - r.t_start_s;
    // The partner's samples. Data of this window (t_s == t_end) are a waveform over it; older
    // data (explicit schemes) are held at their last value. No partner (a dry scene): no force.
    std::vector<double> samples{0.0};
    bool this_window = false;
    if (r.input || p_.role == Role::cfd) {
      samples = partner_values(r.input, in_name);
      this_window = r.input->t_s == r.t_end_s;
      if (!this_window) samples = {samples.back()};
    }
    const double start = r.input_start ? partner_values(r.input_start, in_name).back() : samples.front();
    const std::size_t k = samples.size();
    const double piece = span / static_cast<double>(k);
    auto partner = [&](double t) {
      if (k == 1 && !linear_) return samples[0];
      // The sub-interval (t_start + j piece, t_start + (j+1) piece] that holds t.
      std::size_t j = 0;
      while (j + 1 < k && t > r.t_start_s + static_cast<double>(j + 1) * piece) ++j;
      if (!linear_) return samples[j];
      const double t0 = r.t_start_s + static_cast<double>(j) * piece;
      const double v0 = j == 0 ? start : samples[j - 1];
      return v0 + (samples[j] - v0) * ((t - t0) / piece);
    };
    auto accel = [&](double x, double t) {
      const double coupling = p_.role == Role::dem ? partner(t) : p_.kc * (partner(t) - x);
      return (-p_.k * x + coupling) / p_.m;
    };
    const std::uint32_t n = p_.role == Role::dem ? std::max<std::uint32_t>(1, r.substeps) : p_.substeps;
    const double h = span / n;
    if (n < p_.samples || n % p_.samples != 0)
      throw RunError(fmt::format("{} node, window {}", role_name(p_.role), r.window),
                     fmt::format("{} sub-steps cannot carry {} samples", n, p_.samples),
                     "each sample falls on a sub-step",
                     "make the sub-steps a multiple of samples_per_window");
    const std::uint32_t every = n / p_.samples;
    const int me = p_.role == Role::dem ? 0 : 1;
    std::vector<double> out;
    out.reserve(p_.samples);
    double a = accel(x_, r.t_start_s);
    for (std::uint32_t i = 0; i < n; ++i) {
      const double t1 = r.t_start_s + (i + 1) * h;
      const double vh = v_ + 0.5 * h * a;
      x_ += h * vh;
      a = accel(x_, t1);
      v_ = vh + 0.5 * h * a;
      max_err_ = std::max(max_err_, std::abs(x_ - exact_->position(t1)[me]));
      if ((i + 1) % every == 0) out.push_back(p_.role == Role::dem ? x_ : p_.kc * (x_ - partner(t1)));
    }
    t_ = r.t_end_s;
    if (!std::isfinite(x_))
      throw RunError(fmt::format("{} node, window {}", role_name(p_.role), r.window),
                     "the mass's position is not finite", "the integration must stay bounded",
                     "use a smaller window or more sub-steps");
    // Injected fault: a counter outside the saved state leaks into the output.
    if (p_.fault == cfg::Fault::NONDETERMINISTIC && r.window >= p_.fault_window)
      out.back() += 1e-15 * ++calls_;
    AdvanceResult res;
    res.output = output(out, r.t_end_s);
    // Injected layout change: one more field from at_window on (the partner ignores it).
    if (p_.fault == cfg::Fault::GROW && r.window >= p_.fault_window) {
      const double extra = 0.0;
      res.output.add_f64("extra", std::span(&extra, 1));
    }
    res.diagnostics.push_back({"x", x_});
    return res;
  }

  std::vector<std::uint8_t> save_state() override {
    const double s[4] = {x_, v_, t_, max_err_};
    std::vector<std::uint8_t> bytes(sizeof s);
    std::memcpy(bytes.data(), s, sizeof s);
    return bytes;
  }
  void restore_state(const std::vector<std::uint8_t>& bytes) override {
    double s[4];
    QS_ASSERT(bytes.size() == sizeof s);
    std::memcpy(s, bytes.data(), sizeof s);
    x_ = s[0];
    v_ = s[1];
    t_ = s[2];
    max_err_ = s[3];
  }

  std::vector<NodeMetric> finish() override {
    return {{"max_abs_error", max_err_, NodeMetric::Reduce::max}, {"final_x", x_, NodeMetric::Reduce::none}};
  }

 private:
  FieldSet output(const std::vector<double>& values, double t) const {
    FieldSet out;
    out.t_s = t;
    out.add_f64(p_.role == Role::dem ? "displacement" : "force", values);
    return out;
  }

  static std::vector<double> partner_values(const FieldSet* set, const char* name) {
    const Field* f = set ? set->find(name) : nullptr;
    if (!f || f->dtype != DType::f64 || f->values() == 0)
      throw RunError("oscillator_node", fmt::format("the partner did not send field '{}'", name),
                     "the partner of an oscillator node is an oscillator node",
                     "pair it with an oscillator node (oscillator_node, or examples/python_oscillator/oscillator.py)");
    return f->to_f64();
  }

  // The faults that end the node at one window (the others change its protocol range in Hello,
  // or its outputs from that window on).
  static bool stops_the_node(cfg::Fault::Kind k) {
    return k == cfg::Fault::ERROR || k == cfg::Fault::EXIT || k == cfg::Fault::KILL || k == cfg::Fault::HANG;
  }

  [[noreturn]] void fire_fault() {
    switch (p_.fault) {
      case cfg::Fault::ERROR:
        throw RunError(fmt::format("{} node", role_name(p_.role)), "injected fault", "fault.kind ERROR",
                       "remove the fault section");
      case cfg::Fault::EXIT:
        std::fprintf(stderr, "oscillator_node: injected fault: exiting without a word\n");
        std::_Exit(1);
      case cfg::Fault::KILL:
        std::fprintf(stderr, "oscillator_node: injected fault: SIGKILL\n");
        ::raise(SIGKILL);
        break;
      case cfg::Fault::HANG:
        std::fprintf(stderr, "oscillator_node: injected fault: hanging\n");
        for (;;) ::pause();
      default:
        break;
    }
    std::_Exit(1);
  }

  // The exact solution of both masses: this node's and its partner's (`o`).
  void build_exact(const Mass& o, const std::string& where) {
    const bool dem = p_.role == Role::dem;
    const TwoMass problem = dem ? TwoMass{p_.m, p_.k, o.m, o.k, p_.kc, p_.x0, p_.v0, o.x0, o.v0}
                                : TwoMass{o.m, o.k, p_.m, p_.k, p_.kc, o.x0, o.v0, p_.x0, p_.v0};
    try {
      exact_.emplace(problem);
    } catch (const std::invalid_argument& e) {
      throw ConfigError(where, std::string("the two-mass system has no exact solution: ") + e.what(),
                        "masses are positive and every mode oscillates (a stiffness > 0 holds each mass)",
                        "set stiffness_n_per_m > 0 on a mass, or cfd.oscillator.coupling_stiffness_n_per_m > 0");
    }
  }

  Params p_;
  bool wrong_protocol_ = false;
  std::optional<TwoMassExact> exact_;
  double x_ = 0, v_ = 0, t_ = 0, max_err_ = 0;
  std::uint64_t calls_ = 0;
  bool linear_ = false;  // deliberately not in the saved state (fault NONDETERMINISTIC)
};

}  // namespace

std::unique_ptr<Node> make_node(const NodeArgs& args) {
  bool wrong_protocol = false;
  for (const auto& a : args.extra) {
    if (a == "--fault=WRONG_PROTOCOL")
      wrong_protocol = true;
    else
      throw ConfigError("command line", fmt::format("unknown argument '{}'", a),
                        "oscillator_node takes --connect, --role and --fault=WRONG_PROTOCOL",
                        "remove it from launch.args");
  }
  return std::make_unique<OscillatorNode>(args.role == "dem" ? Role::dem : Role::cfd, wrong_protocol);
}

}  // namespace qs::oscillator
