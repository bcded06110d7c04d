// Minimising a convex quadratic over a box: 1/2 x^T H x - b^T x with lower <= x <= upper, H
// symmetric positive definite. A primal active-set method: exact in finitely many steps, and fast
// from a warm start (the previous frame's solution and active set), which is how per-frame solves
// in mimic use it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace mimic {

class BoxQp {
 public:
  struct Result {
    int iterations = 0;      // active-set changes plus the final solve
    bool converged = false;  // false only when the iteration cap was hit
  };
  // `x` is the warm start (clamped into the box) and the answer. Sizes of H, b, lower, upper and x
  // must agree.
  Result Solve(const Eigen::MatrixXd& h,
               const Eigen::VectorXd& b,
               const Eigen::VectorXd& lower,
               const Eigen::VectorXd& upper,
               Eigen::VectorXd* x);

 private:
  enum Bound : int8_t { kFree = 0, kAtLower = -1, kAtUpper = 1 };
  std::vector<int8_t> bound_;
  std::vector<int> free_;
  Eigen::MatrixXd h_free_;
  Eigen::VectorXd rhs_, y_, gradient_;
};

}  // namespace mimic
