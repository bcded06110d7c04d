// The live tracker: the cleaner's stages made causal. One frame of unlabeled points in, one
// labeled frame out, with no look-ahead: overlap merging, labeling by prediction in head
// coordinates, short gaps filled by prediction (flagged), and a trailing average whose added
// latency is (smooth_frames - 1) / 2 frames. It finds the template by itself in whatever pose
// the performer starts in, and again whenever it has lost the face.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "mimic/core/marker_frame.h"
#include "mimic/core/session.h"
#include "mimic/core/status.h"
#include "mimic/tracking/cleaner.h"
#include "mimic/tracking/labeler.h"
#include "mimic/tracking/marker_template.h"

namespace mimic::tracking {

struct OnlineOptions {
  double merge_mm = 1.0;
  int fill_frames = 6;    // a hidden marker is predicted for this many frames, then left out
  int smooth_frames = 3;  // trailing average; 1 turns it off
  // After this many frames in a row with fewer than half the markers labeled, start over.
  int reacquire_after_frames = 30;
  LabelerOptions labeler;

  Status Validate() const;
  // What the smoothing adds to the latency, in frames: the trailing average's centre of mass.
  double SmoothingLatencyFrames() const { return smooth_frames > 1 ? 0.5 * (smooth_frames - 1) : 0.0; }
};

struct OnlineStats {
  int64_t frames = 0;
  int64_t acquisitions = 0;      // times the template was found from scratch
  int64_t frames_unlabeled = 0;  // frames before the face was found
  int64_t filled_samples = 0;    // predicted, not measured
  int64_t merged_points = 0;
};

struct OnlineFrame {
  LabeledFrame labeled;  // template order; filled samples have residual 0 and no cameras
  RigidTransform head;
  bool head_valid = false;
  HeadSource head_source = HeadSource::kPredicted;
  bool acquired = false;  // the face is being tracked
};

class OnlineTracker {
 public:
  OnlineTracker(MarkerTemplate marker_template, OnlineOptions options);
  ~OnlineTracker();
  OnlineTracker(OnlineTracker&&) noexcept;
  OnlineTracker& operator=(OnlineTracker&&) noexcept;

  // Labels one frame. The reference stays valid until the next call.
  const OnlineFrame& Process(const MarkerFrame& frame);
  const OnlineStats& stats() const;
  const MarkerTemplate& marker_template() const;
  // The markers serving as the headband now (see FrameLabeler::HeadMarkers).
  std::vector<size_t> HeadMarkers() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Runs the online tracker over a recorded raw take frame by frame, as if it were live, for
// `mimic clean --online` and for scoring the live path offline.
Result<CleanResult> TrackSessionOnline(const Session& raw,
                                       const MarkerTemplate& marker_template,
                                       const OnlineOptions& options,
                                       const CleanProgress& progress = {});

}  // namespace mimic::tracking
