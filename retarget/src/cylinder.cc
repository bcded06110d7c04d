#include "cylinder.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace mimic::retarget {

Cylinder Cylinder::Of(const face::FaceRig& rig,
                      std::span<const Eigen::Vector3f> points_mm,
                      std::span<const uint8_t> use) {
  Cylinder c;
  c.axis_z_mm = rig.definition().projection_axis_z_mm;
  std::vector<double> radii;
  for (size_t i = 0; i < points_mm.size(); ++i) {
    if (use[i]) radii.push_back(std::hypot(points_mm[i].x(), points_mm[i].z() - c.axis_z_mm));
  }
  if (!radii.empty()) {
    std::nth_element(radii.begin(), radii.begin() + long(radii.size() / 2), radii.end());
    c.radius_mm = std::max(1.0, radii[radii.size() / 2]);
  }
  return c;
}

Eigen::Vector2d Cylinder::Unroll(const Eigen::Vector3f& p) const {
  return {radius_mm * std::atan2(double(p.x()), double(p.z() - axis_z_mm)), double(p.y())};
}

Eigen::Vector3f Cylinder::Outward(const Eigen::Vector3f& p) const {
  const Eigen::Vector3f d(p.x(), 0.0f, p.z() - axis_z_mm);
  const float n = d.norm();
  return n > 1e-6f ? Eigen::Vector3f(d / n) : Eigen::Vector3f::Zero();
}

}  // namespace mimic::retarget
