// The box-constrained quadratic solver: optimality (KKT) on random problems, warm starts, and
// agreement with the unconstrained solution when no bound is active.
#include "mimic/core/box_qp.h"

#include <gtest/gtest.h>

#include <random>

namespace mimic {
namespace {

struct Problem {
  Eigen::MatrixXd h;
  Eigen::VectorXd b, lower, upper;
};

Problem RandomProblem(int n, std::mt19937& random, double conditioning) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd a(2 * n, n);
  for (int r = 0; r < a.rows(); ++r) {
    for (int c = 0; c < n; ++c) a(r, c) = normal(random);
  }
  // Nearly collinear columns make the ill-conditioned systems a muscle basis gives.
  for (int c = 1; c < n; c += 3) a.col(c) = a.col(c - 1) + conditioning * a.col(c);
  Problem p;
  p.h = a.transpose() * a + 1e-6 * Eigen::MatrixXd::Identity(n, n);
  p.b = Eigen::VectorXd(n);
  for (int i = 0; i < n; ++i) p.b[i] = 3.0 * normal(random);
  p.lower = Eigen::VectorXd::Zero(n);
  p.upper = Eigen::VectorXd::Ones(n);
  return p;
}

// The KKT conditions: zero gradient on free variables, gradient pushing outwards at bounds.
void ExpectOptimal(const Problem& p, const Eigen::VectorXd& x) {
  const Eigen::VectorXd g = p.h * x - p.b;
  const double tolerance = 1e-7 * p.h.diagonal().maxCoeff();
  for (int i = 0; i < x.size(); ++i) {
    ASSERT_GE(x[i], p.lower[i]);
    ASSERT_LE(x[i], p.upper[i]);
    if (x[i] == p.lower[i]) {
      EXPECT_GE(g[i], -tolerance) << i;
    } else if (x[i] == p.upper[i]) {
      EXPECT_LE(g[i], tolerance) << i;
    } else {
      EXPECT_NEAR(g[i], 0.0, tolerance) << i;
    }
  }
}

TEST(BoxQp, SatisfiesTheOptimalityConditionsOnRandomProblems) {
  std::mt19937 random(7);
  BoxQp qp;
  int bounded = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Problem p = RandomProblem(5 + trial % 40, random, trial % 2 ? 1e-3 : 1.0);
    Eigen::VectorXd x = Eigen::VectorXd::Constant(p.b.size(), 0.5);
    const auto result = qp.Solve(p.h, p.b, p.lower, p.upper, &x);
    ASSERT_TRUE(result.converged) << trial;
    ExpectOptimal(p, x);
    for (int i = 0; i < x.size(); ++i) bounded += x[i] == 0.0 || x[i] == 1.0;
  }
  EXPECT_GT(bounded, 500);  // the problems exercise the bounds, not only the interior
}

TEST(BoxQp, AnInteriorSolutionIsTheUnconstrainedOne) {
  std::mt19937 random(3);
  Problem p = RandomProblem(12, random, 1.0);
  const Eigen::VectorXd target = Eigen::VectorXd::LinSpaced(12, 0.1, 0.9);
  p.b = p.h * target;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(12);
  BoxQp qp;
  ASSERT_TRUE(qp.Solve(p.h, p.b, p.lower, p.upper, &x).converged);
  EXPECT_LT((x - target).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(BoxQp, AWarmStartAtTheAnswerTakesOneIteration) {
  std::mt19937 random(11);
  const Problem p = RandomProblem(30, random, 1.0);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(30);
  BoxQp qp;
  const int cold = qp.Solve(p.h, p.b, p.lower, p.upper, &x).iterations;
  const Eigen::VectorXd answer = x;
  const auto warm = qp.Solve(p.h, p.b, p.lower, p.upper, &x);
  EXPECT_EQ(warm.iterations, 1);
  EXPECT_GT(cold, 1);
  EXPECT_LT((x - answer).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace mimic
