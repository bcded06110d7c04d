// One camera's intrinsics from its views of the board: OpenCV's calibrateCamera with the five
// distortion coefficients, views that fit far worse than the rest dropped, view sets that cannot
// determine the lens rejected. The board's pose in each used view comes back too, as the starting
// point of the bundle adjustment.
#pragma once

#include <Eigen/Geometry>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/calib/board.h"
#include "mimic/calib/camera_model.h"
#include "mimic/calib/tag_detector.h"
#include "mimic/core/status.h"

namespace mimic::calib {

struct IntrinsicsOptions {
  int min_views = 3;             // usable views needed
  int min_points_per_view = 16;  // a view with fewer board points is not used (4 tags)
  // A view whose RMS exceeds this many times the median view RMS, and min_outlier_rms_px, is
  // dropped and the calibration run again (up to 5 rounds).
  double outlier_factor = 3.0;
  double min_outlier_rms_px = 0.5;
  // Some view must tilt the board at least this much (degrees between its normal and the optical
  // axis): fronto-parallel views cannot separate the focal length from the distance.
  double required_tilt_deg = 15.0;
  // The fitted focal lengths' standard deviation, relative, at most this (with the residual taken
  // as at least 0.1 px): the views must pin the lens down.
  double max_focal_uncertainty = 0.01;
  bool fix_k3 = false;  // k3 held at 0, for lenses too narrow to observe it

  Status Validate() const;
};

struct IntrinsicsView {
  bool used = false;
  std::string why_not;   // for a view not used: too few points, or its RMS against the median
  double rms_px = -1.0;  // reprojection RMS with the final intrinsics (used views) or when dropped
  Eigen::Isometry3d board_to_camera = Eigen::Isometry3d::Identity();  // mm; valid when used
};

struct IntrinsicsResult {
  CameraIntrinsics intrinsics;
  double rms_px = 0.0;   // over every point of the used views
  int observations = 0;  // points in the used views
  double max_tilt_deg = 0.0;
  double focal_uncertainty = 0.0;     // relative standard deviation of fx, fy (the larger)
  std::vector<IntrinsicsView> views;  // one per input view, same order
};

// `camera_id` names the camera in every error; `width` x `height` is its image size (px). Each
// view's pixels must lie in the image and its point ids on the board, once each.
Result<IntrinsicsResult> CalibrateIntrinsics(std::string_view camera_id,
                                             int width,
                                             int height,
                                             const BoardOptions& board,
                                             std::span<const BoardDetection> views,
                                             const IntrinsicsOptions& options = {});

}  // namespace mimic::calib
