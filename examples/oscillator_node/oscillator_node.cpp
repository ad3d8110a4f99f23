#include "oscillator_node.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

#include "quicksand/config.hpp"
#include "quicksand/config/v1/scene.pb.h"
#include "quicksand/error.hpp"
#include "quicksand/log.hpp"
#include "two_mass.hpp"

namespace qs::oscillator {
namespace cfg = ::quicksand::config::v1;

namespace {

// The solver's own parameters: what the adapter below takes from the scene.
struct Params {
  Role role = Role::dem;
  double m = 1, k = 1, kc = 1, x0 = 0, v0 = 0;
  double partner_x0 = 0;  // for the initial spring force
  std::uint32_t substeps = 1;
  std::uint32_t samples = 1;  // values sent per window
  cfg::Fault::Kind fault = cfg::Fault::NONE;
  std::uint64_t fault_window = 0;
  TwoMass problem;
};

Params params_from_scene(const cfg::Scene& scene, Role role, const std::string& file) {
  const bool dem = role == Role::dem;
  // A dry scene (no cfd section) runs the DEM-role mass alone: no coupling spring, no partner.
  const bool dry = !scene.has_cfd();
  if (dry && !dem)
    throw ConfigError(file, "a CFD-role oscillator in a scene without a cfd section",
                      "the roles come from the scene", "add a cfd section");
  if (!scene.has_dem() || !scene.dem().has_oscillator() || (!dry && !scene.cfd().has_oscillator()))
    throw ConfigError(file, "oscillator_node needs an 'oscillator' section in dem (and in cfd, if present)",
                      "each node integrates its own mass and needs both for the exact solution",
                      "add dem { oscillator { ... } } and cfd { oscillator { ... } }");
  static const cfg::Oscillator kNone = [] {
    cfg::Oscillator o;
    o.set_mass_kg(1.0);  // an uncoupled stand-in: it moves nobody (kc = 0)
    o.set_stiffness_n_per_m(1.0);
    return o;
  }();
  const auto& me = dem ? scene.dem().oscillator() : scene.cfd().oscillator();
  const auto& other = dry ? kNone : dem ? scene.cfd().oscillator() : scene.dem().oscillator();
  Params p;
  p.role = role;
  p.m = me.mass_kg();
  p.k = me.stiffness_n_per_m();
  p.kc = dry ? 0.0 : scene.oscillator_coupling().stiffness_n_per_m();
  p.x0 = me.x0_m();
  p.v0 = me.v0_m_per_s();
  p.partner_x0 = other.x0_m();
  p.substeps = std::max<std::uint32_t>(1, me.substeps());
  p.samples = std::max<std::uint32_t>(1, me.samples_per_window());
  p.fault = me.fault().kind();
  p.fault_window = me.fault().at_window();
  const auto& a = scene.dem().oscillator();
  const auto& b = dry ? kNone : scene.cfd().oscillator();
  p.problem = TwoMass{a.mass_kg(), a.stiffness_n_per_m(), b.mass_kg(), b.stiffness_n_per_m(), p.kc,
                      a.x0_m(),    a.v0_m_per_s(),        b.x0_m(),    b.v0_m_per_s()};
  if (!(p.m > 0))
    throw ConfigError(file, fmt::format("{}.oscillator.mass_kg is {}", role_name(role), p.m),
                      "a mass is positive", "set mass_kg > 0");
  if (p.k < 0 || p.kc < 0)
    throw ConfigError(file, "a stiffness is negative", "stiffnesses are >= 0", "set stiffness_n_per_m >= 0");
  try {
    TwoMassExact check(p.problem);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(file, std::string("the two-mass system has no exact solution: ") + e.what(),
                      "masses are positive and every mode oscillates (a stiffness > 0 holds each mass)",
                      "set stiffness_n_per_m > 0 on a mass, or oscillator_coupling.stiffness_n_per_m > 0");
  }
  return p;
}

class OscillatorNode final : public Node {
 public:
  explicit OscillatorNode(Params p) : p_(p), exact_(p.problem) {
    x_ = p.x0;
    v_ = p.v0;
  }

  NodeInfo info() const override {
    NodeInfo i;
    i.role = p_.role;
    i.name = "oscillator_node";
    i.version = QS_VERSION;
    i.capabilities.reads = {p_.role == Role::dem ? "force" : "displacement"};
    i.capabilities.writes = {p_.role == Role::dem ? "displacement" : "force"};
    if (p_.fault == cfg::Fault::WRONG_PROTOCOL) i.protocol_min = i.protocol_max = 99;
    return i;
  }

  FieldSet init(const InitInfo& init) override {
    t_ = init.t_start_s;
    linear_ = init.linear_waveform;
    const std::uint32_t n =
        p_.role == Role::dem ? std::max<std::uint32_t>(1, init.dem_substeps) : p_.substeps;
    if (n % p_.samples != 0)
      throw ConfigError(fmt::format("{}.oscillator.samples_per_window", role_name(p_.role)),
                        fmt::format("{} samples per window do not divide {} sub-steps", p_.samples, n),
                        "each sample falls on a sub-step", "make the sub-steps a multiple of the samples");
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
      max_err_ = std::max(max_err_, std::abs(x_ - exact_.position(t1)[me]));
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
                     "pair oscillator_node with oscillator_node");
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

  Params p_;
  TwoMassExact exact_;
  double x_ = 0, v_ = 0, t_ = 0, max_err_ = 0;
  std::uint64_t calls_ = 0;
  bool linear_ = false;  // deliberately not in the saved state (fault NONDETERMINISTIC)
};

}  // namespace

std::unique_ptr<Node> make_node(const NodeArgs& args, const std::string& scene_text) {
  cfg::Scene scene;
  parse_textproto(scene_text, args.config_path, &scene);
  return std::make_unique<OscillatorNode>(
      params_from_scene(scene, args.role == "dem" ? Role::dem : Role::cfd, args.config_path));
}

}  // namespace qs::oscillator
