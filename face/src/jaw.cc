#include "mimic/face/jaw.h"

#include <cmath>
#include <numbers>

namespace mimic::face {

JawHinge IctJawHinge() { return {Eigen::Vector3f(0.0f, -5.47f, 18.19f), Eigen::Vector3f::UnitX()}; }

Eigen::Isometry3f JawTransform(const JawHinge& hinge, float opening_deg) {
  const float radians = opening_deg * std::numbers::pi_v<float> / 180.0f;
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.translate(hinge.pivot_mm);
  t.rotate(Eigen::AngleAxisf(radians, hinge.axis.normalized()));
  t.translate(-hinge.pivot_mm);
  return t;
}

void RotateWithJaw(const JawHinge& hinge,
                   float opening_deg,
                   const MeshPart& part,
                   std::span<const Eigen::Vector3f> rest,
                   std::span<Eigen::Vector3f> out) {
  const Eigen::Isometry3f t = JawTransform(hinge, opening_deg);
  const uint32_t end = part.first_vertex + part.vertex_count;
  for (uint32_t v = part.first_vertex; v < end && v < rest.size(); ++v) out[v] = t * rest[v];
}

}  // namespace mimic::face
