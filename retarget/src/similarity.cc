#include "mimic/retarget/similarity.h"

#include <Eigen/SVD>
#include <cmath>

namespace mimic::retarget {

std::optional<Similarity> FitSimilarity(std::span<const Eigen::Vector3d> from,
                                        std::span<const Eigen::Vector3d> to,
                                        std::span<const double> weights) {
  const size_t n = from.size();
  if (to.size() != n || (!weights.empty() && weights.size() != n)) return std::nullopt;
  double total = 0.0;
  int used = 0;
  Eigen::Vector3d mean_from = Eigen::Vector3d::Zero(), mean_to = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!(w > 0.0)) continue;
    total += w;
    ++used;
    mean_from += w * from[i];
    mean_to += w * to[i];
  }
  if (used < 3) return std::nullopt;
  mean_from /= total;
  mean_to /= total;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double spread = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!(w > 0.0)) continue;
    const Eigen::Vector3d a = from[i] - mean_from;
    covariance += w * (to[i] - mean_to) * a.transpose();
    spread += w * a.squaredNorm();
  }
  covariance /= total;
  spread /= total;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sigma = svd.singularValues();
  if (!(spread > 0.0) || sigma[1] < 1e-9 * sigma[0] || !(sigma[0] > 0.0)) return std::nullopt;
  Eigen::Vector3d sign(1.0, 1.0, 1.0);
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) sign[2] = -1.0;
  Similarity result;
  result.rotation = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  result.scale = sigma.dot(sign) / spread;
  result.translation = mean_to - result.scale * result.rotation * mean_from;
  if (!std::isfinite(result.scale) || !(result.scale > 0.0) || !result.translation.allFinite())
    return std::nullopt;
  return result;
}

}  // namespace mimic::retarget
