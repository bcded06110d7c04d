// Rigid fits of reference points to observed ones, for head tracking.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <span>

#include "mimic/tracking/rigid_transform.h"

namespace mimic::tracking {

// Weighted least squares over every pair (the SVD solution of Kabsch / Horn): the pose that
// minimizes sum w_i |R r_i + t - o_i|^2. Nothing for fewer than three pairs of positive weight or
// when they are (nearly) collinear, where the rotation about their line is unknown.
std::optional<RigidTransform> FitRigid(std::span<const Eigen::Vector3d> reference,
                                       std::span<const Eigen::Vector3d> observed,
                                       std::span<const double> weights = {});

// The report's rigid triangle (equations 3.1-3.4): rotate the reference triangle's normal onto the
// observed one, then one edge onto its match, then translate. The translation here matches the
// centroids, which spreads an error in one vertex over the three. Nothing for a degenerate triangle.
std::optional<RigidTransform> FitRigidTriangle(const std::array<Eigen::Vector3d, 3>& reference,
                                               const std::array<Eigen::Vector3d, 3>& observed);

}  // namespace mimic::tracking
