#include "mimic/tracking/score.h"

#include <algorithm>
#include <cstdio>
#include <unordered_map>
#include <vector>

namespace mimic::tracking {
namespace {

double Percentile(std::vector<double>& values, double q) {
  if (values.empty()) return 0.0;
  const size_t k = std::min(values.size() - 1, size_t(q * double(values.size())));
  std::nth_element(values.begin(), values.begin() + long(k), values.end());
  return values[k];
}

}  // namespace

std::string TrackingScore::ToText(const ScoreOptions& options) const {
  char text[1024];
  std::snprintf(text,
                sizeof text,
                "observed samples   %lld, %.3f %% labeled within %.1f mm (%lld left out; error p50 %.2f mm, "
                "p99 %.2f mm)\n"
                "gap samples        %lld in gaps of up to %d frames, %.2f %% filled within %.1f mm; %lld in "
                "longer gaps\n",
                (long long)observed_samples,
                100.0 * ObservedFraction(),
                options.labeled_tolerance_mm,
                (long long)observed_missing,
                observed_error_p50_mm,
                observed_error_p99_mm,
                (long long)gap_samples,
                options.max_gap_frames,
                100.0 * GapFraction(),
                options.filled_tolerance_mm,
                (long long)long_gap_samples);
  std::string out = text;
  if (head_frames > 0) {
    std::snprintf(text,
                  sizeof text,
                  "head               %lld frames, rotation error p50 %.3f deg, p99 %.3f deg, max %.3f deg; "
                  "position at the face p99 %.2f mm\n",
                  (long long)head_frames,
                  head_rotation_p50_deg,
                  head_rotation_p99_deg,
                  head_rotation_max_deg,
                  head_translation_p99_mm);
    out += text;
  }
  return out;
}

Result<TrackingScore> ScoreTake(const Session& cleaned,
                                const Session& truth,
                                const ScoreOptions& options,
                                const HeadTrack* head,
                                const HeadTrack* truth_head) {
  if (cleaned.frame_count() != truth.frame_count()) {
    return InvalidArgument("the cleaned take has " + std::to_string(cleaned.frame_count()) +
                           " frames, the truth " + std::to_string(truth.frame_count()));
  }
  std::unordered_map<std::string, size_t> cleaned_index;
  for (size_t i = 0; i < cleaned.marker_count(); ++i) cleaned_index.emplace(cleaned.labels[i], i);
  TrackingScore score;
  std::vector<double> errors;
  const int64_t frames = truth.frame_count();
  for (size_t t = 0; t < truth.marker_count(); ++t) {
    const auto found = cleaned_index.find(truth.labels[t]);
    for (int64_t f = 0; f < frames;) {
      const MarkerPoint& truth_point = truth.At(f, t);
      if (!truth_point.valid) {
        ++f;
        continue;
      }
      const bool hidden = truth_point.residual_mm == 0.0;
      int64_t end = f + 1;
      while (end < frames && truth.At(end, t).valid && (truth.At(end, t).residual_mm == 0.0) == hidden) ++end;
      const bool short_gap = hidden && end - f <= options.max_gap_frames;
      for (int64_t g = f; g < end; ++g) {
        const MarkerPoint* c = found != cleaned_index.end() ? &cleaned.At(g, found->second) : nullptr;
        const bool have = c && c->valid;
        const double error = have ? (c->position_mm - truth.At(g, t).position_mm).norm() : 0.0;
        if (!hidden) {
          ++score.observed_samples;
          if (!have) {
            ++score.observed_missing;
            continue;
          }
          errors.push_back(error);
          score.observed_within += error <= options.labeled_tolerance_mm;
        } else if (short_gap) {
          ++score.gap_samples;
          score.gap_within += have && error <= options.filled_tolerance_mm;
        } else {
          ++score.long_gap_samples;
        }
      }
      f = end;
    }
  }
  score.observed_error_p50_mm = Percentile(errors, 0.5);
  score.observed_error_p99_mm = Percentile(errors, 0.99);
  if (head && truth_head) {
    // Translation is compared where the face is (the truth markers' centroid at the first frame),
    // not at the capture origin, where any rotation error would be magnified by the distance.
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    int count = 0;
    for (const MarkerPoint& p : truth.Frame(0)) {
      if (p.valid) {
        centre += p.position_mm;
        ++count;
      }
    }
    if (count > 0) centre /= count;
    std::vector<double> rotation, translation;
    const size_t n = std::min(head->size(), truth_head->size());
    for (size_t f = 0; f < n; ++f) {
      if (!head->valid[f] || !truth_head->valid[f]) continue;
      rotation.push_back(RotationAngleDeg(head->poses[f].rotation, truth_head->poses[f].rotation));
      translation.push_back((head->poses[f].Apply(centre) - truth_head->poses[f].Apply(centre)).norm());
    }
    score.head_frames = int64_t(rotation.size());
    if (!rotation.empty()) score.head_rotation_max_deg = *std::max_element(rotation.begin(), rotation.end());
    score.head_rotation_p50_deg = Percentile(rotation, 0.5);
    score.head_rotation_p99_deg = Percentile(rotation, 0.99);
    score.head_translation_p99_mm = Percentile(translation, 0.99);
  }
  return score;
}

}  // namespace mimic::tracking
