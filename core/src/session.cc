#include "mimic/core/session.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace mimic {

void Session::ResizeFrames(int64_t frame_count) {
  const size_t old_size = markers_.size();
  ResizeFramesForOverwrite(frame_count);
  if (markers_.size() > old_size) std::fill(markers_.begin() + long(old_size), markers_.end(), MarkerPoint{});
}

void Session::ResizeFramesForOverwrite(int64_t frame_count) {
  frame_count_ = frame_count;
  markers_.resize(size_t(frame_count) * labels.size());
}

int64_t Session::CaptureTimeNs(int64_t frame) const {
  if (point_rate_hz <= 0.0) return 0;
  return std::llround(double(first_frame_number - 1 + frame) * 1e9 / point_rate_hz);
}

LabeledFrame Session::CopyFrame(int64_t frame) const {
  LabeledFrame out;
  out.frame_number = first_frame_number + frame;
  out.capture_time_ns = CaptureTimeNs(frame);
  const auto points = Frame(frame);
  out.markers.assign(points.begin(), points.end());
  return out;
}

Session Session::WithoutFrames() const {
  Session out;
  out.point_rate_hz = point_rate_hz;
  out.first_frame_number = first_frame_number;
  out.labels = labels;
  out.descriptions = descriptions;
  out.analog.rate_hz = analog.rate_hz;
  out.analog.samples_per_frame = analog.samples_per_frame;
  out.analog.gen_scale = analog.gen_scale;
  out.analog.channels = analog.channels;
  out.events = events;
  return out;
}

Status Session::Validate() const {
  if (!(point_rate_hz > 0.0) || !std::isfinite(point_rate_hz)) {
    return InvalidArgument("session: point rate must be positive, got " + std::to_string(point_rate_hz));
  }
  if (markers_.size() != size_t(frame_count_) * labels.size()) {
    return FailedPrecondition(
        "session: marker storage does not match frames x labels; call "
        "ResizeFrames after changing labels");
  }
  if (!descriptions.empty() && descriptions.size() != labels.size()) {
    return InvalidArgument("session: " + std::to_string(descriptions.size()) + " descriptions for " +
                           std::to_string(labels.size()) + " labels");
  }
  const size_t analog_expected = size_t(frame_count_) * analog.SamplesPerFrameAllChannels();
  if (analog.raw.size() != analog_expected) {
    return InvalidArgument("session: analog holds " + std::to_string(analog.raw.size()) +
                           " samples, frames x subframes x channels is " + std::to_string(analog_expected));
  }
  if (!analog.channels.empty() && !(analog.rate_hz > 0.0)) {
    return InvalidArgument("session: analog channels need a positive analog rate");
  }
  return Status::Ok();
}

std::vector<MarkerGaps> SummarizeGaps(const Session& session) {
  std::vector<MarkerGaps> gaps(session.marker_count());
  std::vector<int64_t> run(session.marker_count(), 0);
  for (int64_t f = 0; f < session.frame_count(); ++f) {
    const auto frame = session.Frame(f);
    for (size_t i = 0; i < frame.size(); ++i) {
      MarkerGaps& g = gaps[i];
      if (frame[i].valid) {
        ++g.valid_frames;
        run[i] = 0;
        continue;
      }
      if (run[i]++ == 0) ++g.gap_count;
      ++g.missing_frames;
      g.longest_gap = std::max(g.longest_gap, run[i]);
    }
  }
  return gaps;
}

}  // namespace mimic
