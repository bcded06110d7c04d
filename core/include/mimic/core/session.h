// A recorded take held in memory: labeled marker trajectories, analog channels and events. What
// C3D files are read into and written from, and what offline stages (cleaning, retargeting) work on.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "mimic/core/large_buffer.h"
#include "mimic/core/marker_frame.h"
#include "mimic/core/status.h"

namespace mimic {

struct Event {
  std::string label;
  std::string context;  // e.g. "Left", "Right", "General"
  std::string description;
  double time_s = 0.0;  // since frame number 1, which is 0 s (C3D convention)
};

struct AnalogChannel {
  std::string label;
  std::string description;
  std::string unit;
  double offset = 0.0;  // value = (raw - offset) * scale * AnalogData::gen_scale
  double scale = 1.0;
};

// Analog samples kept as stored, with the calibration that turns them into values, so a
// re-written file reproduces the source bit for bit.
struct AnalogData {
  double rate_hz = 0.0;
  int samples_per_frame = 0;  // analog subframes per marker frame
  double gen_scale = 1.0;
  std::vector<AnalogChannel> channels;
  // frame-major, then subframe, then channel; size frames * samples_per_frame * channels.size().
  LargeVector<float> raw;

  size_t SamplesPerFrameAllChannels() const { return size_t(samples_per_frame) * channels.size(); }
  double Value(int64_t frame, int subframe, size_t channel) const {
    const float r =
        raw[size_t(frame) * SamplesPerFrameAllChannels() + size_t(subframe) * channels.size() + channel];
    return ((double(r) - channels[channel].offset) * channels[channel].scale) * gen_scale;
  }
};

class Session {
 public:
  double point_rate_hz = 0.0;
  int64_t first_frame_number = 1;  // number of frame 0; capture systems need not start at 1
  std::vector<std::string> labels;
  std::vector<std::string> descriptions;  // per label, may be empty
  AnalogData analog;
  std::vector<Event> events;

  int64_t frame_count() const { return frame_count_; }
  size_t marker_count() const { return labels.size(); }

  // Sets the frame count for the current labels; new samples are invalid.
  void ResizeFrames(int64_t frame_count);
  // As ResizeFrames, but new samples are left unset: for loaders that write every one.
  void ResizeFramesForOverwrite(int64_t frame_count);

  std::span<MarkerPoint> Frame(int64_t frame) {
    return {markers_.data() + size_t(frame) * labels.size(), labels.size()};
  }
  std::span<const MarkerPoint> Frame(int64_t frame) const {
    return {markers_.data() + size_t(frame) * labels.size(), labels.size()};
  }
  MarkerPoint& At(int64_t frame, size_t marker) { return Frame(frame)[marker]; }
  const MarkerPoint& At(int64_t frame, size_t marker) const { return Frame(frame)[marker]; }

  // Capture time of a stored frame from its number and the point rate.
  int64_t CaptureTimeNs(int64_t frame) const;
  LabeledFrame CopyFrame(int64_t frame) const;
  // Rate, labels, analog set-up and events without the samples: what a recorder or replay needs.
  Session WithoutFrames() const;

  // Checks that sizes agree (labels, analog samples) and the rate is positive.
  Status Validate() const;

 private:
  int64_t frame_count_ = 0;
  // frame-major, labels.size() per frame
  std::vector<MarkerPoint, LargeBufferAllocator<MarkerPoint, /*kLeaveUnset=*/true>> markers_;
};

// Where a marker has no data: runs of consecutive invalid frames.
struct MarkerGaps {
  int64_t valid_frames = 0;
  int64_t gap_count = 0;  // runs of missing frames, including at the start and end
  int64_t missing_frames = 0;
  int64_t longest_gap = 0;  // frames
};

std::vector<MarkerGaps> SummarizeGaps(const Session& session);

}  // namespace mimic
