#include "mimic/calib/triangulation.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

namespace mimic::calib {
namespace {

// The rays of a DLT in millimetres are badly scaled (rotations near 1, translations near 1000):
// solving for the point in metres keeps the 4x4 normal matrix well conditioned.
constexpr double kDltScale = 1000.0;

double MeanFocal(const CameraModel& camera) { return 0.5 * (camera.intrinsics.fx + camera.intrinsics.fy); }

}  // namespace

std::optional<Eigen::Vector3d> TriangulateRays(std::span<const CameraModel> cameras,
                                               std::span<const RayView> views) {
  if (views.size() < 2) return std::nullopt;
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  for (const RayView& v : views) {
    const Eigen::Matrix<double, 3, 4> p = cameras[size_t(v.camera)].NormalizedProjection();
    Eigen::Matrix<double, 2, 4> rows;
    rows.row(0) = v.normalized.x() * p.row(2) - p.row(0);
    rows.row(1) = v.normalized.y() * p.row(2) - p.row(1);
    rows.leftCols<3>() *= kDltScale;
    for (int r = 0; r < 2; ++r) rows.row(r).normalize();
    normal += rows.transpose() * rows;
  }
  // The homogeneous least-squares point with its last coordinate fixed at 1: a 3x3 solve, where
  // the eigenvector of the 4x4 costs several times more for the same point (a point at infinity,
  // the only case they differ in, has no depth to measure anyway).
  Eigen::Vector3d point =
      kDltScale * normal.topLeftCorner<3, 3>().ldlt().solve(-normal.topRightCorner<3, 1>());
  if (!point.allFinite()) return std::nullopt;

  // The DLT minimizes an algebraic error; Gauss-Newton moves it to the least-squares point in
  // pixels (each camera's normalized error scaled by its focal length).
  for (int iteration = 0; iteration < 3; ++iteration) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (const RayView& v : views) {
      const CameraModel& camera = cameras[size_t(v.camera)];
      const Eigen::Vector3d c = camera.world_to_camera * point;
      if (!(c.z() > 1e-6)) return std::nullopt;
      const double f = MeanFocal(camera);
      const Eigen::Vector2d r = f * (c.head<2>() / c.z() - v.normalized);
      Eigen::Matrix<double, 2, 3> dc;
      dc << 1.0 / c.z(), 0.0, -c.x() / (c.z() * c.z()), 0.0, 1.0 / c.z(), -c.y() / (c.z() * c.z());
      const Eigen::Matrix<double, 2, 3> j = f * dc * camera.world_to_camera.linear();
      jtj += j.transpose() * j;
      jtr += j.transpose() * r;
    }
    const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite()) return std::nullopt;
    point += step;
    if (step.squaredNorm() < 1e-8) break;
  }
  for (const RayView& v : views) {
    if (!((cameras[size_t(v.camera)].world_to_camera * point).z() > 1e-6)) return std::nullopt;
  }
  return point;
}

double ReprojectionErrorPx(const CameraModel& camera,
                           const Eigen::Vector3d& point_mm,
                           const Eigen::Vector2d& normalized) {
  const Eigen::Vector3d c = camera.world_to_camera * point_mm;
  if (!(c.z() > 1e-6)) return std::numeric_limits<double>::infinity();
  return MeanFocal(camera) * (c.head<2>() / c.z() - normalized).norm();
}

double WidestRayAngleDeg(std::span<const CameraModel> cameras,
                         std::span<const RayView> views,
                         const Eigen::Vector3d& point_mm) {
  // Between lines, not directions: two cameras facing each other see the point along one line.
  double smallest_cos = 1.0;
  for (size_t a = 0; a < views.size(); ++a) {
    const Eigen::Vector3d ra = (point_mm - cameras[size_t(views[a].camera)].Center()).normalized();
    for (size_t b = a + 1; b < views.size(); ++b) {
      const Eigen::Vector3d rb = (point_mm - cameras[size_t(views[b].camera)].Center()).normalized();
      smallest_cos = std::min(smallest_cos, std::abs(ra.dot(rb)));
    }
  }
  return std::acos(std::min(smallest_cos, 1.0)) * 180.0 / std::numbers::pi;
}

std::optional<Eigen::Vector3d> TriangulatePixels(std::span<const CameraModel> cameras,
                                                 std::span<const PixelObservation> observations,
                                                 double min_ray_angle_deg) {
  std::vector<RayView> views;
  views.reserve(observations.size());
  for (const auto& [camera, pixel] : observations) {
    views.push_back({camera, cameras[size_t(camera)].intrinsics.Undistort(pixel)});
  }
  const auto point = TriangulateRays(cameras, views);
  if (!point || WidestRayAngleDeg(cameras, views, *point) < min_ray_angle_deg) return std::nullopt;
  return point;
}

}  // namespace mimic::calib
