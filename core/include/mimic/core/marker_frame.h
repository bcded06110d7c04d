// The per-frame marker data every stage passes on: unlabeled points as an optical system delivers
// them, and labeled frames once tracking has given each point an identity.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <vector>

namespace mimic {

// One 3D marker observation, in millimetres, in the capture volume's frame.
struct MarkerPoint {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

  Eigen::Vector3d position_mm{kNaN, kNaN, kNaN};
  // Reconstruction residual (mm). 0 means the sample was interpolated or filtered rather than
  // measured, as in C3D; -1 means the source reported no sample.
  double residual_mm = -1.0;
  // Bit i set: camera i+1 contributed to this point (C3D carries 7 cameras).
  uint16_t camera_mask = 0;
  bool valid = false;

  static MarkerPoint Measured(const Eigen::Vector3d& p_mm, double residual = 0.0) {
    MarkerPoint m;
    m.position_mm = p_mm;
    m.residual_mm = residual;
    m.valid = true;
    return m;
  }
};

// Unlabeled points from one capture instant, in the order the source sent them.
struct MarkerFrame {
  int64_t frame_number = 0;     // the capture system's own frame counter
  int64_t capture_time_ns = 0;  // when the capture system exposed the frame, on its clock
  int64_t arrival_time_ns = 0;  // when mimic received it, on the local steady clock
  std::vector<MarkerPoint> points;
};

// Points given identities: markers[i] belongs to label i of the session or template in use; an
// unseen marker is present with valid == false.
struct LabeledFrame {
  int64_t frame_number = 0;
  int64_t capture_time_ns = 0;
  int64_t arrival_time_ns = 0;
  std::vector<MarkerPoint> markers;
};

}  // namespace mimic
