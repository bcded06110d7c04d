// The world frame of a calibrated rig: origin and axes on the floor, z up, millimetres. A
// calibration first lives in camera 0's frame; these set the axes from a target lying on the floor
// or from three floor markers placed as an L-frame, and move every camera pose into them.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>
#include <vector>

#include "mimic/calib/camera_model.h"
#include "mimic/core/status.h"

namespace mimic::calib {

// floor_from_world: the current world frame (mm) -> the floor frame (mm, z up).
//
// From a target (board) lying flat on the floor: the origin is the target's origin, x its x axis,
// z the plane's normal on the cameras' side (up) and y = z x x. For a board whose frame has z into
// the board (the AprilTag and OpenCV convention) lying face up, y is the board's -y. The floor lies
// `thickness_mm` below the target's surface. An error when the cameras are not all on one side.
Result<Eigen::Isometry3d> FloorFromTarget(const Eigen::Isometry3d& target_to_world,
                                          std::span<const CameraModel> cameras,
                                          double thickness_mm = 0.0);

struct FloorMarkerOptions {
  double marker_height_mm = 0.0;    // the markers' centres above the floor (half a marker, plus a base)
  double min_separation_mm = 50.0;  // the x and xy-plane markers' least distance from the origin's line

  Status Validate() const;
};

// An L-frame's markers in the current world frame (mm).
struct FloorMarkers {
  Eigen::Vector3d origin;
  Eigen::Vector3d x_axis;    // a point on +x
  Eigen::Vector3d xy_plane;  // a point in the floor on the +y side
};

// z = x x (xy_plane - origin), so the markers fix the handedness; an error when that puts the
// cameras below the floor (the x and xy-plane markers swapped), or the markers are too close or
// collinear.
Result<Eigen::Isometry3d> FloorFromMarkers(const FloorMarkers& markers,
                                           std::span<const CameraModel> cameras,
                                           const FloorMarkerOptions& options);

// One camera's pixel of a floor marker.
struct MarkerSighting {
  int camera = 0;
  Eigen::Vector2d pixel;
};
struct FloorMarkerSightings {
  std::vector<MarkerSighting> origin, x_axis, xy_plane;
};

// The markers triangulated from their pixels (two cameras or more each), then FloorFromMarkers.
Result<Eigen::Isometry3d> FloorFromMarkerSightings(const FloorMarkerSightings& sightings,
                                                   std::span<const CameraModel> cameras,
                                                   const FloorMarkerOptions& options);

// Moves every camera into the new world frame.
void ApplyWorldFrame(const Eigen::Isometry3d& new_from_old, std::span<CameraModel> cameras);

}  // namespace mimic::calib
