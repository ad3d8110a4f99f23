#include "acceleration.hpp"

#include <algorithm>
#include <cmath>

namespace qs::coord {

Eigen::VectorXd ConstantRelaxation::next(const Eigen::VectorXd& x, const Eigen::VectorXd& gx) {
  return x + omega_ * (gx - x);
}

Eigen::VectorXd Aitken::next(const Eigen::VectorXd& x, const Eigen::VectorXd& gx) {
  const Eigen::VectorXd r = gx - x;
  if (first_) {
    omega_ = omega0_;
    first_ = false;
  } else {
    const Eigen::VectorXd dr = r - r_prev_;
    const double den = dr.squaredNorm();
    if (den > 0) omega_ = -omega_ * r_prev_.dot(dr) / den;
    if (max_omega_ > 0) omega_ = std::clamp(omega_, -max_omega_, max_omega_);
  }
  r_prev_ = r;
  return x + omega_ * r;
}

void Anderson::begin_window() {
  have_prev_ = false;
}

void Anderson::end_window() {
  for (auto& c : dF_) ++c.age;
  // Columns older than reuse_ windows go (reuse_ = 0: keep none).
  while (!dF_.empty() && dF_.back().age > reuse_) dF_.pop_back();
}

Eigen::VectorXd Anderson::next(const Eigen::VectorXd& x, const Eigen::VectorXd& gx) {
  const Eigen::VectorXd F = gx - x;
  if (have_prev_) {
    dF_.push_front(Column{F - F_prev_, gx - G_prev_, 0});
    while (static_cast<int>(dF_.size()) > depth_) dF_.pop_back();
  }
  F_prev_ = F;
  G_prev_ = gx;
  have_prev_ = true;
  // Columns must match the vector's size (the data may change length between windows).
  while (!dF_.empty() && dF_.back().dF.size() != F.size()) dF_.pop_back();
  if (dF_.empty()) return x + omega0_ * F;
  const int m = static_cast<int>(dF_.size());
  Eigen::MatrixXd A(F.size(), m), G(F.size(), m);
  for (int j = 0; j < m; ++j) {
    A.col(j) = dF_[j].dF;
    G.col(j) = dF_[j].dG;
  }
  // Least squares by a complete orthogonal decomposition: columns that are nearly dependent
  // (stagnating iterations, stale reused columns) get no weight instead of a huge one. The
  // threshold must be set before the decomposition to take effect.
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod;
  cod.setThreshold(1e-12);
  cod.compute(A);
  const Eigen::VectorXd gamma = cod.solve(F);
  return gx - G * gamma;
}

}  // namespace qs::coord
