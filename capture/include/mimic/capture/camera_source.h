// Images from a set of marker cameras, whatever delivers them: V4L2 devices, the synthetic rig of
// the tests, or recorded frames. Everything above (blobs, triangulation, calibration) sees only
// this interface, so it is tested without hardware.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::capture {

// One exposure of one camera, 8-bit grey (the Y plane of YUYV or MJPEG, or GREY as delivered).
struct CameraImage {
  int width = 0, height = 0;
  int stride = 0;  // bytes per row
  std::vector<uint8_t> pixels;
  int64_t sequence = 0;     // the driver's frame counter: a gap is a dropped frame
  int64_t exposure_ns = 0;  // when the exposure started (or ended, see CameraInfo), steady clock
  bool valid = false;       // false: this camera delivered nothing for the set

  const uint8_t* row(int y) const { return pixels.data() + size_t(y) * size_t(stride); }
};

// What a source knows about each camera, in the order of CameraFrameSet::images.
struct CameraInfo {
  std::string id;     // stable across re-plugging and reboots: the calibration is tied to it
  std::string label;  // for people: device path and model
  int width = 0, height = 0;
  double frames_per_second = 0.0;
  std::string pixel_format;             // "GREY", "YUYV", "MJPG" or "synthetic"
  bool timestamp_end_of_frame = false;  // the driver stamps when the frame was received, not exposed
};

// One image per camera (or none, when a camera dropped or vanished), taken at about one instant.
struct CameraFrameSet {
  int64_t number = 0;       // counts sets delivered, from 0
  int64_t exposure_ns = 0;  // the set's instant: the median of its images' exposures
  std::vector<CameraImage> images;
};

struct CameraSourceHealth {
  struct Camera {
    int64_t frames = 0;
    int64_t dropped = 0;  // sequence gaps and frames never matched into a set
    int64_t reconnects = 0;
    bool streaming = false;
    std::string problem;  // empty while streaming; else what went wrong, naming the camera
  };
  std::vector<Camera> cameras;
  int64_t sets = 0;
  int64_t incomplete_sets = 0;  // sets missing at least one camera
};

class CameraFrameSource {
 public:
  virtual ~CameraFrameSource() = default;
  virtual const std::vector<CameraInfo>& cameras() const = 0;
  // Waits up to `timeout_ms` for the next set, reusing `out`'s storage. Returns false on timeout
  // and at the end of a finite source; an error only when no camera can deliver any more.
  virtual Result<bool> Next(CameraFrameSet* out, int timeout_ms) = 0;
  virtual CameraSourceHealth Health() const = 0;
};

}  // namespace mimic::capture
