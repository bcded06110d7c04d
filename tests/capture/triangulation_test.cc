// Blobs and triangulation against the synthetic rig's ground truth: sub-pixel centres, reflection
// masks, 3D accuracy in a 1 m cube, no ghosts among close face markers, tracking through
// occlusions and dropped cameras, and the errors a bad set-up gets.
#include "mimic/capture/triangulation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <random>

#include "mimic/capture/blob_detector.h"
#include "mimic/capture/camera_markers.h"
#include "mimic/capture/synthetic_cameras.h"
#include "support/face_camera_rig.h"
#include "support/marker_cloud.h"

namespace mimic::capture {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Markers spread through the 1 m cube, at least 60 mm apart.
std::vector<Eigen::Vector3d> CubeMarkers(int count, uint64_t seed) {
  return mimic::testing::MarkerCloud(count, seed, 450.0, 60.0);
}

// Each marker's pixel in every camera that sees it, moved by `noise_px` (a Gaussian per coordinate)
// when a generator is given; `seen(camera, marker)` hides markers, and `valid[camera]` false is a
// camera that delivered nothing.
std::vector<CameraBlobs> ProjectedBlobs(const std::vector<calib::CameraModel>& cameras,
                                        const std::vector<Eigen::Vector3d>& markers,
                                        const std::vector<bool>& valid = {},
                                        std::function<bool(size_t, size_t)> seen = {},
                                        std::mt19937_64* rng = nullptr,
                                        double noise_px = 0.0) {
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<CameraBlobs> blobs(cameras.size());
  for (size_t c = 0; c < cameras.size(); ++c) {
    blobs[c].valid = valid.empty() || valid[c];
    if (!blobs[c].valid) continue;
    for (size_t m = 0; m < markers.size(); ++m) {
      Eigen::Vector2d pixel;
      if ((seen && !seen(c, m)) || !cameras[c].Project(markers[m], &pixel) ||
          !cameras[c].intrinsics.Contains(pixel)) {
        continue;
      }
      Blob b;
      b.pixel = rng ? Eigen::Vector2d(pixel + Eigen::Vector2d(noise(*rng), noise(*rng))) : pixel;
      blobs[c].blobs.push_back(b);
    }
  }
  return blobs;
}

// 106 markers on a face-sized cap (about 160 x 220 mm, 20 mm apart) facing +x, near the cube's
// centre, moving as a head does: a slow sway and nod.
std::vector<Eigen::Vector3d> FaceMarkers() {
  std::vector<Eigen::Vector3d> markers;
  for (int row = 0; row < 11 && markers.size() < 106; ++row) {
    for (int col = 0; col < 10 && markers.size() < 106; ++col) {
      const double y = (col - 4.5) * 18.0 + (row % 2) * 9.0, z = (row - 5.0) * 20.0;
      const double x = 90.0 - (y * y) / 300.0 - (z * z) / 500.0;  // the face's curve
      markers.emplace_back(x, y, z);
    }
  }
  return markers;
}

MarkerScene MovingFace() {
  const std::vector<Eigen::Vector3d> rest = FaceMarkers();
  return [rest](int64_t time_ns, std::vector<Eigen::Vector3d>* out) {
    const double t = double(time_ns) * 1e-9;
    const Eigen::Matrix3d turn =
        Eigen::AngleAxisd(0.3 * std::sin(2.0 * t), Eigen::Vector3d::UnitZ()).toRotationMatrix() *
        Eigen::AngleAxisd(0.15 * std::sin(3.0 * t), Eigen::Vector3d::UnitY()).toRotationMatrix();
    const Eigen::Vector3d sway(0.0, 60.0 * std::sin(1.5 * t), 20.0 * std::sin(2.5 * t));
    out->clear();
    for (const Eigen::Vector3d& p : rest) out->push_back(turn * p + sway);
  };
}

SyntheticRigOptions Rig(MarkerScene scene, int64_t sets) {
  SyntheticRigOptions o;
  o.cameras = StandardCameraRing(4, 640, 480).value();
  o.sets = sets;
  o.markers = std::move(scene);
  o.image.noise_sigma_dn = 2.0;
  return o;
}

// Ground-truth markers a camera drew, away from any other drawn marker (merged blobs have no
// single truth).
std::vector<Eigen::Vector2d> IsolatedTruth(const SyntheticSetTruth::Camera& camera, double apart_px) {
  std::vector<Eigen::Vector2d> pixels;
  for (size_t i = 0; i < camera.markers.size(); ++i) {
    const SyntheticMarkerTruth& m = camera.markers[i];
    if (!m.drawn) continue;
    bool isolated = true;
    for (size_t j = 0; j < camera.markers.size(); ++j) {
      if (j != i && camera.markers[j].drawn && (camera.markers[j].pixel - m.pixel).norm() < apart_px)
        isolated = false;
    }
    if (isolated) pixels.push_back(m.pixel);
  }
  return pixels;
}

const Blob* Nearest(const std::vector<Blob>& blobs, const Eigen::Vector2d& pixel) {
  const Blob* best = nullptr;
  for (const Blob& b : blobs) {
    if (!best || (b.pixel - pixel).squaredNorm() < (best->pixel - pixel).squaredNorm()) best = &b;
  }
  return best;
}

double NearestTruthMm(const std::vector<Eigen::Vector3d>& truth, const Eigen::Vector3d& p) {
  double best = 1e300;
  for (const Eigen::Vector3d& q : truth) best = std::min(best, (q - p).norm());
  return best;
}

TEST(BlobDetector, FindsEveryIsolatedMarkerWithinAFewHundredthsOfAPixel) {
  const std::vector<Eigen::Vector3d> markers = CubeMarkers(60, 3);
  auto rig =
      SyntheticCameraRig::Create(Rig([&](int64_t, std::vector<Eigen::Vector3d>* out) { *out = markers; }, 1));
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  CameraFrameSet set;
  ASSERT_TRUE((*rig)->Next(&set, 0).value());
  BlobDetector detector;
  std::vector<double> errors;
  for (size_t c = 0; c < set.images.size(); ++c) {
    std::vector<Blob> blobs;
    ASSERT_TRUE(detector.Detect(set.images[c], {}, &blobs).ok());
    const std::vector<Eigen::Vector2d> truth = IsolatedTruth((*rig)->truth().cameras[c], 8.0);
    ASSERT_GT(truth.size(), 40u);
    for (const Eigen::Vector2d& t : truth) {
      const Blob* b = Nearest(blobs, t);
      ASSERT_NE(b, nullptr);
      errors.push_back((b->pixel - t).norm());
    }
  }
  EXPECT_LT(Median(errors), 0.05);
  EXPECT_LT(*std::max_element(errors.begin(), errors.end()), 0.25);
}

TEST(BlobDetector, TheMaskLearnedFromTheEmptySceneHidesReflectionsButNotMarkers) {
  std::vector<Eigen::Vector3d> markers = CubeMarkers(20, 5);
  bool empty = true;
  SyntheticRigOptions options = Rig(
      [&](int64_t, std::vector<Eigen::Vector3d>* out) { empty ? out->clear() : (void)(*out = markers); }, 0);
  options.reflections.assign(4, {{{100.0, 100.0}, 3.0, 250.0}, {{500.5, 300.25}, 2.0, 200.0}});
  auto rig = SyntheticCameraRig::Create(options);
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  CameraFrameSet set;
  BlobDetector detector;
  ReflectionMask mask;
  std::vector<Blob> blobs;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE((*rig)->Next(&set, 0).value());
    ASSERT_TRUE(detector.Detect(set.images[0], {}, &blobs).ok());
    EXPECT_EQ(blobs.size(), 2u);  // the reflections look like markers
    ASSERT_TRUE(mask.Learn(set.images[0], detector.options().threshold, 3).ok());
  }
  EXPECT_GT(mask.masked_pixels(), 20);
  EXPECT_LT(mask.masked_pixels(), 400);
  empty = false;
  ASSERT_TRUE((*rig)->Next(&set, 0).value());
  ASSERT_TRUE(detector.Detect(set.images[0], mask, &blobs).ok());
  for (const Blob& b : blobs) {
    EXPECT_GT((b.pixel - Eigen::Vector2d(100.0, 100.0)).norm(), 4.0);
    EXPECT_GT((b.pixel - Eigen::Vector2d(500.5, 300.25)).norm(), 4.0);
  }
  const std::vector<Eigen::Vector2d> truth = IsolatedTruth((*rig)->truth().cameras[0], 8.0);
  int found = 0;
  for (const Eigen::Vector2d& t : truth) {
    const Blob* b = Nearest(blobs, t);
    found += b && (b->pixel - t).norm() < 0.3;
  }
  EXPECT_GE(found, int(truth.size()) - 1);  // a marker may pass behind a masked reflection
}

TEST(BlobDetector, RejectsSpecksElongatedGlintsAndBadSizes) {
  CameraImage image;
  image.width = image.stride = 64;
  image.height = 48;
  image.pixels.assign(64 * 48, 10);
  image.valid = true;
  image.pixels[10 * 64 + 10] = 255;                               // a hot pixel
  for (int x = 20; x < 40; ++x) image.pixels[30 * 64 + x] = 200;  // a glint along an edge
  for (int y = 8; y < 13; ++y) {
    for (int x = 48; x < 53; ++x) image.pixels[size_t(y) * 64 + x] = 200;  // a marker
  }
  BlobDetector detector;
  std::vector<Blob> blobs;
  ASSERT_TRUE(detector.Detect(image, {}, &blobs).ok());
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].pixel.x(), 50.0, 1e-9);
  EXPECT_NEAR(blobs[0].pixel.y(), 10.0, 1e-9);
  EXPECT_EQ(detector.rejected_last(), 2);

  image.pixels.resize(10);
  EXPECT_FALSE(detector.Detect(image, {}, &blobs).ok());
  BlobDetectorOptions bad;
  bad.background = bad.threshold;
  EXPECT_FALSE(bad.Validate().ok());
}

// The accuracy case: 4 cameras, 640x480, 0.2 px noise on every centre, markers across a
// 1 m cube. Exact projections plus noise isolate the triangulation from the blob detector.
TEST(MultiViewTriangulator, MedianErrorUnderHalfAMillimetreWithPointTwoPixelNoise) {
  // Cameras 1.3 m from the cube's centre, where every point of it is in at least three views: the
  // error grows with the distance over the focal length (0.53 mm median at 1.5 m, 0.61 at 1.7 m).
  CameraRingOptions ring;
  ring.radius_mm = 1200.0;
  ring.height_mm = 600.0;
  const std::vector<calib::CameraModel> cameras = StandardCameraRing(4, 640, 480, ring).value();
  auto triangulator = MultiViewTriangulator::Create(cameras);
  ASSERT_TRUE(triangulator.ok()) << triangulator.status().ToString();
  std::mt19937_64 rng(11);
  std::vector<double> errors;
  int ghosts = 0;
  for (int frame = 0; frame < 10; ++frame) {
    const std::vector<Eigen::Vector3d> truth = CubeMarkers(106, 100 + uint64_t(frame));
    const std::vector<CameraBlobs> blobs = ProjectedBlobs(cameras, truth, {}, {}, &rng, 0.2);
    triangulator->Reset();  // new random markers: nothing to track
    MarkerFrame out;
    ASSERT_TRUE(triangulator->Triangulate(blobs, frame * 8'333'333, &out).ok());
    EXPECT_GE(out.points.size(), 100u);
    for (const MarkerPoint& p : out.points) {
      const double error = NearestTruthMm(truth, p.position_mm);
      ghosts += error > 5.0;
      errors.push_back(error);
      EXPECT_GE(std::popcount(unsigned(p.camera_mask)), 3);
      EXPECT_GE(p.residual_mm, 0.0);
    }
  }
  EXPECT_EQ(ghosts, 0);
  EXPECT_LT(Median(errors), 0.5);
  std::printf("3D error over %zu points: median %.3f mm, max %.3f mm\n",
              errors.size(),
              Median(errors),
              *std::max_element(errors.begin(), errors.end()));
}

// Close face markers from rendered, noisy images: every marker found, none invented, and after the
// first frame they come from tracking, not from fresh epipolar pairing.
TEST(CameraMarkerSource, TracksAMovingFaceFromRenderedImagesWithoutGhosts) {
  SyntheticRigOptions options = Rig(MovingFace(), 60);
  options.cameras = mimic::testing::FaceCameraArc(4, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  options.image.marker_diameter_mm = 4.0;  // face markers
  options.occlusion_probability = 0.05;
  auto rig = SyntheticCameraRig::Create(options);
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  SyntheticCameraRig* truth_source = rig->get();
  auto source = CameraMarkerSource::Create(std::move(rig.value()), options.cameras);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  MarkerFrame frame;
  std::vector<double> errors;
  int ghosts = 0, frames = 0;
  double found = 0.0, tracked = 0.0;
  while ((*source)->Next(&frame, 0).value()) {
    const SyntheticSetTruth& t = truth_source->truth();
    std::vector<Eigen::Vector3d> truth;
    for (const SyntheticMarkerTruth& m : t.cameras[0].markers) truth.push_back(m.world_mm);
    for (const MarkerPoint& p : frame.points) {
      const double error = NearestTruthMm(truth, p.position_mm);
      ghosts += error > 4.0;
      errors.push_back(error);
    }
    const TriangulationStats& stats = (*source)->Health().triangulation;
    if (frames > 0) tracked += double(stats.tracked) / std::max(1, stats.points);
    found += double(frame.points.size()) / double(truth.size());
    ++frames;
  }
  ASSERT_EQ(frames, 60);
  EXPECT_EQ(ghosts, 0);
  EXPECT_LT(Median(errors), 0.5);
  EXPECT_GT(found / frames, 0.97);  // occluded in two of four cameras, a new marker waits a frame
  EXPECT_GT(tracked / (frames - 1), 0.95);
  std::printf("face: %.1f%% of markers found, %.1f%% tracked, median error %.3f mm\n",
              100.0 * found / frames,
              100.0 * tracked / (frames - 1),
              Median(errors));
}

TEST(MultiViewTriangulator, KeepsTrackedMarkersThroughADroppedCameraAndTwoViews) {
  const std::vector<calib::CameraModel> cameras = StandardCameraRing(4, 640, 480).value();
  auto triangulator = MultiViewTriangulator::Create(cameras);
  ASSERT_TRUE(triangulator.ok());
  const std::vector<Eigen::Vector3d> truth = CubeMarkers(30, 7);
  auto blobs_of = [&](const std::vector<bool>& camera_valid) {
    return ProjectedBlobs(cameras, truth, camera_valid);
  };
  MarkerFrame out;
  ASSERT_TRUE(triangulator->Triangulate(blobs_of({true, true, true, true}), 0, &out).ok());
  EXPECT_EQ(out.points.size(), truth.size());
  // Two cameras gone: new markers could not be confirmed, tracked ones go on.
  ASSERT_TRUE(triangulator->Triangulate(blobs_of({true, false, true, false}), 8'333'333, &out).ok());
  EXPECT_EQ(out.points.size(), truth.size());
  EXPECT_EQ(triangulator->last_stats().tracked, int(truth.size()));
  for (const MarkerPoint& p : out.points) EXPECT_LT(NearestTruthMm(truth, p.position_mm), 1e-3);
  // After a reset two cameras cannot start a marker at once: an unconfirmed pair may be a ghost.
  triangulator->Reset();
  ASSERT_TRUE(triangulator->Triangulate(blobs_of({true, false, true, false}), 16'666'666, &out).ok());
  EXPECT_EQ(out.points.size(), 0u);
  EXPECT_GT(triangulator->last_stats().rejected_pairs, 0);
}

// Markers only two cameras see (the other two occluded) are born once their pair has lasted three
// frames with no other lasting pair on its blobs, and then tracked; none is a ghost.
TEST(MultiViewTriangulator, BirthsMarkersSeenByTwoCamerasOnlyOnceTheyLast) {
  const std::vector<calib::CameraModel> cameras = StandardCameraRing(4, 640, 480).value();
  const std::vector<Eigen::Vector3d> start = CubeMarkers(60, 21);
  constexpr size_t kHidden =
      12;  // markers 0 to 11: only cameras 0 and 1, neighbours 90 degrees apart, see them
  auto truth_at = [&](int frame) {
    std::vector<Eigen::Vector3d> truth = start;
    for (Eigen::Vector3d& p : truth) p += Eigen::Vector3d(1.5, -0.5, 1.0) * frame;  // 180 mm/s
    return truth;
  };
  auto blobs_at = [&](int frame) {
    return ProjectedBlobs(cameras, truth_at(frame), {}, [&](size_t camera, size_t marker) {
      return camera < 2 || marker >= kHidden;
    });
  };
  auto triangulator = MultiViewTriangulator::Create(cameras);
  ASSERT_TRUE(triangulator.ok());
  int ghosts = 0, two_view = 0;
  for (int frame = 0; frame < 6; ++frame) {
    MarkerFrame out;
    ASSERT_TRUE(triangulator->Triangulate(blobs_at(frame), frame * 8'333'333, &out).ok());
    const TriangulationStats& stats = triangulator->last_stats();
    two_view = 0;
    for (const MarkerPoint& p : out.points) {
      ghosts += NearestTruthMm(truth_at(frame), p.position_mm) > 1e-3;
      two_view += std::popcount(unsigned(p.camera_mask)) == 2;
    }
    EXPECT_EQ(out.points.size() - size_t(two_view), start.size() - kHidden) << "frame " << frame;
    if (frame < 2) {
      EXPECT_EQ(two_view, 0) << "frame " << frame;
    } else if (frame == 2) {
      EXPECT_EQ(stats.two_view_births, two_view);
    } else {
      EXPECT_EQ(stats.tracked, int(out.points.size())) << "frame " << frame;
    }
  }
  EXPECT_EQ(ghosts, 0);
  // A pair whose blob another marker's ray crosses within the gate stays ambiguous and waits.
  EXPECT_GE(two_view, int(kHidden * 3 / 4));
  std::printf("two views: %d of %zu markers seen by two cameras only born and tracked\n", two_view, kHidden);

  TriangulationOptions confirmed_only;
  confirmed_only.two_view_birth_frames = 0;
  auto never = MultiViewTriangulator::Create(cameras, confirmed_only);
  ASSERT_TRUE(never.ok());
  for (int frame = 0; frame < 6; ++frame) {
    MarkerFrame out;
    ASSERT_TRUE(never->Triangulate(blobs_at(frame), frame * 8'333'333, &out).ok());
    EXPECT_EQ(out.points.size(), start.size() - kHidden);
  }
}

// Two cameras alone, 0.2 px of noise: the markers of a random cloud are born from their pairs, the
// ghosts (two markers' rays crossing) never are.
TEST(MultiViewTriangulator, TwoCamerasAloneBirthNoGhosts) {
  std::vector<calib::CameraModel> cameras = StandardCameraRing(4, 640, 480).value();
  cameras.resize(2);
  auto triangulator = MultiViewTriangulator::Create(cameras);
  ASSERT_TRUE(triangulator.ok());
  const std::vector<Eigen::Vector3d> start = CubeMarkers(20, 23);
  std::mt19937_64 rng(5);
  int ghosts = 0;
  size_t found = 0;
  for (int frame = 0; frame < 8; ++frame) {
    std::vector<Eigen::Vector3d> truth = start;
    for (Eigen::Vector3d& p : truth) p += Eigen::Vector3d(-1.0, 2.0, 0.5) * frame;
    const std::vector<CameraBlobs> blobs = ProjectedBlobs(cameras, truth, {}, {}, &rng, 0.2);
    MarkerFrame out;
    ASSERT_TRUE(triangulator->Triangulate(blobs, frame * 8'333'333, &out).ok());
    for (const MarkerPoint& p : out.points) ghosts += NearestTruthMm(truth, p.position_mm) > 5.0;
    found = out.points.size();
  }
  EXPECT_EQ(ghosts, 0);
  EXPECT_GE(found, start.size() / 2);
  std::printf("two cameras alone: %zu of %zu markers\n", found, start.size());
}

TEST(MultiViewTriangulator, NamesWhatIsWrongWithTheSetUp) {
  std::vector<calib::CameraModel> cameras = StandardCameraRing(2, 640, 480).value();
  TriangulationOptions confirmed_only;
  confirmed_only.two_view_birth_frames = 0;
  auto two = MultiViewTriangulator::Create(cameras, confirmed_only);
  ASSERT_FALSE(two.ok());
  EXPECT_NE(two.status().message().find("min_views_new"), std::string::npos);
  EXPECT_TRUE(MultiViewTriangulator::Create(cameras).ok());  // two-view births start its markers
  TriangulationOptions pairs;
  pairs.min_views_new = 2;
  auto ok = MultiViewTriangulator::Create(cameras, pairs);
  ASSERT_TRUE(ok.ok());
  MarkerFrame out;
  EXPECT_FALSE(ok->Triangulate(std::vector<CameraBlobs>(3), 0, &out).ok());
  cameras[1].intrinsics.fx = 0.0;
  auto bad = MultiViewTriangulator::Create(cameras, pairs);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find(cameras[1].id), std::string::npos);
}

TEST(CameraMarkerSource, RefusesACalibrationOfOtherCameras) {
  SyntheticRigOptions options = Rig({}, 1);
  std::vector<calib::CameraModel> calibration = options.cameras;
  calibration[2].id = "usb-0000:00:14.0-2";
  auto rig = SyntheticCameraRig::Create(options);
  ASSERT_TRUE(rig.ok());
  auto source = CameraMarkerSource::Create(std::move(rig.value()), calibration);
  ASSERT_FALSE(source.ok());
  EXPECT_NE(source.status().message().find("usb-0000:00:14.0-2"), std::string::npos);
  EXPECT_NE(source.status().message().find("synthetic-2"), std::string::npos);
}

}  // namespace
}  // namespace mimic::capture
