// Finding a marker template among one frame's unlabeled points in any head pose: triangles of
// template markers are matched to point triangles of the same edge lengths, and the pose that
// brings the most template markers onto points wins.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>

#include "mimic/tracking/rigid_transform.h"

namespace mimic::tracking {

struct Registration {
  RigidTransform pose;
  int inliers = 0;  // template markers with a point within the inlier distance
};

// `rigid` lists template markers known to keep their distances (the headband); triangles are
// drawn from them when there are three, else from the whole template with a looser tolerance.
std::optional<Registration> RegisterTemplate(std::span<const Eigen::Vector3d> template_points,
                                             std::span<const size_t> rigid,
                                             std::span<const Eigen::Vector3d> points,
                                             double inlier_mm);

}  // namespace mimic::tracking
