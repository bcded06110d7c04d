// The floor frame: a board calibration (which lives in camera 0's frame) moved onto the floor by a
// board lying on it, and any world moved onto three triangulated L-frame markers, each checked
// against the known world of the synthetic rig.
#include "mimic/calib/floor_frame.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "mimic/calib/bundle_adjustment.h"
#include "support/calib_scene.h"

namespace mimic::calib {
namespace {

using testing::AngleDeg;
using ::testing::HasSubstr;

void ExpectSameRig(const std::vector<CameraModel>& truth,
                   const std::vector<CameraModel>& got,
                   double max_deg,
                   double max_mm) {
  ASSERT_EQ(got.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    SCOPED_TRACE(truth[i].id);
    EXPECT_LT(AngleDeg(got[i].world_to_camera.linear(), truth[i].world_to_camera.linear()), max_deg);
    EXPECT_LT((got[i].Center() - truth[i].Center()).norm(), max_mm);
  }
}

// A board lying face up on the floor with its origin at `origin`, its x along world x: its frame's
// z (into the board) points down, so its y is world -y.
Eigen::Isometry3d BoardOnTheFloor(const Eigen::Vector3d& origin = Eigen::Vector3d::Zero()) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  pose.translation() = origin;
  return pose;
}

TEST(FloorFromTarget, RecoversTheWorldOfABoardCalibration) {
  const auto truth = testing::RingRig(4);
  auto scene = testing::MakeBoardScene(truth, {});
  // One more view: the board on the floor, centred under the cube (the lower cameras see only part
  // of it, so they are left out). Its origin is the floor frame's.
  const Eigen::Vector3d board_origin(-198.0, 198.0, 0.0);
  Eigen::Isometry3d floor_from_truth = Eigen::Isometry3d::Identity();
  floor_from_truth.translation() = -board_origin;
  std::mt19937_64 rng(9);
  const int floor_view = 1000;
  int seen_by = 0;
  for (size_t c = 0; c < truth.size(); ++c) {
    TargetView v;
    v.camera = int(c);
    v.view = floor_view;
    v.target_mm = scene.target_mm;
    if (!testing::SeeTarget(
            truth[c], BoardOnTheFloor(board_origin), scene.target_mm, 70.0, 0.2, rng, &v.pixels)) {
      continue;
    }
    scene.views.push_back(v);
    ++seen_by;
  }
  ASSERT_GE(seen_by, 2);
  const auto calibrated = CalibrateExtrinsics(truth, scene.views, {});
  ASSERT_TRUE(calibrated.ok()) << calibrated.status().ToString();
  const auto floor_from_world =
      FloorFromTarget(calibrated->target_to_world.at(floor_view), calibrated->cameras);
  ASSERT_TRUE(floor_from_world.ok()) << floor_from_world.status().ToString();
  // The calibration's world is camera 0's frame; the floor frame is the true world moved to the
  // board's origin. Its axes, and its origin where camera 0's frame has it:
  const Eigen::Isometry3d expected = floor_from_truth * truth[0].world_to_camera.inverse();
  EXPECT_LT(AngleDeg(floor_from_world->linear(), expected.linear()), 0.05);
  EXPECT_LT((floor_from_world->inverse().translation() - expected.inverse().translation()).norm(), 1.0);
  std::vector<CameraModel> cameras = calibrated->cameras, expected_cameras = truth;
  ApplyWorldFrame(*floor_from_world, cameras);
  ApplyWorldFrame(floor_from_truth, expected_cameras);
  ExpectSameRig(expected_cameras, cameras, 0.1, 2.0);
}

TEST(FloorFromTarget, TakesTheNormalOnTheCamerasSideAndTheThickness) {
  const auto truth = testing::RingRig(4);
  // The same floor board with its frame's z up (y then is world y): the same world.
  Eigen::Isometry3d z_up = Eigen::Isometry3d::Identity();
  const auto a = FloorFromTarget(BoardOnTheFloor(), truth);
  const auto b = FloorFromTarget(z_up, truth);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(a->isApprox(Eigen::Isometry3d::Identity(), 1e-12));
  EXPECT_TRUE(b->isApprox(Eigen::Isometry3d::Identity(), 1e-12));
  // A board 5 mm thick: its surface is 5 mm above the floor.
  z_up.translation() = Eigen::Vector3d(0.0, 0.0, 5.0);
  const auto thick = FloorFromTarget(z_up, truth, 5.0);
  ASSERT_TRUE(thick.ok());
  EXPECT_TRUE(thick->isApprox(Eigen::Isometry3d::Identity(), 1e-12));

  // A board standing upright in the middle of the rig has cameras on both sides.
  Eigen::Isometry3d upright = Eigen::Isometry3d::Identity();
  upright.linear() = Eigen::AngleAxisd(std::numbers::pi / 2.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  upright.translation() = Eigen::Vector3d(0.0, 0.0, 500.0);
  const auto standing = FloorFromTarget(upright, truth);
  ASSERT_FALSE(standing.ok());
  EXPECT_THAT(standing.status().message(), HasSubstr("not lying on the floor"));
}

// The rig expressed in some other world (as a wand refinement leaves it), and the L-frame's
// markers seen in it: the markers bring back the true, floor-based world.
TEST(FloorFromMarkers, RecoversAKnownWorldFromThreeTriangulatedMarkers) {
  const auto truth = testing::RingRig(4);
  Eigen::Isometry3d old_from_truth = Eigen::Isometry3d::Identity();
  old_from_truth.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, -0.5).normalized()).toRotationMatrix();
  old_from_truth.translation() = Eigen::Vector3d(-300.0, 1200.0, 40.0);
  std::vector<CameraModel> cameras = truth;
  ApplyWorldFrame(old_from_truth, cameras);

  FloorMarkerOptions options;
  options.marker_height_mm = 7.0;
  const Eigen::Vector3d up(0.0, 0.0, options.marker_height_mm);
  const Eigen::Vector3d origin = Eigen::Vector3d(0.0, 0.0, 0.0) + up,
                        x_axis = Eigen::Vector3d(400.0, 0.0, 0.0) + up,
                        xy_plane = Eigen::Vector3d(150.0, 300.0, 0.0) + up;
  std::mt19937_64 rng(6);
  std::normal_distribution<double> noise(0.0, 0.2);
  auto sight = [&](const Eigen::Vector3d& truth_point) {
    std::vector<MarkerSighting> out;
    for (size_t c = 0; c < truth.size(); ++c) {
      Eigen::Vector2d pixel;
      if (!truth[c].Project(truth_point, &pixel) || !truth[c].intrinsics.Contains(pixel)) continue;
      out.push_back({int(c), pixel + Eigen::Vector2d(noise(rng), noise(rng))});
    }
    return out;
  };
  FloorMarkerSightings sightings{sight(origin), sight(x_axis), sight(xy_plane)};
  ASSERT_EQ(sightings.origin.size(), truth.size());
  const auto floor_from_old = FloorFromMarkerSightings(sightings, cameras, options);
  ASSERT_TRUE(floor_from_old.ok()) << floor_from_old.status().ToString();
  // The floor's axes, and its origin where the old world has it.
  const Eigen::Isometry3d expected = old_from_truth.inverse();
  EXPECT_LT(AngleDeg(floor_from_old->linear(), expected.linear()), 0.1);
  EXPECT_LT((floor_from_old->inverse().translation() - old_from_truth.translation()).norm(), 1.0);
  ApplyWorldFrame(*floor_from_old, cameras);
  // Markers 400 mm apart set the axes; 0.1 mm on them turns the far cameras by ~1 mm.
  ExpectSameRig(truth, cameras, 0.1, 3.0);

  // Swapping the x and xy-plane markers mirrors the frame: the cameras end below the floor.
  std::swap(sightings.x_axis, sightings.xy_plane);
  std::vector<CameraModel> old_cameras = truth;
  ApplyWorldFrame(old_from_truth, old_cameras);
  const auto swapped = FloorFromMarkerSightings(sightings, old_cameras, options);
  ASSERT_FALSE(swapped.ok());
  EXPECT_THAT(swapped.status().message(), HasSubstr("below the floor"));

  sightings.origin.resize(1);
  const auto unseen = FloorFromMarkerSightings(sightings, old_cameras, options);
  ASSERT_FALSE(unseen.ok());
  EXPECT_THAT(unseen.status().message(), HasSubstr("origin marker needs sightings from two cameras"));
}

TEST(FloorFromMarkers, RefusesMarkersTooCloseOrInLine) {
  const auto cameras = testing::RingRig(4);
  const FloorMarkerOptions options;
  auto result = FloorFromMarkers({{0, 0, 0}, {20, 0, 0}, {0, 300, 0}}, cameras, options);
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status().message(), HasSubstr("+x marker is"));
  result = FloorFromMarkers({{0, 0, 0}, {400, 0, 0}, {800, 10, 0}}, cameras, options);
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status().message(), HasSubstr("xy-plane marker is"));
}

}  // namespace
}  // namespace mimic::calib
