#include "mimic/capture/replay_source.h"

#include <cmath>
#include <thread>

namespace mimic::capture {

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

Status ReplayOptions::Validate() const {
  if (!(speed >= 0.0) || !std::isfinite(speed)) {
    return InvalidArgument("replay: speed must be >= 0 (0 = as fast as possible), got " +
                           std::to_string(speed));
  }
  return Status::Ok();
}

Result<ReplaySource> ReplaySource::Open(const std::filesystem::path& path, const ReplayOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  auto reader = C3dFrameReader::Open(path);
  if (!reader.ok()) return reader.status();
  if (reader->info().frame_count == 0) {
    return DataLoss(path.string() + ": the take holds no frames to replay");
  }
  if (options.speed > 0.0 && !(reader->layout().point_rate_hz > 0.0)) {
    return DataLoss(path.string() + ": the take has no frame rate, so it can only replay at speed 0");
  }
  return ReplaySource(std::move(reader.value()), options);
}

Result<bool> ReplaySource::Next(LabeledFrame* frame) {
  const int64_t count = reader_.info().frame_count;
  if (next_index_ >= count) {
    if (!options_.loop) return false;
    next_index_ = 0;
    ++loops_;
  }
  if (delivered_ == 0) start_ = std::chrono::steady_clock::now();
  if (options_.speed > 0.0) {
    // Pace against the start so timing errors do not accumulate over a long take.
    const double due_s = double(delivered_) / (reader_.layout().point_rate_hz * options_.speed);
    std::this_thread::sleep_until(start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                               std::chrono::duration<double>(due_s)));
  }
  MIMIC_RETURN_IF_ERROR(reader_.Read(next_index_, frame));
  // A looped take keeps counting frames and time forward, as a live source would.
  const int64_t played = loops_ * count + next_index_;
  frame->frame_number = reader_.layout().first_frame_number + played;
  frame->capture_time_ns = reader_.layout().CaptureTimeNs(played);
  frame->arrival_time_ns = SteadyNowNs();
  ++next_index_;
  ++delivered_;
  return true;
}

void Unlabel(const LabeledFrame& labeled, MarkerFrame* out) {
  out->frame_number = labeled.frame_number;
  out->capture_time_ns = labeled.capture_time_ns;
  out->arrival_time_ns = labeled.arrival_time_ns;
  out->points.clear();
  for (const MarkerPoint& m : labeled.markers) {
    if (m.valid) out->points.push_back(m);
  }
}

}  // namespace mimic::capture
