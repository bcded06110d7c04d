// A calibrated camera: the pinhole with OpenCV's five-coefficient lens distortion (k1, k2, p1, p2,
// k3) and its pose in the capture volume. Pixel coordinates follow OpenCV: the centre of the
// top-left pixel is (0, 0). World units are millimetres, as everywhere in mimic.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>

namespace mimic::calib {

struct CameraIntrinsics {
  int width = 0, height = 0;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  std::array<double, 5> distortion{};  // k1, k2, p1, p2, k3

  // Normalized image-plane point (x/z, y/z) -> distorted pixel.
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  // Pixel -> normalized point: the distortion inverted by fixed-point iteration, then refined by
  // Gauss-Newton, so the round trip is exact to 1e-9 px across the image.
  Eigen::Vector2d Undistort(const Eigen::Vector2d& pixel) const;
  bool Contains(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < width - 0.5 && pixel.y() < height - 0.5;
  }
};

struct CameraModel {
  std::string id;  // the camera's stable identity (USB serial or port path), or a synthetic name
  CameraIntrinsics intrinsics;
  // World (capture volume, mm) -> camera frame (mm; x right, y down, z forward).
  Eigen::Isometry3d world_to_camera = Eigen::Isometry3d::Identity();

  Eigen::Vector3d Center() const { return world_to_camera.inverse().translation(); }
  // False behind the camera (z <= 0); the pixel may lie outside the image.
  bool Project(const Eigen::Vector3d& world_mm, Eigen::Vector2d* pixel) const;
  // The viewing ray of a pixel, as a unit direction in the world frame from Center().
  Eigen::Vector3d RayDirection(const Eigen::Vector2d& pixel) const;
  // 3x4 projection of normalized (undistorted) coordinates: [R | t].
  Eigen::Matrix<double, 3, 4> NormalizedProjection() const;
};

// A camera at `centre_mm` looking at `target_mm`, its image rows level (the world's z is up), as
// rigs are set up and as the synthetic rigs of the tests place their cameras.
CameraModel LookAt(std::string id,
                   const Eigen::Vector3d& centre_mm,
                   const Eigen::Vector3d& target_mm,
                   const CameraIntrinsics& intrinsics);

}  // namespace mimic::calib
