// Groups the frames of free-running cameras into sets taken at about one instant, by their
// exposure timestamps: a set gathers every camera's frame within half that camera's frame period
// of the set's earliest frame. A camera with nothing there leaves its image invalid and the set
// still goes out (counted as incomplete), once every live camera has either delivered something
// later or had `max_wait_ns` past the set's instant to do so. Frames are never reordered within
// a camera, and none is lost while fewer than `max_pending` wait per camera.
//
// With trigger pulses (a sync box's), the pulses time the sets instead: a frame belongs to the
// pulse nearest its timestamp less its camera's lag, and the set of a pulse has the pulse's
// instant. The lag is the driver's fixed delay between trigger and timestamp, estimated from the
// frames: the median of the camera's last offsets from their pulses, the first taken as the
// offset within [-1/4, 3/4) of a period. A frame that comes after its pulse's set went out is
// dropped (counted). Frames no pulse covers (none yet, or the box away) are grouped by their own
// timestamps as above.
//
// Not thread-safe: owned by the thread that hands the sets on. Storage is recycled: once warm,
// adding frames and forming sets allocates nothing.
#pragma once

#include <cstdint>
#include <limits>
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

  // Trigger pulses time the sets once their nominal period is set (> 0); until a pulse covers a
  // frame it waits as SetPulsesLive says.
  void SetPulsePeriod(int64_t period_ns);
  // A pulse on the timestamps' clock, in number order; one not after the last added is ignored.
  void AddPulse(int64_t number, int64_t t_ns);
  // Whether more pulses are coming (the box is there): while they are, a frame past the newest
  // pulse waits for its own, at most `max_wait_ns` past its timestamp. Live at first.
  void SetPulsesLive(bool live);

  int64_t sets() const { return sets_; }
  int64_t pulse_sets() const { return pulse_sets_; }  // of sets(), those timed by a pulse
  int64_t incomplete_sets() const { return incomplete_sets_; }
  int64_t dropped(int camera) const { return cameras_[size_t(camera)].dropped; }
  size_t pending(int camera) const { return cameras_[size_t(camera)].queue.size(); }
  // The camera's timestamp lag behind its pulses, as estimated; 0 before its first pulse set.
  int64_t lag_ns(int camera) const { return cameras_[size_t(camera)].lag_ns; }
  // Of the camera's last kLagFrames frames in pulse sets, those more than a quarter period off
  // their pulse beyond the lag it settled on first: a camera that is not triggered drifts away.
  int off_pulse(int camera) const;

  static constexpr size_t kLagFrames = 31;

 private:
  struct Camera {
    int64_t half_period_ns = 0;
    bool live = true;
    std::vector<CameraImage> queue;  // oldest first
    std::vector<CameraImage> spare;  // storage to hand back
    int64_t dropped = 0;
    // Offsets of the last frames in pulse sets from their pulses (a ring), and whether each was
    // off its pulse.
    std::vector<int64_t> offsets;
    std::vector<bool> off;
    size_t next_offset = 0;
    int64_t lag_ns = 0;    // follows slow changes, for matching
    bool settled = false;  // once kLagFrames offsets came: the lag to stay near
    int64_t settled_lag_ns = 0;
  };
  struct Pulse {
    int64_t number = 0, t_ns = 0;
  };
  // Where a camera's oldest frame belongs.
  struct Match {
    enum Kind { kExposure, kPulse, kPending, kLate } kind = kExposure;
    Pulse pulse;
  };
  void Recycle(Camera& camera, CameraImage&& image);
  // A frame past the newest pulse is kPending while pulses are live, however long it waited.
  Match MatchPulse(const Camera& camera, const CameraImage& image) const;
  void Learn(Camera& camera, int64_t offset_ns);

  std::vector<Camera> cameras_;
  int64_t max_wait_ns_;
  size_t max_pending_;
  int64_t sets_ = 0;
  int64_t incomplete_sets_ = 0;
  std::vector<int64_t> times_;  // scratch for the median
  int64_t pulse_period_ns_ = 0;
  bool pulses_live_ = true;
  std::vector<Pulse> pulses_;  // from the last set's pulse on, oldest first
  Pulse last_set_pulse_{-1, std::numeric_limits<int64_t>::min()};
  int64_t pulse_sets_ = 0;
  std::vector<Match> matches_;   // scratch: each camera's oldest frame's
  std::vector<int64_t> sorted_;  // scratch for the lag's median
};

}  // namespace mimic::capture
