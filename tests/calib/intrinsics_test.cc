#include "mimic/calib/intrinsics.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "calib/board_views.h"

namespace mimic::calib {
namespace {

using board_views::BoardPose;

CameraIntrinsics TrueCamera() {
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = 610.0;
  k.fy = 604.0;
  k.cx = 323.5;
  k.cy = 236.0;
  k.distortion = {-0.28, 0.11, 0.0008, -0.0005, -0.02};
  return k;
}

// The board's points seen through `k` from `pose`, with Gaussian pixel noise; only points inside
// the image (with a 4 px border) are kept, as the detector would.
BoardDetection Observe(const CameraIntrinsics& k,
                       const BoardOptions& board,
                       const Eigen::Isometry3d& pose,
                       double noise_px,
                       std::mt19937* rng) {
  std::normal_distribution<double> noise(0.0, noise_px);
  BoardDetection d;
  const std::vector<Eigen::Vector3d> points = BoardPoints(board);
  for (size_t id = 0; id < points.size(); ++id) {
    const Eigen::Vector3d c = pose * points[id];
    Eigen::Vector2d p = k.Distort(c.head<2>() / c.z());
    p += Eigen::Vector2d(noise(*rng), noise(*rng));
    if (p.x() < 3.5 || p.y() < 3.5 || p.x() > k.width - 4.5 || p.y() > k.height - 4.5) continue;
    d.point_ids.push_back(int(id));
    d.pixels.push_back(p);
  }
  return d;
}

struct Views {
  std::vector<BoardDetection> detections;
  std::vector<Eigen::Isometry3d> poses;
};

// `count` views at tilts of 15 to 45 degrees about varied axes, varied distances and offsets.
Views TiltedViews(const CameraIntrinsics& k, int count, double noise_px, unsigned seed) {
  const BoardOptions board;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Views views;
  while (int(views.detections.size()) < count) {
    const double tilt = 15.0 + 30.0 * unit(rng), axis = 2.0 * M_PI * unit(rng);
    const Eigen::Isometry3d pose = BoardPose(board,
                                             380.0 + 250.0 * unit(rng),
                                             tilt * std::cos(axis),
                                             tilt * std::sin(axis),
                                             -30.0 + 60.0 * unit(rng),
                                             -60.0 + 120.0 * unit(rng),
                                             -40.0 + 80.0 * unit(rng));
    BoardDetection d = Observe(k, board, pose, noise_px, &rng);
    if (d.point_ids.size() < 72) continue;  // most of the board out of the image: choose again
    views.detections.push_back(std::move(d));
    views.poses.push_back(pose);
  }
  return views;
}

TEST(Intrinsics, RecoversTheCameraFromTwentyNoisyViews) {
  const CameraIntrinsics truth = TrueCamera();
  const Views views = TiltedViews(truth, 20, 0.2, 1);
  auto result = CalibrateIntrinsics("cam0", 640, 480, BoardOptions(), views.detections);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const CameraIntrinsics& k = result->intrinsics;
  EXPECT_LT(std::abs(k.fx - truth.fx) / truth.fx, 0.005);
  EXPECT_LT(std::abs(k.fy - truth.fy) / truth.fy, 0.005);
  std::printf("intrinsics from 20 views: fx %.3f %%, fy %.3f %% off, RMS %.3f px\n",
              100.0 * std::abs(k.fx - truth.fx) / truth.fx,
              100.0 * std::abs(k.fy - truth.fy) / truth.fy,
              result->rms_px);
  EXPECT_NEAR(k.cx, truth.cx, 2.0);
  EXPECT_NEAR(k.cy, truth.cy, 2.0);
  EXPECT_LT(result->rms_px, 0.3);
  EXPECT_GT(result->rms_px, 0.15);  // the noise is 0.2 px a coordinate: the fit does not overfit
  EXPECT_GE(result->max_tilt_deg, 30.0);
  // The lens: the distortion of a point near the image corner agrees to a fraction of a pixel.
  const Eigen::Vector2d corner_ray(-0.45, -0.33);
  EXPECT_LT((k.Distort(corner_ray) - truth.Distort(corner_ray)).norm(), 0.5);
  ASSERT_EQ(result->views.size(), 20u);
  int observations = 0;
  for (size_t v = 0; v < 20; ++v) {
    const IntrinsicsView& view = result->views[v];
    ASSERT_TRUE(view.used) << v << ": " << view.why_not;
    EXPECT_LT(view.rms_px, 0.35);
    // The board pose (board -> camera) within 2 mm and 0.3 degrees.
    const Eigen::Isometry3d error = view.board_to_camera * views.poses[v].inverse();
    EXPECT_LT(error.translation().norm(), 2.0) << v;
    EXPECT_LT(Eigen::AngleAxisd(error.linear()).angle() * 180.0 / M_PI, 0.3) << v;
    observations += int(views.detections[v].point_ids.size());
  }
  EXPECT_EQ(result->observations, observations);
}

// Board images rendered through a pinhole camera (warpPerspective knows no lens distortion), found
// by the tag detector and calibrated: the whole path from pixels to focal length.
TEST(Intrinsics, FromRenderedBoardImages) {
  const BoardOptions board;
  auto rendered = RenderBoard(board, 3.6);
  ASSERT_TRUE(rendered.ok());
  auto detector = TagDetector::Create(board);
  ASSERT_TRUE(detector.ok());
  board_views::ViewSetup setup;
  setup.fx = 610.0;
  setup.fy = 606.0;
  setup.cx = 322.0;
  setup.cy = 237.5;
  struct Pose {
    double distance, tilt_x, tilt_y, roll;
  };
  const Pose poses[] = {{450, 35, 0, 0},
                        {480, -30, 15, 20},
                        {520, 0, 40, -15},
                        {500, 20, -35, 90},
                        {430, -25, -25, 0},
                        {550, 40, 20, -60},
                        {470, 10, 30, 180},
                        {500, -35, -10, 30}};
  std::vector<BoardDetection> views;
  for (const Pose& p : poses) {
    setup.seed = unsigned(views.size() + 1);
    const auto view =
        board_views::WarpBoard(*rendered, BoardPose(board, p.distance, p.tilt_x, p.tilt_y, p.roll), setup);
    auto d = detector->Detect(view.view(), "view");
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    views.push_back(std::move(*d));
  }
  IntrinsicsOptions options;
  options.fix_k3 = true;  // eight views of a lens without distortion: k3 would only fit the noise
  auto result = CalibrateIntrinsics("rendered", 640, 480, board, views, options);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_LT(std::abs(result->intrinsics.fx - setup.fx) / setup.fx, 0.005);
  EXPECT_LT(std::abs(result->intrinsics.fy - setup.fy) / setup.fy, 0.005);
  EXPECT_NEAR(result->intrinsics.cx, setup.cx, 2.0);
  EXPECT_NEAR(result->intrinsics.cy, setup.cy, 2.0);
  EXPECT_LT(result->rms_px, 0.1);
  for (const IntrinsicsView& view : result->views) EXPECT_TRUE(view.used) << view.why_not;
}

TEST(Intrinsics, DropsAViewThatFitsFarWorse) {
  const CameraIntrinsics truth = TrueCamera();
  Views views = TiltedViews(truth, 12, 0.2, 2);
  // A badly detected view (motion blur): 2.5 px of noise on its corners, kept within 3.5 px so
  // they stay in the image.
  std::mt19937 rng(9);
  std::normal_distribution<double> blunder(0.0, 2.5);
  for (Eigen::Vector2d& p : views.detections[5].pixels) {
    p += Eigen::Vector2d(std::clamp(blunder(rng), -3.5, 3.5), std::clamp(blunder(rng), -3.5, 3.5));
  }
  auto result = CalibrateIntrinsics("cam1", 640, 480, BoardOptions(), views.detections);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_FALSE(result->views[5].used);
  EXPECT_NE(result->views[5].why_not.find("x the median"), std::string::npos) << result->views[5].why_not;
  EXPECT_GT(result->views[5].rms_px, 1.0);
  for (size_t v = 0; v < views.detections.size(); ++v) {
    if (v != 5) {
      EXPECT_TRUE(result->views[v].used) << v;
    }
  }
  EXPECT_LT(std::abs(result->intrinsics.fx - truth.fx) / truth.fx, 0.005);
  EXPECT_LT(result->rms_px, 0.3);
}

TEST(Intrinsics, FrontoParallelViewsAreDegenerate) {
  const CameraIntrinsics truth = TrueCamera();
  const BoardOptions board;
  std::mt19937 rng(3);
  std::vector<BoardDetection> views;
  for (int v = 0; v < 6; ++v) {
    const Eigen::Isometry3d pose =
        BoardPose(board, 450.0 + 20.0 * v, 0.0, 0.0, 10.0 * v, -30.0 + 6.0 * v, 0.0);
    views.push_back(Observe(truth, board, pose, 0.2, &rng));
  }
  auto result = CalibrateIntrinsics("cam2", 640, 480, board, views);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(result.status().message().find("camera \"cam2\""), std::string::npos)
      << result.status().message();
  EXPECT_NE(result.status().message().find("tilted"), std::string::npos) << result.status().message();
}

TEST(Intrinsics, TooFewViewsOrPointsAreRejected) {
  const CameraIntrinsics truth = TrueCamera();
  const Views views = TiltedViews(truth, 4, 0.2, 4);
  const std::vector<BoardDetection> two(views.detections.begin(), views.detections.begin() + 2);
  auto result = CalibrateIntrinsics("cam3", 640, 480, BoardOptions(), two);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().message().substr(0, 50), "camera \"cam3\": only 2 usable board views of 2, at ");

  // Two of four views cut to 12 points: too few to be used, so two usable views remain.
  std::vector<BoardDetection> cut = views.detections;
  for (size_t v : {1u, 3u}) {
    cut[v].point_ids.resize(12);
    cut[v].pixels.resize(12);
  }
  result = CalibrateIntrinsics("cam3", 640, 480, BoardOptions(), cut);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("only 2 usable board views of 4"), std::string::npos);
}

TEST(Intrinsics, InconsistentViewsNameTheCameraAndView) {
  const CameraIntrinsics truth = TrueCamera();
  Views views = TiltedViews(truth, 3, 0.2, 5);
  views.detections[2].point_ids[0] = 999;
  auto result = CalibrateIntrinsics("cam4", 640, 480, BoardOptions(), views.detections);
  EXPECT_EQ(result.status().message(), "camera \"cam4\": view 2: point id 999 is not on the board");
  views = TiltedViews(truth, 3, 0.2, 5);
  views.detections[1].pixels[3].x() = 700.0;
  result = CalibrateIntrinsics("cam4", 640, 480, BoardOptions(), views.detections);
  EXPECT_NE(result.status().message().find("camera \"cam4\": view 1: point"), std::string::npos);
  views = TiltedViews(truth, 3, 0.2, 5);
  views.detections[0].point_ids[1] = views.detections[0].point_ids[0];
  result = CalibrateIntrinsics("cam4", 640, 480, BoardOptions(), views.detections);
  EXPECT_NE(result.status().message().find("appears twice"), std::string::npos);
  EXPECT_FALSE(CalibrateIntrinsics("cam4", 0, 480, BoardOptions(), views.detections).ok());
}

}  // namespace
}  // namespace mimic::calib
