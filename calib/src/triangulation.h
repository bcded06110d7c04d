// Internal: a point from its pixels in several calibrated cameras, for the wand and floor markers.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <utility>

#include "mimic/calib/camera_model.h"

namespace mimic::calib::internal {

// (camera index, distorted pixel).
using PixelObservation = std::pair<int, Eigen::Vector2d>;

// DLT on undistorted normalized coordinates, then Gauss-Newton on the pixel reprojection error.
// Nothing for fewer than two cameras, near-parallel rays or a point behind a camera.
std::optional<Eigen::Vector3d> TriangulatePixels(std::span<const CameraModel> cameras,
                                                 std::span<const PixelObservation> observations);

}  // namespace mimic::calib::internal
