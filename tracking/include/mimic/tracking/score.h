// Scores a cleaned take against ground truth (a simulated take's truth.c3d and head.csv): how
// many observed samples carry the right label within a tolerance, how well gaps were filled, and
// how far the head pose is off.
#pragma once

#include <cstdint>
#include <string>

#include "mimic/core/session.h"
#include "mimic/core/status.h"
#include "mimic/tracking/rigid_transform.h"

namespace mimic::tracking {

struct ScoreOptions {
  double labeled_tolerance_mm = 4.0;
  double filled_tolerance_mm = 6.0;
  int max_gap_frames = 20;  // hidden runs up to this long are the ones a cleaner should fill
};

struct TrackingScore {
  int64_t observed_samples = 0;  // truth samples the capture saw
  int64_t observed_within = 0;   // ... that the cleaned take has within the labeled tolerance
  int64_t observed_missing = 0;  // ... that the cleaned take left out
  int64_t gap_samples = 0;       // truth samples hidden in runs of up to max_gap_frames
  int64_t gap_within = 0;        // ... filled within the filled tolerance
  int64_t long_gap_samples = 0;  // hidden in longer runs
  double observed_error_p50_mm = 0.0, observed_error_p99_mm = 0.0;
  // Head pose, when both tracks are given; frames invalid in either are skipped.
  int64_t head_frames = 0;
  double head_rotation_p50_deg = 0.0, head_rotation_p99_deg = 0.0, head_rotation_max_deg = 0.0;
  double head_translation_p99_mm = 0.0;  // at the face's centre

  double ObservedFraction() const {
    return observed_samples ? double(observed_within) / double(observed_samples) : 1.0;
  }
  double GapFraction() const { return gap_samples ? double(gap_within) / double(gap_samples) : 1.0; }
  std::string ToText(const ScoreOptions& options) const;
};

// Truth marks hidden samples with residual 0 (valid, not measured). Labels are matched by name;
// a truth label missing from the cleaned take counts as left out everywhere.
Result<TrackingScore> ScoreTake(const Session& cleaned,
                                const Session& truth,
                                const ScoreOptions& options = {},
                                const HeadTrack* head = nullptr,
                                const HeadTrack* truth_head = nullptr);

}  // namespace mimic::tracking
