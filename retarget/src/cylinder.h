// The rig's vertical projection cylinder: the axis the report projects skin and muscles from
// onto the marker mesh (x = 0, z = projection_axis_z_mm, along +Y), and the face unrolled about it.
#pragma once

#include <Eigen/Core>
#include <span>

#include "mimic/face/rig.h"

namespace mimic::retarget {

struct Cylinder {
  float axis_z_mm = 0.0f;
  double radius_mm = 100.0;  // unrolled angles are scaled by it, so both coordinates are millimetres

  // The axis from the rig; the radius is the median distance of the flagged points from it.
  static Cylinder Of(const face::FaceRig& rig,
                     std::span<const Eigen::Vector3f> points_mm,
                     std::span<const uint8_t> use);

  // (radius x angle about the axis, height): the plane the marker mesh is triangulated in.
  Eigen::Vector2d Unroll(const Eigen::Vector3f& p) const;
  // The horizontal direction from the axis through `p`; zero on the axis.
  Eigen::Vector3f Outward(const Eigen::Vector3f& p) const;
};

}  // namespace mimic::retarget
