// A small synthetic take for the tracking tests, independent of the face rig: face markers on a
// sphere cap that deform smoothly, a rigid band of head markers, a moving head, and raw
// trajectories that break where a marker is hidden.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "mimic/core/session.h"
#include "mimic/tracking/marker_template.h"
#include "mimic/tracking/rigid_transform.h"

namespace mimic::tracking::testing {

struct SyntheticTake {
  MarkerTemplate marker_template;
  Session truth;  // hidden samples: residual 0
  Session raw;    // one slot per unbroken run of each marker
  HeadTrack head;
};

struct SyntheticOptions {
  int face_markers = 40;
  int head_markers = 5;
  double cap_radius_mm = 90.0;  // 99 face markers on it are about 20 mm apart
  int frames = 600;
  double rate_hz = 120.0;
  double head_angle_rad = 0.4;      // amplitude
  double deformation_mm = 6.0;      // amplitude
  double hide_probability = 0.004;  // per marker and frame, starts a gap
  int gap_frames = 8;
  bool hide_head_band = false;  // frames 200..299 see at most two head markers
  bool roles = true;
  uint64_t seed = 1;
};

inline SyntheticTake MakeSyntheticTake(const SyntheticOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  SyntheticTake take;
  const int n = o.face_markers + o.head_markers;
  std::vector<Eigen::Vector3d> rest(static_cast<size_t>(n));
  // Face markers on a golden-angle spiral over a sphere cap.
  for (int i = 0; i < o.face_markers; ++i) {
    const double z = 1.0 - 0.9 * (i + 0.5) / o.face_markers;
    const double r = std::sqrt(1.0 - z * z), phi = i * 2.399963;
    rest[size_t(i)] = o.cap_radius_mm * Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z);
  }
  for (int i = 0; i < o.head_markers; ++i) {
    const double phi = M_PI * (0.2 + 0.6 * i / std::max(1, o.head_markers - 1));
    const double band = o.cap_radius_mm + 20.0;
    rest[size_t(o.face_markers + i)] =
        Eigen::Vector3d(band * std::cos(phi), 40.0 + 10.0 * (i % 2), band * std::sin(phi) - 20.0);
  }
  const Eigen::Vector3d world_offset(300.0, -200.0, 1600.0);
  for (int i = 0; i < n; ++i) {
    const bool head = i >= o.face_markers;
    take.marker_template.markers.push_back(
        {(head ? "H" : "F") + std::to_string(i),
         rest[size_t(i)] + world_offset,
         o.roles ? (head ? MarkerRole::kHead : MarkerRole::kFace) : MarkerRole::kUnknown});
  }
  take.truth.point_rate_hz = o.rate_hz;
  take.truth.labels = take.marker_template.Labels();
  take.truth.ResizeFrames(o.frames);
  take.head.Resize(size_t(o.frames));
  std::vector<int> hidden_until(static_cast<size_t>(n), -1);
  struct Run {
    int marker, start, end;
  };
  std::vector<Run> runs;
  std::vector<int> run_start(static_cast<size_t>(n), 0);
  const Eigen::Vector3d pivot = world_offset + Eigen::Vector3d(0, 0, -120);
  for (int f = 0; f < o.frames; ++f) {
    const double t = f / o.rate_hz;
    RigidTransform pose;
    pose.rotation = Eigen::AngleAxisd(o.head_angle_rad * std::sin(1.3 * t), Eigen::Vector3d::UnitX()) *
                    Eigen::AngleAxisd(0.6 * o.head_angle_rad * (std::sin(0.7 * t + 1.0) - std::sin(1.0)),
                                      Eigen::Vector3d::UnitZ());
    pose.translation = pivot - pose.rotation * pivot + Eigen::Vector3d(30.0 * std::sin(0.5 * t), 0, 0);
    take.head.poses[size_t(f)] = pose;
    take.head.valid[size_t(f)] = true;
    for (int i = 0; i < n; ++i) {
      Eigen::Vector3d local = rest[size_t(i)];
      if (i < o.face_markers && f > 0) {
        const double phase = 0.37 * i;
        local += o.deformation_mm * Eigen::Vector3d(std::sin(2.1 * t + phase) - std::sin(phase),
                                                    0.5 * std::sin(3.3 * t + phase) - 0.5 * std::sin(phase),
                                                    0.0);
      }
      bool hidden = f > 0 && f <= hidden_until[size_t(i)];
      if (f > 0 && !hidden && u(rng) < o.hide_probability) {
        hidden_until[size_t(i)] = f + o.gap_frames - 1;
        hidden = true;
      }
      if (o.hide_head_band && i >= o.face_markers + 2 && f >= 200 && f < 300) hidden = true;
      MarkerPoint& p = take.truth.At(f, size_t(i));
      p = MarkerPoint::Measured(pose.Apply(local + world_offset), hidden ? 0.0 : 0.5);
      p.camera_mask = hidden ? 0 : 3;
      const bool was_hidden = f > 0 && take.truth.At(f - 1, size_t(i)).residual_mm == 0.0;
      if (hidden && f > 0 && !was_hidden) runs.push_back({i, run_start[size_t(i)], f});
      if (!hidden && was_hidden) run_start[size_t(i)] = f;
    }
  }
  for (int i = 0; i < n; ++i) {
    if (take.truth.At(o.frames - 1, size_t(i)).residual_mm != 0.0)
      runs.push_back({i, run_start[size_t(i)], o.frames});
  }
  std::shuffle(runs.begin(), runs.end(), rng);
  take.raw.point_rate_hz = o.rate_hz;
  for (size_t r = 0; r < runs.size(); ++r) take.raw.labels.push_back("*" + std::to_string(r));
  take.raw.ResizeFrames(o.frames);
  for (size_t r = 0; r < runs.size(); ++r) {
    for (int f = runs[r].start; f < runs[r].end; ++f)
      take.raw.At(f, r) = take.truth.At(f, size_t(runs[r].marker));
  }
  return take;
}

}  // namespace mimic::tracking::testing
