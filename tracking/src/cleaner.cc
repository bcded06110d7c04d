#include "mimic/tracking/cleaner.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "mimic/tracking/stabilized_take.h"
#include "overlap_merge.h"

namespace mimic::tracking {
namespace {

// One frame's points after overlap merging, kept for both tracking passes.
struct FramePoints {
  std::vector<int64_t> offsets{0};
  std::vector<Eigen::Vector3d> positions;
  std::vector<float> residuals;
  std::vector<uint16_t> camera_masks;

  std::span<const Eigen::Vector3d> Frame(int64_t f) const {
    return {positions.data() + offsets[size_t(f)], size_t(offsets[size_t(f) + 1] - offsets[size_t(f)])};
  }
};

void Report(const CleanProgress& progress, std::string_view stage, int64_t done, int64_t total) {
  if (progress && total > 0 && (done % 2048 == 0 || done == total))
    progress(stage, double(done) / double(total));
}

}  // namespace

Status CleanOptions::Validate() const {
  if (!(merge_mm >= 0.0)) return InvalidArgument("--merge-mm must not be negative");
  if (smooth_frames < 0) return InvalidArgument("--smooth must not be negative");
  if (max_gap_frames < 0) return InvalidArgument("--max-gap must not be negative");
  return labeler.Validate();
}

std::string CleanSummary::ToText() const {
  std::ostringstream out;
  out << "frames            " << frames << "\n"
      << "raw trajectories  " << raw_trajectories << " (" << raw_points << " points)\n"
      << "overlap merged    " << merged_points << " points from " << overlap_trajectories << " trajectories\n"
      << "labeled samples   " << labeled_samples << "\n"
      << "unlabeled points  " << unlabeled_points << " (ghosts and extras, dropped)\n"
      << "filled            " << filled_samples << " samples in " << filled_gaps << " gaps\n"
      << "left invalid      " << missing_samples << " samples (gaps beyond the limit or no data)\n"
      << "swaps repaired    " << swaps_repaired << "\n"
      << "head pose         " << head_from_markers << " frames from head markers, " << head_from_skin
      << " from skin markers, " << head_interpolated << " interpolated\n"
      << "head markers      ";
  for (size_t i = 0; i < head_markers.size(); ++i) out << (i ? " " : "") << head_markers[i];
  out << (head_markers.empty() ? "(none found: skin markers only)" : "") << "\n";
  auto list = [&](const char* title, const std::vector<std::string>& labels) {
    if (labels.empty()) return;
    out << title;
    for (size_t i = 0; i < labels.size(); ++i) out << (i ? " " : "") << labels[i];
    out << "\n";
  };
  list("not at reference  ", missing_at_reference);
  list("never seen        ", never_seen);
  return out.str();
}

Result<CleanResult> CleanSession(const Session& raw,
                                 const MarkerTemplate& marker_template,
                                 const CleanOptions& options,
                                 const CleanProgress& progress) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  const int64_t frames = raw.frame_count();
  const size_t labels = marker_template.size();
  if (frames == 0 || raw.marker_count() == 0) return InvalidArgument("the raw take has no points");
  if (labels < 3) return InvalidArgument("the template needs at least three markers");
  if (options.reference_frame < 0 || options.reference_frame >= frames) {
    return InvalidArgument("reference frame " + std::to_string(options.reference_frame) +
                           " is outside the take's 0.." + std::to_string(frames - 1));
  }
  CleanResult result;
  CleanSummary& summary = result.summary;
  summary.frames = frames;
  summary.raw_trajectories = raw.marker_count();

  // Overlap merging, frame by frame.
  FramePoints points;
  points.positions.reserve(size_t(frames) * labels);
  {
    OverlapMerger merger;
    std::vector<Eigen::Vector3d> frame_points, merged;
    std::vector<uint32_t> slot_of_point, group_of;
    std::vector<float> residual_sum;
    std::vector<uint16_t> mask;
    std::vector<uint32_t> first_slot_of_group;
    std::vector<int> members;
    std::vector<bool> overlap_slot(raw.marker_count(), false);
    for (int64_t f = 0; f < frames; ++f) {
      frame_points.clear();
      slot_of_point.clear();
      const std::span<const MarkerPoint> frame = raw.Frame(f);
      for (size_t slot = 0; slot < frame.size(); ++slot) {
        if (!frame[slot].valid || !frame[slot].position_mm.allFinite()) continue;
        frame_points.push_back(frame[slot].position_mm);
        slot_of_point.push_back(uint32_t(slot));
      }
      summary.raw_points += int64_t(frame_points.size());
      summary.merged_points += int64_t(merger.Merge(frame_points, options.merge_mm, &merged, &group_of));
      residual_sum.assign(merged.size(), 0.0f);
      mask.assign(merged.size(), 0);
      first_slot_of_group.assign(merged.size(), UINT32_MAX);
      members.assign(merged.size(), 0);
      for (size_t p = 0; p < frame_points.size(); ++p) {
        const uint32_t g = group_of[p];
        const MarkerPoint& source = frame[slot_of_point[p]];
        residual_sum[g] += float(std::max(0.0, source.residual_mm));
        mask[g] |= source.camera_mask;
        ++members[g];
        if (first_slot_of_group[g] == UINT32_MAX) {
          first_slot_of_group[g] = slot_of_point[p];
        } else {
          overlap_slot[slot_of_point[p]] = true;
        }
      }
      for (size_t g = 0; g < merged.size(); ++g) {
        points.positions.push_back(merged[g]);
        points.residuals.push_back(residual_sum[g] / float(members[g]));
        points.camera_masks.push_back(mask[g]);
      }
      points.offsets.push_back(int64_t(points.positions.size()));
      Report(progress, "merging overlaps", f + 1, frames);
    }
    summary.overlap_trajectories = size_t(std::count(overlap_slot.begin(), overlap_slot.end(), true));
  }

  // Tracking: forwards from the reference frame, then backwards from it.
  std::vector<int32_t> point_of(size_t(frames) * labels, -1);
  std::vector<RigidTransform> head_pose(static_cast<size_t>(frames));
  std::vector<HeadSource> head_source(size_t(frames), HeadSource::kPredicted);
  FrameLabeler labeler(marker_template, options.labeler);
  {
    Status acquired = labeler.Acquire(points.Frame(options.reference_frame));
    if (!acquired.ok()) {
      return Status(acquired.code(),
                    "reference frame " + std::to_string(options.reference_frame) + ": " + acquired.message());
    }
  }
  auto record = [&](int64_t f) {
    const std::span<const int32_t> assigned = labeler.point_of_label();
    std::copy(assigned.begin(), assigned.end(), point_of.begin() + f * int64_t(labels));
    head_pose[size_t(f)] = labeler.head();
    head_source[size_t(f)] = labeler.head_source();
  };
  record(options.reference_frame);
  for (size_t l = 0; l < labels; ++l) {
    if (point_of[size_t(options.reference_frame) * labels + l] < 0) {
      summary.missing_at_reference.push_back(marker_template.markers[l].label);
    }
  }
  const std::shared_ptr<const FrameLabeler::State> start = labeler.SaveState();
  int64_t tracked = 1;
  for (int64_t f = options.reference_frame + 1; f < frames; ++f) {
    labeler.Step(points.Frame(f));
    record(f);
    Report(progress, "tracking", ++tracked, frames);
  }
  for (const size_t l : labeler.HeadMarkers())
    summary.head_markers.push_back(marker_template.markers[l].label);
  labeler.RestoreState(*start);
  for (int64_t f = options.reference_frame - 1; f >= 0; --f) {
    labeler.Step(points.Frame(f));
    record(f);
    Report(progress, "tracking", ++tracked, frames);
  }

  // The head track: fitted poses, with the frames that had nothing to fit interpolated.
  result.head.Resize(size_t(frames));
  for (int64_t f = 0; f < frames; ++f) {
    result.head.poses[size_t(f)] = head_pose[size_t(f)];
    result.head.valid[size_t(f)] = head_source[size_t(f)] != HeadSource::kPredicted;
    summary.head_from_markers += head_source[size_t(f)] == HeadSource::kHeadMarkers;
    summary.head_from_skin += head_source[size_t(f)] == HeadSource::kSkinFallback;
  }
  summary.head_interpolated = InterpolateHeadGaps(&result.head);
  if (summary.head_interpolated < 0) return FailedPrecondition("the head could not be found in any frame");
  {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const TemplateMarker& m : marker_template.markers) centre += m.position_mm;
    SmoothHeadTrack(&result.head, options.smooth_frames, centre / double(labels));
  }

  // Head motion removed: every labeled sample in reference coordinates.
  StabilizedTake take(marker_template, frames);
  for (int64_t f = 0; f < frames; ++f) {
    const RigidTransform& pose = result.head.poses[size_t(f)];
    const size_t base = points.offsets[size_t(f)];
    for (size_t l = 0; l < labels; ++l) {
      const int32_t p = point_of[size_t(f) * labels + l];
      if (p < 0) continue;
      take.SetMeasured(f,
                       l,
                       pose.ApplyInverse(points.positions[base + size_t(p)]),
                       std::max(0.1f, points.residuals[base + size_t(p)]),
                       points.camera_masks[base + size_t(p)]);
    }
    const int64_t in_frame = points.offsets[size_t(f) + 1] - points.offsets[size_t(f)];
    summary.unlabeled_points += in_frame - int64_t(std::count_if(point_of.begin() + f * int64_t(labels),
                                                                 point_of.begin() + (f + 1) * int64_t(labels),
                                                                 [](int32_t p) { return p >= 0; }));
  }
  summary.labeled_samples = take.CountKind(SampleKind::kMeasured);
  if (options.repair_swaps) summary.swaps_repaired = take.RepairSwaps(options.labeler.max_gate_mm);
  if (progress) progress("filling gaps", 0.0);
  const GapFillCounts fill = take.FillGaps(options.max_gap_frames);
  summary.filled_samples = fill.samples;
  summary.filled_gaps = fill.gaps;
  if (progress) progress("smoothing", 0.0);
  take.Smooth(options.smooth_frames);
  summary.missing_samples = take.CountKind(SampleKind::kMissing);
  for (size_t l = 0; l < labels; ++l) {
    if (!take.EverMeasured(l)) summary.never_seen.push_back(marker_template.markers[l].label);
  }

  result.stabilized = take.ToSession(raw, nullptr);
  result.cleaned = take.ToSession(raw, &result.head);
  result.kinds = take.kinds();
  if (progress) progress("done", 1.0);
  return result;
}

}  // namespace mimic::tracking
