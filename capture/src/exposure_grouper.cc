#include "mimic/capture/exposure_grouper.h"

#include <algorithm>
#include <cstdlib>
#include <limits>
#include <utility>

namespace mimic::capture {
namespace {

constexpr size_t kMaxPulses = 1024;  // kept at most, when no frames come to use them

}  // namespace

ExposureGrouper::ExposureGrouper(std::vector<int64_t> period_ns, int64_t max_wait_ns, int max_pending)
    : cameras_(period_ns.size()), max_wait_ns_(max_wait_ns), max_pending_(size_t(std::max(1, max_pending))) {
  for (size_t c = 0; c < cameras_.size(); ++c) {
    cameras_[c].half_period_ns = std::max<int64_t>(1, period_ns[c] / 2);
    cameras_[c].queue.reserve(max_pending_ + 1);
    cameras_[c].spare.reserve(max_pending_ + 2);
    cameras_[c].offsets.reserve(kLagFrames);
    cameras_[c].off.reserve(kLagFrames);
  }
  times_.reserve(cameras_.size());
  matches_.resize(cameras_.size());
  sorted_.reserve(kLagFrames);
  pulses_.reserve(kMaxPulses);
}

void ExposureGrouper::SetPulsePeriod(int64_t period_ns) {
  pulse_period_ns_ = std::max<int64_t>(0, period_ns);
}

void ExposureGrouper::SetPulsesLive(bool live) { pulses_live_ = live; }

void ExposureGrouper::AddPulse(int64_t number, int64_t t_ns) {
  const Pulse& newest = pulses_.empty() ? last_set_pulse_ : pulses_.back();
  if (number <= newest.number || t_ns <= newest.t_ns) return;
  if (pulses_.size() == kMaxPulses) pulses_.erase(pulses_.begin());
  pulses_.push_back({number, t_ns});
}

int ExposureGrouper::off_pulse(int camera) const {
  const Camera& c = cameras_[size_t(camera)];
  return int(std::count(c.off.begin(), c.off.end(), true));
}

ExposureGrouper::Match ExposureGrouper::MatchPulse(const Camera& camera, const CameraImage& image) const {
  Match match;
  if (pulse_period_ns_ == 0) return match;
  const int64_t half_ns = pulse_period_ns_ / 2;
  const int64_t lag_ns = camera.offsets.empty() ? pulse_period_ns_ / 4 : camera.lag_ns;
  const int64_t target_ns = image.exposure_ns - lag_ns;
  if (target_ns <= last_set_pulse_.t_ns + half_ns) {
    match.kind = Match::kLate;
    return match;
  }
  auto later = std::lower_bound(
      pulses_.begin(), pulses_.end(), target_ns, [](const Pulse& p, int64_t t) { return p.t_ns < t; });
  const Pulse* nearest = nullptr;
  if (later != pulses_.end()) nearest = &*later;
  if (later != pulses_.begin() &&
      (nearest == nullptr || target_ns - (later - 1)->t_ns < nearest->t_ns - target_ns)) {
    nearest = &*(later - 1);
  }
  // Past the newest pulse by less than half a period, the next one cannot be nearer.
  if (nearest != nullptr && std::abs(nearest->t_ns - target_ns) <= half_ns) {
    match.kind = Match::kPulse;
    match.pulse = *nearest;
  } else if (later == pulses_.end() && pulses_live_) {
    match.kind = Match::kPending;
  }
  return match;
}

void ExposureGrouper::Learn(Camera& camera, int64_t offset_ns) {
  const bool off = camera.settled && std::abs(offset_ns - camera.settled_lag_ns) > pulse_period_ns_ / 4;
  if (camera.offsets.size() < kLagFrames) {
    camera.offsets.push_back(offset_ns);
    camera.off.push_back(off);
  } else {
    camera.offsets[camera.next_offset] = offset_ns;
    camera.off[camera.next_offset] = off;
    camera.next_offset = (camera.next_offset + 1) % kLagFrames;
  }
  sorted_.assign(camera.offsets.begin(), camera.offsets.end());
  std::nth_element(sorted_.begin(), sorted_.begin() + long(sorted_.size() / 2), sorted_.end());
  camera.lag_ns = sorted_[sorted_.size() / 2];
  if (!camera.settled && camera.offsets.size() == kLagFrames) {
    camera.settled = true;
    camera.settled_lag_ns = camera.lag_ns;
  }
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
    if (camera.queue.empty()) continue;
    const Match match = MatchPulse(camera, camera.queue.front());
    first_ns =
        std::min(first_ns, match.kind == Match::kPulse ? match.pulse.t_ns : camera.queue.front().exposure_ns);
  }
  return first_ns == std::numeric_limits<int64_t>::max() ? first_ns : first_ns + max_wait_ns_;
}

void ExposureGrouper::SetLive(int camera, bool live) { cameras_[size_t(camera)].live = live; }

bool ExposureGrouper::Next(int64_t now_ns, CameraFrameSet* out) {
  // The set's instant: the earliest of the oldest frames' pulses, or their own timestamps where no
  // pulse covers them.
  int64_t first_ns = std::numeric_limits<int64_t>::max();
  const Match* first = nullptr;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    Camera& camera = cameras_[c];
    Match& match = matches_[c];
    for (;;) {
      if (camera.queue.empty()) break;
      match = MatchPulse(camera, camera.queue.front());
      if (match.kind != Match::kLate) break;
      Recycle(camera, std::move(camera.queue.front()));
      camera.queue.erase(camera.queue.begin());
      ++camera.dropped;
    }
    if (camera.queue.empty()) continue;
    if (match.kind == Match::kPending) {
      if (now_ns - camera.queue.front().exposure_ns < max_wait_ns_) return false;  // its pulse is to come
      match.kind = Match::kExposure;
    }
    const int64_t instant_ns =
        match.kind == Match::kPulse ? match.pulse.t_ns : camera.queue.front().exposure_ns;
    if (instant_ns < first_ns) {
      first_ns = instant_ns;
      first = &match;
    }
  }
  if (first == nullptr) return false;
  const bool by_pulse = first->kind == Match::kPulse;
  const Pulse pulse = first->pulse;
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
    const Match& match = matches_[c];
    const bool belongs =
        !camera.queue.empty() &&
        (by_pulse ? match.kind == Match::kPulse && match.pulse.number == pulse.number
                  : match.kind == Match::kExposure &&
                        camera.queue.front().exposure_ns - first_ns <= camera.half_period_ns);
    if (belongs) {
      std::swap(slot, camera.queue.front());
      Recycle(camera, std::move(camera.queue.front()));
      camera.queue.erase(camera.queue.begin());
      times_.push_back(slot.exposure_ns);
      if (by_pulse) Learn(camera, slot.exposure_ns - pulse.t_ns);
    } else {
      slot.valid = false;
    }
  }
  out->number = sets_++;
  if (times_.size() < cameras_.size()) ++incomplete_sets_;
  if (by_pulse) {
    out->exposure_ns = pulse.t_ns;
    ++pulse_sets_;
    last_set_pulse_ = pulse;
    auto used =
        std::find_if(pulses_.begin(), pulses_.end(), [&](const Pulse& p) { return p.number > pulse.number; });
    pulses_.erase(pulses_.begin(), used);
    return true;
  }
  const size_t middle = times_.size() / 2;
  std::nth_element(times_.begin(), times_.begin() + long(middle), times_.end());
  int64_t median = times_[middle];
  if (times_.size() % 2 == 0) {
    const int64_t below = *std::max_element(times_.begin(), times_.begin() + long(middle));
    median = below + (median - below) / 2;
  }
  out->exposure_ns = median;
  return true;
}

}  // namespace mimic::capture
