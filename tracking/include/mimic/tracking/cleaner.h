// Offline cleaning of a raw take (report section 3.2, made automatic): overlap markers merged,
// the template found at the reference frame, markers tracked backwards and forwards from it with
// the head's motion removed, swaps repaired, gaps filled, an N-frame centred average, and the head
// motion put back. Also the online tracker run over a file, to score it offline.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/session.h"
#include "mimic/core/status.h"
#include "mimic/tracking/labeler.h"
#include "mimic/tracking/marker_template.h"
#include "mimic/tracking/rigid_transform.h"

namespace mimic::tracking {

enum class SampleKind : uint8_t { kMissing, kMeasured, kFilled };

struct CleanOptions {
  int64_t reference_frame = 0;
  double merge_mm = 1.0;    // points closer than this in one frame are one marker
  int smooth_frames = 7;    // centred average over this many frames; 0 or 1 turns it off
  int max_gap_frames = 20;  // longer gaps stay invalid
  bool repair_swaps = true;
  LabelerOptions labeler;

  Status Validate() const;
};

struct CleanSummary {
  int64_t frames = 0;
  size_t raw_trajectories = 0;
  int64_t raw_points = 0;
  int64_t merged_points = 0;        // overlap duplicates folded into their marker
  size_t overlap_trajectories = 0;  // raw trajectories that were a duplicate somewhere
  int64_t unlabeled_points = 0;     // ghosts and anything else no label took
  int64_t labeled_samples = 0;
  int64_t filled_samples = 0;
  int64_t filled_gaps = 0;
  int64_t missing_samples = 0;  // left invalid: gaps beyond the limit, or no data
  int64_t swaps_repaired = 0;
  int64_t head_from_markers = 0, head_from_skin = 0, head_interpolated = 0;
  std::vector<std::string> head_markers;          // what served as the headband
  std::vector<std::string> missing_at_reference;  // template labels not found at the reference frame
  std::vector<std::string> never_seen;            // template labels no frame gave data for

  std::string ToText() const;
};

struct CleanResult {
  Session cleaned;     // the template's labels, the raw take's frame count, rate and numbering
  Session stabilized;  // the same with the head's motion removed: reference-frame coordinates
  HeadTrack head;
  std::vector<SampleKind> kinds;  // frame-major, one per label
  CleanSummary summary;
};

// Called now and then with the stage and how far it has come (0..1).
using CleanProgress = std::function<void(std::string_view stage, double fraction)>;

Result<CleanResult> CleanSession(const Session& raw,
                                 const MarkerTemplate& marker_template,
                                 const CleanOptions& options,
                                 const CleanProgress& progress = {});

}  // namespace mimic::tracking
