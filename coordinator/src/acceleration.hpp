// Acceleration of the implicit coupling iteration (preCICE's acceleration module; docs/coupling.md §7).
// The fixed point is x = g(x): x is the DEM output the CFD node is given, g(x) the DEM output
// that comes back after both nodes advanced the window. Each iteration hands in the x that was
// used and the g(x) obtained, and gets the next x.
#pragma once

#include <deque>
#include <memory>
#include <vector>

#include <Eigen/Dense>

namespace qs::coord {

class Acceleration {
 public:
  virtual ~Acceleration() = default;
  virtual void begin_window() = 0;
  // x: the input of this iteration; gx: the output it produced. Returns the next input.
  virtual Eigen::VectorXd next(const Eigen::VectorXd& x, const Eigen::VectorXd& gx) = 0;
  virtual void end_window() {}
  // Forgets what earlier windows left (the iterated data changed layout: particles came or went).
  virtual void reset() { begin_window(); }
};

// x+ = x + omega (g(x) - x). omega = 1 is plain (Gauss-Seidel) fixed-point iteration.
class ConstantRelaxation final : public Acceleration {
 public:
  explicit ConstantRelaxation(double omega) : omega_(omega) {}
  void begin_window() override {}
  Eigen::VectorXd next(const Eigen::VectorXd& x, const Eigen::VectorXd& gx) override;

 private:
  double omega_;
};

// Aitken's dynamic relaxation (Irons & Tuck 1969; Kuettler & Wall 2008, eq. 44):
//   omega_k = -omega_{k-1} r_{k-1}.(r_k - r_{k-1}) / |r_k - r_{k-1}|^2,  r = g(x) - x,
// starting each window from initial_omega.
class Aitken final : public Acceleration {
 public:
  Aitken(double initial_omega, double max_omega) : omega0_(initial_omega), max_omega_(max_omega) {}
  void begin_window() override { first_ = true; }
  Eigen::VectorXd next(const Eigen::VectorXd& x, const Eigen::VectorXd& gx) override;
  double omega() const { return omega_; }

 private:
  double omega0_, max_omega_, omega_ = 0;
  bool first_ = true;
  Eigen::VectorXd r_prev_;
};

// Anderson acceleration, type II (Walker & Ni 2011), the algorithm of SUNDIALS KINSOL's
// fixed-point solver and, with columns kept across windows, of preCICE's IQN-ILS
// (Degroote et al. 2009):
//   F_k = g(x_k) - x_k,  dF_i = F_{i+1} - F_i,  dG_i = g(x_{i+1}) - g(x_i)  (newest `depth`)
//   gamma = argmin |F_k - dF gamma|_2,   x_{k+1} = g(x_k) - dG gamma.
// The first iteration of a window with no columns is a relaxation step with initial_omega.
class Anderson final : public Acceleration {
 public:
  Anderson(int depth, double initial_omega, int reuse_windows)
      : depth_(depth), omega0_(initial_omega), reuse_(reuse_windows) {}
  void begin_window() override;
  Eigen::VectorXd next(const Eigen::VectorXd& x, const Eigen::VectorXd& gx) override;
  void end_window() override;
  void reset() override {
    dF_.clear();
    begin_window();
  }
  int columns() const { return static_cast<int>(dF_.size()); }

 private:
  struct Column {
    Eigen::VectorXd dF, dG;
    int age = 0;  // windows since it was made
  };
  int depth_;
  double omega0_;
  int reuse_;
  std::deque<Column> dF_;  // newest first
  bool have_prev_ = false;
  Eigen::VectorXd F_prev_, G_prev_;
};

}  // namespace qs::coord
