// exchange_bench: what one particle-state exchange costs through the real coordinator path,
// against raw ZeroMQ sends of the same bytes, measured in the same run.
//
// Coordinator path (one "exchange" = the communication of a serial-explicit window with
// negligible compute):
//   coordinator --Advance(small)--> dem node --Advanced(N particles)--> coordinator
//   coordinator --Advance(N particles)--> cfd node --Advanced(small)--> coordinator
// The coordinator is the real qs::coord::Session over make_zmq_hub() on an ipc:// endpoint in a
// private mkdtemp folder; the nodes are threads running the real SDK loop qs::run_node() over
// make_zmq_link(). Measured with the journal off, in HEADERS mode and in FULL mode.
//
// Raw baselines (same process, threads, ipc://, ROUTER/DEALER, the same frames):
//   raw_send : A --N particles--> B --ack--> A              (one raw send + a tiny ack)
//   raw_relay: A --N--> relay --N--> B --ack--> relay --ack--> A   (the coordinator's hop count)
//
// A PARTICLE_STATE set is ids (i64), positions (f64 x3), velocities (x3), radii (x1),
// fluid_force (x3), beta (x1): 96 bytes per particle, 6 frames.
//
// Usage: exchange_bench [--n 1000,10000,100000] [--scale S] [--cases LIST] [--block K]
//                       [--tune-malloc] [--no-components]
//   LIST is a comma list of off,headers,full,raw_send,raw_relay (default all).
//   --scale multiplies the repetition counts (e.g. 0.1 for a quick look or under callgrind).
//   --tune-malloc fixes glibc's mmap and trim thresholds before anything is allocated, so that
//   the multi-megabyte frames ZeroMQ allocates on every receive reuse memory instead of taking
//   fresh pages (page faults) each time: it measures a proposed fix, not the shipped behaviour.
// Cases run interleaved in blocks of K repetitions (warm-up first, then the median of 500/300/100
// repetitions for 1k/10k/100k particles, times --scale). Phase 1: journal off and headers with
// both raw baselines; phase 2: journal full with both raw baselines again (FULL writes gigabytes
// and changes the allocator's state, so its ratios use raw numbers measured beside it).
// Each line also gives minflt_per_exchange: minor page faults of the whole process per exchange,
// and for the coordinator coord_serialize_us: Session::timings.serialize_send + serialize_recv per exchange
// (envelope coding, FieldSet decoding, and the journal record of each received message). At the end,
// component= lines time the journal's frame digest, memcpy and a copy into fresh pages on the largest payload
// (--no-components skips them). Timing is never asserted: the verdict lines say PASS or FAIL and the exit
// code is 0 either way.
#include <malloc.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <zmq.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "quicksand/error.hpp"
#include "quicksand/fields.hpp"
#include "quicksand/hash.hpp"
#include "quicksand/journal.hpp"
#include "quicksand/log.hpp"
#include "quicksand/node.hpp"
#include "quicksand/transport.hpp"
#include "quicksand/wire_codec.hpp"
#include "session.hpp"

namespace {

using Clock = std::chrono::steady_clock;
namespace pb = qs::wire::pb;
namespace fs = std::filesystem;

constexpr std::size_t kBytesPerParticle = 96;
const char* const kHash = "fnv1a64:00000000bench000";

double us_since(Clock::time_point t) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t).count();
}

std::atomic<std::uint64_t> g_sink{0};  // keeps the "touch the data" reads alive

// ---- the particle state -------------------------------------------------------------------

struct FieldSpec {
  const char* name;
  qs::DType dtype;
  std::uint32_t components;
};
constexpr FieldSpec kParticleFields[] = {
    {"ids", qs::DType::i64, 1},   {"positions", qs::DType::f64, 3},   {"velocities", qs::DType::f64, 3},
    {"radii", qs::DType::f64, 1}, {"fluid_force", qs::DType::f64, 3}, {"beta", qs::DType::f64, 1},
};

// Built once per N, as a solver's persistent arrays: every advance() returns the same Buffers.
qs::FieldSet make_particle_state(std::size_t n) {
  qs::FieldSet set;
  set.kind = qs::FieldSetKind::particle_state;
  for (const auto& spec : kParticleFields) {
    std::vector<std::uint8_t> bytes(n * spec.components * 8);
    for (std::size_t i = 0; i < n * spec.components; ++i) {
      if (spec.dtype == qs::DType::i64) {
        const std::int64_t v = static_cast<std::int64_t>(i);
        std::memcpy(bytes.data() + i * 8, &v, 8);
      } else {
        const double v = 1e-3 * static_cast<double>(i % 1000) + spec.components;
        std::memcpy(bytes.data() + i * 8, &v, 8);
      }
    }
    set.add(qs::Field{spec.name, spec.dtype, spec.components, n, qs::Buffer(std::move(bytes))});
  }
  std::size_t total = 0;
  for (const auto& f : set.fields) total += f.data.size();
  QS_ASSERT(total == n * kBytesPerParticle);
  return set;
}

// What the receiving side does with the data in every case: check sizes, read both ends.
void touch(const std::uint8_t* data, std::size_t size) {
  std::uint64_t a = 0, b = 0;
  if (size >= 8) {
    std::memcpy(&a, data, 8);
    std::memcpy(&b, data + size - 8, 8);
  }
  g_sink.fetch_add(a ^ b, std::memory_order_relaxed);
}

// ---- the bench nodes (real SDK hooks) -----------------------------------------------------

class DemBenchNode final : public qs::Node {
 public:
  explicit DemBenchNode(const std::map<std::size_t, qs::FieldSet>* sets) : sets_(sets) {}
  qs::NodeInfo info() const override {
    qs::NodeInfo i;
    i.role = qs::Role::dem;
    i.name = "exchange_bench_dem";
    i.version = QS_VERSION;
    i.capabilities.reads = {"porosity"};
    for (const auto& s : kParticleFields) i.capabilities.writes.push_back(s.name);
    return i;
  }
  qs::FieldSet init(const qs::InitInfo&) override { return sets_->begin()->second; }
  qs::AdvanceResult advance(const qs::AdvanceRequest& r) override {
    // The bench coordinator names the particle count in `substeps`.
    auto it = sets_->find(r.substeps);
    if (it == sets_->end()) throw std::runtime_error("no particle set of that size");
    if (r.input)
      for (const auto& f : r.input->fields) touch(f.data.data(), f.data.size());
    qs::AdvanceResult out;
    out.output = it->second;  // shares the persistent Buffers: no copy of the arrays
    out.output.t_s = r.t_end_s;
    return out;
  }
  std::vector<std::uint8_t> save_state() override { return {}; }
  void restore_state(const std::vector<std::uint8_t>&) override {}

 private:
  const std::map<std::size_t, qs::FieldSet>* sets_;
};

qs::FieldSet make_cell_fields() {
  qs::FieldSet set;
  set.kind = qs::FieldSetKind::cell_fields;
  set.grid = qs::Grid{{0, 0, 0}, {1e-3, 1e-3, 1e-3}, {4, 4, 4}};
  std::vector<double> porosity(64, 0.4);
  set.add_f64("porosity", porosity);
  return set;
}

class CfdBenchNode final : public qs::Node {
 public:
  qs::NodeInfo info() const override {
    qs::NodeInfo i;
    i.role = qs::Role::cfd;
    i.name = "exchange_bench_cfd";
    i.version = QS_VERSION;
    for (const auto& s : kParticleFields) i.capabilities.reads.push_back(s.name);
    i.capabilities.writes = {"porosity"};
    return i;
  }
  qs::FieldSet init(const qs::InitInfo&) override { return out_; }
  qs::AdvanceResult advance(const qs::AdvanceRequest& r) override {
    if (!r.input) throw std::runtime_error("no particle state in Advance");
    std::uint64_t n = 0;
    for (const auto& spec : kParticleFields) {
      const qs::Field* f = r.input->find(spec.name);
      if (!f || f->components != spec.components || f->dtype != spec.dtype ||
          f->data.size() != f->values() * 8)
        throw std::runtime_error(std::string("bad particle field ") + spec.name);
      if (n == 0) n = f->count;
      if (f->count != n) throw std::runtime_error("particle fields of different lengths");
      touch(f->data.data(), f->data.size());
    }
    last_n_ = n;
    qs::AdvanceResult res;
    res.output = out_;
    res.output.t_s = r.t_end_s;
    return res;
  }
  std::vector<std::uint8_t> save_state() override { return {}; }
  void restore_state(const std::vector<std::uint8_t>&) override {}
  std::atomic<std::uint64_t> last_n_{0};

 private:
  qs::FieldSet out_ = make_cell_fields();
};

// ---- coordinator rig ----------------------------------------------------------------------

struct CoordinatorRig {
  std::string label;    // off / headers / full / shm_off / shm_headers
  std::string shm_dir;  // "" = frames through the sockets
  std::string endpoint;
  std::unique_ptr<qs::Hub> hub;
  std::unique_ptr<qs::journal::Writer> journal;
  std::unique_ptr<qs::coord::Session> session;
  DemBenchNode dem;
  CfdBenchNode cfd;
  std::thread dem_thread, cfd_thread;
  std::atomic<int> dem_rc{-1}, cfd_rc{-1};
  qs::FieldSet last_cfd;
  std::uint64_t window = 0;

  CoordinatorRig(std::string name, const std::string& dir, const std::map<std::size_t, qs::FieldSet>* sets,
                 std::optional<qs::journal::Mode> mode, const std::string& journal_dir, std::string shm)
      : label(std::move(name)), shm_dir(std::move(shm)), dem(sets) {
    endpoint = "ipc://" + dir + "/coordinator-" + label + ".sock";
    hub = qs::make_zmq_hub(shm_dir);
    hub->listen(endpoint);
    if (mode) {
      qs::journal::pb::Header h;
      h.set_quicksand_version(QS_VERSION);
      h.set_protocol_version(qs::kProtocolMax);
      h.set_scene_path("exchange_bench");
      h.set_scene_hash(kHash);
      qs::journal::add_descriptors(&h);
      qs::journal::Options o;
      o.mode = *mode;
      journal = std::make_unique<qs::journal::Writer>(journal_dir + "/" + label + ".qsj", o, std::move(h));
    }
    session = std::make_unique<qs::coord::Session>(*hub, journal.get());
    // Attached nodes (no Process): generous timeouts so that callgrind does not trip them.
    session->add(qs::Role::dem, nullptr, endpoint, 600, 600);
    session->add(qs::Role::cfd, nullptr, endpoint, 600, 600);
    auto start = [this](qs::Node& node, std::atomic<int>& rc) {
      return std::thread([this, &node, &rc] {
        auto link = qs::make_zmq_link(endpoint, shm_dir);
        rc = qs::run_node(node, *link);
      });
    };
    dem_thread = start(dem, dem_rc);
    cfd_thread = start(cfd, cfd_rc);
    session->handshake(false, false);
    // Configure (the bench nodes have no settings), then Init, as coordinator/src/run.cpp does.
    for (qs::Role r : {qs::Role::dem, qs::Role::cfd}) {
      pb::Envelope env;
      env.mutable_configure()->set_protocol_version(qs::kProtocolMax);
      session->call(r, env, pb::Envelope::kConfigured);
    }
    for (qs::Role r : {qs::Role::cfd, qs::Role::dem}) {
      pb::Envelope env;
      auto* in = env.mutable_init();
      in->set_protocol_version(qs::kProtocolMax);
      in->set_t_start_s(0);
      in->set_t_end_s(1e9);
      in->set_window_s(1e-3);
      in->set_dem_substeps(1);
      in->set_output_dir(dir);
      in->set_waveform(1);
      qs::coord::Reply rep = session->call(r, env, pb::Envelope::kReady);
      if (r == qs::Role::cfd) last_cfd = std::move(rep.fields);
    }
  }

  static pb::Envelope advance_envelope(std::uint64_t w, std::uint32_t substeps, const qs::FieldSet& input,
                                       qs::Frames& extra) {
    pb::Envelope env;
    env.set_window(w);
    env.set_iteration(0);
    env.set_t_start_s(static_cast<double>(w) * 1e-3);
    env.set_t_end_s(static_cast<double>(w + 1) * 1e-3);
    auto* a = env.mutable_advance();
    a->set_substeps(substeps);
    extra.clear();
    qs::wire::encode_fields(input, a->mutable_input(), extra);
    return env;
  }

  // One exchange; returns its wall time in microseconds.
  double exchange(std::size_t n, bool check) {
    const std::uint64_t w = window++;
    const auto t0 = Clock::now();
    qs::Frames ed;
    pb::Envelope d = advance_envelope(w, static_cast<std::uint32_t>(n), last_cfd, ed);
    qs::coord::Reply rd = session->call(qs::Role::dem, std::move(d), pb::Envelope::kAdvanced, std::move(ed));
    qs::Frames ec;
    pb::Envelope c = advance_envelope(w, 0, rd.fields, ec);
    qs::coord::Reply rc = session->call(qs::Role::cfd, std::move(c), pb::Envelope::kAdvanced, std::move(ec));
    last_cfd = std::move(rc.fields);
    const double us = us_since(t0);
    if (check) {
      std::size_t bytes = 0;
      for (const auto& f : rd.fields.fields) bytes += f.data.size();
      if (bytes != n * kBytesPerParticle || rd.fields.fields.size() != 6 || cfd.last_n_ != n)
        throw std::runtime_error("coordinator path moved the wrong data");
    }
    return us;
  }

  void stop() {
    session->shutdown();
    dem_thread.join();
    cfd_thread.join();
    if (journal) journal->finish("ok", window);
  }
};

// ---- raw ZeroMQ baselines -----------------------------------------------------------------

zmq::context_t& raw_context() {
  static zmq::context_t ctx(1);  // one I/O thread, as the quicksand transport's context
  return ctx;
}

void tune(zmq::socket_t& s) {
  s.set(zmq::sockopt::linger, 0);
  s.set(zmq::sockopt::sndhwm, 0);
  s.set(zmq::sockopt::rcvhwm, 0);
}

std::vector<zmq::message_t> recv_multipart(zmq::socket_t& s) {
  std::vector<zmq::message_t> out;
  for (;;) {
    zmq::message_t m;
    (void)s.recv(m, zmq::recv_flags::none);
    const bool more = m.more();
    out.push_back(std::move(m));
    if (!more) return out;
  }
}

void send_multipart(zmq::socket_t& s, std::vector<zmq::message_t>& parts, std::size_t from = 0) {
  for (std::size_t i = from; i < parts.size(); ++i)
    s.send(parts[i], i + 1 == parts.size() ? zmq::send_flags::none : zmq::send_flags::sndmore);
}

// The 64-byte head frame says N (0 = stop); then the 6 particle frames, sent zero copy from the
// same persistent arrays the DEM node sends.
void send_payload(zmq::socket_t& s, std::uint64_t n, const qs::FieldSet* set) {
  std::uint8_t head[64] = {};
  std::memcpy(head, &n, 8);
  zmq::message_t h(head, sizeof head);
  s.send(h, set ? zmq::send_flags::sndmore : zmq::send_flags::none);
  if (!set) return;
  for (std::size_t i = 0; i < set->fields.size(); ++i) {
    const qs::Buffer& b = set->fields[i].data;
    zmq::message_t m(const_cast<std::uint8_t*>(b.data()), b.size(), nullptr, nullptr);
    s.send(m, i + 1 == set->fields.size() ? zmq::send_flags::none : zmq::send_flags::sndmore);
  }
}

// The receiving end B: checks and touches the frames [first, end), returns N (0 = stop).
std::uint64_t consume(const std::vector<zmq::message_t>& parts, std::size_t first) {
  if (parts.size() <= first) throw std::runtime_error("raw: empty message");
  std::uint64_t n = 0;
  std::memcpy(&n, parts[first].data(), 8);
  if (n == 0) return 0;
  if (parts.size() != first + 7) throw std::runtime_error("raw: wrong frame count");
  std::size_t bytes = 0;
  for (std::size_t i = first + 1; i < parts.size(); ++i) {
    const auto& spec = kParticleFields[i - first - 1];
    if (parts[i].size() != n * spec.components * 8) throw std::runtime_error("raw: wrong frame size");
    bytes += parts[i].size();
    touch(static_cast<const std::uint8_t*>(parts[i].data()), parts[i].size());
  }
  QS_ASSERT(bytes == n * kBytesPerParticle);
  return n;
}

// The measuring side of both raw baselines: A sends the payload and waits for the ack.
struct RawRig {
  zmq::socket_t a{raw_context(), zmq::socket_type::dealer};
  std::thread b;
  double exchange(const qs::FieldSet& set) {
    const auto t0 = Clock::now();
    send_payload(a, set.fields.front().count, &set);
    zmq::message_t ack;
    (void)a.recv(ack, zmq::recv_flags::none);
    return us_since(t0);
  }
  // An empty payload tells the other side to stop.
  void finish() {
    send_payload(a, 0, nullptr);
    zmq::message_t ack;
    (void)a.recv(ack, zmq::recv_flags::none);
    b.join();
  }
};

// (a) A (DEALER, the measuring thread) -> B (ROUTER, a thread) and a 16-byte ack back.
struct RawSendRig : RawRig {
  std::string endpoint;

  explicit RawSendRig(const std::string& dir) {
    endpoint = "ipc://" + dir + "/raw-send.sock";
    std::atomic<bool> bound{false};
    b = std::thread([this, &bound] {
      zmq::socket_t s(raw_context(), zmq::socket_type::router);
      tune(s);
      s.set(zmq::sockopt::router_mandatory, 1);
      s.bind(endpoint);
      bound = true;
      for (;;) {
        auto parts = recv_multipart(s);  // [id, head, 6 frames]
        const std::uint64_t n = consume(parts, 1);
        std::uint8_t ack[16] = {};
        zmq::message_t id(parts[0].data(), parts[0].size());
        zmq::message_t m(ack, sizeof ack);
        s.send(id, zmq::send_flags::sndmore);
        s.send(m, zmq::send_flags::none);
        if (n == 0) return;
      }
    });
    while (!bound) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    tune(a);
    a.connect(endpoint);
  }
  void stop() { finish(); }
};

// (b) A (DEALER) -> relay (ROUTER thread, forwards zero copy) -> B (DEALER thread), ack back the
// same way: the hop count of the coordinator path, without protobuf, FieldSets or the journal.
struct RawRelayRig : RawRig {
  std::thread relay;
  std::string endpoint;

  explicit RawRelayRig(const std::string& dir) {
    endpoint = "ipc://" + dir + "/raw-relay.sock";
    std::atomic<bool> bound{false};
    relay = std::thread([this, &bound] {
      zmq::socket_t s(raw_context(), zmq::socket_type::router);
      tune(s);
      s.set(zmq::sockopt::router_mandatory, 1);
      s.bind(endpoint);
      bound = true;
      // Both peers say hello first; then A is told to go.
      int hellos = 0;
      while (hellos < 2) {
        (void)recv_multipart(s);
        ++hellos;
      }
      {
        zmq::message_t id("A", 1), go("go", 2);
        s.send(id, zmq::send_flags::sndmore);
        s.send(go, zmq::send_flags::none);
      }
      int stops = 0;
      for (;;) {
        auto parts = recv_multipart(s);  // [id, frames...]
        const bool from_a = parts[0].size() == 1 && *static_cast<const char*>(parts[0].data()) == 'A';
        // A head-only message with N = 0 is the stop, or the acknowledgement of the stop.
        std::uint64_t n = 1;
        if (parts.size() == 2 && parts[1].size() >= 8) std::memcpy(&n, parts[1].data(), 8);
        zmq::message_t to(from_a ? "B" : "A", 1);
        s.send(to, zmq::send_flags::sndmore);
        send_multipart(s, parts, 1);  // moves the received messages on: no copy
        if (n == 0 && ++stops == 2) return;
      }
    });
    while (!bound) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    b = std::thread([this] {
      zmq::socket_t s(raw_context(), zmq::socket_type::dealer);
      tune(s);
      s.set(zmq::sockopt::routing_id, zmq::const_buffer("B", 1));
      s.connect(endpoint);
      zmq::message_t hello("hi", 2);
      s.send(hello, zmq::send_flags::none);
      for (;;) {
        auto parts = recv_multipart(s);  // [head, 6 frames]
        const std::uint64_t n = consume(parts, 0);
        std::uint8_t ack[16] = {};  // zero: also the stop's acknowledgement
        std::memcpy(ack, &n, 8);
        zmq::message_t m(ack, sizeof ack);
        s.send(m, zmq::send_flags::none);
        if (n == 0) return;
      }
    });
    tune(a);
    a.set(zmq::sockopt::routing_id, zmq::const_buffer("A", 1));
    a.connect(endpoint);
    zmq::message_t hello("hi", 2), go;
    a.send(hello, zmq::send_flags::none);
    (void)a.recv(go, zmq::recv_flags::none);
  }
  void stop() {
    finish();
    relay.join();
  }
};

// ---- statistics and reporting -------------------------------------------------------------

struct Stats {
  double median = 0, p90 = 0, min = 0, mean = 0;
  std::size_t reps = 0;
};
Stats stats_of(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) {
    const double x = p * static_cast<double>(v.size() - 1);
    const std::size_t i = static_cast<std::size_t>(std::floor(x));
    const std::size_t j = std::min(i + 1, v.size() - 1);
    return v[i] + (v[j] - v[i]) * (x - static_cast<double>(i));
  };
  s.median = q(0.5);
  s.p90 = q(0.9);
  s.min = v.front();
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.reps = v.size();
  return s;
}

struct Case {
  std::string name;     // coordinator / raw_send / raw_relay
  std::string journal;  // off / headers / full / -
  std::function<double(std::size_t n, bool check)> run;
  std::function<double()>
      codec_us;       // coordinator: Session::timings.serialize_send + serialize_recv so far, in us
  bool late = false;  // phase 2 (FULL writes gigabytes)
};

struct Result {
  Stats stats;
  double codec_us_per_exchange = -1;
  double minflt_per_exchange = 0;
};

long minor_faults() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

std::vector<std::size_t> parse_sizes(const std::string& text) {
  std::vector<std::size_t> out;
  std::size_t at = 0;
  while (at < text.size()) {
    std::size_t comma = text.find(',', at);
    if (comma == std::string::npos) comma = text.size();
    out.push_back(static_cast<std::size_t>(std::stoull(text.substr(at, comma - at))));
    at = comma + 1;
  }
  return out;
}

bool has_item(const std::string& list, const std::string& item) {
  return ("," + list + ",").find("," + item + ",") != std::string::npos;
}

std::size_t reps_for(std::size_t n, double scale) {
  const double base = n <= 1000 ? 500 : n <= 10000 ? 300 : 100;
  return std::max<std::size_t>(5, static_cast<std::size_t>(std::lround(base * scale)));
}

int bench_main(int argc, char** argv) {
  std::vector<std::size_t> sizes{1000, 10000, 100000};
  double scale = 1.0;
  std::string cases = "off,headers,full,shm_off,shm_headers,raw_send,raw_relay";
  std::size_t block = 10;
  bool tune_malloc = false, no_components = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--n")
      sizes = parse_sizes(value());
    else if (a == "--scale")
      scale = std::stod(value());
    else if (a == "--cases")
      cases = value();
    else if (a == "--block")
      block = std::max<std::size_t>(1, std::stoul(value()));
    else if (a == "--tune-malloc")
      tune_malloc = true;
    else if (a == "--no-components")
      no_components = true;
    else {
      std::fprintf(
          stderr,
          "usage: exchange_bench [--n 1000,10000,100000] [--scale S] "
          "[--cases off,headers,full,raw_send,raw_relay] [--block K] [--tune-malloc] [--no-components]\n");
      return 2;
    }
  }
  if (tune_malloc) {
    // Fixed thresholds (this also turns off glibc's dynamic threshold): chunks up to 32 MiB come
    // from the heap, and freed memory stays mapped for the next receive.
    ::mallopt(M_MMAP_THRESHOLD, 32 << 20);
    ::mallopt(M_TRIM_THRESHOLD, 1 << 30);
  }
  qs::log::set_program("exchange_bench");

  char tmpl[] = "/tmp/qs-bench-XXXXXX";  // mode 0700, like the coordinator's run folder
  if (!::mkdtemp(tmpl)) throw std::runtime_error("cannot create a folder in /tmp");
  const std::string dir = tmpl;
  struct Cleanup {
    std::string dir;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } cleanup{dir};

  std::map<std::size_t, qs::FieldSet> sets;
  for (std::size_t n : sizes) sets.emplace(n, make_particle_state(n));

  std::vector<std::unique_ptr<CoordinatorRig>> coords;
  std::unique_ptr<RawSendRig> raw_send;
  std::unique_ptr<RawRelayRig> raw_relay;
  std::vector<Case> all;
  // The shared-memory data plane (common/src/shm.hpp), as the coordinator uses it for launched nodes.
  char shm_tmpl[] = "/dev/shm/qs-bench-XXXXXX";
  if (!::mkdtemp(shm_tmpl)) throw std::runtime_error("cannot create a folder in /dev/shm");
  const std::string shm_dir = shm_tmpl;
  Cleanup shm_cleanup{shm_dir};
  struct Mode {
    const char* label;
    std::optional<qs::journal::Mode> journal;
    bool shm;
  };
  const Mode modes[] = {{"off", std::nullopt, false},
                        {"headers", qs::journal::Mode::headers, false},
                        {"full", qs::journal::Mode::full, false},
                        {"shm_off", std::nullopt, true},
                        {"shm_headers", qs::journal::Mode::headers, true}};
  for (const auto& [label, mode, shm] : modes) {
    if (!has_item(cases, label)) continue;
    coords.push_back(std::make_unique<CoordinatorRig>(label, dir, &sets, mode, dir, shm ? shm_dir : ""));
    CoordinatorRig* rig = coords.back().get();
    all.push_back(Case{
        "coordinator", label, [rig](std::size_t n, bool check) { return rig->exchange(n, check); },
        [rig] { return (rig->session->timings.serialize_send + rig->session->timings.serialize_recv) * 1e6; },
        std::string(label) == "full"});
  }
  if (has_item(cases, "raw_send")) {
    raw_send = std::make_unique<RawSendRig>(dir);
    RawSendRig* r = raw_send.get();
    all.push_back(Case{
        "raw_send", "-", [r, &sets](std::size_t n, bool) { return r->exchange(sets.at(n)); }, {}, false});
  }
  if (has_item(cases, "raw_relay")) {
    raw_relay = std::make_unique<RawRelayRig>(dir);
    RawRelayRig* r = raw_relay.get();
    all.push_back(Case{
        "raw_relay", "-", [r, &sets](std::size_t n, bool) { return r->exchange(sets.at(n)); }, {}, false});
  }

  std::printf("# exchange_bench: PARTICLE_STATE of %zu bytes per particle (6 frames), ipc:// in %s\n",
              kBytesPerParticle, dir.c_str());
  std::printf(
      "# one exchange (coordinator) = Advance->dem, Advanced(N)->coordinator, Advance(N)->cfd, "
      "Advanced->coordinator\n");
  std::printf("# raw_send = N bytes A->B + 16-byte ack; raw_relay = A->relay->B + ack B->relay->A\n");
  std::printf(
      "# cases interleaved in blocks of %zu repetitions; phase 1: journal off/headers + raw, "
      "phase 2: journal full + raw again\n",
      block);
  std::printf("# MBps = N*96 bytes / median time (1 MB = 1e6 bytes); malloc %s\n",
              tune_malloc ? "TUNED (--tune-malloc: M_MMAP_THRESHOLD 32 MiB, M_TRIM_THRESHOLD 1 GiB)"
                          : "as shipped (glibc defaults)");
  std::fflush(stdout);

  // Two phases, each interleaving its cases in blocks: phase 1 = journal off/headers and the raw
  // baselines; phase 2 = journal full with the raw baselines again (FULL writes gigabytes to /tmp
  // and changes the allocator's state, so its ratios use raw numbers measured beside it).
  std::vector<std::size_t> raw_cases, phase_cases[2];
  for (std::size_t c = 0; c < all.size(); ++c) {
    if (all[c].name != "coordinator")
      raw_cases.push_back(c);
    else
      phase_cases[all[c].late ? 1 : 0].push_back(c);
  }
  std::vector<int> phases;
  for (int ph = 0; ph < 2; ++ph) {
    if (phase_cases[ph].empty() && !(ph == 0 && !raw_cases.empty())) continue;
    phase_cases[ph].insert(phase_cases[ph].end(), raw_cases.begin(), raw_cases.end());
    phases.push_back(ph);
  }

  // results[phase][n][case index]
  std::map<int, std::map<std::size_t, std::vector<Result>>> results;

  auto measure = [&](int ph, std::size_t n) {
    const std::vector<std::size_t>& which = phase_cases[ph];
    const std::size_t reps = reps_for(n, scale);
    const std::size_t warm = std::max<std::size_t>(5, reps / 10);
    std::vector<std::vector<double>> samples(all.size());
    std::vector<double> codec(all.size(), 0.0);
    std::vector<long> faults(all.size(), 0);
    for (std::size_t c : which) {
      all[c].run(n, true);  // checks that the right data arrived
      for (std::size_t i = 0; i < warm; ++i) all[c].run(n, false);
    }
    bool more = true;
    while (more) {
      more = false;
      for (std::size_t c : which) {
        const std::size_t todo = std::min(block, reps - samples[c].size());
        const double codec0 = all[c].codec_us ? all[c].codec_us() : 0;
        const long faults0 = minor_faults();
        for (std::size_t i = 0; i < todo; ++i) samples[c].push_back(all[c].run(n, false));
        faults[c] += minor_faults() - faults0;
        if (all[c].codec_us) codec[c] += all[c].codec_us() - codec0;
        if (samples[c].size() < reps) more = true;
      }
    }
    auto& row = results[ph][n];
    row.resize(all.size());
    for (std::size_t c : which) {
      Result& r = row[c];
      r.stats = stats_of(samples[c]);
      if (all[c].codec_us) r.codec_us_per_exchange = codec[c] / static_cast<double>(reps);
      r.minflt_per_exchange = static_cast<double>(faults[c]) / static_cast<double>(reps);
    }
  };
  for (int ph : phases)
    for (std::size_t n : sizes) measure(ph, n);

  auto find_case = [&](const std::string& name, const std::string& journal) -> int {
    for (std::size_t c = 0; c < all.size(); ++c)
      if (all[c].name == name && all[c].journal == journal) return static_cast<int>(c);
    return -1;
  };
  const int i_send = find_case("raw_send", "-"), i_relay = find_case("raw_relay", "-");
  auto phase_of = [&](std::size_t c) { return all[c].late ? 1 : 0; };
  auto median = [&](int ph, std::size_t n, int c) {
    return results[ph][n][static_cast<std::size_t>(c)].stats.median;
  };

  for (int ph : phases) {
    for (std::size_t n : sizes) {
      for (std::size_t c : phase_cases[ph]) {
        const Result& r = results[ph][n][c];
        const double mbps = static_cast<double>(n * kBytesPerParticle) / r.stats.median;  // bytes/us = MB/s
        std::printf(
            "case=%s journal=%s phase=%d n=%zu bytes=%zu reps=%zu median_us=%.1f p90_us=%.1f "
            "min_us=%.1f MBps=%.0f",
            all[c].name.c_str(), all[c].journal.c_str(), ph + 1, n, n * kBytesPerParticle, r.stats.reps,
            r.stats.median, r.stats.p90, r.stats.min, mbps);
        if (all[c].name == "coordinator") {
          if (i_send >= 0) std::printf(" ratio_vs_raw_send=%.2f", r.stats.median / median(ph, n, i_send));
          if (i_relay >= 0) std::printf(" ratio_vs_raw_relay=%.2f", r.stats.median / median(ph, n, i_relay));
          std::printf(" coord_serialize_us=%.1f", r.codec_us_per_exchange);
        }
        std::printf(" minflt_per_exchange=%.0f\n", r.minflt_per_exchange);
      }
    }
  }

  // Verdicts: the targets apply to journal off and headers.
  for (const char* j : {"off", "headers", "shm_off", "shm_headers"}) {
    const int c = find_case("coordinator", j);
    if (c < 0) continue;
    const int ph = phase_of(static_cast<std::size_t>(c));
    if (std::find(sizes.begin(), sizes.end(), 10000) != sizes.end()) {
      const double med = median(ph, 10000, c);
      std::printf(
          "verdict target=\"10k particles: exchange under 1 ms\" journal=%s median_us=%.1f limit_us=1000 "
          "%s\n",
          j, med, med < 1000 ? "PASS" : "FAIL");
    }
    if (std::find(sizes.begin(), sizes.end(), 100000) != sizes.end() && i_send >= 0) {
      const double ratio = median(ph, 100000, c) / median(ph, 100000, i_send);
      std::printf(
          "verdict target=\"100k particles: exchange <= 1.5x raw ZeroMQ send\" journal=%s ratio=%.2f "
          "limit=1.5 %s\n",
          j, ratio, ratio <= 1.5 ? "PASS" : "FAIL");
    }
  }
  if (!no_components) {
    // What the bytes cost on this machine, for reading the numbers above.
    const qs::FieldSet& big = sets.rbegin()->second;
    std::vector<std::uint8_t> flat(big.fields.front().count * kBytesPerParticle), copy(flat.size());
    std::size_t at = 0;
    for (const auto& f : big.fields) {
      std::memcpy(flat.data() + at, f.data.data(), f.data.size());
      at += f.data.size();
    }
    auto best_of = [](int times, const std::function<void()>& fn) {
      double best = 1e300;
      for (int i = 0; i < times; ++i) {
        const auto t0 = Clock::now();
        fn();
        best = std::min(best, us_since(t0));
      }
      return best;
    };
    const double bytes = static_cast<double>(flat.size());
    const double us_digest = best_of(20, [&] { g_sink += qs::frame_digest(flat.data(), flat.size()); });
    const double us_copy = best_of(20, [&] {
      std::memcpy(copy.data(), flat.data(), flat.size());
      g_sink += copy[copy.size() / 2];
    });
    const double us_fresh = best_of(5, [&] {
      // Newly mapped pages, as a receive gets them when malloc maps the frame afresh.
      void* p = ::mmap(nullptr, flat.size(), PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (p == MAP_FAILED) throw std::runtime_error("mmap failed");
      std::memcpy(p, flat.data(), flat.size());
      g_sink += static_cast<const std::uint8_t*>(p)[flat.size() / 2];
      ::munmap(p, flat.size());
    });
    const double pages = std::ceil(bytes / static_cast<double>(::sysconf(_SC_PAGESIZE)));
    std::printf("component=frame_digest bytes=%.0f best_us=%.1f GBps=%.2f\n", bytes, us_digest,
                bytes / us_digest / 1e3);
    std::printf("component=memcpy bytes=%.0f best_us=%.1f GBps=%.2f\n", bytes, us_copy,
                bytes / us_copy / 1e3);
    std::printf("component=copy_into_fresh_pages bytes=%.0f best_us=%.1f GBps=%.2f us_per_page=%.2f\n", bytes,
                us_fresh, bytes / us_fresh / 1e3, (us_fresh - us_copy) / pages);
  }
  std::fflush(stdout);

  for (auto& rig : coords) rig->stop();
  if (raw_send) raw_send->stop();
  if (raw_relay) raw_relay->stop();
  for (auto& rig : coords)
    if (rig->dem_rc != 0 || rig->cfd_rc != 0)
      throw std::runtime_error("a bench node did not end with an orderly Shutdown");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return bench_main(argc, argv);
  } catch (const qs::Error& e) {
    std::fprintf(stderr, "exchange_bench: %s\n", qs::format_error(e).c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "exchange_bench: %s\n", e.what());
    return 1;
  }
}
