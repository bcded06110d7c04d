#include "mimic/calib/camera_model.h"

#include <Eigen/LU>
#include <cmath>

namespace mimic::calib {
namespace {

// Distorted normalized point and its 2x2 Jacobian with respect to the undistorted one.
Eigen::Vector2d DistortNormalized(const std::array<double, 5>& d,
                                  const Eigen::Vector2d& p,
                                  Eigen::Matrix2d* jacobian) {
  const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3], k3 = d[4];
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const Eigen::Vector2d out(x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y);
  if (jacobian) {
    const double dradial_dr2 = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
    const double dr_dx = 2.0 * dradial_dr2 * x, dr_dy = 2.0 * dradial_dr2 * y;
    (*jacobian)(0, 0) = radial + x * dr_dx + 2.0 * p1 * y + 6.0 * p2 * x;
    (*jacobian)(0, 1) = x * dr_dy + 2.0 * p1 * x + 2.0 * p2 * y;
    (*jacobian)(1, 0) = y * dr_dx + 2.0 * p1 * x + 2.0 * p2 * y;
    (*jacobian)(1, 1) = radial + y * dr_dy + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return out;
}

}  // namespace

Eigen::Vector2d CameraIntrinsics::Distort(const Eigen::Vector2d& normalized) const {
  const Eigen::Vector2d d = DistortNormalized(distortion, normalized, nullptr);
  return {fx * d.x() + cx, fy * d.y() + cy};
}

Eigen::Vector2d CameraIntrinsics::Undistort(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d target((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  // Fixed-point iteration converges for the mild lenses of marker cameras; the Newton steps that
  // follow make the inverse exact where it converged only roughly (strong barrel at the corners).
  Eigen::Vector2d p = target;
  for (int i = 0; i < 8; ++i) {
    const double x = p.x(), y = p.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (distortion[0] + r2 * (distortion[1] + r2 * distortion[4]));
    const Eigen::Vector2d tangential(2.0 * distortion[2] * x * y + distortion[3] * (r2 + 2.0 * x * x),
                                     distortion[2] * (r2 + 2.0 * y * y) + 2.0 * distortion[3] * x * y);
    if (!(std::abs(radial) > 1e-6)) break;
    p = (target - tangential) / radial;
  }
  for (int i = 0; i < 5; ++i) {
    Eigen::Matrix2d jacobian;
    const Eigen::Vector2d residual = DistortNormalized(distortion, p, &jacobian) - target;
    if (residual.squaredNorm() < 1e-26) break;
    const double det = jacobian.determinant();
    if (!(std::abs(det) > 1e-12)) break;
    p -= jacobian.inverse() * residual;
  }
  return p;
}

bool CameraModel::Project(const Eigen::Vector3d& world_mm, Eigen::Vector2d* pixel) const {
  const Eigen::Vector3d c = world_to_camera * world_mm;
  if (!(c.z() > 1e-9)) return false;
  *pixel = intrinsics.Distort(c.head<2>() / c.z());
  return true;
}

Eigen::Vector3d CameraModel::RayDirection(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d n = intrinsics.Undistort(pixel);
  return (world_to_camera.linear().transpose() * Eigen::Vector3d(n.x(), n.y(), 1.0)).normalized();
}

Eigen::Matrix<double, 3, 4> CameraModel::NormalizedProjection() const {
  return world_to_camera.matrix().topRows<3>();
}

CameraModel LookAt(std::string id,
                   const Eigen::Vector3d& centre_mm,
                   const Eigen::Vector3d& target_mm,
                   const CameraIntrinsics& intrinsics) {
  const Eigen::Vector3d forward = (target_mm - centre_mm).normalized();
  // x right and level, y down: for a camera looking straight down, "right" is taken along world x.
  Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ());
  right = right.norm() > 1e-9 ? right.normalized() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d down = forward.cross(right);
  CameraModel camera;
  camera.id = std::move(id);
  camera.intrinsics = intrinsics;
  Eigen::Matrix3d camera_from_world;
  camera_from_world.row(0) = right;
  camera_from_world.row(1) = down;
  camera_from_world.row(2) = forward;
  camera.world_to_camera.linear() = camera_from_world;
  camera.world_to_camera.translation() = -camera_from_world * centre_mm;
  return camera;
}

}  // namespace mimic::calib
