// The jaw: a rigid part that only rotates about the temporomandibular hinge, carrying the lower
// teeth (and, through the rig, the lower gums, tongue and the muscles attached below the lip).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>

#include "mimic/face/face_mesh.h"

namespace mimic::face {

struct JawHinge {
  Eigen::Vector3f pivot_mm = Eigen::Vector3f::Zero();  // a point on the hinge axis, face frame
  // Unit; positive angles open the mouth. With +Y up and +Z forward, +X turns the chin down and back.
  Eigen::Vector3f axis = Eigen::Vector3f::UnitX();
};

// The ICT head's hinge, fitted on its `jawOpen` target: a pure rotation about an axis parallel to
// X through (0, -5.47, 18.19) mm, the chin going down and back (residual under 0.25 mm).
JawHinge IctJawHinge();

// Where a point at rest goes when the jaw opens by `opening_deg`.
Eigen::Isometry3f JawTransform(const JawHinge& hinge, float opening_deg);

// Moves the vertices of `part` from `rest` into `out` (same size as `rest`) with the jaw open by
// `opening_deg`; other vertices are left as they are in `out`.
void RotateWithJaw(const JawHinge& hinge,
                   float opening_deg,
                   const MeshPart& part,
                   std::span<const Eigen::Vector3f> rest,
                   std::span<Eigen::Vector3f> out);

}  // namespace mimic::face
