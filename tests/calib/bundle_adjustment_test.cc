// Board-based extrinsic calibration on a synthetic 4-camera VGA rig around a 1 m cube (0.2 px
// noise): target poses, the spanning-tree start, and the bundle adjustment's accuracy against the
// true cameras, its robustness to blunders and its errors on degenerate input.
#include "mimic/calib/bundle_adjustment.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <set>

#include "mimic/calib/extrinsics.h"
#include "support/calib_scene.h"

namespace mimic::calib {
namespace {

using testing::AngleDeg;
using ::testing::HasSubstr;

// Intrinsics a per-camera calibration might leave: focal 2 % off, centre a few pixels, k1 off.
std::vector<CameraModel> RoughIntrinsics(std::vector<CameraModel> cameras) {
  for (size_t i = 0; i < cameras.size(); ++i) {
    CameraIntrinsics& in = cameras[i].intrinsics;
    const double sign = i % 2 ? -1.0 : 1.0;
    in.fx *= 1.0 + 0.02 * sign;
    in.fy *= 1.0 + 0.015 * sign;
    in.cx += 4.0 * sign;
    in.cy -= 3.0;
    in.distortion[0] += 0.02;
    in.distortion[1] -= 0.01;
  }
  return cameras;
}

// The accuracy on the synthetic rig: rotations within 0.1 degree, camera centres within
// 1 mm once the rigs are aligned (camera 0's own lens error moves the whole world frame a little,
// which is no error of the rig; the floor frame re-anchors it), focal lengths within 0.5 %, and a
// reprojection RMS under 0.3 px.
void ExpectMatchesTruth(const std::vector<CameraModel>& truth, const BundleAdjustmentResult& result) {
  ASSERT_EQ(result.cameras.size(), truth.size());
  const auto expected = testing::InCameraFrame(truth, 0);
  const double centre_error_mm = testing::AlignedCentreErrorMm(expected, result.cameras);
  EXPECT_LT(centre_error_mm, 1.0);
  double worst_deg = 0.0, worst_focal = 0.0, worst_rms_px = 0.0;
  for (size_t i = 0; i < truth.size(); ++i) {
    SCOPED_TRACE(truth[i].id);
    const CameraModel& got = result.cameras[i];
    const double angle_deg = AngleDeg(got.world_to_camera.linear(), expected[i].world_to_camera.linear());
    EXPECT_LT(angle_deg, 0.1);
    worst_deg = std::max(worst_deg, angle_deg);
    worst_focal = std::max({worst_focal,
                            std::abs(got.intrinsics.fx / truth[i].intrinsics.fx - 1.0),
                            std::abs(got.intrinsics.fy / truth[i].intrinsics.fy - 1.0)});
    worst_rms_px = std::max(worst_rms_px, result.report.cameras[i].rms_px);
    EXPECT_LT((got.Center() - expected[i].Center()).norm(), 2.0);
    EXPECT_LT(std::abs(got.intrinsics.fx / truth[i].intrinsics.fx - 1.0), 0.005);
    EXPECT_LT(std::abs(got.intrinsics.fy / truth[i].intrinsics.fy - 1.0), 0.005);
    EXPECT_LT(result.report.cameras[i].rms_px, 0.3);
    EXPECT_GT(result.report.cameras[i].observations, 1000);
  }
  std::printf(
      "rig: centres within %.3f mm aligned, rotations %.4f deg, focal %.3f %%, RMS %.3f px at worst\n",
      centre_error_mm,
      worst_deg,
      100.0 * worst_focal,
      worst_rms_px);
}

TEST(BundleAdjustment, RecoversAFourCameraRigFromBoardViews) {
  const auto truth = testing::RingRig(4);
  const auto scene = testing::MakeBoardScene(truth, {});
  const auto result = CalibrateExtrinsics(RoughIntrinsics(truth), scene.views, {});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  ExpectMatchesTruth(truth, *result);
  EXPECT_EQ(result->report.rejected, 0);
  // A clean start fits inside the last threshold after the first round: the rest are skipped.
  EXPECT_GE(result->report.rounds, 1);
  EXPECT_GT(result->report.iterations, 0);
  EXPECT_TRUE(result->report.converged);
  // The views' poses come out in the same frame (each from fewer points than a camera's pose).
  for (size_t v = 0; v < scene.target_to_world.size(); ++v) {
    const Eigen::Isometry3d expected = truth[0].world_to_camera * scene.target_to_world[v];
    const Eigen::Isometry3d& got = result->target_to_world.at(int(v));
    EXPECT_LT(AngleDeg(got.linear(), expected.linear()), 0.2);
    EXPECT_LT((got.translation() - expected.translation()).norm(), 2.0);
  }
}

TEST(BundleAdjustment, RejectsBlundersWithTheRobustLoss) {
  const auto truth = testing::RingRig(4);
  auto scene = testing::MakeBoardScene(truth, {.views = 20, .close_views = 10});
  // Twelve 20 px blunders, as a mis-refined corner gives.
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<size_t> pick_view(0, scene.views.size() - 1);
  std::uniform_int_distribution<size_t> pick_point(0, scene.target_mm.size() - 1);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * std::numbers::pi);
  std::set<std::pair<size_t, size_t>> blunders;
  while (blunders.size() < 12) {
    const auto [it, added] = blunders.insert({pick_view(rng), pick_point(rng)});
    if (!added) continue;
    const double a = angle(rng);
    scene.views[it->first].pixels[it->second] += 20.0 * Eigen::Vector2d(std::cos(a), std::sin(a));
  }
  const auto result = CalibrateExtrinsics(RoughIntrinsics(truth), scene.views, {});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->report.rejected, 12);
  EXPECT_GE(result->report.rounds, 2);  // the blunders went after the first round
  ExpectMatchesTruth(truth, *result);

  // The same data under plain least squares (one round, a Huber threshold no residual reaches):
  // the blunders pull the fit off.
  BundleAdjustmentOptions plain;
  plain.schedule.huber_px = {1e6};
  const auto unguarded = CalibrateExtrinsics(RoughIntrinsics(truth), scene.views, plain);
  ASSERT_TRUE(unguarded.ok()) << unguarded.status().ToString();
  EXPECT_EQ(unguarded->report.rejected, 0);
  EXPECT_GT(unguarded->report.rms_px, 0.4);
}

TEST(BundleAdjustment, HoldsTheIntrinsicsItIsToldToHold) {
  const auto truth = testing::RingRig(4);
  const auto scene = testing::MakeBoardScene(truth, {.views = 10, .close_views = 8});
  BundleAdjustmentOptions options;
  options.intrinsics = IntrinsicsRefinement::None();
  options.intrinsics.focal = true;
  const auto start = RoughIntrinsics(truth);
  const auto result = CalibrateExtrinsics(start, scene.views, options);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  for (size_t i = 0; i < truth.size(); ++i) {
    const CameraIntrinsics& in = result->cameras[i].intrinsics;
    EXPECT_EQ(in.cx, start[i].intrinsics.cx);
    EXPECT_EQ(in.cy, start[i].intrinsics.cy);
    EXPECT_EQ(in.distortion, start[i].intrinsics.distortion);
    EXPECT_NE(in.fx, start[i].intrinsics.fx);
  }
  // Camera 0 is the gauge.
  EXPECT_TRUE(result->cameras[0].world_to_camera.isApprox(Eigen::Isometry3d::Identity(), 1e-12));
}

TEST(BundleAdjustment, LocatesATargetWithTheWholeRigHeld) {
  const auto truth = testing::RingRig(4);
  const auto scene = testing::MakeBoardScene(truth, {.views = 1, .close_views = 0});
  std::map<int, Eigen::Isometry3d> start{{0, scene.target_to_world[0]}};
  start[0].translation() += Eigen::Vector3d(8.0, -5.0, 6.0);
  start[0].linear() =
      start[0].linear() * Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX()).toRotationMatrix();
  BundleAdjustmentOptions options;
  options.intrinsics = IntrinsicsRefinement::None();
  options.refine_poses = false;
  const auto result = BundleAdjust(truth, scene.views, start, options);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  for (size_t i = 0; i < truth.size(); ++i) {
    EXPECT_TRUE(result->cameras[i].world_to_camera.isApprox(truth[i].world_to_camera, 1e-12));
  }
  const Eigen::Isometry3d& got = result->target_to_world.at(0);
  EXPECT_LT(AngleDeg(got.linear(), scene.target_to_world[0].linear()), 0.1);
  EXPECT_LT((got.translation() - scene.target_to_world[0].translation()).norm(), 0.5);
  EXPECT_LT(result->report.rms_px, 0.3);
}

TEST(EstimateInitialExtrinsics, ChainsPosesAlongTheMostSharedViews) {
  const auto truth = testing::RingRig(4);
  const auto scene = testing::MakeBoardScene(truth, {});
  const auto poses = EstimateTargetPoses(truth, scene.views);
  ASSERT_TRUE(poses.ok()) << poses.status().ToString();
  for (const TargetPose& p : *poses) EXPECT_LT(p.rms_px, 0.5);
  const auto initial = EstimateInitialExtrinsics(truth, *poses);
  ASSERT_TRUE(initial.ok()) << initial.status().ToString();
  EXPECT_EQ(initial->parent[0], -1);
  const auto expected = testing::InCameraFrame(truth, 0);
  for (size_t i = 1; i < truth.size(); ++i) {
    SCOPED_TRACE(truth[i].id);
    ASSERT_GE(initial->parent[i], 0);
    EXPECT_GT(initial->shared_views[i], 0);
    // Chained PnP poses are rough but close enough for the bundle adjustment to start from.
    const CameraModel& got = initial->cameras[i];
    EXPECT_LT(AngleDeg(got.world_to_camera.linear(), expected[i].world_to_camera.linear()), 0.5);
    EXPECT_LT((got.Center() - expected[i].Center()).norm(), 10.0);
  }
  EXPECT_EQ(initial->target_to_world.size(), scene.target_to_world.size());
}

TEST(EstimateInitialExtrinsics, NamesACameraNotLinkedToTheOthers) {
  const auto truth = testing::RingRig(4);
  const auto scene = testing::MakeBoardScene(truth, {});
  // cam3 keeps its sightings, but under view numbers no other camera saw.
  std::vector<TargetView> views = scene.views;
  for (TargetView& v : views) {
    if (v.camera == 3) v.view += 1000;
  }
  const auto result = CalibrateExtrinsics(truth, views, {});
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(result.status().message(), HasSubstr("degenerate view set"));
  EXPECT_THAT(result.status().message(), HasSubstr("camera 3 ('cam3')"));

  // A camera with no view at all is named as such.
  std::erase_if(views, [](const TargetView& v) { return v.camera == 2; });
  const auto missing = CalibrateExtrinsics(truth, views, {});
  ASSERT_FALSE(missing.ok());
  EXPECT_THAT(missing.status().message(), HasSubstr("camera 2 ('cam2') (no target view at all)"));
}

TEST(EstimateTargetPoses, NamesTheCameraAndViewOfBadInput) {
  const auto cameras = testing::RingRig(2);
  TargetView v;
  v.camera = 1;
  v.view = 7;
  v.target_mm = {{0, 0, 0}, {100, 0, 0}, {0, 100, 0}};
  v.pixels = {{10, 10}, {20, 10}, {10, 20}};
  auto poses = EstimateTargetPoses(cameras, std::vector<TargetView>{v});
  ASSERT_FALSE(poses.ok());
  EXPECT_THAT(poses.status().message(), HasSubstr("target view 7 of camera 1 ('cam1'): 3 points"));

  v.target_mm.push_back({100, 100, 0});
  poses = EstimateTargetPoses(cameras, std::vector<TargetView>{v});
  ASSERT_FALSE(poses.ok());
  EXPECT_THAT(poses.status().message(), HasSubstr("4 target points but 3 pixels"));

  v.pixels.push_back({20, 20});
  v.target_mm = {{0, 0, 0}, {10, 0, 0}, {20, 0, 0}, {30, 0, 0}};
  poses = EstimateTargetPoses(cameras, std::vector<TargetView>{v});
  ASSERT_FALSE(poses.ok());
  EXPECT_THAT(poses.status().message(), HasSubstr("collinear"));

  v.camera = 5;
  poses = EstimateTargetPoses(cameras, std::vector<TargetView>{v});
  ASSERT_FALSE(poses.ok());
  EXPECT_THAT(poses.status().message(), HasSubstr("camera index 5 outside the 2 cameras"));
}

TEST(BundleAdjustment, RefusesViewsWithoutAStartAndBadSchedules) {
  const auto truth = testing::RingRig(4);
  const auto scene = testing::MakeBoardScene(truth, {.views = 6});
  std::map<int, Eigen::Isometry3d> starts;
  for (size_t v = 1; v < scene.target_to_world.size(); ++v) starts[int(v)] = scene.target_to_world[v];
  auto result = BundleAdjust(truth, scene.views, starts, {});
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status().message(), HasSubstr("target view 0 has no start pose"));

  BundleAdjustmentOptions options;
  options.schedule.huber_px = {15.0, -1.0};
  EXPECT_FALSE(options.Validate().ok());
  options.schedule.huber_px.clear();
  EXPECT_FALSE(options.Validate().ok());
  result = CalibrateExtrinsics(truth, scene.views, options);
  EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace mimic::calib
