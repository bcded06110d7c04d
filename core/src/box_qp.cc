#include "mimic/core/box_qp.h"

#include <Eigen/Cholesky>
#include <algorithm>

namespace mimic {

BoxQp::Result BoxQp::Solve(const Eigen::MatrixXd& h,
                           const Eigen::VectorXd& b,
                           const Eigen::VectorXd& lower,
                           const Eigen::VectorXd& upper,
                           Eigen::VectorXd* x) {
  const int n = int(b.size());
  Eigen::VectorXd& v = *x;
  bound_.resize(size_t(n));
  // Sized once for the largest free set; the iterations work in their corners, so a per-frame
  // solve does not allocate.
  if (h_free_.rows() != n) {
    h_free_.resize(n, n);
    rhs_.resize(n);
    y_.resize(n);
  }
  for (int i = 0; i < n; ++i) {
    v[i] = std::clamp(v[i], lower[i], upper[i]);
    bound_[size_t(i)] = v[i] <= lower[i] ? kAtLower : v[i] >= upper[i] ? kAtUpper : kFree;
  }
  // Scale-aware tolerance on the multipliers, so that rounding cannot make a bound flip forever.
  const double tolerance = 1e-12 * std::max(1.0, h.diagonal().cwiseAbs().maxCoeff());
  Result result;
  const int cap = 4 * n + 10;
  while (result.iterations < cap) {
    ++result.iterations;
    free_.clear();
    for (int i = 0; i < n; ++i) {
      if (bound_[size_t(i)] == kFree) free_.push_back(i);
    }
    const int m = int(free_.size());
    // The minimiser over the free variables with the bound ones held.
    if (m > 0) {
      auto h_free = h_free_.topLeftCorner(m, m);
      for (int r = 0; r < m; ++r) {
        double sum = b[free_[size_t(r)]];
        for (int j = 0; j < n; ++j) {
          if (bound_[size_t(j)] != kFree) sum -= h(free_[size_t(r)], j) * v[j];
        }
        rhs_[r] = sum;
        for (int c = 0; c < m; ++c) h_free(r, c) = h(free_[size_t(r)], free_[size_t(c)]);
      }
      Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(h_free);  // factorises in place
      auto y = y_.head(m);
      y = rhs_.head(m);
      llt.solveInPlace(y);
      // Step towards it as far as the box allows; a variable that hits its bound is fixed there.
      double step = 1.0;
      int blocking = -1;
      Bound blocked_at = kFree;
      for (int r = 0; r < m; ++r) {
        const int i = free_[size_t(r)];
        const double d = y_[r] - v[i];
        if (d < 0.0 && y_[r] < lower[i]) {
          const double s = (lower[i] - v[i]) / d;
          if (s < step) step = s, blocking = i, blocked_at = kAtLower;
        } else if (d > 0.0 && y_[r] > upper[i]) {
          const double s = (upper[i] - v[i]) / d;
          if (s < step) step = s, blocking = i, blocked_at = kAtUpper;
        }
      }
      for (int r = 0; r < m; ++r) {
        const int i = free_[size_t(r)];
        v[i] = std::clamp(v[i] + step * (y_[r] - v[i]), lower[i], upper[i]);
      }
      if (blocking >= 0) {
        bound_[size_t(blocking)] = blocked_at;
        v[blocking] = blocked_at == kAtLower ? lower[blocking] : upper[blocking];
        continue;
      }
    }
    // At the minimiser of the free face: release the bound whose multiplier has the wrong sign
    // the most, or stop when none has.
    gradient_.noalias() = h * v - b;
    int release = -1;
    double worst = tolerance;
    for (int i = 0; i < n; ++i) {
      const double push = bound_[size_t(i)] == kAtLower   ? -gradient_[i]
                          : bound_[size_t(i)] == kAtUpper ? gradient_[i]
                                                          : 0.0;
      if (push > worst) worst = push, release = i;
    }
    if (release < 0) {
      result.converged = true;
      return result;
    }
    bound_[size_t(release)] = kFree;
  }
  return result;
}

}  // namespace mimic
