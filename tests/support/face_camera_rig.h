// Cameras set up for a face, as a lab rigs its own: an arc in front of the performer about a metre
// away, at and a little above eye height, all aimed at the head, for the camera tests that run a
// face through rendered images.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "mimic/calib/camera_model.h"

namespace mimic::testing {

// `count` VGA cameras spread over `arc_deg` around `forward` (the way the face looks, level), at
// `distance_mm` from `head_mm`; odd cameras 150 mm higher so no two share an epipolar plane with
// the head's rows. Lenses differ a little, as units of one model do.
inline std::vector<calib::CameraModel> FaceCameraArc(int count,
                                                     const Eigen::Vector3d& head_mm,
                                                     const Eigen::Vector3d& forward,
                                                     double distance_mm = 1000.0,
                                                     double arc_deg = 100.0) {
  const Eigen::Vector3d level = Eigen::Vector3d(forward.x(), forward.y(), 0.0).normalized();
  std::vector<calib::CameraModel> cameras;
  for (int i = 0; i < count; ++i) {
    const double azimuth =
        (count > 1 ? (double(i) / (count - 1) - 0.5) : 0.0) * arc_deg * std::numbers::pi / 180.0;
    const Eigen::Vector3d direction = Eigen::AngleAxisd(azimuth, Eigen::Vector3d::UnitZ()) * level;
    const Eigen::Vector3d centre =
        head_mm + distance_mm * direction + Eigen::Vector3d(0.0, 0.0, i % 2 ? 150.0 : -50.0);
    calib::CameraIntrinsics k;
    k.width = 640;
    k.height = 480;
    k.fx = k.fy = 320.0 / std::tan(25.0 * std::numbers::pi / 180.0) * (1.0 + 0.003 * (i % 3));
    k.cx = 319.5 + 2.0 * (i % 3) - 2.0;
    k.cy = 239.5 - 1.5 * (i % 2);
    k.distortion = {-0.1 - 0.02 * (i % 2), 0.03, 1e-4, -1e-4, 0.0};
    cameras.push_back(calib::LookAt("face-" + std::to_string(i), centre, head_mm, k));
  }
  return cameras;
}

}  // namespace mimic::testing
