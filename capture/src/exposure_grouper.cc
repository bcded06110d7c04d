#include "mimic/capture/exposure_grouper.h"

#include <algorithm>
#include <limits>
#include <utility>

namespace mimic::capture {

ExposureGrouper::ExposureGrouper(std::vector<int64_t> period_ns, int64_t max_wait_ns, int max_pending)
    : cameras_(period_ns.size()), max_wait_ns_(max_wait_ns), max_pending_(size_t(std::max(1, max_pending))) {
  for (size_t c = 0; c < cameras_.size(); ++c) {
    cameras_[c].half_period_ns = std::max<int64_t>(1, period_ns[c] / 2);
    cameras_[c].queue.reserve(max_pending_ + 1);
    cameras_[c].spare.reserve(max_pending_ + 2);
  }
  times_.reserve(cameras_.size());
}

void ExposureGrouper::Recycle(Camera& camera, CameraImage&& image) {
  image.valid = false;
  if (camera.spare.size() < max_pending_ + 2) camera.spare.push_back(std::move(image));
}

void ExposureGrouper::Add(int index, CameraImage* image) {
  Camera& camera = cameras_[size_t(index)];
  if (camera.queue.size() >= max_pending_) {
    Recycle(camera, std::move(camera.queue.front()));
    camera.queue.erase(camera.queue.begin());
    ++camera.dropped;
  }
  CameraImage spare;
  if (!camera.spare.empty()) {
    spare = std::move(camera.spare.back());
    camera.spare.pop_back();
  }
  std::swap(*image, spare);
  camera.queue.push_back(std::move(spare));
}

int64_t ExposureGrouper::due_ns() const {
  int64_t first_ns = std::numeric_limits<int64_t>::max();
  for (const Camera& camera : cameras_) {
    if (!camera.queue.empty()) first_ns = std::min(first_ns, camera.queue.front().exposure_ns);
  }
  return first_ns == std::numeric_limits<int64_t>::max() ? first_ns : first_ns + max_wait_ns_;
}

void ExposureGrouper::SetLive(int camera, bool live) { cameras_[size_t(camera)].live = live; }

bool ExposureGrouper::Next(int64_t now_ns, CameraFrameSet* out) {
  int64_t first_ns = std::numeric_limits<int64_t>::max();
  for (const Camera& camera : cameras_) {
    if (!camera.queue.empty()) first_ns = std::min(first_ns, camera.queue.front().exposure_ns);
  }
  if (first_ns == std::numeric_limits<int64_t>::max()) return false;
  // Frames arrive in exposure order per camera, so a camera whose next frame lies past the window
  // will not fill it any more; only one with nothing queued might.
  if (now_ns - first_ns < max_wait_ns_) {
    for (const Camera& camera : cameras_) {
      if (camera.live && camera.queue.empty()) return false;
    }
  }
  out->images.resize(cameras_.size());
  times_.clear();
  for (size_t c = 0; c < cameras_.size(); ++c) {
    Camera& camera = cameras_[c];
    CameraImage& slot = out->images[c];
    if (!camera.queue.empty() && camera.queue.front().exposure_ns - first_ns <= camera.half_period_ns) {
      std::swap(slot, camera.queue.front());
      Recycle(camera, std::move(camera.queue.front()));
      camera.queue.erase(camera.queue.begin());
      times_.push_back(slot.exposure_ns);
    } else {
      slot.valid = false;
    }
  }
  const size_t middle = times_.size() / 2;
  std::nth_element(times_.begin(), times_.begin() + long(middle), times_.end());
  int64_t median = times_[middle];
  if (times_.size() % 2 == 0) {
    const int64_t below = *std::max_element(times_.begin(), times_.begin() + long(middle));
    median = below + (median - below) / 2;
  }
  out->exposure_ns = median;
  out->number = sets_++;
  if (times_.size() < cameras_.size()) ++incomplete_sets_;
  return true;
}

}  // namespace mimic::capture
