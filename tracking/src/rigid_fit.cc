#include "mimic/tracking/rigid_fit.h"

#include <Eigen/SVD>
#include <cmath>

namespace mimic::tracking {

std::optional<RigidTransform> FitRigid(std::span<const Eigen::Vector3d> reference,
                                       std::span<const Eigen::Vector3d> observed,
                                       std::span<const double> weights) {
  const size_t n = reference.size();
  if (observed.size() != n || (!weights.empty() && weights.size() != n)) return std::nullopt;
  double total = 0.0;
  int used = 0;
  Eigen::Vector3d ref_mean = Eigen::Vector3d::Zero(), obs_mean = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!(w > 0.0)) continue;
    total += w;
    ++used;
    ref_mean += w * reference[i];
    obs_mean += w * observed[i];
  }
  if (used < 3) return std::nullopt;
  ref_mean /= total;
  obs_mean /= total;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double spread = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!(w > 0.0)) continue;
    const Eigen::Vector3d r = reference[i] - ref_mean;
    covariance += w * (observed[i] - obs_mean) * r.transpose();
    spread += w * r.squaredNorm();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  // The second singular value measures the spread off the points' main line; below this fraction
  // of the total the rotation about that line is noise.
  if (!(svd.singularValues()[1] > 1e-6 * spread)) return std::nullopt;
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d rotation = svd.matrixU() * d * svd.matrixV().transpose();
  RigidTransform pose;
  pose.rotation = Eigen::Quaterniond(rotation).normalized();
  pose.translation = obs_mean - pose.rotation * ref_mean;
  return pose;
}

std::optional<RigidTransform> FitRigidTriangle(const std::array<Eigen::Vector3d, 3>& reference,
                                               const std::array<Eigen::Vector3d, 3>& observed) {
  const Eigen::Vector3d n_ref = (reference[1] - reference[0]).cross(reference[2] - reference[0]);
  const Eigen::Vector3d n_obs = (observed[1] - observed[0]).cross(observed[2] - observed[0]);
  if (n_ref.norm() < 1e-9 || n_obs.norm() < 1e-9) return std::nullopt;
  // Equations 3.1-3.3: the quaternion turning one normal onto the other.
  const Eigen::Quaterniond r1 = Eigen::Quaterniond::FromTwoVectors(n_ref, n_obs);
  // The edge step: both edges now lie in the observed plane, so this turns about its normal.
  const Eigen::Vector3d edge_ref = r1 * (reference[1] - reference[0]);
  const Eigen::Vector3d edge_obs = observed[1] - observed[0];
  Eigen::Quaterniond r2 = Eigen::Quaterniond::FromTwoVectors(edge_ref, edge_obs);
  RigidTransform pose;
  pose.rotation = (r2 * r1).normalized();
  const Eigen::Vector3d ref_centroid = (reference[0] + reference[1] + reference[2]) / 3.0;
  const Eigen::Vector3d obs_centroid = (observed[0] + observed[1] + observed[2]) / 3.0;
  pose.translation = obs_centroid - pose.rotation * ref_centroid;
  return pose;
}

}  // namespace mimic::tracking
