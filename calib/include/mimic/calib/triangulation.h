// A 3D point from its views in several calibrated cameras: the one triangulation shared by the
// live cameras (capture's MultiViewTriangulator, which adds correspondence and view rejection on
// top) and the calibration's wand and floor markers.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <utility>

#include "mimic/calib/camera_model.h"

namespace mimic::calib {

// A point seen by camera `camera` (an index into the rig) at undistorted normalized image
// coordinates (x/z, y/z in the camera's frame).
struct RayView {
  int camera = 0;
  Eigen::Vector2d normalized = Eigen::Vector2d::Zero();
};

// DLT on the normalized coordinates, then Gauss-Newton on the reprojection error in pixels.
// Nothing for fewer than two views, a degenerate DLT or a point behind a camera. It does not judge
// the views: see ReprojectionErrorPx and WidestRayAngleDeg.
std::optional<Eigen::Vector3d> TriangulateRays(std::span<const CameraModel> cameras,
                                               std::span<const RayView> views);

// How far, in pixels at the camera's mean focal length, `point_mm` projects from `normalized`;
// infinity behind the camera.
double ReprojectionErrorPx(const CameraModel& camera,
                           const Eigen::Vector3d& point_mm,
                           const Eigen::Vector2d& normalized);

// The widest angle (0 to 90 degrees) between the lines of any two views' rays to `point_mm`: near
// 0, the rays carry no depth.
double WidestRayAngleDeg(std::span<const CameraModel> cameras,
                         std::span<const RayView> views,
                         const Eigen::Vector3d& point_mm);

// (camera index, distorted pixel).
using PixelObservation = std::pair<int, Eigen::Vector2d>;

// Undistorts the pixels and triangulates them; nothing also when the rays are closer to parallel
// than `min_ray_angle_deg`.
std::optional<Eigen::Vector3d> TriangulatePixels(std::span<const CameraModel> cameras,
                                                 std::span<const PixelObservation> observations,
                                                 double min_ray_angle_deg = 1.0);

}  // namespace mimic::calib
