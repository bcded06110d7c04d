#include "mimic/calib/bundle_adjustment.h"

#include <ceres/autodiff_cost_function.h>

#include "robust_solver.h"

namespace mimic::calib {
namespace {

using internal::CameraName;

// One target point seen by one camera in one view: target -> world (view pose) -> camera -> pixel.
struct TargetPointResidual {
  TargetPointResidual(const Eigen::Vector3d& target_mm, const Eigen::Vector2d& pixel)
      : target_mm_(target_mm), pixel_(pixel) {}

  template <typename T>
  bool operator()(const T* target_to_world,
                  const T* world_to_camera,
                  const T* intrinsics,
                  T* residual) const {
    const T target[3] = {T(target_mm_.x()), T(target_mm_.y()), T(target_mm_.z())};
    T world[3], camera[3], pixel[2];
    internal::TransformPoint(target_to_world, target, world);
    internal::TransformPoint(world_to_camera, world, camera);
    if (!internal::ProjectToPixel(intrinsics, camera, pixel)) return false;
    residual[0] = pixel[0] - T(pixel_.x());
    residual[1] = pixel[1] - T(pixel_.y());
    return true;
  }

  Eigen::Vector3d target_mm_;
  Eigen::Vector2d pixel_;
};

}  // namespace

Result<BundleAdjustmentResult> BundleAdjust(std::span<const CameraModel> cameras,
                                            std::span<const TargetView> views,
                                            const std::map<int, Eigen::Isometry3d>& target_to_world,
                                            const BundleAdjustmentOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  const int n = int(cameras.size());
  if (n == 0) return InvalidArgument("bundle adjustment: no cameras");
  std::vector<int> views_per_camera(size_t(n), 0);
  for (const TargetView& v : views) {
    if (v.camera < 0 || v.camera >= n) {
      return InvalidArgument("bundle adjustment: target view " + std::to_string(v.view) + " names camera " +
                             std::to_string(v.camera) + " outside the " + std::to_string(n) + " cameras");
    }
    if (v.target_mm.size() != v.pixels.size()) {
      return InvalidArgument("bundle adjustment: target view " + std::to_string(v.view) + " of " +
                             CameraName(cameras, v.camera) + ": point and pixel counts differ");
    }
    for (size_t i = 0; i < v.pixels.size(); ++i) {
      if (!v.pixels[i].allFinite() || !v.target_mm[i].allFinite()) {
        return InvalidArgument("bundle adjustment: target view " + std::to_string(v.view) + " of " +
                               CameraName(cameras, v.camera) + ": point " + std::to_string(i) +
                               " is not finite");
      }
    }
    if (!target_to_world.count(v.view)) {
      return InvalidArgument("bundle adjustment: target view " + std::to_string(v.view) +
                             " has no start pose");
    }
    ++views_per_camera[size_t(v.camera)];
  }
  // A camera with something to refine must see the target.
  auto is_free = [&](int c) { return options.intrinsics.any() || (options.refine_poses && c != 0); };
  for (int c = 0; c < n; ++c) {
    if (is_free(c) && views_per_camera[size_t(c)] == 0) {
      return FailedPrecondition("bundle adjustment: " + CameraName(cameras, c) + " has no target view");
    }
  }

  std::vector<internal::PoseBlock> camera_poses(cameras.size());
  std::vector<internal::IntrinsicsBlock> intrinsics(cameras.size());
  for (int c = 0; c < n; ++c) {
    camera_poses[size_t(c)] = internal::ToPoseBlock(cameras[size_t(c)].world_to_camera);
    intrinsics[size_t(c)] = internal::ToIntrinsicsBlock(cameras[size_t(c)].intrinsics);
  }
  std::map<int, internal::PoseBlock> view_poses;
  for (const auto& [view, pose] : target_to_world) view_poses[view] = internal::ToPoseBlock(pose);

  internal::RobustSolver solver(n);
  ceres::Manifold* pose_manifold = solver.Own(
      std::make_unique<ceres::ProductManifold<ceres::QuaternionManifold, ceres::EuclideanManifold<3>>>());
  const std::vector<int> held = internal::HeldIntrinsics(options.intrinsics);
  ceres::Manifold* intrinsics_manifold = held.empty() || !options.intrinsics.any()
                                             ? nullptr
                                             : solver.Own(std::make_unique<ceres::SubsetManifold>(9, held));
  for (int c = 0; c < n; ++c) {
    // Camera 0's pose is the gauge: it defines the world frame.
    solver.AddBlock(camera_poses[size_t(c)].data(), pose_manifold, c == 0 || !options.refine_poses, false);
    solver.AddBlock(intrinsics[size_t(c)].data(), intrinsics_manifold, !options.intrinsics.any(), false);
  }
  for (auto& [view, block] : view_poses) solver.AddBlock(block.data(), pose_manifold, false, true);
  for (const TargetView& v : views) {
    double* view_block = view_poses[v.view].data();
    for (size_t i = 0; i < v.pixels.size(); ++i) {
      solver.AddObservation(
          v.camera,
          new ceres::AutoDiffCostFunction<TargetPointResidual, 2, 7, 7, 9>(
              new TargetPointResidual(v.target_mm[i], v.pixels[i])),
          {view_block, camera_poses[size_t(v.camera)].data(), intrinsics[size_t(v.camera)].data()});
    }
  }

  BundleAdjustmentResult result;
  MIMIC_RETURN_IF_ERROR(solver.Solve(options.schedule, "bundle adjustment", &result.report));
  for (int c = 0; c < n; ++c) {
    if (is_free(c) && result.report.cameras[size_t(c)].observations == 0) {
      return FailedPrecondition("bundle adjustment: every target point of " + CameraName(cameras, c) +
                                " was rejected as an outlier");
    }
  }
  result.cameras.assign(cameras.begin(), cameras.end());
  for (int c = 0; c < n; ++c) {
    result.cameras[size_t(c)].world_to_camera = internal::FromPoseBlock(camera_poses[size_t(c)]);
    internal::FromIntrinsicsBlock(intrinsics[size_t(c)], &result.cameras[size_t(c)].intrinsics);
  }
  for (const auto& [view, block] : view_poses) result.target_to_world[view] = internal::FromPoseBlock(block);
  return result;
}

Result<BundleAdjustmentResult> CalibrateExtrinsics(std::span<const CameraModel> cameras,
                                                   std::span<const TargetView> views,
                                                   const BundleAdjustmentOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  auto poses = EstimateTargetPoses(cameras, views);
  if (!poses.ok()) return poses.status();
  auto initial = EstimateInitialExtrinsics(cameras, *poses);
  if (!initial.ok()) return initial.status();
  return BundleAdjust(initial->cameras, views, initial->target_to_world, options);
}

}  // namespace mimic::calib
