// Rigid fits, the gated assignment, the point grid and template registration, each against a
// brute-force or closed-form answer.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "assignment.h"
#include "mimic/tracking/rigid_fit.h"
#include "point_grid.h"
#include "registration.h"

namespace mimic::tracking {
namespace {

RigidTransform RandomPose(std::mt19937_64& rng, double max_angle_rad, double max_shift_mm) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  RigidTransform pose;
  const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
  pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(max_angle_rad * std::abs(u(rng)), axis));
  pose.translation = max_shift_mm * Eigen::Vector3d(u(rng), u(rng), u(rng));
  return pose;
}

std::vector<Eigen::Vector3d> RandomCloud(std::mt19937_64& rng, size_t n, double extent_mm) {
  std::uniform_real_distribution<double> u(-extent_mm, extent_mm);
  std::vector<Eigen::Vector3d> points(n);
  for (auto& p : points) p = {u(rng), u(rng), u(rng)};
  return points;
}

TEST(FitRigid, RecoversAnExactPoseAndIgnoresZeroWeights) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform truth = RandomPose(rng, M_PI, 2000.0);
    std::vector<Eigen::Vector3d> reference = RandomCloud(rng, 7, 100.0), observed;
    for (const auto& r : reference) observed.push_back(truth.Apply(r));
    std::vector<double> weights(7, 1.0);
    observed[3] += Eigen::Vector3d(50, 0, 0);  // an outlier the weights exclude
    weights[3] = 0.0;
    const auto fitted = FitRigid(reference, observed, weights);
    ASSERT_TRUE(fitted);
    EXPECT_LT(RotationAngleDeg(fitted->rotation, truth.rotation), 1e-6);
    EXPECT_LT((fitted->translation - truth.translation).norm(), 1e-6);
  }
}

TEST(FitRigid, RefusesFewerThanThreePointsAndCollinearOnes) {
  const std::vector<Eigen::Vector3d> two{{0, 0, 0}, {1, 0, 0}};
  EXPECT_FALSE(FitRigid(two, two));
  const std::vector<Eigen::Vector3d> line{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {5, 0, 0}};
  EXPECT_FALSE(FitRigid(line, line));
}

TEST(FitRigidTriangle, MatchesTheLeastSquaresFitOnAnExactTriangle) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform truth = RandomPose(rng, M_PI, 500.0);
    const auto cloud = RandomCloud(rng, 3, 80.0);
    const std::array<Eigen::Vector3d, 3> reference{cloud[0], cloud[1], cloud[2]};
    const std::array<Eigen::Vector3d, 3> observed{
        truth.Apply(cloud[0]), truth.Apply(cloud[1]), truth.Apply(cloud[2])};
    const auto fitted = FitRigidTriangle(reference, observed);
    ASSERT_TRUE(fitted);
    EXPECT_LT(RotationAngleDeg(fitted->rotation, truth.rotation), 1e-6);
    EXPECT_LT((fitted->translation - truth.translation).norm(), 1e-6);
  }
  const std::array<Eigen::Vector3d, 3> flat{
      Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(2, 0, 0)};
  EXPECT_FALSE(FitRigidTriangle(flat, flat));
}

// Every way of giving labels distinct points or none, for small problems.
double BruteForceCost(size_t labels,
                      size_t points,
                      const std::vector<std::vector<double>>& cost,
                      const std::vector<double>& unassigned,
                      size_t label,
                      std::vector<bool>& taken) {
  if (label == labels) return 0.0;
  double best = unassigned[label] + BruteForceCost(labels, points, cost, unassigned, label + 1, taken);
  for (size_t p = 0; p < points; ++p) {
    if (taken[p] || !std::isfinite(cost[label][p])) continue;
    taken[p] = true;
    best =
        std::min(best, cost[label][p] + BruteForceCost(labels, points, cost, unassigned, label + 1, taken));
    taken[p] = false;
  }
  return best;
}

TEST(GatedAssignment, IsOptimalOnRandomProblems) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  GatedAssignment assignment;
  for (int trial = 0; trial < 300; ++trial) {
    const size_t labels = 1 + rng() % 6, points = rng() % 7;
    std::vector<std::vector<double>> cost(labels, std::vector<double>(points, INFINITY));
    std::vector<double> unassigned(labels);
    std::vector<AssignmentCandidate> candidates;
    for (size_t l = 0; l < labels; ++l) {
      unassigned[l] = 4.0 + u(rng);
      for (size_t p = 0; p < points; ++p) {
        const double c = u(rng);
        if (c < unassigned[l] && rng() % 3 != 0) {
          cost[l][p] = c;
          candidates.push_back({uint32_t(l), uint32_t(p), c});
        }
      }
    }
    std::vector<int32_t> result(labels);
    assignment.Solve(labels, points, candidates, unassigned, result);
    double total = 0.0;
    std::vector<bool> used(points, false);
    for (size_t l = 0; l < labels; ++l) {
      if (result[l] < 0) {
        total += unassigned[l];
        continue;
      }
      ASSERT_FALSE(used[size_t(result[l])]) << "point given twice";
      used[size_t(result[l])] = true;
      ASSERT_TRUE(std::isfinite(cost[l][size_t(result[l])])) << "a pair outside the gate";
      total += cost[l][size_t(result[l])];
    }
    std::vector<bool> taken(points, false);
    EXPECT_NEAR(total, BruteForceCost(labels, points, cost, unassigned, 0, taken), 1e-9) << "trial " << trial;
  }
}

TEST(GatedAssignment, PrefersTheGlobalOptimumToTheGreedyChoice) {
  // Greedy gives point 0 to label 0 (cost 1) and leaves label 1 unassigned (9): 10. Optimal: 2 + 2.
  const std::vector<AssignmentCandidate> candidates{{0, 0, 1.0}, {0, 1, 2.0}, {1, 0, 2.0}};
  const std::vector<double> unassigned{9.0, 9.0};
  std::vector<int32_t> result(2);
  GatedAssignment().Solve(2, 2, candidates, unassigned, result);
  EXPECT_EQ(result, (std::vector<int32_t>{1, 0}));
}

TEST(PointGrid, FindsExactlyThePointsWithinTheRadius) {
  std::mt19937_64 rng(5);
  const auto points = RandomCloud(rng, 500, 200.0);
  PointGrid grid;
  grid.Build(points, 40.0);
  const auto queries = RandomCloud(rng, 200, 220.0);
  for (const double radius : {20.0, 55.0}) {  // within half a cell, and reaching past the next
    for (const auto& q : queries) {
      std::vector<uint32_t> found;
      grid.ForEachWithin(q, radius, [&](uint32_t i, double d2) {
        found.push_back(i);
        EXPECT_NEAR(d2, (points[i] - q).squaredNorm(), 1e-9);
      });
      std::sort(found.begin(), found.end());
      std::vector<uint32_t> expected;
      for (uint32_t i = 0; i < points.size(); ++i) {
        if ((points[i] - q).norm() <= radius) expected.push_back(i);
      }
      EXPECT_EQ(found, expected);
    }
  }
}

TEST(RegisterTemplate, FindsATemplateInAnyPoseAmongExtraPoints) {
  std::mt19937_64 rng(9);
  for (int trial = 0; trial < 10; ++trial) {
    const auto template_points = RandomCloud(rng, 40, 90.0);
    const RigidTransform truth = RandomPose(rng, M_PI, 1500.0);
    std::vector<Eigen::Vector3d> points;
    for (size_t i = 0; i < template_points.size(); ++i) {
      if (i % 7 == 3) continue;  // hidden
      points.push_back(truth.Apply(template_points[i]));
    }
    for (const auto& ghost : RandomCloud(rng, 10, 300.0)) points.push_back(truth.translation + ghost);
    std::shuffle(points.begin(), points.end(), rng);
    const std::vector<size_t> rigid{0, 1, 2, 3, 4, 5, 6};
    for (const bool with_rigid : {true, false}) {
      const auto found =
          RegisterTemplate(template_points,
                           with_rigid ? std::span<const size_t>(rigid) : std::span<const size_t>(),
                           points,
                           4.0);
      ASSERT_TRUE(found) << "trial " << trial;
      EXPECT_GE(found->inliers, 34);
      EXPECT_LT(RotationAngleDeg(found->pose.rotation, truth.rotation), 0.01);
    }
  }
}

}  // namespace
}  // namespace mimic::tracking
