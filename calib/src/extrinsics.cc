#include "mimic/calib/extrinsics.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <set>

#include "robust_solver.h"

namespace mimic::calib {
namespace {

using internal::CameraName;

std::string ViewName(std::span<const CameraModel> cameras, int camera, int view) {
  return "target view " + std::to_string(view) + " of " + CameraName(cameras, camera);
}

Status CheckView(std::span<const CameraModel> cameras, const TargetView& v) {
  if (v.camera < 0 || size_t(v.camera) >= cameras.size()) {
    return InvalidArgument("target view " + std::to_string(v.view) + ": camera index " +
                           std::to_string(v.camera) + " outside the " + std::to_string(cameras.size()) +
                           " cameras");
  }
  if (v.target_mm.size() != v.pixels.size()) {
    return InvalidArgument(ViewName(cameras, v.camera, v.view) + ": " + std::to_string(v.target_mm.size()) +
                           " target points but " + std::to_string(v.pixels.size()) + " pixels");
  }
  if (v.target_mm.size() < 4) {
    return InvalidArgument(ViewName(cameras, v.camera, v.view) + ": " + std::to_string(v.target_mm.size()) +
                           " points; a pose needs at least 4");
  }
  for (size_t i = 0; i < v.pixels.size(); ++i) {
    if (!v.pixels[i].allFinite() || !v.target_mm[i].allFinite()) {
      return InvalidArgument(ViewName(cameras, v.camera, v.view) + ": point " + std::to_string(i) +
                             " is not finite");
    }
  }
  return Status::Ok();
}

// Eigenvalues of the points' scatter, ascending: the smallest tells planar targets, the middle one
// collinear ones.
Eigen::Vector3d ScatterEigenvalues(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= double(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter / double(points.size())).eigenvalues();
}

Result<TargetPose> SolvePnp(std::span<const CameraModel> cameras, const TargetView& v) {
  const CameraIntrinsics& in = cameras[size_t(v.camera)].intrinsics;
  const Eigen::Vector3d spread = ScatterEigenvalues(v.target_mm);
  if (!(spread[1] > 1e-6 * spread[2])) {
    return InvalidArgument(ViewName(cameras, v.camera, v.view) + ": the target points are collinear");
  }
  const bool planar = spread[0] < 1e-9 * spread[2];
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (size_t i = 0; i < v.pixels.size(); ++i) {
    object.emplace_back(v.target_mm[i].x(), v.target_mm[i].y(), v.target_mm[i].z());
    image.emplace_back(v.pixels[i].x(), v.pixels[i].y());
  }
  const cv::Matx33d k(in.fx, 0.0, in.cx, 0.0, in.fy, in.cy, 0.0, 0.0, 1.0);
  const auto& d = in.distortion;
  const cv::Matx<double, 1, 5> dist(d[0], d[1], d[2], d[3], d[4]);
  cv::Mat rvec, tvec;
  try {
    if (!cv::solvePnP(
            object, image, k, dist, rvec, tvec, false, planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_SQPNP)) {
      return FailedPrecondition(ViewName(cameras, v.camera, v.view) + ": no target pose fits the points");
    }
    cv::solvePnPRefineLM(object, image, k, dist, rvec, tvec);
  } catch (const cv::Exception& e) {
    return FailedPrecondition(ViewName(cameras, v.camera, v.view) + ": pose estimation failed: " + e.what());
  }
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  TargetPose pose;
  pose.camera = v.camera;
  pose.view = v.view;
  pose.points = int(v.pixels.size());
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) pose.target_to_camera.linear()(i, j) = r(i, j);
    pose.target_to_camera.translation()[i] = tvec.at<double>(i);
  }
  double sum_squared = 0.0;
  for (size_t i = 0; i < v.pixels.size(); ++i) {
    const Eigen::Vector3d c = pose.target_to_camera * v.target_mm[i];
    if (!(c.z() > 0.0)) {
      return FailedPrecondition(ViewName(cameras, v.camera, v.view) + ": the pose puts point " +
                                std::to_string(i) + " behind the camera");
    }
    sum_squared += (in.Distort(c.head<2>() / c.z()) - v.pixels[i]).squaredNorm();
  }
  pose.rms_px = std::sqrt(sum_squared / double(v.pixels.size()));
  return pose;
}

double AngleRad(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) { return a.angularDistance(b); }

// A robust mean of relative-pose samples: the rotation medoid (least summed angle to the others),
// then the mean of the rotations within three median deviations of it; the translation the same
// way around its component-wise median. A wrong PnP branch in a few views does not move it.
Eigen::Isometry3d RobustMeanPose(const std::vector<Eigen::Isometry3d>& samples) {
  const size_t n = samples.size();
  std::vector<Eigen::Quaterniond> q(n);
  for (size_t i = 0; i < n; ++i) q[i] = Eigen::Quaterniond(samples[i].linear());
  size_t medoid = 0;
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i) {
    double sum = 0.0;
    for (size_t j = 0; j < n; ++j) sum += AngleRad(q[i], q[j]);
    if (sum < best) best = sum, medoid = i;
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  std::vector<double> angles(n);
  for (size_t i = 0; i < n; ++i) angles[i] = AngleRad(q[i], q[medoid]);
  const double angle_gate = std::max(3.0 * median(angles), 1e-3);
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (size_t i = 0; i < n; ++i) {
    if (angles[i] > angle_gate) continue;
    // q and -q are one rotation: add them on the medoid's side.
    const double sign = q[i].dot(q[medoid]) < 0.0 ? -1.0 : 1.0;
    sum += sign * q[i].coeffs();
  }
  Eigen::Quaterniond mean_q;
  mean_q.coeffs() = sum.normalized();

  Eigen::Vector3d centre;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> values(n);
    for (size_t i = 0; i < n; ++i) values[i] = samples[i].translation()[axis];
    centre[axis] = median(values);
  }
  std::vector<double> distances(n);
  for (size_t i = 0; i < n; ++i) distances[i] = (samples[i].translation() - centre).norm();
  const double distance_gate = std::max(3.0 * median(distances), 1e-3);
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  int inliers = 0;
  for (size_t i = 0; i < n; ++i) {
    if (distances[i] > distance_gate) continue;
    t += samples[i].translation();
    ++inliers;
  }
  Eigen::Isometry3d mean = Eigen::Isometry3d::Identity();
  mean.linear() = mean_q.toRotationMatrix();
  mean.translation() = inliers > 0 ? Eigen::Vector3d(t / inliers) : centre;
  return mean;
}

}  // namespace

Result<std::vector<TargetPose>> EstimateTargetPoses(std::span<const CameraModel> cameras,
                                                    std::span<const TargetView> views) {
  std::vector<TargetPose> poses;
  poses.reserve(views.size());
  std::set<std::pair<int, int>> seen;
  for (const TargetView& v : views) {
    MIMIC_RETURN_IF_ERROR(CheckView(cameras, v));
    if (!seen.insert({v.camera, v.view}).second) {
      return InvalidArgument(ViewName(cameras, v.camera, v.view) + " is given twice");
    }
    auto pose = SolvePnp(cameras, v);
    if (!pose.ok()) return pose.status();
    poses.push_back(*pose);
  }
  return poses;
}

Result<InitialExtrinsics> EstimateInitialExtrinsics(std::span<const CameraModel> cameras,
                                                    std::span<const TargetPose> poses) {
  const int n = int(cameras.size());
  if (n == 0) return InvalidArgument("extrinsics: no cameras");
  // Per camera: view number -> index into `poses`.
  std::vector<std::map<int, size_t>> by_camera(cameras.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    const TargetPose& p = poses[i];
    if (p.camera < 0 || p.camera >= n) {
      return InvalidArgument("extrinsics: target pose of view " + std::to_string(p.view) + " names camera " +
                             std::to_string(p.camera) + " outside the " + std::to_string(n) + " cameras");
    }
    if (!by_camera[size_t(p.camera)].emplace(p.view, i).second) {
      return InvalidArgument("extrinsics: " + ViewName(cameras, p.camera, p.view) + " has two poses");
    }
  }
  std::vector<std::vector<int>> shared(size_t(n), std::vector<int>(size_t(n), 0));
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      for (const auto& [view, index] : by_camera[size_t(a)]) {
        if (by_camera[size_t(b)].count(view)) ++shared[size_t(a)][size_t(b)];
      }
      shared[size_t(b)][size_t(a)] = shared[size_t(a)][size_t(b)];
    }
  }

  // Prim's algorithm for the maximum spanning tree from camera 0: the next camera is always the one
  // sharing the most views with a camera already placed, so every pose rests on the best-seen link.
  InitialExtrinsics out;
  out.cameras.assign(cameras.begin(), cameras.end());
  out.parent.assign(size_t(n), -1);
  out.shared_views.assign(size_t(n), 0);
  std::vector<bool> placed(size_t(n), false);
  placed[0] = true;
  out.cameras[0].world_to_camera = Eigen::Isometry3d::Identity();
  for (int step = 1; step < n; ++step) {
    int best_parent = -1, best_child = -1, best_weight = 0;
    for (int a = 0; a < n; ++a) {
      if (!placed[size_t(a)]) continue;
      for (int b = 0; b < n; ++b) {
        if (placed[size_t(b)] || shared[size_t(a)][size_t(b)] <= best_weight) continue;
        best_weight = shared[size_t(a)][size_t(b)];
        best_parent = a;
        best_child = b;
      }
    }
    if (best_child < 0) {
      std::string unreached;
      for (int c = 0; c < n; ++c) {
        if (placed[size_t(c)]) continue;
        if (!unreached.empty()) unreached += ", ";
        unreached += CameraName(cameras, c);
        if (by_camera[size_t(c)].empty()) unreached += " (no target view at all)";
      }
      return FailedPrecondition("extrinsics: degenerate view set: " + unreached +
                                " shares no target view with camera 0 or the cameras linked to it; show "
                                "the target to it together with a linked camera");
    }
    // Samples of child_from_parent, one per shared view.
    std::vector<Eigen::Isometry3d> samples;
    for (const auto& [view, index] : by_camera[size_t(best_parent)]) {
      const auto it = by_camera[size_t(best_child)].find(view);
      if (it == by_camera[size_t(best_child)].end()) continue;
      samples.push_back(poses[it->second].target_to_camera * poses[index].target_to_camera.inverse());
    }
    out.cameras[size_t(best_child)].world_to_camera =
        RobustMeanPose(samples) * out.cameras[size_t(best_parent)].world_to_camera;
    out.parent[size_t(best_child)] = best_parent;
    out.shared_views[size_t(best_child)] = best_weight;
    placed[size_t(best_child)] = true;
  }

  // Each view's start from the camera that saw most of it (then the best-fitting pose).
  std::map<int, size_t> best_pose;
  for (size_t i = 0; i < poses.size(); ++i) {
    const auto [it, inserted] = best_pose.emplace(poses[i].view, i);
    if (inserted) continue;
    const TargetPose& held = poses[it->second];
    if (poses[i].points > held.points || (poses[i].points == held.points && poses[i].rms_px < held.rms_px)) {
      it->second = i;
    }
  }
  for (const auto& [view, index] : best_pose) {
    const TargetPose& p = poses[index];
    out.target_to_world[view] = out.cameras[size_t(p.camera)].world_to_camera.inverse() * p.target_to_camera;
  }
  return out;
}

}  // namespace mimic::calib
