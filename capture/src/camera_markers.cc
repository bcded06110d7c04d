#include "mimic/capture/camera_markers.h"

#include <chrono>
#include <cstdio>

#include "mimic/capture/replay_source.h"

namespace mimic::capture {

Status CameraMarkerOptions::Validate() const {
  MIMIC_RETURN_IF_ERROR(blobs.Validate());
  MIMIC_RETURN_IF_ERROR(triangulation.Validate());
  if (mask_sets < 0) return InvalidArgument("cameras: mask_sets must be >= 0");
  if (mask_grow_px < 0 || mask_grow_px > 32) return InvalidArgument("cameras: mask_grow_px must be 0 to 32");
  return Status::Ok();
}

Result<std::unique_ptr<CameraMarkerSource>> CameraMarkerSource::Create(
    std::unique_ptr<CameraFrameSource> source,
    std::vector<calib::CameraModel> cameras,
    const CameraMarkerOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (!source) return InvalidArgument("cameras: no camera source");
  const std::vector<CameraInfo>& infos = source->cameras();
  if (infos.size() != cameras.size()) {
    return InvalidArgument("cameras: the source has " + std::to_string(infos.size()) +
                           " cameras, the calibration " + std::to_string(cameras.size()));
  }
  for (size_t i = 0; i < cameras.size(); ++i) {
    const calib::CameraIntrinsics& k = cameras[i].intrinsics;
    if (infos[i].id != cameras[i].id) {
      return InvalidArgument("cameras: camera " + std::to_string(i) + " is " + infos[i].id +
                             " but the calibration's is " + cameras[i].id);
    }
    if (infos[i].width != k.width || infos[i].height != k.height) {
      return InvalidArgument("cameras: " + infos[i].id + " delivers " + std::to_string(infos[i].width) + "x" +
                             std::to_string(infos[i].height) + " but was calibrated at " +
                             std::to_string(k.width) + "x" + std::to_string(k.height));
    }
  }
  auto triangulator = MultiViewTriangulator::Create(std::move(cameras), options.triangulation);
  if (!triangulator.ok()) return triangulator.status();
  return std::unique_ptr<CameraMarkerSource>(
      new CameraMarkerSource(std::move(source), std::move(triangulator.value()), options));
}

CameraMarkerSource::CameraMarkerSource(std::unique_ptr<CameraFrameSource> source,
                                       MultiViewTriangulator triangulator,
                                       const CameraMarkerOptions& options)
    : source_(std::move(source)), triangulator_(std::move(triangulator)), options_(options) {
  const size_t n = source_->cameras().size();
  for (size_t i = 0; i < n; ++i) detectors_.emplace_back(options_.blobs);
  masks_.resize(n);
  blobs_.resize(n);
}

Status CameraMarkerSource::LearnReflections(int timeout_ms) {
  for (int learned = 0; learned < options_.mask_sets;) {
    auto got = source_->Next(&set_, timeout_ms);
    if (!got.ok()) return got.status();
    if (!*got) {
      return FailedPrecondition("cameras: no images to learn the reflection mask from within " +
                                std::to_string(timeout_ms) + " ms");
    }
    for (size_t c = 0; c < set_.images.size(); ++c) {
      if (!set_.images[c].valid) continue;
      MIMIC_RETURN_IF_ERROR(masks_[c].Learn(set_.images[c], options_.blobs.threshold, options_.mask_grow_px));
    }
    ++learned;
  }
  return Status::Ok();
}

Result<bool> CameraMarkerSource::Next(MarkerFrame* out, int timeout_ms) {
  auto got = source_->Next(&set_, timeout_ms);
  if (!got.ok()) return got.status();
  if (!*got) return false;
  const int64_t arrival_ns = SteadyNowNs();
  const auto start = std::chrono::steady_clock::now();
  for (size_t c = 0; c < set_.images.size() && c < blobs_.size(); ++c) {
    CameraBlobs& camera = blobs_[c];
    camera.valid = set_.images[c].valid;
    camera.blobs.clear();
    if (!camera.valid) continue;
    const Status detected = detectors_[c].Detect(set_.images[c], masks_[c], &camera.blobs);
    // A frame of the wrong size (a camera re-plugged at another mode) counts as missing.
    if (!detected.ok()) camera.valid = false;
  }
  MIMIC_RETURN_IF_ERROR(triangulator_.Triangulate(blobs_, set_.exposure_ns, out));
  out->frame_number = set_.number + 1;
  out->arrival_time_ns = arrival_ns;
  process_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return true;
}

CameraMarkerHealth CameraMarkerSource::Health() const {
  CameraMarkerHealth health;
  health.source = source_->Health();
  for (const CameraBlobs& camera : blobs_) health.blobs.push_back(int(camera.blobs.size()));
  health.triangulation = triangulator_.last_stats();
  for (const ReflectionMask& mask : masks_) health.masked_pixels += mask.empty() ? 0 : mask.masked_pixels();
  health.process_ms = process_ms_;
  return health;
}

std::string CameraMarkerSource::Describe() const {
  const std::vector<CameraInfo>& infos = source_->cameras();
  std::string text = std::to_string(infos.size()) + " cameras (";
  for (size_t i = 0; i < infos.size(); ++i) {
    char rate[32];
    std::snprintf(rate, sizeof(rate), "%.0f Hz", infos[i].frames_per_second);
    text += (i ? ", " : "") + infos[i].id + " " + std::to_string(infos[i].width) + "x" +
            std::to_string(infos[i].height) + " " + infos[i].pixel_format + " " + rate;
  }
  return text + ")";
}

}  // namespace mimic::capture
