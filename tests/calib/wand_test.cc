// Wand-wave refinement on the synthetic 4-camera rig: telling the wand's markers apart from an
// unordered set of blobs, and refining poses (and focal lengths) perturbed as a board calibration
// leaves them, with the wand's length triangulated freely afterwards.
#include "mimic/calib/wand.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "support/calib_scene.h"

namespace mimic::calib {
namespace {

using testing::AngleDeg;
using ::testing::HasSubstr;

// The true cameras with a board calibration's typical errors: camera 0 (the gauge) exact, the
// others turned 0.3 degrees and shifted 5 mm.
std::vector<CameraModel> Perturbed(const std::vector<CameraModel>& truth) {
  std::mt19937_64 rng(3);
  std::vector<CameraModel> cameras = truth;
  for (size_t i = 1; i < cameras.size(); ++i) {
    const Eigen::Vector3d axis = testing::Jitter(Eigen::Vector3d::UnitX(), 0.0, 180.0, rng);
    const Eigen::Vector3d shift = 5.0 * testing::Jitter(Eigen::Vector3d::UnitY(), 0.0, 180.0, rng);
    Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
    delta.linear() = Eigen::AngleAxisd(0.3 * std::numbers::pi / 180.0, axis).toRotationMatrix();
    delta.translation() = shift;
    cameras[i].world_to_camera = delta * cameras[i].world_to_camera;
  }
  return cameras;
}

void ExpectPosesMatch(const std::vector<CameraModel>& truth, const std::vector<CameraModel>& got) {
  ASSERT_EQ(got.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    SCOPED_TRACE(truth[i].id);
    EXPECT_LT(AngleDeg(got[i].world_to_camera.linear(), truth[i].world_to_camera.linear()), 0.1);
    EXPECT_LT((got[i].Center() - truth[i].Center()).norm(), 1.0);
  }
}

TEST(OrderWandBlobs, OrdersTheMarkersInAnyOrderAndPose) {
  const auto cameras = testing::RingRig(4);
  const WandOptions options;
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int identified = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d centre(400.0 * u(rng), 400.0 * u(rng), 500.0 + 400.0 * u(rng));
    const Eigen::Vector3d direction = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const CameraModel& camera = cameras[size_t(trial) % cameras.size()];
    std::array<Eigen::Vector2d, 3> truth;
    for (size_t m = 0; m < 3; ++m) {
      ASSERT_TRUE(camera.Project(centre + (options.marker_mm[m] - 350.0 / 3.0) * direction, &truth[m]));
    }
    std::vector<Eigen::Vector2d> blobs(truth.begin(), truth.end());
    std::sort(blobs.begin(), blobs.end(), [](const auto& a, const auto& b) { return a.x() < b.x(); });
    do {
      std::array<Eigen::Vector2d, 3> ordered;
      const WandShape shape = OrderWandBlobs(camera.intrinsics, blobs, options, &ordered);
      // An image foreshortened past the tolerance is skipped, never misread.
      if (shape != WandShape::kOk) {
        EXPECT_TRUE(shape == WandShape::kTooShort || shape == WandShape::kAmbiguousEnds)
            << WandShapeName(shape);
        continue;
      }
      ++identified;
      for (size_t m = 0; m < 3; ++m) EXPECT_EQ(ordered[m], truth[m]);
    } while (std::next_permutation(
        blobs.begin(), blobs.end(), [](const auto& a, const auto& b) { return a.x() < b.x(); }));
  }
  EXPECT_GT(identified, 6 * 180);
}

TEST(OrderWandBlobs, RejectsWhatIsNotTheWand) {
  const CameraIntrinsics in = testing::VgaIntrinsics();
  const WandOptions options;
  std::array<Eigen::Vector2d, 3> ordered;
  const std::vector<Eigen::Vector2d> two = {{300, 200}, {400, 200}};
  EXPECT_EQ(OrderWandBlobs(in, two, options, &ordered), WandShape::kNotThreeBlobs);
  const std::vector<Eigen::Vector2d> bent = {{300, 240}, {340, 250}, {400, 240}};
  EXPECT_EQ(OrderWandBlobs(in, bent, options, &ordered), WandShape::kNotCollinear);
  const std::vector<Eigen::Vector2d> even = {{300, 240}, {350, 240}, {400, 240}};
  EXPECT_EQ(OrderWandBlobs(in, even, options, &ordered), WandShape::kAmbiguousEnds);
  const std::vector<Eigen::Vector2d> end_on = {{320, 240}, {324, 240}, {330, 240}};
  EXPECT_EQ(OrderWandBlobs(in, end_on, options, &ordered), WandShape::kTooShort);
  const std::vector<Eigen::Vector2d> wand = {{400, 240}, {300, 240}, {340, 240}};
  ASSERT_EQ(OrderWandBlobs(in, wand, options, &ordered), WandShape::kOk);
  EXPECT_EQ(ordered[0], wand[1]);
  EXPECT_EQ(ordered[1], wand[2]);
  EXPECT_EQ(ordered[2], wand[0]);
}

TEST(RefineWithWand, RecoversPosesAndTheWandLength) {
  const auto truth = testing::RingRig(4);
  const auto sightings = testing::MakeWandWave(truth, {});
  const auto result = RefineWithWand(Perturbed(truth), sightings, {});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  ExpectPosesMatch(truth, result->cameras);
  const WandReport& report = result->report;
  EXPECT_GT(report.frames_used, 250);
  EXPECT_NEAR(report.length_mean_mm, 250.0, 0.5);
  EXPECT_LT(report.length_sd_mm, 0.5);
  std::printf("wand: length %.3f mm mean, %.3f mm SD (%.3f before), %d samples\n",
              report.length_mean_mm,
              report.length_sd_mm,
              report.length_sd_before_mm,
              report.length_samples);
  EXPECT_GT(report.length_sd_before_mm, 1.5 * report.length_sd_mm);
  EXPECT_GT(report.length_samples, 250);
  for (size_t c = 0; c < truth.size(); ++c) {
    SCOPED_TRACE(truth[c].id);
    EXPECT_LT(report.solve.cameras[c].rms_px, 0.3);
    EXPECT_GT(report.solve.cameras[c].observations, 500);
    // The stray and the lost blobs were skipped, not fitted.
    EXPECT_GT(report.cameras[c].skipped_blob_count, 0);
  }
  EXPECT_EQ(report.solve.rejected, 0);
}

TEST(RefineWithWand, RefinesFocalLengthsWhenAsked) {
  const auto truth = testing::RingRig(4);
  const auto sightings = testing::MakeWandWave(truth, {.frames = 500});
  auto start = Perturbed(truth);
  for (size_t i = 0; i < start.size(); ++i) {
    start[i].intrinsics.fx *= i % 2 ? 0.985 : 1.015;
    start[i].intrinsics.fy *= i % 2 ? 0.985 : 1.015;
  }
  WandOptions options;
  options.intrinsics.focal = true;
  const auto result = RefineWithWand(start, sightings, options);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  ExpectPosesMatch(truth, result->cameras);
  for (size_t i = 0; i < truth.size(); ++i) {
    SCOPED_TRACE(truth[i].id);
    EXPECT_LT(std::abs(result->cameras[i].intrinsics.fx / truth[i].intrinsics.fx - 1.0), 0.005);
    EXPECT_EQ(result->cameras[i].intrinsics.cx, start[i].intrinsics.cx);
  }
  EXPECT_LT(result->report.length_sd_mm, 0.5);
}

TEST(RefineWithWand, NamesACameraWithoutUsableSightings) {
  const auto truth = testing::RingRig(4);
  auto sightings = testing::MakeWandWave(truth, {.frames = 40});
  for (WandSighting& s : sightings) {
    if (s.camera == 2) s.blobs.resize(2);
  }
  const auto result = RefineWithWand(truth, sightings, {});
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status().message(), HasSubstr("camera 2 ('cam2') has no usable wand sighting"));

  sightings.push_back(sightings.front());
  const auto twice = RefineWithWand(truth, sightings, {});
  ASSERT_FALSE(twice.ok());
  EXPECT_THAT(twice.status().message(), HasSubstr("is given twice"));
}

TEST(WandOptions, NeedsUnequalGapsAndATighterRatioTolerance) {
  WandOptions options;
  EXPECT_TRUE(options.Validate().ok());
  options.marker_mm = {0.0, 125.0, 250.0};
  EXPECT_FALSE(options.Validate().ok());
  options.marker_mm = {0.0, 100.0, 250.0};
  options.ratio_tolerance = 0.5;  // above |log(100 / 150)| = 0.405
  EXPECT_FALSE(options.Validate().ok());
  options.ratio_tolerance = 0.25;
  options.min_cameras = 1;
  EXPECT_FALSE(options.Validate().ok());
}

}  // namespace
}  // namespace mimic::calib
