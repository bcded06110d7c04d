#include "mimic/capture/synthetic_cameras.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "mimic/capture/replay_source.h"

namespace mimic::capture {
namespace {

constexpr double kBackground = 12.0;

std::vector<calib::CameraModel> Ring(int cameras, int width = 640, int height = 480) {
  auto ring = StandardCameraRing(cameras, width, height);
  EXPECT_TRUE(ring.ok()) << ring.status().ToString();
  return ring.ok() ? *ring : std::vector<calib::CameraModel>{};
}

std::unique_ptr<SyntheticCameraRig> MakeRig(SyntheticRigOptions options) {
  auto rig = SyntheticCameraRig::Create(std::move(options));
  EXPECT_TRUE(rig.ok()) << rig.status().ToString();
  return rig.ok() ? std::move(rig.value()) : nullptr;
}

double Pixel(const CameraImage& image, int x, int y) { return image.row(y)[x]; }

// Brightness-weighted centroid, background subtracted, over the window of half-size `half`
// around `around`.
Eigen::Vector2d Centroid(const CameraImage& image, const Eigen::Vector2d& around, int half) {
  const int cx = int(std::lround(around.x())), cy = int(std::lround(around.y()));
  double sum = 0.0, sx = 0.0, sy = 0.0;
  for (int y = cy - half; y <= cy + half; ++y) {
    for (int x = cx - half; x <= cx + half; ++x) {
      const double w = Pixel(image, x, y) - kBackground;
      sum += w;
      sx += w * x;
      sy += w * y;
    }
  }
  return {sx / sum, sy / sum};
}

// An image smoothed by a Gaussian of 1 px: a symmetric filter leaves a corner where it is, and
// the corner finder below then samples smooth gradients.
struct Smoothed {
  int width = 0, height = 0;
  std::vector<double> values;

  explicit Smoothed(const CameraImage& image) : width(image.width), height(image.height) {
    constexpr int kRadius = 3;
    std::vector<double> kernel;
    double total = 0.0;
    for (int i = -kRadius; i <= kRadius; ++i) total += kernel.emplace_back(std::exp(-0.5 * i * i));
    const auto clamp_x = [this](int x) { return std::clamp(x, 0, width - 1); };
    const auto clamp_y = [this](int y) { return std::clamp(y, 0, height - 1); };
    std::vector<double> rows(size_t(width) * size_t(height));
    values.resize(rows.size());
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) {
        double sum = 0.0;
        for (int i = -kRadius; i <= kRadius; ++i)
          sum += kernel[size_t(i + kRadius)] * Pixel(image, clamp_x(x + i), y);
        rows[size_t(y) * size_t(width) + size_t(x)] = sum / total;
      }
    }
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) {
        double sum = 0.0;
        for (int i = -kRadius; i <= kRadius; ++i) {
          sum += kernel[size_t(i + kRadius)] * rows[size_t(clamp_y(y + i)) * size_t(width) + size_t(x)];
        }
        values[size_t(y) * size_t(width) + size_t(x)] = sum / total;
      }
    }
  }
  double at(int x, int y) const { return values[size_t(y) * size_t(width) + size_t(x)]; }
};

// A checker corner to sub-pixel precision: the point every image gradient in the window is
// orthogonal to (the edges through the corner), iterated with the window re-centred.
Eigen::Vector2d RefineCorner(const Smoothed& image, Eigen::Vector2d corner) {
  constexpr int kHalf = 6;
  constexpr double kWindowSigma = 2.5;
  for (int iteration = 0; iteration < 20; ++iteration) {
    const int cx = int(std::lround(corner.x())), cy = int(std::lround(corner.y()));
    Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    for (int y = cy - kHalf; y <= cy + kHalf; ++y) {
      for (int x = cx - kHalf; x <= cx + kHalf; ++x) {
        const Eigen::Vector2d g(0.5 * (image.at(x + 1, y) - image.at(x - 1, y)),
                                0.5 * (image.at(x, y + 1) - image.at(x, y - 1)));
        // Weights centred on the estimate, not on its pixel: a point-symmetric corner is then a
        // fixed point.
        const double w =
            std::exp(-0.5 * (Eigen::Vector2d(x, y) - corner).squaredNorm() / (kWindowSigma * kWindowSigma));
        const Eigen::Matrix2d ggt = w * g * g.transpose();
        a += ggt;
        b += ggt * Eigen::Vector2d(x, y);
      }
    }
    const Eigen::Vector2d next = a.ldlt().solve(b);
    const double moved = (next - corner).norm();
    corner = next;
    if (moved < 1e-4) break;
  }
  return corner;
}

// A checkerboard: `columns` x `rows` squares of `square_mm`, `texels` texels per square.
PlaneTexture Checkerboard(int columns, int rows, double square_mm, int texels) {
  PlaneTexture plane;
  plane.width = columns * texels;
  plane.height = rows * texels;
  plane.width_mm = columns * square_mm;
  plane.height_mm = rows * square_mm;
  plane.texels.resize(size_t(plane.width) * size_t(plane.height));
  for (int y = 0; y < plane.height; ++y) {
    for (int x = 0; x < plane.width; ++x) {
      plane.texels[size_t(y) * size_t(plane.width) + size_t(x)] = ((x / texels + y / texels) % 2) ? 40 : 200;
    }
  }
  return plane;
}

// The board centred on the world origin, turned away from the camera by a few tens of degrees.
Eigen::Isometry3d BoardFacing(const calib::CameraModel& camera, const PlaneTexture& plane) {
  const Eigen::Matrix3d camera_from_plane =
      (Eigen::AngleAxisd(20.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(-30.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  Eigen::Isometry3d world_from_plane = Eigen::Isometry3d::Identity();
  world_from_plane.linear() = camera.world_to_camera.linear().transpose() * camera_from_plane;
  world_from_plane.translation() =
      -world_from_plane.linear() * Eigen::Vector3d(0.5 * plane.width_mm, 0.5 * plane.height_mm, 0.0);
  return world_from_plane;
}

// One marker per set, at random places 0.8 to 1.2 m in front of camera 0 and across its view (a
// 10 mm marker is then 5.5 to 7 px across); returns the worst centroid error over `sets` sets.
double WorstCentroidError(double noise_sigma_dn, int sets, double* rms) {
  SyntheticRigOptions options;
  options.cameras = Ring(4);
  options.image.noise_sigma_dn = noise_sigma_dn;
  options.sets = sets;
  const Eigen::Isometry3d camera_to_world = options.cameras[0].world_to_camera.inverse();
  std::vector<Eigen::Vector3d> places;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> depth(800.0, 1200.0), across(-0.3, 0.3);
  for (int i = 0; i < sets; ++i) {
    const double z = depth(rng);
    places.push_back(camera_to_world * Eigen::Vector3d(across(rng) * z, 0.8 * across(rng) * z, z));
  }
  const int64_t period_ns = int64_t(std::llround(1e9 / options.frames_per_second));
  options.markers = [places, period_ns](int64_t time_ns, std::vector<Eigen::Vector3d>* markers) {
    markers->push_back(places[size_t(std::llround(double(time_ns) / double(period_ns)))]);
  };
  auto rig = MakeRig(options);
  if (!rig) return 1e9;
  CameraFrameSet set;
  double worst = 0.0, sum2 = 0.0;
  int measured = 0;
  while (true) {
    auto next = rig->Next(&set, 0);
    EXPECT_TRUE(next.ok());
    if (!next.ok() || !*next) break;
    const SyntheticMarkerTruth& truth = rig->truth().cameras[0].markers.at(0);
    EXPECT_TRUE(truth.drawn);
    // Window: the disc, its blur and the pixel's extent, with a pixel to spare.
    const int half = int(std::ceil(truth.radius_px + 4.0 * 0.65)) + 1;
    const Eigen::Vector2d error = Centroid(set.images[0], truth.pixel, half) - truth.pixel;
    worst = std::max(worst, error.norm());
    sum2 += error.squaredNorm();
    ++measured;
  }
  EXPECT_EQ(measured, sets);
  *rms = std::sqrt(sum2 / std::max(measured, 1));
  return worst;
}

TEST(SyntheticCameras, MarkerCentroidMatchesTruthWithoutNoise) {
  double rms = 0.0;
  const double worst = WorstCentroidError(0.0, 40, &rms);
  RecordProperty("worst_px", std::to_string(worst));
  RecordProperty("rms_px", std::to_string(rms));
  EXPECT_LT(worst, 0.05);
}

TEST(SyntheticCameras, MarkerCentroidWithinATenthOfAPixelWithNoise) {
  double rms = 0.0;
  const double worst = WorstCentroidError(2.0, 40, &rms);
  RecordProperty("worst_px", std::to_string(worst));
  RecordProperty("rms_px", std::to_string(rms));
  EXPECT_LT(worst, 0.1);
  EXPECT_LT(rms, 0.05);
}

TEST(SyntheticCameras, MarkerRadiusFollowsDistance) {
  SyntheticRigOptions options;
  options.cameras = Ring(1);
  const calib::CameraModel camera = options.cameras[0];
  const Eigen::Vector3d centre = camera.Center();
  const Eigen::Vector3d forward = -centre.normalized();
  const Eigen::Vector3d right = camera.world_to_camera.linear().row(0).transpose();
  options.markers = [centre, forward, right](int64_t, std::vector<Eigen::Vector3d>* markers) {
    markers->push_back(centre + 1000.0 * forward);
    markers->push_back(centre + 2000.0 * forward + 100.0 * right);  // same depth ratio, apart
  };
  auto rig = MakeRig(options);
  ASSERT_TRUE(rig);
  CameraFrameSet set;
  ASSERT_TRUE(*rig->Next(&set, 0));
  const auto& markers = rig->truth().cameras[0].markers;
  ASSERT_EQ(markers.size(), 2u);
  // 5 mm radius at 1 m through a focal length of about 554 px, nearly on the axis.
  EXPECT_NEAR(markers[0].radius_px, camera.intrinsics.fx * 5.0 / 1000.0, 0.02);
  EXPECT_NEAR(markers[0].radius_px / markers[1].radius_px, 2.0, 0.02);
  // The nearer, larger disc is brighter in total.
  const auto energy = [&set](const Eigen::Vector2d& pixel) {
    double sum = 0.0;
    for (int y = int(pixel.y()) - 8; y <= int(pixel.y()) + 8; ++y) {
      for (int x = int(pixel.x()) - 8; x <= int(pixel.x()) + 8; ++x)
        sum += Pixel(set.images[0], x, y) - kBackground;
    }
    return sum;
  };
  EXPECT_NEAR(energy(markers[0].pixel) / energy(markers[1].pixel), 4.0, 0.3);
  // Blur moves light, it does not make or lose it: the disc's area times its brightness.
  const double disc = (220.0 - kBackground) * std::numbers::pi * markers[0].radius_px * markers[0].radius_px;
  EXPECT_NEAR(energy(markers[0].pixel) / disc, 1.0, 0.02);
}

TEST(SyntheticCameras, MarkersBehindOrOutsideTheViewAreNotDrawn) {
  SyntheticRigOptions options;
  options.cameras = Ring(1);
  calib::CameraModel& camera = options.cameras[0];
  // A lens whose polynomial folds back far outside the field: Project would put a point 63
  // degrees off the axis inside the image.
  camera.intrinsics.distortion = {-0.2, 0.0, 0.0, 0.0, 0.0};
  const Eigen::Isometry3d camera_to_world = camera.world_to_camera.inverse();
  const Eigen::Vector3d behind = camera_to_world * Eigen::Vector3d(10.0, 5.0, -500.0);
  const Eigen::Vector3d folded = camera_to_world * Eigen::Vector3d(2000.0, 0.0, 1000.0);
  const Eigen::Vector3d aside = camera_to_world * Eigen::Vector3d(900.0, 0.0, 1000.0);
  const Eigen::Vector3d seen = camera_to_world * Eigen::Vector3d(0.0, 0.0, 2000.0);
  Eigen::Vector2d folded_pixel;
  ASSERT_TRUE(camera.Project(folded, &folded_pixel));
  ASSERT_TRUE(camera.intrinsics.Contains(folded_pixel));
  options.markers = [=](int64_t, std::vector<Eigen::Vector3d>* markers) {
    *markers = {behind, folded, aside, seen};
  };
  auto rig = MakeRig(options);
  ASSERT_TRUE(rig);
  CameraFrameSet set;
  ASSERT_TRUE(*rig->Next(&set, 0));
  const auto& markers = rig->truth().cameras[0].markers;
  ASSERT_EQ(markers.size(), 4u);
  for (int m = 0; m < 3; ++m) {
    EXPECT_FALSE(markers[size_t(m)].in_view) << m;
    EXPECT_FALSE(markers[size_t(m)].drawn) << m;
  }
  EXPECT_TRUE(std::isnan(markers[0].pixel.x()));
  EXPECT_TRUE(std::isnan(markers[1].pixel.x()));
  EXPECT_FALSE(camera.intrinsics.Contains(markers[2].pixel));
  EXPECT_TRUE(markers[3].drawn);
  // Without noise, everything but the seen marker is background.
  const Eigen::Vector2d& p = markers[3].pixel;
  int lit_elsewhere = 0, lit_near = 0;
  for (int y = 0; y < set.images[0].height; ++y) {
    for (int x = 0; x < set.images[0].width; ++x) {
      const bool lit = Pixel(set.images[0], x, y) != kBackground;
      const bool near = std::abs(x - p.x()) < 8 && std::abs(y - p.y()) < 8;
      (near ? lit_near : lit_elsewhere) += lit;
    }
  }
  EXPECT_EQ(lit_elsewhere, 0);
  EXPECT_GT(lit_near, 4);
}

TEST(SyntheticCameras, ExposureOffsetsSkewTimestampsAndMarkers) {
  SyntheticRigOptions options;
  options.cameras = Ring(4);
  options.exposure_offset_ns = {0, 2'500'000, 1'000'000, -2'000'000};
  options.start_ns = 5'000'000'000;
  options.sets = 3;
  // 1 m/s along x: camera 1 (on the +y side) sees it move across its view.
  const auto position = [](int64_t time_ns) {
    return Eigen::Vector3d(-100.0 + 1e-6 * double(time_ns - 5'000'000'000), 50.0, 0.0);
  };
  options.markers = [position](int64_t time_ns, std::vector<Eigen::Vector3d>* markers) {
    markers->push_back(position(time_ns));
  };
  auto rig = MakeRig(options);
  ASSERT_TRUE(rig);
  CameraFrameSet set;
  for (int64_t n = 0; n < 3; ++n) {
    ASSERT_TRUE(*rig->Next(&set, 0));
    EXPECT_EQ(set.number, n);
    const int64_t set_ns = 5'000'000'000 + int64_t(std::llround(double(n) * 1e9 / 120.0));
    EXPECT_EQ(set.exposure_ns, set_ns + 500'000);  // the median of the four exposures
    for (size_t c = 0; c < 4; ++c) {
      const int64_t exposure_ns = set_ns + options.exposure_offset_ns[c];
      EXPECT_EQ(set.images[c].exposure_ns, exposure_ns);
      const SyntheticSetTruth::Camera& truth = rig->truth().cameras[c];
      EXPECT_EQ(truth.exposure_ns, exposure_ns);
      const SyntheticMarkerTruth& marker = truth.markers.at(0);
      EXPECT_LT((marker.world_mm - position(exposure_ns)).norm(), 1e-9);
      Eigen::Vector2d expected;
      ASSERT_TRUE(options.cameras[c].Project(position(exposure_ns), &expected));
      EXPECT_LT((marker.pixel - expected).norm(), 1e-9);
      EXPECT_LT((Centroid(set.images[c], marker.pixel, 6) - marker.pixel).norm(), 0.05) << c;
    }
    // Camera 1 exposed 2.5 ms late: the marker had moved 2.5 mm, over half a pixel in its view.
    Eigen::Vector2d at_set_instant;
    ASSERT_TRUE(options.cameras[1].Project(position(set_ns), &at_set_instant));
    const Eigen::Vector2d seen = Centroid(set.images[1], rig->truth().cameras[1].markers[0].pixel, 6);
    EXPECT_GT((seen - at_set_instant).norm(), 0.4);
  }
  EXPECT_FALSE(*rig->Next(&set, 0));
}

TEST(SyntheticCameras, DropsMakeSequenceGapsAndInvalidImages) {
  SyntheticRigOptions options;
  options.cameras = Ring(4, 160, 120);
  options.drop_probability = 0.25;
  options.sets = 200;
  auto rig = MakeRig(options);
  ASSERT_TRUE(rig);
  CameraFrameSet set;
  std::vector<int64_t> last_sequence(4, -1), invalid(4, 0), gaps(4, 0);
  int64_t incomplete = 0, sets = 0;
  while (*rig->Next(&set, 0)) {
    ++sets;
    bool complete = true;
    for (size_t c = 0; c < 4; ++c) {
      EXPECT_EQ(rig->truth().cameras[c].dropped, !set.images[c].valid);
      if (!set.images[c].valid) {
        ++invalid[c];
        complete = false;
        continue;
      }
      EXPECT_GT(set.images[c].sequence, last_sequence[c]);
      gaps[c] += set.images[c].sequence - last_sequence[c] - 1;
      last_sequence[c] = set.images[c].sequence;
    }
    incomplete += !complete;
  }
  EXPECT_EQ(sets, 200);
  const CameraSourceHealth health = rig->Health();
  EXPECT_EQ(health.sets, 200);
  EXPECT_EQ(health.incomplete_sets, incomplete);
  for (size_t c = 0; c < 4; ++c) {
    // Every lost image shows as a gap in the sequence, except at the very end.
    EXPECT_EQ(gaps[c] + (199 - last_sequence[c]), invalid[c]) << c;
    EXPECT_EQ(health.cameras[c].dropped, invalid[c]);
    EXPECT_EQ(health.cameras[c].frames, 200 - invalid[c]);
    EXPECT_GT(invalid[c], 30) << c;
    EXPECT_LT(invalid[c], 70) << c;
  }
}

TEST(SyntheticCameras, OcclusionHidesMarkersAtRandom) {
  SyntheticRigOptions options;
  options.cameras = Ring(2);
  options.occlusion_probability = 0.5;
  options.sets = 20;
  options.markers = [](int64_t, std::vector<Eigen::Vector3d>* markers) {
    // Along a horizontal diagonal: well apart in both cameras' images.
    for (int i = 0; i < 5; ++i) markers->emplace_back(-200.0 + 100.0 * i, 200.0 - 100.0 * i, 0.0);
  };
  auto rig = MakeRig(options);
  ASSERT_TRUE(rig);
  CameraFrameSet set;
  int occluded = 0, total = 0;
  while (*rig->Next(&set, 0)) {
    for (size_t c = 0; c < 2; ++c) {
      for (const SyntheticMarkerTruth& marker : rig->truth().cameras[c].markers) {
        ASSERT_TRUE(marker.in_view);
        EXPECT_EQ(marker.drawn, !marker.occluded);
        const double peak =
            Pixel(set.images[c], int(std::lround(marker.pixel.x())), int(std::lround(marker.pixel.y())));
        if (marker.occluded) {
          EXPECT_EQ(peak, kBackground);
        } else {
          EXPECT_GT(peak, 100.0);
        }
        occluded += marker.occluded;
        ++total;
      }
    }
  }
  EXPECT_EQ(total, 200);
  EXPECT_GT(occluded, 70);
  EXPECT_LT(occluded, 130);
}

TEST(SyntheticCameras, SameSeedSameImagesAndTruth) {
  SyntheticRigOptions options;
  options.cameras = Ring(3, 320, 240);
  options.image.noise_sigma_dn = 2.0;
  options.drop_probability = 0.2;
  options.occlusion_probability = 0.2;
  options.reflections = {{{{40.0, 30.0}, 2.0, 180.0}}, {}, {}};
  options.sets = 6;
  options.markers = [](int64_t time_ns, std::vector<Eigen::Vector3d>* markers) {
    for (int i = 0; i < 10; ++i)
      markers->emplace_back(30.0 * i + 1e-6 * double(time_ns), 20.0 * i, -10.0 * i);
  };
  auto a = MakeRig(options), b = MakeRig(options);
  options.seed = 2;
  auto c = MakeRig(options);
  ASSERT_TRUE(a && b && c);
  CameraFrameSet set_a, set_b, set_c;
  bool any_difference = false;
  while (*a->Next(&set_a, 0)) {
    ASSERT_TRUE(*b->Next(&set_b, 0));
    ASSERT_TRUE(*c->Next(&set_c, 0));
    for (size_t cam = 0; cam < 3; ++cam) {
      ASSERT_EQ(set_a.images[cam].valid, set_b.images[cam].valid);
      const auto& ta = a->truth().cameras[cam].markers;
      const auto& tb = b->truth().cameras[cam].markers;
      for (size_t m = 0; m < ta.size(); ++m) EXPECT_EQ(ta[m].drawn, tb[m].drawn);
      if (set_a.images[cam].valid) {
        EXPECT_EQ(set_a.images[cam].pixels, set_b.images[cam].pixels);
      }
      any_difference |= set_a.images[cam].valid != set_c.images[cam].valid ||
                        (set_a.images[cam].valid && set_a.images[cam].pixels != set_c.images[cam].pixels);
    }
  }
  EXPECT_TRUE(any_difference);
}

TEST(SyntheticCameras, PlaneCornersLandWhereTheCameraProjectsThem) {
  const calib::CameraModel camera = Ring(4)[0];
  const PlaneTexture board = Checkerboard(10, 8, 50.0, 20);
  const Eigen::Isometry3d world_from_plane = BoardFacing(camera, board);
  auto image = RenderPlaneStill(camera, board, world_from_plane);
  ASSERT_TRUE(image.ok()) << image.status().ToString();
  const Smoothed smoothed(*image);
  double worst = 0.0, sum2 = 0.0;
  int corners = 0;
  for (int row = 1; row < 8; ++row) {
    for (int column = 1; column < 10; ++column) {
      Eigen::Vector2d expected;
      ASSERT_TRUE(
          camera.Project(world_from_plane * Eigen::Vector3d(50.0 * column, 50.0 * row, 0.0), &expected));
      ASSERT_TRUE(expected.x() > 10 && expected.y() > 10 && expected.x() < 630 && expected.y() < 470);
      const double error = (RefineCorner(smoothed, expected) - expected).norm();
      worst = std::max(worst, error);
      sum2 += error * error;
      ++corners;
    }
  }
  RecordProperty("worst_px", std::to_string(worst));
  RecordProperty("rms_px", std::to_string(std::sqrt(sum2 / corners)));
  EXPECT_LT(worst, 0.1);
  EXPECT_LT(std::sqrt(sum2 / corners), 0.05);
}

TEST(SyntheticCameras, RigDrawsThePlaneAsTheStillDoes) {
  SyntheticRigOptions options;
  options.cameras = Ring(4);
  auto board = std::make_shared<PlaneTexture>(Checkerboard(6, 5, 60.0, 12));
  const Eigen::Isometry3d facing_camera_0 = BoardFacing(options.cameras[0], *board);
  options.plane = board;
  options.plane_pose = [facing_camera_0](int64_t, Eigen::Isometry3d* world_from_plane) {
    *world_from_plane = facing_camera_0;
    return true;
  };
  auto rig = MakeRig(options);
  ASSERT_TRUE(rig);
  CameraFrameSet set;
  ASSERT_TRUE(*rig->Next(&set, 0));
  auto still = RenderPlaneStill(options.cameras[0], *board, facing_camera_0);
  ASSERT_TRUE(still.ok());
  EXPECT_TRUE(rig->truth().cameras[0].plane_drawn);
  EXPECT_EQ(set.images[0].pixels, still->pixels);
  // The other cameras see the board's front at a slant, or its back (camera 2, opposite).
  for (size_t c = 1; c < 4; ++c) {
    const bool front = (facing_camera_0.inverse() * options.cameras[c].Center()).z() < 0.0;
    EXPECT_EQ(rig->truth().cameras[c].plane_drawn, front) << c;
    const uint8_t brightest = *std::max_element(set.images[c].pixels.begin(), set.images[c].pixels.end());
    EXPECT_EQ(brightest > kBackground, front) << c;
  }
  EXPECT_FALSE(rig->truth().cameras[2].plane_drawn);
}

TEST(SyntheticCameras, BackOfThePlaneIsNotDrawn) {
  const calib::CameraModel camera = Ring(4)[0];
  const PlaneTexture board = Checkerboard(6, 5, 60.0, 12);
  Eigen::Isometry3d turned = BoardFacing(camera, board);
  turned.linear() = turned.linear() * Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitY());
  auto image = RenderPlaneStill(camera, board, turned);
  ASSERT_TRUE(image.ok());
  for (uint8_t v : image->pixels) ASSERT_EQ(v, kBackground);
}

TEST(SyntheticCameras, ReflectionsAppearAtTheirPixelsInEveryFrame) {
  SyntheticRigOptions options;
  options.cameras = Ring(2);
  options.image.noise_sigma_dn = 1.0;
  options.reflections = {{{{100.3, 50.7}, 2.0, 200.0}, {{500.0, 400.0}, 2.5, 150.0}}, {}};
  options.sets = 3;
  auto rig = MakeRig(options);
  ASSERT_TRUE(rig);
  CameraFrameSet set;
  while (*rig->Next(&set, 0)) {
    EXPECT_NEAR(Pixel(set.images[0], 100, 51), 200.0, 25.0);
    EXPECT_GT(Pixel(set.images[0], 500, 400), 80.0);
    EXPECT_LT((Centroid(set.images[0], {100.3, 50.7}, 6) - Eigen::Vector2d(100.3, 50.7)).norm(), 0.1);
    EXPECT_LT((Centroid(set.images[0], {500.0, 400.0}, 6) - Eigen::Vector2d(500.0, 400.0)).norm(), 0.1);
    // The other camera has none: noise only.
    EXPECT_LT(*std::max_element(set.images[1].pixels.begin(), set.images[1].pixels.end()), kBackground + 8.0);
  }
}

TEST(SyntheticCameras, RealTimeWaitsForTheNextSet) {
  SyntheticRigOptions options;
  options.cameras = Ring(1, 64, 48);
  options.frames_per_second = 0.2;  // a set every 5 s
  options.real_time = true;
  auto rig = MakeRig(options);
  ASSERT_TRUE(rig);
  CameraFrameSet set;
  const int64_t before = SteadyNowNs();
  ASSERT_TRUE(*rig->Next(&set, 1000));
  EXPECT_GE(set.exposure_ns, before);
  EXPECT_LE(set.exposure_ns, SteadyNowNs());
  EXPECT_FALSE(*rig->Next(&set, 0));  // the next set is 5 s away
}

TEST(SyntheticCameras, RejectsBadOptionsNamingTheField) {
  const auto error = [](const SyntheticRigOptions& options) {
    auto rig = SyntheticCameraRig::Create(options);
    EXPECT_FALSE(rig.ok());
    EXPECT_EQ(rig.status().code(), StatusCode::kInvalidArgument);
    return rig.status().message();
  };
  SyntheticRigOptions good;
  good.cameras = Ring(2);
  ASSERT_TRUE(SyntheticCameraRig::Create(good).ok());

  SyntheticRigOptions o = good;
  o.cameras.clear();
  EXPECT_NE(error(o).find("no cameras"), std::string::npos);
  o = good;
  o.cameras[1].id = o.cameras[0].id;
  EXPECT_NE(error(o).find("synthetic-0"), std::string::npos);
  o = good;
  o.cameras[1].intrinsics.fx = 0.0;
  EXPECT_NE(error(o).find("synthetic-1"), std::string::npos);
  o = good;
  o.exposure_offset_ns = {0};
  EXPECT_NE(error(o).find("exposure offsets"), std::string::npos);
  o = good;
  o.exposure_offset_ns = {0, 9'000'000};  // more than 1/120 s
  EXPECT_NE(error(o).find("synthetic-1"), std::string::npos);
  o = good;
  o.drop_probability = 1.5;
  EXPECT_NE(error(o).find("drop_probability"), std::string::npos);
  o = good;
  o.image.noise_sigma_dn = -1.0;
  EXPECT_NE(error(o).find("noise_sigma_dn"), std::string::npos);
  o = good;
  o.reflections = {{}};
  EXPECT_NE(error(o).find("reflection"), std::string::npos);
  o = good;
  o.plane = std::make_shared<PlaneTexture>(Checkerboard(2, 2, 10.0, 4));
  EXPECT_NE(error(o).find("plane_pose"), std::string::npos);
  auto bad_texture = std::make_shared<PlaneTexture>(Checkerboard(2, 2, 10.0, 4));
  bad_texture->texels.pop_back();
  o.plane = bad_texture;
  o.plane_pose = [](int64_t, Eigen::Isometry3d*) { return true; };
  EXPECT_NE(error(o).find("texels"), std::string::npos);

  EXPECT_FALSE(StandardCameraRing(0, 640, 480).ok());
  EXPECT_FALSE(StandardCameraRing(4, 0, 480).ok());
}

TEST(SyntheticCameras, StandardRingSeesTheWholeCube) {
  for (int count : {4, 8}) {
    const std::vector<calib::CameraModel> ring = Ring(count);
    ASSERT_EQ(ring.size(), size_t(count));
    for (int i = 0; i < count; ++i) {
      const calib::CameraModel& camera = ring[size_t(i)];
      EXPECT_EQ(camera.id, "synthetic-" + std::to_string(i));
      // About 60 degrees across: 320 px / tan(30 degrees).
      EXPECT_NEAR(camera.intrinsics.fx, 554.3, 5.0);
      EXPECT_LE(camera.intrinsics.distortion[0], -0.1);
      EXPECT_GE(camera.intrinsics.distortion[0], -0.2);
      EXPECT_GT(camera.Center().z(), 500.0);  // above the cube
      Eigen::Vector2d centre;
      ASSERT_TRUE(camera.Project(Eigen::Vector3d::Zero(), &centre));
      EXPECT_LT((centre - Eigen::Vector2d(319.5, 239.5)).norm(), 10.0);
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d p(
            (corner & 1) ? 500.0 : -500.0, (corner & 2) ? 500.0 : -500.0, (corner & 4) ? 500.0 : -500.0);
        Eigen::Vector2d pixel;
        ASSERT_TRUE(camera.Project(p, &pixel));
        EXPECT_TRUE(camera.intrinsics.Contains(pixel)) << camera.id << " corner " << corner;
      }
    }
  }
}

}  // namespace
}  // namespace mimic::capture
