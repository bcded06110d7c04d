// Plays a recorded C3D take back as a live source: frames come out at the take's rate (or faster,
// or as fast as possible), stamped with capture and arrival times like frames off the network.
// Memory stays bounded whatever the take's length. Used by `mimic demo` and by CI to drive the
// live pipeline from files.
#pragma once

#include <chrono>
#include <filesystem>

#include "mimic/capture/c3d_reader.h"
#include "mimic/core/marker_frame.h"
#include "mimic/core/status.h"

namespace mimic::capture {

struct ReplayOptions {
  // Playback speed: 1 is real time, 2 twice as fast; 0 plays as fast as the consumer takes frames.
  double speed = 1.0;
  // Start over at the end instead of reporting end of take.
  bool loop = false;

  Status Validate() const;
};

// Not thread-safe: owned by the capture thread.
class ReplaySource {
 public:
  static Result<ReplaySource> Open(const std::filesystem::path& path, const ReplayOptions& options = {});

  const C3dFileInfo& info() const { return reader_.info(); }
  const Session& layout() const { return reader_.layout(); }

  // Waits until the next frame is due and decodes it into `frame`, reusing its storage. Returns
  // false at the end of the take (never when looping).
  Result<bool> Next(LabeledFrame* frame);

  int64_t frames_delivered() const { return delivered_; }

 private:
  ReplaySource(C3dFrameReader reader, const ReplayOptions& options)
      : reader_(std::move(reader)), options_(options) {}

  C3dFrameReader reader_;
  ReplayOptions options_;
  int64_t next_index_ = 0;
  int64_t loops_ = 0;
  int64_t delivered_ = 0;
  std::chrono::steady_clock::time_point start_{};
};

// The points an optical system would send for a labeled frame: the valid ones, labels dropped.
void Unlabel(const LabeledFrame& labeled, MarkerFrame* out);

int64_t SteadyNowNs();

}  // namespace mimic::capture
