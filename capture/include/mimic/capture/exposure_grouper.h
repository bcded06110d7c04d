// Groups the frames of free-running cameras into sets taken at about one instant, by their
// exposure timestamps: a set gathers every camera's frame within half that camera's frame period
// of the set's earliest frame. A camera with nothing there leaves its image invalid and the set
// still goes out (counted as incomplete), once every live camera has either delivered something
// later or had `max_wait_ns` past the set's instant to do so. Frames are never reordered within
// a camera, and none is lost while fewer than `max_pending` wait per camera.
//
// Not thread-safe: owned by the thread that hands the sets on. Storage is recycled: once warm,
// adding frames and forming sets allocates nothing.
#pragma once

#include <cstdint>
#include <vector>

#include "mimic/capture/camera_source.h"

namespace mimic::capture {

class ExposureGrouper {
 public:
  // `period_ns`: each camera's frame period (> 0); `max_wait_ns`: how long past a set's instant
  // (on the exposure timestamps' clock) a camera that has delivered nothing more is waited for.
  ExposureGrouper(std::vector<int64_t> period_ns, int64_t max_wait_ns, int max_pending = 8);

  int camera_count() const { return int(cameras_.size()); }
  // Takes `image` into camera `camera`'s queue by swapping storage: `image` comes back holding
  // spare storage to fill next. A full queue drops its oldest frame (counted in dropped()).
  void Add(int camera, CameraImage* image);
  // A camera that is not live (vanished) is not waited for. Cameras start live.
  void SetLive(int camera, bool live);
  // The next set, when it is due at `now_ns` (steady clock, as the timestamps); false while a live
  // camera may still deliver into it. `out->images` gets one entry per camera; storage is reused.
  bool Next(int64_t now_ns, CameraFrameSet* out);
  // When the oldest queued frame stops waiting for cameras that have not delivered: Next() is
  // worth calling again then even if nothing arrives. INT64_MAX with nothing queued.
  int64_t due_ns() const;

  int64_t sets() const { return sets_; }
  int64_t incomplete_sets() const { return incomplete_sets_; }
  int64_t dropped(int camera) const { return cameras_[size_t(camera)].dropped; }
  size_t pending(int camera) const { return cameras_[size_t(camera)].queue.size(); }

 private:
  struct Camera {
    int64_t half_period_ns = 0;
    bool live = true;
    std::vector<CameraImage> queue;  // oldest first
    std::vector<CameraImage> spare;  // storage to hand back
    int64_t dropped = 0;
  };
  void Recycle(Camera& camera, CameraImage&& image);

  std::vector<Camera> cameras_;
  int64_t max_wait_ns_;
  size_t max_pending_;
  int64_t sets_ = 0;
  int64_t incomplete_sets_ = 0;
  std::vector<int64_t> times_;  // scratch for the median
};

}  // namespace mimic::capture
