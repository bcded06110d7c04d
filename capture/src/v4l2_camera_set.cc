#include "mimic/capture/v4l2_camera_set.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <optional>
#include <thread>

#include "mimic/capture/exposure_grouper.h"
#include "mimic/core/spsc_ring.h"
#include "reconnect_pacer.h"

namespace mimic::capture {
namespace {

int64_t NowNs() {
  // libstdc++'s steady clock reads CLOCK_MONOTONIC, the clock of the kernel's buffer timestamps.
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::chrono::steady_clock::time_point AtNs(int64_t ns) {
  return std::chrono::steady_clock::time_point(std::chrono::nanoseconds(ns));
}

int64_t PeriodNs(const CameraInfo& info, const V4l2CameraOptions& options) {
  const double fps = info.frames_per_second > 0.0 ? info.frames_per_second : options.frames_per_second;
  return int64_t(std::llround(1e9 / fps));
}

constexpr int kGrabTimeoutMs = 100;  // how soon a camera thread sees a stop request

}  // namespace

// One camera: its device and thread, and what the thread reports. The thread alone touches
// `device`; the counters are atomics and the texts sit behind `mutex`, for Health() from anywhere.
struct V4l2CameraSet::Camera {
  Camera(const V4l2CameraOptions& camera_options, size_t queue_frames, const CameraImage& prototype)
      : options(camera_options), ring(queue_frames, prototype) {}

  V4l2CameraOptions options;  // `device` is the identity once open, so a reopen finds the same camera
  std::unique_ptr<V4l2Camera> device;
  SpscRing<CameraImage> ring;
  std::atomic<int64_t> frames{0}, dropped{0}, reconnects{0};
  std::atomic<int64_t> grouper_dropped{0};  // the consumer's share, published for Health()
  std::atomic<int> off_pulse{0};            // ExposureGrouper::off_pulse, likewise
  std::atomic<bool> streaming{false};
  std::atomic<bool> failed{false};  // broken for good: not looked for again
  mutable std::mutex mutex;
  std::string problem;
  std::vector<V4l2Control> controls;
  std::jthread thread;  // last: joined before the rest goes
};

struct V4l2CameraSet::Shared {
  // Only the wake-up goes through the mutex: a camera thread holds it for an increment, never
  // while anything is processed.
  std::mutex mutex;
  std::condition_variable wake;
  uint64_t generation = 0;
  std::optional<ExposureGrouper> grouper;  // Next()'s own
  CameraImage scratch;
  std::vector<bool> live;
  std::vector<SyncPulse> pulses;  // scratch
  int64_t last_pulse = -1;        // the newest pulse handed to the grouper
  std::atomic<int64_t> sets{0}, incomplete_sets{0};
};

Status V4l2CameraSetOptions::Validate() const {
  if (cameras.empty()) return InvalidArgument("v4l2: the camera set has no cameras");
  for (const V4l2CameraOptions& camera : cameras) MIMIC_RETURN_IF_ERROR(camera.Validate());
  if (!(reopen_interval_s > 0.0) || reopen_interval_s > 3600.0) {
    return InvalidArgument("v4l2: reopen_interval_s must be in (0, 3600]");
  }
  if (queue_frames < 2 || queue_frames > 1024) {
    return InvalidArgument("v4l2: queue_frames must be in 2..1024");
  }
  if (!(max_wait_periods >= 0.5) || max_wait_periods > 100.0) {
    return InvalidArgument("v4l2: max_wait_periods must be in [0.5, 100]");
  }
  return Status::Ok();
}

V4l2CameraSet::V4l2CameraSet(const V4l2CameraSetOptions& options, V4l2Io& io)
    : options_(options), io_(io), shared_(std::make_unique<Shared>()) {}

V4l2CameraSet::~V4l2CameraSet() {
  if (options_.sync_box) options_.sync_box->SetListener({});
  for (auto& camera : cameras_) camera->thread.request_stop();
  for (auto& camera : cameras_) {
    if (camera->thread.joinable()) camera->thread.join();
  }
}

void V4l2CameraSet::Notify() {
  {
    std::lock_guard lock(shared_->mutex);
    ++shared_->generation;
  }
  shared_->wake.notify_one();
}

Result<std::unique_ptr<V4l2CameraSet>> V4l2CameraSet::Open(const V4l2CameraSetOptions& options, V4l2Io& io) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  // A camera given twice is caught before anything opens: the second open would only say "busy".
  const std::vector<V4l2DeviceInfo> connected = ListV4l2Cameras(io);
  std::vector<std::string> ids;
  for (size_t c = 0; c < options.cameras.size(); ++c) {
    const std::string& device = options.cameras[c].device;
    std::string id = device;
    if (device.front() == '/') {
      const std::string real = io.RealPath(device).value_or(device);
      for (const V4l2DeviceInfo& camera : connected) {
        if (camera.path == real) id = camera.id;
      }
    }
    for (size_t i = 0; i < ids.size(); ++i) {
      if (ids[i] == id) {
        return InvalidArgument("v4l2: camera " + id + " is given twice (as \"" + options.cameras[i].device +
                               "\" and \"" + device + "\")");
      }
    }
    ids.push_back(id);
  }
  std::unique_ptr<V4l2CameraSet> set(new V4l2CameraSet(options, io));
  std::vector<int64_t> periods;
  for (const V4l2CameraOptions& camera_options : options.cameras) {
    auto device = V4l2Camera::Open(camera_options, io);
    if (!device.ok()) return device.status();
    const CameraInfo& info = (*device)->info();
    CameraImage prototype;
    prototype.pixels.resize(size_t(info.width) * size_t(info.height));
    auto camera = std::make_unique<Camera>(camera_options, size_t(options.queue_frames), prototype);
    camera->options.device = info.id;
    camera->controls = (*device)->controls();
    camera->device = std::move(device.value());
    camera->streaming = true;
    set->infos_.push_back(info);
    periods.push_back(PeriodNs(info, camera_options));
    set->cameras_.push_back(std::move(camera));
  }
  const int64_t longest = *std::max_element(periods.begin(), periods.end());
  set->shared_->grouper.emplace(
      periods, int64_t(double(longest) * options.max_wait_periods), options.queue_frames);
  set->shared_->live.assign(set->cameras_.size(), true);
  if (options.sync_box) {
    set->shared_->grouper->SetPulsePeriod(int64_t(std::llround(1e9 / options.sync_box->rate_hz())));
    set->shared_->pulses.reserve(4096);
    // A frame waiting for its pulse goes into its set as soon as the pulse is reported.
    options.sync_box->SetListener([self = set.get()] { self->Notify(); });
  }

  for (size_t index = 0; index < set->cameras_.size(); ++index) {
    set->cameras_[index]->thread =
        std::jthread([self = set.get(), index](std::stop_token stop) { self->Capture(stop, index); });
  }
  return set;
}

void V4l2CameraSet::Report(Camera& camera, std::string problem, bool streaming) {
  {
    std::lock_guard lock(camera.mutex);
    camera.problem = std::move(problem);
  }
  camera.streaming = streaming;
  Notify();
}

bool V4l2CameraSet::Reopen(Camera& camera, const CameraInfo& info, const std::string& gone) {
  auto reopened = V4l2Camera::Open(camera.options, io_);
  if (!reopened.ok()) {
    // Still away, or back but unusable (busy, say): the problem tells which.
    if (reopened.status().code() != StatusCode::kNotFound) {
      Report(camera, gone + "; found again, but: " + reopened.status().message(), false);
    }
    return false;
  }
  const CameraInfo& now = (*reopened)->info();
  if (now.width != info.width || now.height != info.height || now.pixel_format != info.pixel_format) {
    Report(camera,
           gone + "; found again, but as " + std::to_string(now.width) + "x" + std::to_string(now.height) +
               " " + now.pixel_format + ", not " + std::to_string(info.width) + "x" +
               std::to_string(info.height) + " " + info.pixel_format,
           false);
    return false;
  }
  {
    std::lock_guard lock(camera.mutex);
    camera.controls = (*reopened)->controls();
  }
  camera.device = std::move(reopened.value());
  ++camera.reconnects;
  Report(camera, "", true);
  return true;
}

void V4l2CameraSet::Capture(std::stop_token stop, size_t index) {
  Camera& camera = *cameras_[index];
  const CameraInfo& info = infos_[index];
  try {
    CameraImage image;
    image.pixels.reserve(size_t(info.width) * size_t(info.height));
    int64_t counted_drops = 0;
    std::string gone;  // the problem since the camera vanished
    ReconnectPacer reconnect(options_.reopen_interval_s);
    while (!stop.stop_requested()) {
      if (!camera.device) {
        if (!reconnect.AttemptDue()) continue;
        if (Reopen(camera, info, gone)) counted_drops = 0;
        continue;
      }
      auto grabbed = camera.device->Grab(&image, kGrabTimeoutMs);
      camera.dropped += camera.device->dropped() - counted_drops;
      counted_drops = camera.device->dropped();
      if (!grabbed.ok()) {
        const bool vanished = camera.device->vanished();
        camera.device.reset();  // unmapped and closed, so that the driver can let the device go
        if (!vanished) {
          camera.failed = true;
          Report(camera, grabbed.status().message(), false);
          return;
        }
        char every[64];
        std::snprintf(every, sizeof every, "; looking for it every %.1f s", options_.reopen_interval_s);
        gone = grabbed.status().message() + every;
        Report(camera, gone, false);
        reconnect.Lost();
        continue;
      }
      if (!*grabbed) continue;
      ++camera.frames;
      if (camera.ring.TryPush(image)) {
        Notify();
      } else {
        ++camera.dropped;  // Next() is not keeping up: the newest frame goes
      }
    }
  } catch (...) {
    camera.failed = true;
    Report(camera, "v4l2: camera " + info.id + ": internal error in its capture thread", false);
  }
}

Result<bool> V4l2CameraSet::Next(CameraFrameSet* out, int timeout_ms) {
  Shared& shared = *shared_;
  ExposureGrouper& grouper = *shared.grouper;
  const int64_t deadline_ns = NowNs() + int64_t(std::max(0, timeout_ms)) * 1000000;
  for (;;) {
    uint64_t seen;
    {
      std::lock_guard lock(shared.mutex);
      seen = shared.generation;
    }
    // Liveness before the frames: a camera that vanished has pushed its last frame by then.
    bool any_usable = false;
    for (size_t c = 0; c < cameras_.size(); ++c) {
      const bool live = cameras_[c]->streaming.load();
      if (live != shared.live[c]) {
        grouper.SetLive(int(c), live);
        shared.live[c] = live;
      }
      any_usable = any_usable || !cameras_[c]->failed.load();
    }
    if (const std::shared_ptr<SyncBox>& box = options_.sync_box) {
      grouper.SetPulsesLive(box->connected());
      shared.pulses.clear();
      box->PulsesAfter(shared.last_pulse, &shared.pulses);
      for (const SyncPulse& pulse : shared.pulses) grouper.AddPulse(pulse.number, pulse.t_ns);
      if (!shared.pulses.empty()) shared.last_pulse = shared.pulses.back().number;
    }
    for (size_t c = 0; c < cameras_.size(); ++c) {
      while (cameras_[c]->ring.TryPop(&shared.scratch)) grouper.Add(int(c), &shared.scratch);
    }
    const int64_t now_ns = NowNs();
    if (grouper.Next(now_ns, out)) {
      shared.sets = grouper.sets();
      shared.incomplete_sets = grouper.incomplete_sets();
      for (size_t c = 0; c < cameras_.size(); ++c) {
        cameras_[c]->grouper_dropped = grouper.dropped(int(c));
        cameras_[c]->off_pulse = grouper.off_pulse(int(c));
      }
      return true;
    }
    if (!any_usable) {
      std::string problems;
      for (const auto& camera : cameras_) {
        std::lock_guard lock(camera->mutex);
        problems += (problems.empty() ? "" : "; ") + camera->problem;
      }
      return IoError("v4l2: no camera can deliver any more: " + problems);
    }
    if (now_ns >= deadline_ns) return false;
    // Wake for a frame, a camera coming or going, or when a late camera stops being waited for.
    const int64_t wake_ns = std::min(deadline_ns, grouper.due_ns());
    std::unique_lock lock(shared.mutex);
    shared.wake.wait_until(lock, AtNs(wake_ns), [&] { return shared.generation != seen; });
  }
}

CameraSourceHealth V4l2CameraSet::Health() const {
  CameraSourceHealth health;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    const Camera& camera = *cameras_[c];
    CameraSourceHealth::Camera& entry = health.cameras.emplace_back();
    entry.frames = camera.frames;
    entry.dropped = camera.dropped + camera.grouper_dropped;
    entry.reconnects = camera.reconnects;
    entry.streaming = camera.streaming;
    {
      std::lock_guard lock(camera.mutex);
      entry.problem = camera.problem;
    }
    // A quarter or more off: more than jitter, a camera running on its own clock.
    if (const int off = camera.off_pulse;
        entry.problem.empty() && off > int(ExposureGrouper::kLagFrames / 4)) {
      entry.problem = "v4l2: camera " + infos_[c].id + ": " + std::to_string(off) + " of its last " +
                      std::to_string(ExposureGrouper::kLagFrames) +
                      " frames were more than a quarter period off the sync box's pulses: is it in external "
                      "trigger mode?";
    }
  }
  health.sets = shared_->sets;
  health.incomplete_sets = shared_->incomplete_sets;
  return health;
}

std::vector<V4l2Control> V4l2CameraSet::controls(int index) const {
  if (index < 0 || size_t(index) >= cameras_.size()) return {};
  const Camera& camera = *cameras_[size_t(index)];
  std::lock_guard lock(camera.mutex);
  return camera.controls;
}

}  // namespace mimic::capture
