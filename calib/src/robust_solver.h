// Internal machinery the board bundle adjustment and the wand refinement share: Ceres parameter
// blocks for poses and intrinsics, the camera projection as a templated functor piece, and the
// rounds of robust solving with an annealed Huber threshold and outlier dropping.
#pragma once

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "mimic/calib/bundle_adjustment.h"
#include "mimic/calib/camera_model.h"
#include "mimic/core/status.h"

namespace mimic::calib::internal {

// A rigid transform b_from_a as Ceres stores it: unit quaternion (w, x, y, z), then translation (mm).
using PoseBlock = std::array<double, 7>;
PoseBlock ToPoseBlock(const Eigen::Isometry3d& pose);
Eigen::Isometry3d FromPoseBlock(const PoseBlock& block);

// fx, fy, cx, cy (px), then k1, k2, p1, p2, k3, in the order CameraIntrinsics keeps them.
using IntrinsicsBlock = std::array<double, 9>;
IntrinsicsBlock ToIntrinsicsBlock(const CameraIntrinsics& intrinsics);
void FromIntrinsicsBlock(const IntrinsicsBlock& block, CameraIntrinsics* intrinsics);
// The entries of an intrinsics block that `refinement` holds fixed, ascending.
std::vector<int> HeldIntrinsics(const IntrinsicsRefinement& refinement);

// "camera 2 ('usb-1.3')", for messages.
std::string CameraName(std::span<const CameraModel> cameras, int index);

// point_b = pose (b_from_a) * point_a.
template <typename T>
void TransformPoint(const T* pose, const T* point, T* out) {
  ceres::UnitQuaternionRotatePoint(pose, point, out);
  out[0] += pose[4];
  out[1] += pose[5];
  out[2] += pose[6];
}

// Camera-frame point -> distorted pixel, exactly as CameraIntrinsics::Distort. False behind the
// camera, which makes Ceres reject the step that led there.
template <typename T>
bool ProjectToPixel(const T* intrinsics, const T* camera_point, T* pixel) {
  if (!(camera_point[2] > T(1e-9))) return false;
  const T x = camera_point[0] / camera_point[2], y = camera_point[1] / camera_point[2];
  const T& k1 = intrinsics[4];
  const T& k2 = intrinsics[5];
  const T& p1 = intrinsics[6];
  const T& p2 = intrinsics[7];
  const T& k3 = intrinsics[8];
  const T r2 = x * x + y * y;
  const T radial = T(1.0) + r2 * (k1 + r2 * (k2 + r2 * k3));
  const T xd = x * radial + T(2.0) * p1 * x * y + p2 * (r2 + T(2.0) * x * x);
  const T yd = y * radial + p1 * (r2 + T(2.0) * y * y) + T(2.0) * p2 * x * y;
  pixel[0] = intrinsics[0] * xd + intrinsics[2];
  pixel[1] = intrinsics[1] * yd + intrinsics[3];
  return true;
}

// The least-squares problem of a calibration, solved in rounds (RobustSchedule): every round
// builds a fresh ceres::Problem over the observations still active with that round's Huber
// threshold, so the cost functions and manifolds live here and the problems only borrow them.
// Each observation is one 2-vector of pixel residuals of one camera.
class RobustSolver {
 public:
  explicit RobustSolver(int camera_count) : camera_count_(camera_count) {}

  // `manifold` may be null (Euclidean); `eliminate` puts the block in the first Schur group (the
  // per-view and per-wand-frame blocks), which no two blocks of one residual may share.
  void AddBlock(double* values, ceres::Manifold* manifold, bool constant, bool eliminate);
  // Takes ownership of `cost`, whose residual is the reprojection error in pixels.
  void AddObservation(int camera, ceres::CostFunction* cost, std::vector<double*> blocks);
  // The manifold's lifetime is the solver's.
  ceres::Manifold* Own(std::unique_ptr<ceres::Manifold> manifold);

  // Solves and fills `report`; `what` prefixes error messages ("bundle adjustment").
  Status Solve(const RobustSchedule& schedule, const std::string& what, SolveReport* report);

  int observation_count() const { return int(observations_.size()); }
  bool active(int observation) const { return observations_[size_t(observation)].active; }
  // Reprojection error (px) at the current parameters; infinite where it cannot be evaluated.
  double Error(int observation) const;

 private:
  struct Block {
    double* values;
    ceres::Manifold* manifold;
    bool constant, eliminate;
  };
  struct Observation {
    int camera;
    std::unique_ptr<ceres::CostFunction> cost;
    std::vector<double*> blocks;
    bool active = true;
  };

  int camera_count_;
  std::vector<Block> blocks_;
  std::vector<Observation> observations_;
  std::vector<std::unique_ptr<ceres::Manifold>> manifolds_;
};

}  // namespace mimic::calib::internal
