// Synthetic calibration scenes for the calib tests and benchmarks: VGA cameras around a 1 m cube
// (floor at z = 0, z up, mm), a planar target of known points in random poses, and a three-marker
// wand waved through the cube, all projected through the true cameras (CameraModel::Project) with
// Gaussian pixel noise.
#pragma once

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "mimic/calib/camera_model.h"
#include "mimic/calib/extrinsics.h"
#include "mimic/calib/wand.h"

namespace mimic::calib::testing {

// 640x480 with a 60 degree horizontal field of view and a mild barrel lens.
inline CameraIntrinsics VgaIntrinsics() {
  CameraIntrinsics in;
  in.width = 640;
  in.height = 480;
  in.fx = in.fy = 320.0 / std::tan(30.0 * std::numbers::pi / 180.0);
  in.cx = 319.5;
  in.cy = 239.5;
  in.distortion = {-0.08, 0.03, 0.0005, -0.0003, 0.0};
  return in;
}

// `count` cameras on a circle of `radius` around the cube (about 1.3 m from its centre by default,
// as cameras stand around a face), heights alternating 200 mm about `height`, all looking at the
// cube's centre (0, 0, 500).
inline std::vector<CameraModel> RingRig(int count, double radius_mm = 1200.0, double height_mm = 1100.0) {
  std::vector<CameraModel> cameras;
  for (int i = 0; i < count; ++i) {
    const double azimuth = 2.0 * std::numbers::pi * i / count + std::numbers::pi / 4.0;
    const Eigen::Vector3d centre(
        radius_mm * std::cos(azimuth), radius_mm * std::sin(azimuth), height_mm + (i % 2 ? 200.0 : -200.0));
    cameras.push_back(LookAt("cam" + std::to_string(i), centre, {0.0, 0.0, 500.0}, VgaIntrinsics()));
  }
  return cameras;
}

// The cameras in the frame of camera `index`, the world a calibration from target views lives in.
inline std::vector<CameraModel> InCameraFrame(std::vector<CameraModel> cameras, size_t index) {
  const Eigen::Isometry3d world_from_camera = cameras[index].world_to_camera.inverse();
  for (auto& c : cameras) c.world_to_camera = c.world_to_camera * world_from_camera;
  return cameras;
}

// The largest camera-centre error (mm) once the estimated centres are rigidly aligned to the true
// ones (Kabsch): the error of the rig's own geometry, apart from where its world frame sits.
inline double AlignedCentreErrorMm(const std::vector<CameraModel>& truth,
                                   const std::vector<CameraModel>& got) {
  Eigen::Vector3d mean_got = Eigen::Vector3d::Zero(), mean_truth = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < truth.size(); ++i) {
    mean_got += got[i].Center() / double(truth.size());
    mean_truth += truth[i].Center() / double(truth.size());
  }
  Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < truth.size(); ++i) {
    cross += (got[i].Center() - mean_got) * (truth[i].Center() - mean_truth).transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d v = svd.matrixV();
  if ((v * svd.matrixU().transpose()).determinant() < 0.0) v.col(2) *= -1.0;
  const Eigen::Matrix3d r = v * svd.matrixU().transpose();
  double worst = 0.0;
  for (size_t i = 0; i < truth.size(); ++i) {
    worst = std::max(worst, (r * (got[i].Center() - mean_got) + mean_truth - truth[i].Center()).norm());
  }
  return worst;
}

// A planar grid of points in the target's frame (z = 0), like the corners of a tag board.
inline std::vector<Eigen::Vector3d> GridTarget(int columns = 12, int rows = 12, double spacing_mm = 36.0) {
  std::vector<Eigen::Vector3d> points;
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < columns; ++i) points.emplace_back(i * spacing_mm, j * spacing_mm, 0.0);
  }
  return points;
}

inline double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / std::numbers::pi;
}

// A random unit vector between `min_deg` and `max_deg` away from `axis`.
inline Eigen::Vector3d Jitter(const Eigen::Vector3d& axis,
                              double min_deg,
                              double max_deg,
                              std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), unit(0.0, 1.0);
  const Eigen::Vector3d about = axis.cross(Eigen::Vector3d(u(rng), u(rng), u(rng))).normalized();
  const double angle = (min_deg + (max_deg - min_deg) * unit(rng)) * std::numbers::pi / 180.0;
  return Eigen::AngleAxisd(angle, about) * axis;
}

// What `camera` sees of the target in pose `target_to_world`: every point inside the image and the
// target's front (its -z side) within `max_angle_deg` of the camera, else nothing.
inline bool SeeTarget(const CameraModel& camera,
                      const Eigen::Isometry3d& target_to_world,
                      const std::vector<Eigen::Vector3d>& target_mm,
                      double max_angle_deg,
                      double noise_px,
                      std::mt19937_64& rng,
                      std::vector<Eigen::Vector2d>* pixels) {
  const Eigen::Vector3d front = -target_to_world.linear().col(2);
  const Eigen::Vector3d to_camera = (camera.Center() - target_to_world.translation()).normalized();
  if (front.dot(to_camera) < std::cos(max_angle_deg * std::numbers::pi / 180.0)) return false;
  std::normal_distribution<double> noise(0.0, noise_px);
  pixels->clear();
  for (const auto& p : target_mm) {
    Eigen::Vector2d pixel;
    if (!camera.Project(target_to_world * p, &pixel)) return false;
    if (pixel.x() < 2.0 || pixel.y() < 2.0 || pixel.x() > camera.intrinsics.width - 3.0 ||
        pixel.y() > camera.intrinsics.height - 3.0) {
      return false;
    }
    pixels->push_back(pixel + Eigen::Vector2d(noise(rng), noise(rng)));
  }
  return true;
}

struct BoardSceneOptions {
  int views = 30;        // seen by two cameras or more, in the cube
  int close_views = 15;  // per camera: the target held close to it, anywhere in its image
  double close_mm_min = 500.0, close_mm_max = 900.0;  // distance from the camera
  double close_tilt_deg_min = 20.0,
         close_tilt_deg_max = 50.0;  // away from facing it: tilt shows the focal length
  double noise_px = 0.2;
  double max_angle_deg = 70.0;
  uint64_t seed = 1;
};

struct BoardScene {
  std::vector<Eigen::Vector3d> target_mm;
  std::vector<Eigen::Isometry3d> target_to_world;  // per view number
  std::vector<TargetView> views;
};

// A target pose centred at `centre`, its front turned to `front`, at a random angle in its plane.
inline Eigen::Isometry3d TargetPoseFacing(const Eigen::Vector3d& centre,
                                          const Eigen::Vector3d& front,
                                          const Eigen::Vector3d& centroid,
                                          std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d z = -front;
  const Eigen::Vector3d x = Eigen::AngleAxisd(std::numbers::pi * u(rng), z) * z.unitOrthogonal();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear().col(0) = x;
  pose.linear().col(1) = z.cross(x);
  pose.linear().col(2) = z;
  pose.translation() = centre - pose.linear() * centroid;
  return pose;
}

// The views a board session gives: poses in the cube, each facing between a random camera and a
// neighbour of it (so that at least two cameras see it), tilted up to 20 degrees; and poses held
// close to each camera anywhere in its image, tilted 20 to 50 degrees, which pin its lens down (the
// views a per-camera intrinsic calibration uses). The target turns at random in its plane.
inline BoardScene MakeBoardScene(const std::vector<CameraModel>& cameras, const BoardSceneOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, int(cameras.size()) - 1);
  BoardScene scene;
  scene.target_mm = GridTarget();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : scene.target_mm) centroid += p / double(scene.target_mm.size());
  const int n = int(cameras.size());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int total = o.views + n * o.close_views;
  while (int(scene.target_to_world.size()) < total) {
    const bool shared = int(scene.target_to_world.size()) < o.views;
    Eigen::Isometry3d pose;
    const int near_index = shared ? -1 : (int(scene.target_to_world.size()) - o.views) / o.close_views;
    if (shared) {
      const Eigen::Vector3d centre(300.0 * u(rng), 300.0 * u(rng), 500.0 + 300.0 * u(rng));
      const int a = pick(rng);
      const int b = (a + (u(rng) > 0.0 ? 1 : n - 1)) % n;
      const Eigen::Vector3d front = Jitter(((cameras[size_t(a)].Center() - centre).normalized() +
                                            (cameras[size_t(b)].Center() - centre).normalized())
                                               .normalized(),
                                           0.0,
                                           20.0,
                                           rng);
      pose = TargetPoseFacing(centre, front, centroid, rng);
    } else {
      const CameraModel& near = cameras[size_t(near_index)];
      const Eigen::Vector2d pixel(near.intrinsics.width * (0.15 + 0.7 * unit(rng)),
                                  near.intrinsics.height * (0.15 + 0.7 * unit(rng)));
      const double distance = o.close_mm_min + (o.close_mm_max - o.close_mm_min) * unit(rng);
      const Eigen::Vector3d centre = near.Center() + distance * near.RayDirection(pixel);
      const Eigen::Vector3d front =
          Jitter((near.Center() - centre).normalized(), o.close_tilt_deg_min, o.close_tilt_deg_max, rng);
      pose = TargetPoseFacing(centre, front, centroid, rng);
    }
    std::vector<TargetView> seen;
    const int view = int(scene.target_to_world.size());
    for (int c = 0; c < n; ++c) {
      TargetView v;
      v.camera = c;
      v.view = view;
      if (!SeeTarget(cameras[size_t(c)], pose, scene.target_mm, o.max_angle_deg, o.noise_px, rng, &v.pixels))
        continue;
      v.target_mm = scene.target_mm;
      seen.push_back(std::move(v));
    }
    const bool near_sees =
        std::any_of(seen.begin(), seen.end(), [&](const TargetView& v) { return v.camera == near_index; });
    if (shared ? seen.size() < 2 : !near_sees) continue;
    scene.target_to_world.push_back(pose);
    scene.views.insert(scene.views.end(), seen.begin(), seen.end());
  }
  return scene;
}

struct WandWaveOptions {
  int frames = 300;
  std::array<double, 3> marker_mm = {0.0, 100.0, 250.0};
  double noise_px = 0.2;
  double extra_blob_share = 0.03;    // camera-frames that also see a stray reflection
  double missing_blob_share = 0.03;  // camera-frames that lose a marker
  uint64_t seed = 2;
};

// The wand at random positions and directions in the cube; each camera's blobs shuffled.
inline std::vector<WandSighting> MakeWandWave(const std::vector<CameraModel>& cameras,
                                              const WandWaveOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), share(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, o.noise_px);
  std::vector<WandSighting> sightings;
  for (int frame = 0; frame < o.frames; ++frame) {
    const Eigen::Vector3d centre(400.0 * u(rng), 400.0 * u(rng), 500.0 + 400.0 * u(rng));
    const Eigen::Vector3d direction = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const double mid = (o.marker_mm[0] + o.marker_mm[1] + o.marker_mm[2]) / 3.0;
    for (size_t c = 0; c < cameras.size(); ++c) {
      WandSighting s;
      s.frame = frame;
      s.camera = int(c);
      bool visible = true;
      for (double offset : o.marker_mm) {
        Eigen::Vector2d pixel;
        visible = visible && cameras[c].Project(centre + (offset - mid) * direction, &pixel) &&
                  cameras[c].intrinsics.Contains(pixel);
        if (visible) s.blobs.push_back(pixel + Eigen::Vector2d(noise(rng), noise(rng)));
      }
      if (!visible) continue;
      const double r = share(rng);
      if (r < o.extra_blob_share) {
        s.blobs.emplace_back(320.0 + 300.0 * u(rng), 240.0 + 220.0 * u(rng));
      } else if (r < o.extra_blob_share + o.missing_blob_share) {
        s.blobs.pop_back();
      }
      std::shuffle(s.blobs.begin(), s.blobs.end(), rng);
      sightings.push_back(std::move(s));
    }
  }
  return sightings;
}

}  // namespace mimic::calib::testing
