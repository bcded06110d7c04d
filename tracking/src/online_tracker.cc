#include "mimic/tracking/online_tracker.h"

#include <algorithm>

#include "mimic/tracking/stabilized_take.h"
#include "overlap_merge.h"

namespace mimic::tracking {

Status OnlineOptions::Validate() const {
  if (!(merge_mm >= 0.0)) return InvalidArgument("the merge distance must not be negative");
  if (fill_frames < 0) return InvalidArgument("the fill length must not be negative");
  if (smooth_frames < 1) return InvalidArgument("the smoothing length must be at least 1 frame");
  if (reacquire_after_frames < 1) return InvalidArgument("the re-acquisition delay must be at least 1 frame");
  return labeler.Validate();
}

struct OnlineTracker::Impl {
  OnlineOptions options;
  FrameLabeler labeler;
  OverlapMerger merger;
  OnlineStats stats;
  OnlineFrame out;
  bool acquired = false;
  int frames_poor = 0;
  std::vector<Eigen::Vector3d> points, merged;
  std::vector<uint32_t> group_of;
  std::vector<size_t> source_of_group;
  // Per label, the last smooth_frames positions in head coordinates (a ring) and how many of them
  // are consecutive up to now.
  std::vector<Eigen::Vector3d> history;
  std::vector<int> history_count;
  int64_t ring = 0;

  Impl(MarkerTemplate t, OnlineOptions o) : options(o), labeler(std::move(t), o.labeler) {
    const size_t n = labeler.marker_template().size();
    history.assign(n * size_t(options.smooth_frames), Eigen::Vector3d::Zero());
    history_count.assign(n, 0);
    out.labeled.markers.resize(n);
  }
};

OnlineTracker::OnlineTracker(MarkerTemplate marker_template, OnlineOptions options)
    : impl_(std::make_unique<Impl>(std::move(marker_template), options)) {}
OnlineTracker::~OnlineTracker() = default;
OnlineTracker::OnlineTracker(OnlineTracker&&) noexcept = default;
OnlineTracker& OnlineTracker::operator=(OnlineTracker&&) noexcept = default;
const OnlineStats& OnlineTracker::stats() const { return impl_->stats; }
const MarkerTemplate& OnlineTracker::marker_template() const { return impl_->labeler.marker_template(); }
std::vector<size_t> OnlineTracker::HeadMarkers() const { return impl_->labeler.HeadMarkers(); }

const OnlineFrame& OnlineTracker::Process(const MarkerFrame& frame) {
  Impl& m = *impl_;
  ++m.stats.frames;
  OnlineFrame& out = m.out;
  out.labeled.frame_number = frame.frame_number;
  out.labeled.capture_time_ns = frame.capture_time_ns;
  out.labeled.arrival_time_ns = frame.arrival_time_ns;
  for (MarkerPoint& p : out.labeled.markers) p = MarkerPoint{};

  m.points.clear();
  m.source_of_group.clear();
  for (const MarkerPoint& p : frame.points) {
    if (p.valid && p.position_mm.allFinite()) m.points.push_back(p.position_mm);
  }
  m.stats.merged_points += int64_t(m.merger.Merge(m.points, m.options.merge_mm, &m.merged, &m.group_of));
  // A merged point reports the residual and cameras of its first source point.
  m.source_of_group.assign(m.merged.size(), SIZE_MAX);
  {
    size_t valid_index = 0;
    for (size_t i = 0; i < frame.points.size(); ++i) {
      const MarkerPoint& p = frame.points[i];
      if (!p.valid || !p.position_mm.allFinite()) continue;
      size_t& source = m.source_of_group[m.group_of[valid_index++]];
      if (source == SIZE_MAX) source = i;
    }
  }

  const size_t n = out.labeled.markers.size();
  if (!m.acquired) {
    m.acquired = m.labeler.Acquire(m.merged).ok();
    if (m.acquired) {
      ++m.stats.acquisitions;
      m.frames_poor = 0;
      std::fill(m.history_count.begin(), m.history_count.end(), 0);
    }
  } else {
    m.labeler.Step(m.merged);
  }
  out.acquired = m.acquired;
  if (!m.acquired) {
    ++m.stats.frames_unlabeled;
    out.head_valid = false;
    out.head_source = HeadSource::kPredicted;
    return out;
  }
  out.head = m.labeler.head();
  out.head_source = m.labeler.head_source();
  out.head_valid = out.head_source != HeadSource::kPredicted;

  const std::span<const int32_t> assigned = m.labeler.point_of_label();
  const size_t window = size_t(m.options.smooth_frames);
  const size_t slot = size_t(m.ring % int64_t(window));
  size_t labeled = 0;
  for (size_t l = 0; l < n; ++l) {
    MarkerPoint& p = out.labeled.markers[l];
    if (assigned[l] >= 0) {
      ++labeled;
      Eigen::Vector3d* h = &m.history[l * window];
      h[slot] = m.labeler.ReferencePosition(l);
      m.history_count[l] = std::min<int>(m.history_count[l] + 1, int(window));
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int k = 0; k < m.history_count[l]; ++k) sum += h[(slot + window - size_t(k)) % window];
      const MarkerPoint& source = frame.points[m.source_of_group[size_t(assigned[l])]];
      p = MarkerPoint::Measured(out.head.Apply(sum / double(m.history_count[l])),
                                std::max(0.1, source.residual_mm));
      p.camera_mask = source.camera_mask;
    } else {
      m.history_count[l] = 0;
      if (m.labeler.frames_lost(l) <= m.options.fill_frames) {
        p = MarkerPoint::Measured(m.labeler.PredictedPosition(l), 0.0);
        ++m.stats.filled_samples;
      }
    }
  }
  ++m.ring;
  m.frames_poor = 2 * labeled < n ? m.frames_poor + 1 : 0;
  if (m.frames_poor >= m.options.reacquire_after_frames) m.acquired = false;
  return out;
}

Result<CleanResult> TrackSessionOnline(const Session& raw,
                                       const MarkerTemplate& marker_template,
                                       const OnlineOptions& options,
                                       const CleanProgress& progress) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (raw.frame_count() == 0 || raw.marker_count() == 0) return InvalidArgument("the raw take has no points");
  if (marker_template.size() < 3) return InvalidArgument("the template needs at least three markers");
  OnlineTracker tracker(marker_template, options);
  CleanResult result;
  const int64_t frames = raw.frame_count();
  const size_t n = marker_template.size();
  result.cleaned.point_rate_hz = raw.point_rate_hz;
  result.cleaned.first_frame_number = raw.first_frame_number;
  result.cleaned.labels = marker_template.Labels();
  result.cleaned.analog = raw.analog;
  result.cleaned.events = raw.events;
  result.cleaned.ResizeFrames(frames);
  result.stabilized = result.cleaned;
  result.head.Resize(size_t(frames));
  result.kinds.assign(size_t(frames) * n, SampleKind::kMissing);
  MarkerFrame input;
  for (int64_t f = 0; f < frames; ++f) {
    input.frame_number = raw.first_frame_number + f;
    input.capture_time_ns = raw.CaptureTimeNs(f);
    input.points.assign(raw.Frame(f).begin(), raw.Frame(f).end());
    const OnlineFrame& out = tracker.Process(input);
    result.summary.raw_points += int64_t(std::count_if(
        input.points.begin(), input.points.end(), [](const MarkerPoint& p) { return p.valid; }));
    result.head.poses[size_t(f)] = out.head;
    result.head.valid[size_t(f)] = out.head_valid;
    result.summary.head_from_markers += out.head_source == HeadSource::kHeadMarkers;
    result.summary.head_from_skin += out.head_source == HeadSource::kSkinFallback;
    for (size_t l = 0; l < n; ++l) {
      const MarkerPoint& p = out.labeled.markers[l];
      if (!p.valid) continue;
      result.cleaned.At(f, l) = p;
      MarkerPoint& s = result.stabilized.At(f, l);
      s = p;
      s.position_mm = out.head.ApplyInverse(p.position_mm);
      const bool measured = p.residual_mm > 0.0;
      result.kinds[size_t(f) * n + l] = measured ? SampleKind::kMeasured : SampleKind::kFilled;
      (measured ? result.summary.labeled_samples : result.summary.filled_samples) += 1;
    }
    if (progress && (f % 2048 == 0 || f + 1 == frames))
      progress("tracking online", double(f + 1) / double(frames));
  }
  CleanSummary& summary = result.summary;
  summary.frames = frames;
  summary.raw_trajectories = raw.marker_count();
  summary.merged_points = tracker.stats().merged_points;
  summary.missing_samples =
      int64_t(std::count(result.kinds.begin(), result.kinds.end(), SampleKind::kMissing));
  summary.unlabeled_points = summary.raw_points - summary.merged_points - summary.labeled_samples;
  for (const size_t l : tracker.HeadMarkers())
    summary.head_markers.push_back(marker_template.markers[l].label);
  for (size_t l = 0; l < n; ++l) {
    bool seen = false;
    for (int64_t f = 0; f < frames && !seen; ++f)
      seen = result.kinds[size_t(f) * n + l] == SampleKind::kMeasured;
    if (!seen) summary.never_seen.push_back(marker_template.markers[l].label);
  }
  return result;
}

}  // namespace mimic::tracking
