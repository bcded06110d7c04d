// mimic's own cameras as an optical system: each set of camera images becomes one frame of
// unlabeled 3D markers (blobs per camera, then triangulation), the same MarkerFrame a NatNet
// server delivers, so tracking, retargeting, recording and the viewer take it unchanged.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "mimic/calib/camera_model.h"
#include "mimic/capture/blob_detector.h"
#include "mimic/capture/camera_source.h"
#include "mimic/capture/triangulation.h"
#include "mimic/core/marker_frame.h"
#include "mimic/core/status.h"

namespace mimic::capture {

struct CameraMarkerOptions {
  BlobDetectorOptions blobs;
  TriangulationOptions triangulation;
  // Reflection masks: learned from this many sets of the empty scene before the performer enters
  // (0: no mask), each bright pixel grown by `mask_grow_px`.
  int mask_sets = 0;
  int mask_grow_px = 3;

  Status Validate() const;
};

struct CameraMarkerHealth {
  CameraSourceHealth source;
  std::vector<int> blobs;  // per camera, in the last set
  TriangulationStats triangulation;
  int64_t masked_pixels = 0;  // over all cameras
  double process_ms = 0.0;    // blobs and triangulation for the last set, this thread's time
};

// Not thread-safe: owned by the receive thread.
class CameraMarkerSource {
 public:
  // `cameras` are the calibrated models in the source's camera order (see calib::MatchCameras).
  static Result<std::unique_ptr<CameraMarkerSource>> Create(std::unique_ptr<CameraFrameSource> source,
                                                            std::vector<calib::CameraModel> cameras,
                                                            const CameraMarkerOptions& options = {});

  // Learns the reflection masks from the next `mask_sets` sets (the scene must be empty).
  Status LearnReflections(int timeout_ms);
  // The next set's markers: frame_number counts sets from 1 (as C3D numbers frames), capture_time_ns is the
  // set's exposure instant, arrival_time_ns when the set was complete. False on timeout or the end of a
  // finite source.
  Result<bool> Next(MarkerFrame* out, int timeout_ms);

  const std::vector<CameraInfo>& cameras() const { return source_->cameras(); }
  CameraMarkerHealth Health() const;
  // "4 cameras (synthetic-0 640x480 GREY 120 Hz, ...)"
  std::string Describe() const;

 private:
  CameraMarkerSource(std::unique_ptr<CameraFrameSource> source,
                     MultiViewTriangulator triangulator,
                     const CameraMarkerOptions& options);

  std::unique_ptr<CameraFrameSource> source_;
  MultiViewTriangulator triangulator_;
  CameraMarkerOptions options_;
  std::vector<BlobDetector> detectors_;
  std::vector<ReflectionMask> masks_;
  CameraFrameSet set_;
  std::vector<CameraBlobs> blobs_;
  double process_ms_ = 0.0;
};

}  // namespace mimic::capture
