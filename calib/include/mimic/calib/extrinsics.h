// The starting point of a multi-camera calibration: each camera's pose relative to camera 0 from
// views of a rigid target (an AprilTag board) that several cameras saw at the same instant. The
// inputs are plain points and pixels, so nothing here depends on the tag detector.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <map>
#include <span>
#include <vector>

#include "mimic/calib/camera_model.h"
#include "mimic/core/status.h"

namespace mimic::calib {

// One camera's sighting of the target in one view. A view is one pose of the target: every camera
// that saw it at the same instant shares the view number.
struct TargetView {
  int camera = 0;                          // index into the rig's cameras
  int view = 0;                            // any number, the same across cameras for one pose
  std::vector<Eigen::Vector3d> target_mm;  // the target's known points in its own frame (mm)
  std::vector<Eigen::Vector2d> pixels;     // where the camera saw them (px), same order
};

// The target's pose in one camera for one view (perspective-n-point with that camera's intrinsics).
struct TargetPose {
  int camera = 0;
  int view = 0;
  Eigen::Isometry3d target_to_camera = Eigen::Isometry3d::Identity();  // mm
  int points = 0;
  double rms_px = 0.0;  // reprojection RMS of the pose
};

// Every view's target pose in its camera: OpenCV's IPPE for planar targets (else SQPnP), refined by
// Levenberg-Marquardt. An error names the camera and view: too few points (under 4), collinear
// points, sizes that differ, a camera index outside `cameras`.
Result<std::vector<TargetPose>> EstimateTargetPoses(std::span<const CameraModel> cameras,
                                                    std::span<const TargetView> views);

struct InitialExtrinsics {
  // The input cameras with world_to_camera set; the world frame is camera 0's.
  std::vector<CameraModel> cameras;
  std::map<int, Eigen::Isometry3d> target_to_world;  // per view number
  // The spanning tree the poses were chained along: each camera's parent (-1 for camera 0) and the
  // number of views it shares with it.
  std::vector<int> parent;
  std::vector<int> shared_views;
};

// Builds the camera graph (an edge's weight is the number of views two cameras share), takes the
// spanning tree from camera 0 that keeps the most shared views, and chains the relative poses along
// it, each a robust average over the shared views (the medoid, then the mean of the samples near
// it). A camera the tree does not reach is an error naming it: the view set is degenerate.
Result<InitialExtrinsics> EstimateInitialExtrinsics(std::span<const CameraModel> cameras,
                                                    std::span<const TargetPose> poses);

}  // namespace mimic::calib
