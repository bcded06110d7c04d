#include "triangulation.h"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <vector>

namespace mimic::calib::internal {

std::optional<Eigen::Vector3d> TriangulatePixels(std::span<const CameraModel> cameras,
                                                 std::span<const PixelObservation> observations) {
  if (observations.size() < 2) return std::nullopt;
  Eigen::MatrixXd a(2 * observations.size(), 4);
  for (size_t i = 0; i < observations.size(); ++i) {
    const CameraModel& camera = cameras[size_t(observations[i].first)];
    const Eigen::Vector2d n = camera.intrinsics.Undistort(observations[i].second);
    const Eigen::Matrix<double, 3, 4> p = camera.NormalizedProjection();
    a.row(long(2 * i)) = n.x() * p.row(2) - p.row(0);
    a.row(long(2 * i + 1)) = n.y() * p.row(2) - p.row(1);
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  // Near-parallel rays leave two small singular values: the depth along them is unknown.
  const Eigen::VectorXd& s = svd.singularValues();
  if (!(std::abs(h[3]) > 1e-12) || !(s[2] > 1e-9 * s[0])) return std::nullopt;
  Eigen::Vector3d x = h.head<3>() / h[3];

  // The DLT minimizes an algebraic error; a few Gauss-Newton steps (central-difference Jacobian)
  // move it to the least-squares point in pixels.
  for (int iteration = 0; iteration < 5; ++iteration) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (const auto& [index, pixel] : observations) {
      const CameraModel& camera = cameras[size_t(index)];
      Eigen::Vector2d projected;
      if (!camera.Project(x, &projected)) return std::nullopt;
      Eigen::Matrix<double, 2, 3> j;
      for (int axis = 0; axis < 3; ++axis) {
        const double step = 1e-3;  // mm
        Eigen::Vector3d plus = x, minus = x;
        plus[axis] += step;
        minus[axis] -= step;
        Eigen::Vector2d pp, pm;
        if (!camera.Project(plus, &pp) || !camera.Project(minus, &pm)) return std::nullopt;
        j.col(axis) = (pp - pm) / (2.0 * step);
      }
      jtj += j.transpose() * j;
      jtr += j.transpose() * (projected - pixel);
    }
    const Eigen::Vector3d delta = jtj.ldlt().solve(jtr);
    if (!delta.allFinite()) break;
    x -= delta;
    if (delta.norm() < 1e-6) break;
  }
  for (const auto& [index, pixel] : observations) {
    Eigen::Vector2d projected;
    if (!cameras[size_t(index)].Project(x, &projected)) return std::nullopt;
  }
  return x;
}

}  // namespace mimic::calib::internal
