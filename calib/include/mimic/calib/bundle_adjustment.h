// Multi-camera bundle adjustment from target views: every camera's pose and (optionally) its
// intrinsics, and every view's target pose, refined together by Ceres over the reprojection errors
// of all target points. Camera 0's pose is held (the gauge); the scale comes from the target's
// millimetre geometry. Ceres stays inside the library.
#pragma once

#include <map>
#include <span>
#include <vector>

#include "mimic/calib/camera_model.h"
#include "mimic/calib/extrinsics.h"
#include "mimic/core/status.h"

namespace mimic::calib {

// Which intrinsics a solve may change; the rest stay as given (held through a subset manifold).
struct IntrinsicsRefinement {
  bool focal = true;            // fx, fy
  bool principal_point = true;  // cx, cy
  bool radial = true;           // k1, k2
  // p1, p2 are small in marker lenses and trade against the principal point, and k3 is poorly
  // constrained unless the target reaches the image corners: both stay as the per-camera
  // calibration found them unless asked.
  bool tangential = false;
  bool k3 = false;

  static IntrinsicsRefinement None() { return {false, false, false, false, false}; }
  bool any() const { return focal || principal_point || radial || tangential || k3; }
};

// Rounds of robust least squares. Round r uses a Huber loss with threshold huber_px[r]; before
// every round after the first, observations whose reprojection error exceeds
// outlier_factor * huber_px[r] are dropped for good. A falling threshold lets the first rounds pull
// a rough start in while blunders cannot dominate, and the last ones fit the inliers tightly. A
// round is skipped when it would solve the same problem again: nothing dropped and every residual
// already inside its threshold.
struct RobustSchedule {
  std::vector<double> huber_px = {15.0, 8.0, 4.0, 2.0};  // px, one entry a round, each > 0
  double outlier_factor = 1.5;                           // > 0
  int max_iterations = 100;                              // Levenberg-Marquardt iterations a round
  double function_tolerance = 1e-8;                      // relative cost change that ends a round

  Status Validate() const;
};

struct BundleAdjustmentOptions {
  IntrinsicsRefinement intrinsics;
  // false: every camera pose is held too and only the targets move, as when a calibrated rig
  // locates a board (the one lying on the floor) from all the cameras that see it.
  bool refine_poses = true;
  RobustSchedule schedule;

  Status Validate() const { return schedule.Validate(); }
};

// One camera's fit after a solve.
struct CameraFit {
  int observations = 0;  // points the final round used
  int rejected = 0;      // dropped as outliers (or unprojectable from the start)
  double rms_px = 0.0;   // reprojection RMS over the used points
};

struct SolveReport {
  std::vector<CameraFit> cameras;  // same order as the cameras
  double rms_px = 0.0;             // over every used point
  int observations = 0;
  int rejected = 0;
  int rounds = 0;          // rounds solved (skipped ones not counted)
  int iterations = 0;      // Levenberg-Marquardt iterations over all rounds
  double seconds = 0.0;    // wall time of the whole solve (building and solving every round)
  bool converged = false;  // the last round met a tolerance rather than its iteration limit
};

struct BundleAdjustmentResult {
  std::vector<CameraModel> cameras;                  // refined; world frame = camera 0's input pose
  std::map<int, Eigen::Isometry3d> target_to_world;  // refined, per view number
  SolveReport report;
};

// Refines `cameras` (their poses and intrinsics as the start) and the views' target poses. Every
// view number in `views` needs a start in `target_to_world`, every camera with something to refine
// needs at least one view; errors name the camera or view. Solved with DENSE_SCHUR on one thread
// (SPARSE_SCHUR beyond 50 cameras), the view poses eliminated first.
Result<BundleAdjustmentResult> BundleAdjust(std::span<const CameraModel> cameras,
                                            std::span<const TargetView> views,
                                            const std::map<int, Eigen::Isometry3d>& target_to_world,
                                            const BundleAdjustmentOptions& options);

// The whole board-based extrinsic calibration: target poses by PnP, the initial extrinsics along
// the camera graph's spanning tree, then BundleAdjust. `cameras` carry the per-camera intrinsics.
Result<BundleAdjustmentResult> CalibrateExtrinsics(std::span<const CameraModel> cameras,
                                                   std::span<const TargetView> views,
                                                   const BundleAdjustmentOptions& options);

}  // namespace mimic::calib
