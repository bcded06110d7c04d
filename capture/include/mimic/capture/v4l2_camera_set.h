// Several V4L2 cameras streaming at once as one CameraFrameSource. Each camera has its own thread
// that only dequeues frames and copies the grey plane out (processing never holds it up); Next()
// groups the frames into sets by exposure time (ExposureGrouper). A camera that vanishes (unplugged,
// its driver gone) is marked not streaming with a problem naming it while the others go on, and is
// looked for again by its identity about once a second; when it is back it is reopened with the
// same format and controls, and the reconnect counted.
//
// With a sync box the box's pulses time the sets (ExposureGrouper's pulse mode): each set's
// exposure_ns is its trigger pulse's instant. A camera whose frames do not follow the pulses has
// a problem saying so.
#pragma once

#include <memory>
#include <stop_token>
#include <string>
#include <vector>

#include "mimic/capture/camera_source.h"
#include "mimic/capture/sync_box.h"
#include "mimic/capture/v4l2_camera.h"
#include "mimic/capture/v4l2_io.h"
#include "mimic/core/status.h"

namespace mimic::capture {

struct V4l2CameraSetOptions {
  std::vector<V4l2CameraOptions> cameras;
  double reopen_interval_s = 1.0;  // how often a vanished camera is looked for
  int queue_frames = 8;  // frames held per camera between its thread and Next(); more are dropped, counted
  // How long a set waits for a camera that has delivered nothing for it, in frame periods past
  // the set's instant. Frames stamped at the end of the frame arrive at once, those stamped at
  // the start of the exposure one period later.
  double max_wait_periods = 2.0;
  std::shared_ptr<SyncBox> sync_box;  // optional: triggers the cameras, at their frame rate

  Status Validate() const;
};

// Thread safety: Next() from one thread at a time; cameras(), Health() and controls() from any.
class V4l2CameraSet final : public CameraFrameSource {
 public:
  // Opens every camera (an error naming the first that fails, or a camera given twice) and starts
  // their threads.
  static Result<std::unique_ptr<V4l2CameraSet>> Open(const V4l2CameraSetOptions& options,
                                                     V4l2Io& io = SystemV4l2Io());
  ~V4l2CameraSet() override;  // stops the threads and closes the cameras

  // As negotiated when the set was opened; a reopened camera must come back the same.
  const std::vector<CameraInfo>& cameras() const override { return infos_; }
  // Waits up to `timeout_ms` for the next set. False on timeout, also while every camera is away
  // being looked for; an error only when every camera has failed for good (a broken stream, not
  // a vanished device).
  Result<bool> Next(CameraFrameSet* out, int timeout_ms) override;
  CameraSourceHealth Health() const override;
  // Camera `index`'s controls as read back at its latest (re)open.
  std::vector<V4l2Control> controls(int index) const;

 private:
  struct Camera;
  explicit V4l2CameraSet(const V4l2CameraSetOptions& options, V4l2Io& io);
  // Camera `index`'s thread: dequeue and copy, and after a vanish, reopen by identity.
  void Capture(std::stop_token stop, size_t index);
  bool Reopen(Camera& camera, const CameraInfo& info, const std::string& gone);
  void Report(Camera& camera, std::string problem, bool streaming);
  void Notify();  // wakes Next()

  V4l2CameraSetOptions options_;
  V4l2Io& io_;
  std::vector<CameraInfo> infos_;
  std::vector<std::unique_ptr<Camera>> cameras_;
  struct Shared;
  std::unique_ptr<Shared> shared_;
};

}  // namespace mimic::capture
