// Frame-to-frame labeling shared by the offline cleaner and the online tracker: markers are
// predicted in head coordinates (the head's own motion removed), matched to the frame's points by
// an optimal assignment within gates, and the head pose is refitted from the matched head
// markers; labels lost to occlusion are predicted from their neighbours and picked up again.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/tracking/marker_template.h"
#include "mimic/tracking/rigid_transform.h"

namespace mimic::tracking {

enum class HeadMethod {
  kLeastSquares,  // a rigid fit over every visible head marker, outliers dropped (the default)
  kTriangle,      // the report's rigid triangle of three head markers
};

// Where a frame's head pose came from.
enum class HeadSource : uint8_t {
  kHeadMarkers,   // the headband (or, without roles, the markers found to move rigidly)
  kSkinFallback,  // fewer than three head markers: low-motion skin markers instead
  kPredicted,     // nothing to fit: carried on from the previous frames
};

struct LabelerOptions {
  double gate_mm = 8.0;  // how far a marker may land from its prediction
  // A lost marker's gate widens by this much per frame, up to max_gate_mm, to pick it up again.
  double lost_gate_growth_mm = 0.5;
  double max_gate_mm = 16.0;
  HeadMethod head_method = HeadMethod::kLeastSquares;
  // A head marker farther than this from the fitted pose is dropped from the fit (a jitter spike,
  // a wrong match).
  double head_outlier_mm = 1.0;
  // Without head roles, markers whose position in head coordinates varies less than this are
  // taken as the headband once they have been seen long enough.
  double rigid_motion_mm = 0.6;

  Status Validate() const;
};

struct LabelerStats {
  int64_t frames = 0;
  int64_t head_from_markers = 0;
  int64_t head_from_skin = 0;
  int64_t head_predicted = 0;
  int64_t second_passes = 0;  // frames re-matched after the head moved unlike its prediction
};

class FrameLabeler {
 public:
  FrameLabeler(MarkerTemplate marker_template, LabelerOptions options);
  ~FrameLabeler();
  FrameLabeler(FrameLabeler&&) noexcept;
  FrameLabeler& operator=(FrameLabeler&&) noexcept;

  // Finds the template among `points` in any head pose and labels them. Fails, naming how many
  // markers matched, when fewer than half the template or fewer than three markers are found.
  Status Acquire(std::span<const Eigen::Vector3d> points);
  // Labels the next frame in either direction of time from the current state.
  void Step(std::span<const Eigen::Vector3d> points);

  // Per label: the index of its point in the last frame given, or -1.
  std::span<const int32_t> point_of_label() const;
  const RigidTransform& head() const;
  HeadSource head_source() const;
  int head_markers_used() const;
  // Where a label is expected in the last frame, in capture coordinates (for filling short gaps).
  Eigen::Vector3d PredictedPosition(size_t label) const;
  // The label's last position in reference (head) coordinates.
  Eigen::Vector3d ReferencePosition(size_t label) const;
  int frames_lost(size_t label) const;
  // The markers used as the headband: the head role, or those found rigid.
  std::vector<size_t> HeadMarkers() const;
  const LabelerStats& stats() const;
  const MarkerTemplate& marker_template() const;

  // The tracking state, to run a second pass (backwards) from the same start.
  struct State;
  std::shared_ptr<const State> SaveState() const;
  void RestoreState(const State& state);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mimic::tracking
