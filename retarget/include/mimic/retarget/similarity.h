// A similarity transform (rotation, uniform scale, translation): how the face model's frame sits in
// a capture's, with the actor's head size.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <span>

namespace mimic::retarget {

struct Similarity {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d Apply(const Eigen::Vector3d& x) const { return scale * (rotation * x) + translation; }
  Eigen::Vector3d ApplyInverse(const Eigen::Vector3d& y) const {
    return rotation.transpose() * (y - translation) / scale;
  }
};

// The similarity minimising sum w_i |s R a_i + t - b_i|^2 (Umeyama's closed form). Nothing for
// fewer than three pairs of positive weight or (nearly) collinear points.
std::optional<Similarity> FitSimilarity(std::span<const Eigen::Vector3d> from,
                                        std::span<const Eigen::Vector3d> to,
                                        std::span<const double> weights = {});

}  // namespace mimic::retarget
