// Unit tests of the coupling accelerators (coordinator/src/acceleration.hpp).
//
// The Anderson accelerator claims to be "the algorithm of SUNDIALS KINSOL's fixed-point solver".
// AndersonKinsolUnit checks that claim literally: the same fixed-point problems are solved by
// KINSOL (strategy KIN_FP, KINSetMAA(depth)) and by qs::coord::Anderson driven by a loop that
// mirrors KINSOL's KINFP, and the two iterate sequences are compared step by step.
//
// What KINFP does (kinsol.c; the loop reads the same in the SUNDIALS 5.x and 7.x sources, and
// KinsolStoppingRuleIsTheStepNorm checks the installed 6.4.1 behaves that way):
//   nni = 0
//   loop: nni++;  fval = func(uu)           <- func is g itself for KIN_FP
//         unew = AndersonAcc(...)           <- iteration 1 (iter_aa = 0): unew = g(uu)
//         delta = unew - uu
//         fnorm = || fscale * delta ||_max  <- commented "|| g(x) - x ||" in the source, but it is
//                                              the change between successive iterates, which is
//                                              g(uu) - uu only for a non-accelerated step
//         if nni >= mxiter: MAXITER;  if fnorm <= fnormtol: SUCCESS (wins over MAXITER)
//         otherwise uu = unew
// So every argument handed to the callback is an iterate u_0, u_1, ..., u_{nni-1}, and nni is
// the number of g evaluations. The driver loop `drive` below mirrors exactly this loop (stop on
// |x_{k+1} - x_k|_max <= tol after producing x_{k+1}), so "iterations" means the same thing on
// both sides.
//
// AndersonAcc keeps min(iter, maa) columns dF_i = F_{i+1}-F_i, dG_i = g_{i+1}-g_i (oldest dropped
// first), solves min |F_k - dF gamma|_2 by a QR factorisation updated with modified Gram-Schmidt
// (column deletion by Givens rotations), and sets u_{k+1} = g(u_k) - dG gamma: mathematically
// the same map as Anderson::next with initial_omega = 1 (x + 1*(g-x) == g up to one rounding).
#include <gtest/gtest.h>

#include <kinsol/kinsol.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "acceleration.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using qs::coord::Acceleration;
using qs::coord::Aitken;
using qs::coord::Anderson;
using qs::coord::ConstantRelaxation;
using Map = std::function<VectorXd(const VectorXd&)>;

constexpr double kEps = std::numeric_limits<double>::epsilon();  // 2.2e-16
constexpr int kN = 20;
// Stopping tolerance of every solve (KINSetFuncNormTol and the mirrored loop). The solutions
// are O(1), so 1e-10 is an absolute/relative test far above round-off (~1e-15) and far below
// the initial step (~1), leaving ~10 decades of convergence to compare.
constexpr double kTol = 1e-10;

double max_norm(const VectorXd& v) {
  return v.lpNorm<Eigen::Infinity>();
}

// ---- test problems ----------------------------------------------------------------------
// A deterministic orthogonal basis: Q of the QR factorisation of a fixed trigonometric matrix.
MatrixXd orthogonal_basis(int n) {
  MatrixXd m(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) m(i, j) = std::sin(0.7 * (i + 1) * (j + 1) + 0.3 * i) + (i == j ? 2.0 : 0.0);
  Eigen::HouseholderQR<MatrixXd> qr(m);
  return qr.householderQ() * MatrixXd::Identity(n, n);
}

// A = Q T Q^T, T upper triangular with diagonal `eigenvalues` and a 0.1 superdiagonal: the
// spectrum of A is exactly `eigenvalues`, but A is not normal (not symmetric), so this is not
// the easy case where Anderson reduces to a short recurrence.
MatrixXd matrix_with_spectrum(const std::vector<double>& eigenvalues) {
  const int n = static_cast<int>(eigenvalues.size());
  MatrixXd t = MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    t(i, i) = eigenvalues[i];
    if (i + 1 < n) t(i, i + 1) = 0.1;
  }
  const MatrixXd q = orthogonal_basis(n);
  return q * t * q.transpose();
}

VectorXd offset(int n) {
  VectorXd b(n);
  for (int i = 0; i < n; ++i) b(i) = std::cos(0.5 * i) + 0.25;
  return b;
}

struct LinearProblem {
  MatrixXd a;
  VectorXd b;
  VectorXd solution() const { return (MatrixXd::Identity(a.rows(), a.cols()) - a).lu().solve(b); }
  Map map() const {
    return [a = a, b = b](const VectorXd& x) -> VectorXd { return a * x + b; };
  }
};

// (a) contractive: eigenvalues spread over [-0.9, 0.9], spectral radius 0.9.
LinearProblem contractive_problem() {
  std::vector<double> ev(kN);
  for (int i = 0; i < kN; ++i) ev[i] = 0.9 * std::cos(std::numbers::pi * i / (kN - 1));
  return {matrix_with_spectrum(ev), offset(kN)};
}

// (c) not contractive: three eigenvalues -3, -2.2, -1.5 (plain iteration blows up along them),
// the rest in [-0.5, 0.8]. All eigenvalues are < 1, so I - A is nonsingular and relaxation
// x + w (g - x) with small w contracts: its eigenvalues 1 + w (lambda - 1) lie in
// [1 - 4w, 1 - 0.2w], inside (-1, 1) for 0 < w < 0.5.
LinearProblem expansive_problem() {
  std::vector<double> ev(kN);
  ev[0] = -3.0;
  ev[1] = -2.2;
  ev[2] = -1.5;
  for (int i = 3; i < kN; ++i) ev[i] = -0.5 + 1.3 * (i - 3) / (kN - 4);
  return {matrix_with_spectrum(ev), offset(kN)};
}

// (b) nonlinear, coupled: g_i(x) = 0.5 cos(x_i) + 0.2 sin(x_{i+1}) + c_i. Its Jacobian has
// max-norm <= 0.7, so g is a contraction in the max norm and has a unique fixed point.
Map nonlinear_map() {
  return [](const VectorXd& x) -> VectorXd {
    const int n = static_cast<int>(x.size());
    VectorXd y(n);
    for (int i = 0; i < n; ++i)
      y(i) = 0.5 * std::cos(x(i)) + 0.2 * std::sin(x((i + 1) % n)) + 0.1 * (i % 5) - 0.2;
    return y;
  };
}

VectorXd start_point(int n) {
  VectorXd x0(n);
  for (int i = 0; i < n; ++i) x0(i) = 0.5 * std::sin(1.3 * i);
  return x0;
}

// ---- our accelerator driven exactly like KINFP -------------------------------------------
struct Trace {
  std::vector<VectorXd> iterates;  // u_0, u_1, ...: every input g was evaluated at
  std::vector<VectorXd> values;    // g(u_0), g(u_1), ...
  VectorXd newest;                 // the iterate produced by the last next()
  int evaluations = 0;
  bool converged = false;
};

Trace drive(Acceleration& acc, const Map& g, const VectorXd& x0, double tol, int max_evals,
            bool manage_window = true) {
  Trace run;
  if (manage_window) acc.begin_window();
  VectorXd x = x0;
  for (int k = 1; k <= max_evals; ++k) {
    const VectorXd gx = g(x);
    run.iterates.push_back(x);
    run.values.push_back(gx);
    const VectorXd xn = acc.next(x, gx);
    run.evaluations = k;
    const double step = max_norm(xn - x);
    x = xn;
    if (step <= tol) {       // KINSOL: fnorm <= fnormtol, checked after the max-iteration test,
      run.converged = true;  // so it also counts on the last allowed iteration
      break;
    }
    if (!std::isfinite(step) || step > 1e100) break;  // diverged: no point going on
  }
  run.newest = x;
  if (manage_window) acc.end_window();
  return run;
}

// ---- KINSOL ------------------------------------------------------------------------------
void check(int flag, const char* what) {
  if (flag < 0) throw std::runtime_error(std::string(what) + " failed with flag " + std::to_string(flag));
}

struct KinsolTrace {
  std::vector<VectorXd> iterates;  // the argument u of every callback
  VectorXd result;                 // u returned by KINSol (newest iterate: KINSetReturnNewest)
  long nni = 0;
  double fnorm = 0;
  int flag = 0;
};

struct CallbackData {
  const Map* g;
  std::vector<VectorXd>* calls;
};

int kinsol_fixed_point_function(N_Vector u, N_Vector gval, void* user_data) {
  auto* data = static_cast<CallbackData*>(user_data);
  const auto n = static_cast<Eigen::Index>(N_VGetLength(u));
  const VectorXd x = Eigen::Map<const VectorXd>(N_VGetArrayPointer(u), n);
  data->calls->push_back(x);
  Eigen::Map<VectorXd>(N_VGetArrayPointer(gval), n) = (*data->g)(x);
  return 0;
}

KinsolTrace kinsol_anderson(const Map& g, const VectorXd& x0, long depth, double tol, long max_iters) {
  struct Resources {
    SUNContext ctx = nullptr;
    void* mem = nullptr;
    N_Vector u = nullptr, scale = nullptr;
    ~Resources() {
      if (mem) KINFree(&mem);
      if (u) N_VDestroy(u);
      if (scale) N_VDestroy(scale);
      if (ctx) SUNContext_Free(&ctx);
    }
  } r;
  KinsolTrace out;
  CallbackData data{&g, &out.iterates};
  const auto n = static_cast<sunindextype>(x0.size());
  check(SUNContext_Create(nullptr, &r.ctx), "SUNContext_Create");
  r.u = N_VNew_Serial(n, r.ctx);
  r.scale = N_VNew_Serial(n, r.ctx);
  if (!r.u || !r.scale) throw std::runtime_error("N_VNew_Serial");
  Eigen::Map<VectorXd>(N_VGetArrayPointer(r.u), n) = x0;
  N_VConst(1.0, r.scale);  // uscale = fscale = 1: fnorm is the plain max norm
  r.mem = KINCreate(r.ctx);
  if (!r.mem) throw std::runtime_error("KINCreate");
  // Order matters: KINSetMAA reads mxiter, and KINInit allocates the Anderson workspace (and
  // picks the QR-update routine) from maa, so both come before KINInit.
  check(KINSetNumMaxIters(r.mem, max_iters), "KINSetNumMaxIters");
  check(KINSetMAA(r.mem, depth), "KINSetMAA");
  check(KINInit(r.mem, kinsol_fixed_point_function, r.u), "KINInit");
  check(KINSetUserData(r.mem, &data), "KINSetUserData");
  check(KINSetFuncNormTol(r.mem, tol), "KINSetFuncNormTol");
  // No damping (beta = 1 switches it off for both the plain and the accelerated steps); the
  // default orthogonalisation is modified Gram-Schmidt; no delay of the acceleration.
  check(KINSetDamping(r.mem, 1.0), "KINSetDamping");
  check(KINSetDampingAA(r.mem, 1.0), "KINSetDampingAA");
  check(KINSetOrthAA(r.mem, KIN_ORTH_MGS), "KINSetOrthAA");
  check(KINSetDelayAA(r.mem, 0), "KINSetDelayAA");
  check(KINSetReturnNewest(r.mem, SUNTRUE), "KINSetReturnNewest");
  check(KINSetErrFile(r.mem, nullptr), "KINSetErrFile");  // MAXITER is an expected outcome below
  out.flag = KINSol(r.mem, r.u, KIN_FP, r.scale, r.scale);
  check(KINGetNumNonlinSolvIters(r.mem, &out.nni), "KINGetNumNonlinSolvIters");
  check(KINGetFuncNorm(r.mem, &out.fnorm), "KINGetFuncNorm");
  out.result = Eigen::Map<const VectorXd>(N_VGetArrayPointer(r.u), n);
  return out;
}

// Largest relative difference max_k |ours_k - kinsol_k|_max / |kinsol_k|_max over k < count.
double max_relative_difference(const std::vector<VectorXd>& ours, const std::vector<VectorXd>& kinsol,
                               size_t count) {
  double worst = 0;
  for (size_t k = 0; k < count; ++k)
    worst = std::max(worst, max_norm(ours[k] - kinsol[k]) / max_norm(kinsol[k]));
  return worst;
}

// 2-norm condition number of the Anderson least-squares matrix dF used to produce iterate
// k + 1 (k = 0-based evaluation index), rebuilt from the recorded iterates and g values.
double least_squares_condition(const Trace& run, size_t k, int depth) {
  const int m = static_cast<int>(std::min<size_t>(k, static_cast<size_t>(depth)));
  if (m == 0) return 1.0;
  MatrixXd df(run.iterates[0].size(), m);
  for (int j = 0; j < m; ++j) {
    const size_t i = k - j;  // column dF = F_i - F_{i-1}
    df.col(j) = (run.values[i] - run.iterates[i]) - (run.values[i - 1] - run.iterates[i - 1]);
  }
  Eigen::JacobiSVD<MatrixXd> svd(df);
  const VectorXd& s = svd.singularValues();
  return s(0) / s(s.size() - 1);
}

// The comparison shared by the three KINSOL problems.
struct Agreement {
  double early_rel_diff;  // over the first kEarly iterates
  double all_rel_diff;    // over all common iterates
  double max_condition;   // max cond(dF) over the first kEarly steps
  int ours, kinsol;       // evaluations to reach kTol
};
constexpr size_t kEarly = 8;

Agreement compare_with_kinsol(const Map& g, const VectorXd& x0, int depth, int max_evals, const char* name) {
  Anderson ours(depth, /*initial_omega=*/1.0, /*reuse_windows=*/0);
  const Trace run = drive(ours, g, x0, kTol, max_evals);
  const KinsolTrace kin = kinsol_anderson(g, x0, depth, kTol, max_evals);

  EXPECT_TRUE(run.converged) << name;
  EXPECT_EQ(kin.flag, KIN_SUCCESS) << name;
  EXPECT_EQ(static_cast<long>(kin.iterates.size()), kin.nni) << name << ": one g call per iteration";
  EXPECT_GE(kin.iterates.size(), kEarly) << name;
  EXPECT_GE(run.iterates.size(), kEarly) << name;
  // u_0 is handed to g unchanged by both.
  EXPECT_EQ(max_norm(run.iterates.at(0) - kin.iterates.at(0)), 0.0) << name;

  Agreement a{};
  const size_t common = std::min(run.iterates.size(), kin.iterates.size());
  a.early_rel_diff = max_relative_difference(run.iterates, kin.iterates, std::min(common, kEarly));
  a.all_rel_diff = max_relative_difference(run.iterates, kin.iterates, common);
  for (size_t k = 0; k + 1 < std::min(common, kEarly); ++k)
    a.max_condition = std::max(a.max_condition, least_squares_condition(run, k, depth));
  a.ours = run.evaluations;
  a.kinsol = static_cast<int>(kin.nni);
  std::printf(
      "[ measured ] %s: depth %d, iterations ours %d / KINSOL %d, max rel. diff of iterates "
      "first %zu: %.3g, all %zu: %.3g, max cond(dF) first %zu: %.3g\n",
      name, depth, a.ours, a.kinsol, std::min(common, kEarly), a.early_rel_diff, common, a.all_rel_diff,
      kEarly, a.max_condition);
  return a;
}

}  // namespace

// ---- 1. Anderson vs KINSOL --------------------------------------------------------------

TEST(AndersonKinsolUnit, KinsolStoppingRuleIsTheStepNorm) {
  const Map g = nonlinear_map();
  const VectorXd x0 = start_point(kN);
  // A long reference run (tolerance far below the one used next) records u_0, u_1, ...
  const KinsolTrace ref = kinsol_anderson(g, x0, 5, 1e-14, 200);
  ASSERT_GE(ref.iterates.size(), 6u);
  const auto& u = ref.iterates;
  // Two candidate stopping rules, both as functions of the tolerance: the step rule
  // |u_{k+1} - u_k| <= tol (our reading of KINFP) and the residual rule |g(u_k) - u_k| <= tol.
  // They coincide on the first (plain) step and then differ; pick a tolerance at which they
  // stop at different iterations, so the run below tells them apart.
  auto first_step_stop = [&](double tol) {
    for (size_t k = 0; k + 1 < u.size(); ++k)
      if (max_norm(u[k + 1] - u[k]) <= tol) return static_cast<long>(k + 1);
    return -1L;
  };
  auto first_residual_stop = [&](double tol) {
    for (size_t k = 0; k < u.size(); ++k)
      if (max_norm(g(u[k]) - u[k]) <= tol) return static_cast<long>(k + 1);
    return -1L;
  };
  // Search from the end, so the separating tolerance is a tight one (in the asymptotic regime,
  // not in the first few steps); stay above 1e-12 to keep clear of round-off-level steps.
  double tol = -1;
  for (size_t k = u.size() - 2; k >= 1 && tol < 0; --k) {
    // Geometric mean of the k-th step and residual: strictly between them when they differ.
    const double t = std::sqrt(max_norm(u[k + 1] - u[k]) * max_norm(g(u[k]) - u[k]));
    const long s = first_step_stop(t), r = first_residual_stop(t);
    if (t >= 1e-12 && s > 0 && r > 0 && s != r) tol = t;
  }
  ASSERT_GT(tol, 0) << "no tolerance separates the two rules on this problem";
  const long by_step = first_step_stop(tol), by_residual = first_residual_stop(tol);

  const KinsolTrace kin = kinsol_anderson(g, x0, 5, tol, 200);
  ASSERT_EQ(kin.flag, KIN_SUCCESS);
  // Same iterates as the reference run up to the stop (a run is deterministic), and it stops
  // where the step rule says, not where the residual rule says.
  EXPECT_EQ(kin.nni, by_step) << "residual rule would stop at " << by_residual;
  EXPECT_NE(kin.nni, by_residual);
  std::printf(
      "[ measured ] stopping rule, tol %.3g: KINSOL stops after %ld evaluations, step rule %ld, "
      "residual rule %ld\n",
      tol, kin.nni, by_step, by_residual);
  // With ReturnNewest, KINSol hands back unew = u_nni, and fnorm is |u_nni - u_{nni-1}|: the
  // same subtraction and max, so they agree to the last bit; 4 eps relative leaves room for a
  // different evaluation order of the max.
  const double step = max_norm(kin.result - kin.iterates.back());
  EXPECT_NEAR(kin.fnorm, step, 4 * kEps * step);
  EXPECT_LE(kin.fnorm, tol);
}

// Tolerances of the three comparisons below, derived from the algorithm:
//  * iterate 0 is identical; iterate 1 is g(u0) for KINSOL and u0 + 1*(g(u0) - u0) for us,
//    one or two roundings apart (~1e-16 relative).
//  * every later iterate is g(u_k) - dG gamma with gamma the solution of the same least-squares
//    problem, computed by two backward-stable methods (Gram-Schmidt + Givens in KINSOL,
//    column-pivoted Householder in Eigen). Their results differ by about
//    eps * cond(dF) (|gamma| O(1) and small residual), and |dG gamma| <= |x|, so each step adds
//    roughly eps * cond(dF) relative to the iterate, and earlier differences are carried along
//    by the Anderson map without large amplification while the columns are well conditioned.
//  * over the first kEarly = 8 iterates the measured cond(dF) is ~34 on the linear maps and
//    ~3e3 on the nonlinear one (printed); the test asserts it stays below 1e4, the premise of
//    the bound ~8 * 2.2e-16 * 1e4 ~ 2e-11. We allow 1e-10 (a factor 5 above the worst case of
//    the premise; measured: below 1e-15). Any algorithmic difference (a different column
//    order, a missing column, damping, a relaxation step instead of g(u0)) changes the
//    iterates by a fraction of the step, i.e. by many orders of magnitude more.
//  * iteration counts: the stopping test |u_{k+1} - u_k|_max <= tol is evaluated on numbers
//    that agree to round-off (bounded above), so it can flip only if a step lands within that band of
//    tol; that moves the count by at most one. Later iterates may drift further apart (the
//    least-squares matrix becomes ill-conditioned as the residuals shrink), but both
//    sequences keep converging, so a difference of one is the most we accept.
constexpr double kEarlyRelTol = 1e-10;
constexpr double kEarlyConditionLimit = 1e4;  // premise of the bound above

// The bounds above: early iterates to kEarlyRelTol under the conditioning premise, and the
// iteration counts within one.
void expect_agreement(const Agreement& a) {
  EXPECT_LT(a.max_condition, kEarlyConditionLimit);
  EXPECT_LE(a.early_rel_diff, kEarlyRelTol);
  EXPECT_LE(std::abs(a.ours - a.kinsol), 1);
}

TEST(AndersonKinsolUnit, MatchesKinsolOnContractiveLinearMap) {
  const LinearProblem p = contractive_problem();
  const Agreement a = compare_with_kinsol(p.map(), start_point(kN), 5, 200, "linear contractive");
  expect_agreement(a);
}

TEST(AndersonKinsolUnit, MatchesKinsolOnNonlinearMap) {
  const Agreement a = compare_with_kinsol(nonlinear_map(), start_point(kN), 5, 200, "nonlinear");
  expect_agreement(a);
}

TEST(AndersonKinsolUnit, MatchesKinsolOnExpansiveLinearMap) {
  const LinearProblem p = expansive_problem();
  const Agreement a = compare_with_kinsol(p.map(), start_point(kN), 5, 400, "linear expansive");
  expect_agreement(a);
}

// ---- 2. relaxation, Aitken and Anderson on the same problems -----------------------------

TEST(AccelerationUnit, PlainIterationDivergesOnExpansiveMapAndSmallRelaxationConverges) {
  const LinearProblem p = expansive_problem();
  const Map g = p.map();
  const VectorXd x0 = start_point(kN);
  const VectorXd xs = p.solution();

  ConstantRelaxation plain(1.0);
  const Trace diverging = drive(plain, g, x0, kTol, 200);
  EXPECT_FALSE(diverging.converged);
  // The error grows by |lambda| = 3 per iteration along the first eigenvector; after at most
  // 200 evaluations (3^200 ~ 1e95, or the 1e100 cut-off of the driver) it is astronomically
  // larger than at the start. 1e6 is a threshold no converging or merely stalling run reaches.
  EXPECT_GT(max_norm(diverging.newest - xs), 1e6 * max_norm(x0 - xs));

  // w = 0.4: relaxation eigenvalues 1 + 0.4 (lambda - 1) in [-0.6, 0.92], so the error
  // contracts by ~0.92 per step (plus a transient of the non-normal part): about 300 steps to
  // go from O(1) to a 1e-10 step; 1000 is a generous cap.
  ConstantRelaxation relaxed(0.4);
  const Trace converging = drive(relaxed, g, x0, kTol, 1000);
  EXPECT_TRUE(converging.converged);
  // A step below tol with contraction 0.92 means an error below tol * 0.92 / (1 - 0.92) ~ 12 tol
  // in the eigen-coordinates; the basis change and non-normality cost a small factor more, so
  // 1e-8 (100 tol) is a safe bound that still requires real convergence.
  EXPECT_LT(max_norm(converging.newest - xs), 1e-8);
  std::printf("[ measured ] relaxation w=0.4 on expansive map: %d evaluations\n", converging.evaluations);
}

TEST(AccelerationUnit, AitkenConvergesOnExpansiveMap) {
  const LinearProblem p = expansive_problem();
  const VectorXd xs = p.solution();
  // initial_omega 0.4 (a safe relaxation, see above), no upper clamp on omega.
  Aitken aitken(0.4, 0.0);
  const Trace run = drive(aitken, p.map(), start_point(kN), kTol, 1000);
  EXPECT_TRUE(run.converged);
  // Same reasoning as for the relaxation: a 1e-10 step leaves an error of a small multiple of it.
  EXPECT_LT(max_norm(run.newest - xs), 1e-8);
  std::printf("[ measured ] Aitken on expansive map: %d evaluations\n", run.evaluations);
}

// Anderson with memory depth >= n on an affine map is essentially GMRES (Walker & Ni 2011,
// Theorem 2.2): x_{k+1} = g(x_k^GMRES), and GMRES on the nonsingular n x n system (I - A) x = b
// terminates by step n, so x_{n+1} = x* and the evaluation at x_{n+1} sees a zero step: n + 2
// evaluations in exact arithmetic. Aitken (a lagged minimal-residual / Barzilai-Borwein-type
// scalar relaxation) has no finite termination on a 20-dimensional map with 20 distinct
// eigenvalues.
//
// Note: with a short memory the ordering is NOT guaranteed and indeed does not hold on these
// problems: Anderson(5) needs 121 (a) / 75 (c) evaluations against Aitken's 64 / 55 (measured,
// identical for KINSOL, see above). The comparison is therefore made at full depth, where it
// follows from the theorem; the depth-5 counts are printed for the record.
TEST(AccelerationUnit, AndersonWithFullMemoryNeedsNoMoreIterationsThanAitken) {
  for (const auto& [name, p] :
       {std::pair{"contractive", contractive_problem()}, std::pair{"expansive", expansive_problem()}}) {
    Aitken aitken(0.4, 0.0);
    Anderson anderson(kN, 1.0, 0);
    Anderson short_memory(5, 1.0, 0);
    const Trace a = drive(aitken, p.map(), start_point(kN), kTol, 1000);
    const Trace b = drive(anderson, p.map(), start_point(kN), kTol, 1000);
    const Trace c = drive(short_memory, p.map(), start_point(kN), kTol, 1000);
    EXPECT_TRUE(a.converged) << name;
    EXPECT_TRUE(b.converged) << name;
    EXPECT_LE(b.evaluations, a.evaluations) << name;
    // n + 2 in exact arithmetic (above); in floating point the last columns of dF become
    // numerically dependent as the residual reaches round-off, which the rank-revealing QR
    // drops, and that can cost an extra iteration or two: n + 4.
    EXPECT_LE(b.evaluations, kN + 4) << name;
    // 1e-8: as above, a 1e-10 step bounds the error to a small multiple.
    EXPECT_LT(max_norm(b.newest - p.solution()), 1e-8) << name;
    std::printf("[ measured ] %s: Aitken %d, Anderson(%d) %d, Anderson(5) %d evaluations\n", name,
                a.evaluations, kN, b.evaluations, c.evaluations);
  }
}

// ---- 3. Aitken ---------------------------------------------------------------------------

TEST(AccelerationUnit, AitkenUsesKuettlerWallUpdateAndRestartsEachWindow) {
  const LinearProblem p = expansive_problem();
  const Map g = p.map();
  const double omega0 = 0.3;
  Aitken aitken(omega0, 0.0);
  aitken.begin_window();
  const VectorXd x0 = start_point(kN);
  const VectorXd r0 = g(x0) - x0;
  const VectorXd x1 = aitken.next(x0, g(x0));
  // First step: plain relaxation with initial_omega. The expression is the one the class
  // evaluates, so only contraction/reordering could make it differ: 4 eps relative.
  EXPECT_NEAR(max_norm(x1 - (x0 + omega0 * r0)), 0.0, 4 * kEps * max_norm(x1));
  EXPECT_EQ(aitken.omega(), omega0);
  // Second step: omega1 = -omega0 r0.(r1 - r0) / |r1 - r0|^2 (Kuettler & Wall 2008, eq. 44).
  const VectorXd r1 = g(x1) - x1;
  const double omega1 = -omega0 * r0.dot(r1 - r0) / (r1 - r0).squaredNorm();
  const VectorXd x2 = aitken.next(x1, g(x1));
  // Same formula, summation order of the dot products may differ: a few eps relative.
  EXPECT_NEAR(aitken.omega(), omega1, 16 * kEps * std::abs(omega1));
  EXPECT_NEAR(max_norm(x2 - (x1 + omega1 * r1)), 0.0, 16 * kEps * max_norm(x2));
  // A few more steps so omega has moved well away from omega0.
  VectorXd x = x2;
  for (int k = 0; k < 4; ++k) x = aitken.next(x, g(x));
  ASSERT_GT(std::abs(aitken.omega() - omega0), 1e-3);
  aitken.end_window();

  // New window: the first step is again a relaxation with initial_omega, whatever omega was.
  aitken.begin_window();
  const VectorXd y0 = x0 + VectorXd::Constant(kN, 0.125);
  const VectorXd y1 = aitken.next(y0, g(y0));
  EXPECT_EQ(aitken.omega(), omega0);
  EXPECT_NEAR(max_norm(y1 - (y0 + omega0 * (g(y0) - y0))), 0.0, 4 * kEps * max_norm(y1));
}

// On a scalar affine map g(x) = a x + b (a != 1) the residual r(x) = (a - 1) x + b is affine,
// and Aitken's omega after two evaluations is the secant step: r1 - r0 = (a - 1)(x1 - x0) =
// (a - 1) omega0 r0, so omega1 = -omega0 r0 (r1 - r0) / (r1 - r0)^2 = 1 / (1 - a) and
// x2 = x1 + r1 / (1 - a) = b / (1 - a), the fixed point, whatever a (contractive or not).
// The third evaluation g(x2) = x2 gives a zero step and stops: at most 3 evaluations.
TEST(AccelerationUnit, AitkenSolvesScalarLinearProblemInThreeEvaluations) {
  for (const double a : {0.7, -0.95, -2.0, 3.0}) {
    const double b = 1.25;
    const Map g = [a, b](const VectorXd& x) -> VectorXd { return a * x + VectorXd::Constant(1, b); };
    Aitken aitken(0.5, 0.0);  // no clamp: for a = 3 the secant omega is -0.5
    const Trace run = drive(aitken, g, VectorXd::Constant(1, 0.1), 1e-12, 50);
    EXPECT_TRUE(run.converged) << "a = " << a;
    EXPECT_LE(run.evaluations, 3) << "a = " << a;
    // x2 is b/(1-a) up to the rounding of a handful of operations on O(1) numbers: 1e-14.
    const double xs = b / (1 - a);
    EXPECT_NEAR(run.newest(0), xs, 1e-14 * std::max(1.0, std::abs(xs))) << "a = " << a;
  }
}

// ---- 4. Anderson across windows ----------------------------------------------------------

TEST(AccelerationUnit, AndersonWithoutReuseForgetsColumnsAtWindowEnd) {
  const LinearProblem p = contractive_problem();
  const Map g = p.map();
  const VectorXd x0 = start_point(kN);
  const double omega0 = 0.5;
  Anderson anderson(5, omega0, /*reuse_windows=*/0);
  anderson.begin_window();
  const Trace first = drive(anderson, g, x0, kTol, 500, /*manage_window=*/false);
  ASSERT_TRUE(first.converged);
  ASSERT_EQ(anderson.columns(), 5);
  anderson.end_window();
  EXPECT_EQ(anderson.columns(), 0);

  // The first step of the next window is a relaxation step x + omega0 (g(x) - x) (the same
  // expression, so equal up to reordering: 4 eps relative), not an Anderson step.
  anderson.begin_window();
  const VectorXd gx = g(x0);
  const VectorXd x1 = anderson.next(x0, gx);
  EXPECT_NEAR(max_norm(x1 - (x0 + omega0 * (gx - x0))), 0.0, 4 * kEps * max_norm(x1));
  anderson.end_window();

  // And the whole second window from the same start repeats the first exactly: nothing of the
  // first window is left to change it (bitwise, so no tolerance).
  const Trace again = drive(anderson, g, x0, kTol, 500);
  EXPECT_EQ(again.evaluations, first.evaluations);
  ASSERT_EQ(again.iterates.size(), first.iterates.size());
  for (size_t k = 0; k < first.iterates.size(); ++k)
    EXPECT_EQ(max_norm(again.iterates[k] - first.iterates[k]), 0.0) << "iterate " << k;
}

// With reuse, the columns of window 1 carry secant information about the (unchanged) map
// into window 2. With full memory (depth = n) window 1 ends with n pairs dF = (A - I) dX,
// dG = A dX that span R^n, so the first step of window 2, g(x0) - dG gamma with
// gamma = dF^+ (g(x0) - x0), is the exact fixed point up to the round-off carried by those
// columns, and window 2 needs only a couple of evaluations.
TEST(AccelerationUnit, AndersonWithReuseConvergesFasterInSecondWindow) {
  const LinearProblem p = contractive_problem();
  const Map g = p.map();
  const VectorXd x0 = start_point(kN);
  const double omega0 = 0.5;
  Anderson anderson(kN, omega0, /*reuse_windows=*/1);
  const Trace first = drive(anderson, g, x0, kTol, 500);
  ASSERT_TRUE(first.converged);
  EXPECT_EQ(anderson.columns(), kN);  // kept across end_window (more than n differences were made)

  // Second window, same map, same start: the kept columns make the first step an Anderson step
  // rather than a relaxation step ...
  anderson.begin_window();
  const VectorXd gx = g(x0);
  const VectorXd relaxation = x0 + omega0 * (gx - x0);
  const VectorXd x1 = anderson.next(x0, gx);
  // ... which differs from the relaxation step by O(|g(x0) - x0|) = O(1) (1e-3: far above
  // round-off, far below that), and lands on the fixed point. The late columns of window 1 are
  // differences of size ~tol computed from O(1) vectors, so they carry relative errors up to
  // ~eps / tol ~ 1e-6; 1e-4 allows for that with margin and still rules out the relaxation
  // step, whose error is O(1).
  EXPECT_GT(max_norm(x1 - relaxation), 1e-3);
  EXPECT_LT(max_norm(x1 - p.solution()), 1e-4);
  anderson.end_window();
  // That window made no column (a single evaluation), and the first window's columns are now
  // two windows old: all gone.
  EXPECT_EQ(anderson.columns(), 0);

  Anderson fresh(kN, omega0, 1);
  const Trace w1 = drive(fresh, g, x0, kTol, 500);
  const Trace w2 = drive(fresh, g, x0, kTol, 500);
  ASSERT_TRUE(w1.converged);
  EXPECT_TRUE(w2.converged);
  EXPECT_EQ(w1.evaluations, first.evaluations);
  EXPECT_LT(w2.evaluations, w1.evaluations);
  // Exact arithmetic: 2 evaluations (x1 exact, then a zero step). The ~1e-6 error of x1 is
  // removed by the next Anderson step (one more evaluation), so 5 leaves a margin of two.
  EXPECT_LE(w2.evaluations, 5);
  // 1e-8: a 1e-10 step bounds the error to a small multiple (see above).
  EXPECT_LT(max_norm(w2.newest - p.solution()), 1e-8);

  // For the record (not asserted): with a short memory the reused columns are flushed out by
  // the first few new ones, and the second window is not reliably faster.
  Anderson short_memory(5, omega0, 1);
  const Trace s1 = drive(short_memory, g, x0, kTol, 500);
  const Trace s2 = drive(short_memory, g, x0, kTol, 500);
  std::printf(
      "[ measured ] Anderson reuse 1: depth %d windows %d -> %d, depth 5 windows %d -> %d evaluations\n", kN,
      w1.evaluations, w2.evaluations, s1.evaluations, s2.evaluations);
}
