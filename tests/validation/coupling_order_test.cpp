// The coupling schemes against the exact solution of the two-mass oscillator
// (configs/oscillators/scene.textproto): the error's order of convergence as the window shrinks,
// and the behaviour of the accelerations on the strongly coupled variant.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "run_helpers.hpp"

namespace qs::test {
namespace {

const std::vector<double> kWindows{0.04, 0.02, 0.01, 0.005};

// Least-squares slope of log(error) against log(window).
double order(const std::vector<double>& windows, const std::vector<double>& errors) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(windows.size());
  for (std::size_t i = 0; i < windows.size(); ++i) {
    const double x = std::log(windows[i]), y = std::log(errors[i]);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

std::vector<double> errors_for(const std::string& extra) {
  std::vector<double> errors;
  for (double w : kWindows) {
    TempDir dir;
    const auto r = coordinator_run(source("configs/oscillators/scene.textproto"), dir / "out",
                                   "--journal none --set time.window_s=" + std::to_string(w) + " " + extra);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    const auto s = read_json(dir / "out/summary.json");
    EXPECT_EQ(s.value("status", ""), "ok");
    errors.push_back(s["metrics"].value("max_abs_error", std::nan("")));
  }
  return errors;
}

const char* kImplicit =
    "--set coupling.scheme=SERIAL_IMPLICIT --set coupling.implicit.rel_tolerance=1e-12 "
    "--set coupling.implicit.anderson.depth=8 ";

// With the partner's value held over the window the coupling error is O(window): the slope is 1.
// The nodes' own integration error is O(substep^2) = O((window/100)^2), three orders of
// magnitude below, so the measured slope is 1 to +-0.1 over these windows (measured: 1.00).
TEST(CouplingOrderValidation, SerialExplicitIsFirstOrder) {
  const auto e = errors_for("");
  EXPECT_NEAR(order(kWindows, e), 1.0, 0.1);
}

TEST(CouplingOrderValidation, ParallelExplicitIsFirstOrder) {
  const auto e = errors_for("--set coupling.scheme=PARALLEL_EXPLICIT");
  EXPECT_NEAR(order(kWindows, e), 1.0, 0.1);
}

// Implicit with a constant waveform: converged, but the partner's value is still held over the
// window (backward-Euler-like): first order.
TEST(CouplingOrderValidation, SerialImplicitConstantIsFirstOrder) {
  const auto e = errors_for(kImplicit);
  EXPECT_NEAR(order(kWindows, e), 1.0, 0.1);
}

// Implicit with the exchanged data interpolated linearly across the window (waveform
// iteration): trapezoidal in the coupling term, second order. Slope 2 to +-0.1 (measured: 2.00),
// and at every window more accurate than explicit.
TEST(CouplingOrderValidation, SerialImplicitLinearIsSecondOrder) {
  const auto e = errors_for(std::string(kImplicit) + "--set coupling.waveform=LINEAR");
  const auto explicit_e = errors_for("");
  EXPECT_NEAR(order(kWindows, e), 2.0, 0.1);
  for (std::size_t i = 0; i < e.size(); ++i) EXPECT_LT(e[i], explicit_e[i]);
}

// Every window converges to the tolerance: with continue_unconverged false (the default) a
// window that does not converge within max_iterations fails the run, so status ok means all did.
TEST(CouplingOrderValidation, ImplicitConvergesInEveryWindow) {
  TempDir dir;
  const auto r =
      coordinator_run(source("configs/oscillators/scene.textproto"), dir / "out",
                      std::string("--journal none ") + kImplicit +
                          "--set coupling.waveform=LINEAR --set coupling.implicit.max_iterations=20");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = read_json(dir / "out/summary.json");
  EXPECT_EQ(s["status"], "ok");
  EXPECT_LT(s["iterations"]["max"].get<int>(), 20);
  EXPECT_GE(s["iterations"]["mean"].get<double>(), 2.0);  // at least one correction per window
}

// A tolerance that cannot be met within max_iterations fails the run with status not_converged.
TEST(CouplingOrderValidation, UnconvergedWindowFailsTheRun) {
  TempDir dir;
  const auto r = coordinator_run(source("configs/oscillators/strong.textproto"), dir / "out",
                                 "--journal none --set coupling.implicit.constant.omega=0.1 "
                                 "--set coupling.implicit.max_iterations=3");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_EQ(read_json(dir / "out/summary.json")["status"], "not_converged");
  EXPECT_NE(r.output.find("not converged after 3 iterations"), std::string::npos) << r.output;
}

// The DEM output changes its layout in a window (as when particles are inserted): the implicit
// scheme restarts that window's iteration from the new output instead of failing.
TEST(CouplingOrderValidation, ImplicitSurvivesALayoutChange) {
  TempDir dir;
  const std::string base = std::string("--journal none ") + kImplicit;
  const auto plain = coordinator_run(source("configs/oscillators/scene.textproto"), dir / "plain", base);
  const auto grow =
      coordinator_run(source("configs/oscillators/scene.textproto"), dir / "grow",
                      base + "--set dem.oscillator.fault.kind=GROW --set dem.oscillator.fault.at_window=5");
  ASSERT_EQ(plain.exit_code, 0) << plain.output;
  ASSERT_EQ(grow.exit_code, 0) << grow.output;
  const auto a = read_json(dir / "plain/summary.json"), b = read_json(dir / "grow/summary.json");
  // One extra iteration in window 5, where the guess had the old layout.
  EXPECT_EQ(b["iterations"]["total"].get<int>(), a["iterations"]["total"].get<int>() + 1);
  // Both converge to 1e-12: the same solution to far better than the coupling error (~1e-2).
  EXPECT_NEAR(b["metrics"]["max_abs_error"].get<double>(), a["metrics"]["max_abs_error"].get<double>(), 1e-9);
}

struct StrongRun {
  int exit_code;
  std::string status;
  long iterations;
  std::string output;
};

StrongRun strong(const std::string& extra, const char* scene = "configs/oscillators/strong.textproto") {
  TempDir dir;
  const auto r = coordinator_run(source(scene), dir / "out", "--journal none " + extra);
  const auto s = read_json(dir / "out/summary.json");
  return {r.exit_code, s.value("status", ""), s["iterations"].value("total", -1L), r.output};
}

TEST(StrongCouplingValidation, PlainGaussSeidelDivergesAndIsReported) {
  const auto r = strong("--set coupling.implicit.constant.omega=1");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_EQ(r.status, "diverged");
  EXPECT_NE(r.output.find("diverges"), std::string::npos) << r.output;
}

TEST(StrongCouplingValidation, AitkenAndAndersonConvergeAndAndersonNeedsNoMore) {
  const auto aitken = strong("--set coupling.implicit.aitken.initial_omega=0.1");
  const auto anderson = strong("");
  ASSERT_EQ(aitken.exit_code, 0) << aitken.output;
  ASSERT_EQ(anderson.exit_code, 0) << anderson.output;
  EXPECT_EQ(aitken.status, "ok");
  EXPECT_EQ(anderson.status, "ok");
  EXPECT_LE(anderson.iterations, aitken.iterations);
}

// With waveforms of 10 samples the fixed point is a vector: Anderson's multi-secant update needs
// fewer iterations than Aitken's single factor (measured: 12.8 against 21.5 per window), and
// reusing columns across windows fewer still (6.2).
TEST(StrongCouplingValidation, OnWaveformsAndersonNeedsFewerIterationsThanAitken) {
  const char* scene = "configs/oscillators/strong-waveform.textproto";
  const auto aitken = strong("--set coupling.implicit.aitken.initial_omega=0.1", scene);
  const auto anderson = strong("", scene);
  const auto reuse = strong("--set coupling.implicit.anderson.reuse_windows=2", scene);
  ASSERT_EQ(aitken.exit_code, 0) << aitken.output;
  ASSERT_EQ(anderson.exit_code, 0) << anderson.output;
  ASSERT_EQ(reuse.exit_code, 0) << reuse.output;
  EXPECT_LT(anderson.iterations, aitken.iterations);
  EXPECT_LT(reuse.iterations, anderson.iterations);
}

// The samples are a waveform: with the linear waveform, 10 samples per window are more accurate
// than one (the coupling term is interpolated over a tenth of the window).
TEST(CouplingOrderValidation, MoreSamplesPerWindowAreMoreAccurate) {
  const std::string base =
      std::string(kImplicit) + "--set coupling.waveform=LINEAR --set time.window_s=0.04 ";
  TempDir dir;
  const auto r1 =
      coordinator_run(source("configs/oscillators/scene.textproto"), dir / "one", "--journal none " + base);
  const auto r10 = coordinator_run(
      source("configs/oscillators/scene.textproto"), dir / "ten",
      "--journal none " + base +
          "--set dem.oscillator.samples_per_window=10 --set cfd.oscillator.samples_per_window=10");
  ASSERT_EQ(r1.exit_code, 0) << r1.output;
  ASSERT_EQ(r10.exit_code, 0) << r10.output;
  const double e1 = read_json(dir / "one/summary.json")["metrics"]["max_abs_error"];
  const double e10 = read_json(dir / "ten/summary.json")["metrics"]["max_abs_error"];
  // Second order in the sampling interval: 10x finer sampling, about 100x smaller coupling error,
  // down to the nodes' own integration error; ask for 10x.
  EXPECT_LT(e10, e1 / 10) << e1 << " " << e10;
}

}  // namespace
}  // namespace qs::test
