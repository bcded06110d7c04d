// Runs inside the test virtual machine (scripts/vivid-test), as root, with the kernel's vivid
// virtual camera loaded: drives V4l2Camera and V4l2CameraSet through the real V4L2 ioctls and vb2
// buffers, then takes the camera away from under them (the driver unbound, as an unplug does) and
// gives it back. Prints what it measured and one final line, "VIVID-TEST: PASS" or
// "VIVID-TEST: FAIL: ...". Built static: it links only the V4L2 code and core.
#include <fcntl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "mimic/capture/v4l2_camera.h"
#include "mimic/capture/v4l2_camera_set.h"

namespace mimic::capture {
namespace {

std::vector<std::string> failures;

void Check(bool ok, const std::string& what) {
  if (!ok) {
    failures.push_back(what);
    std::printf("probe: FAILED CHECK: %s\n", what.c_str());
  }
}

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

bool WriteSysfs(const std::string& path, const std::string& value) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = ::write(fd, value.data(), value.size()) == ssize_t(value.size());
  ::close(fd);
  return ok;
}

// The module's unload as rmmod does it, without waiting: EWOULDBLOCK while anything holds it.
int DeleteModule(const char* name) { return ::syscall(SYS_delete_module, name, O_NONBLOCK) == 0 ? 0 : errno; }

// Frames from one camera alone: sequence numbers, timestamps on the steady clock, the rate.
void CaptureWith(const V4l2DeviceInfo& device, const std::string& format) {
  V4l2CameraOptions options;
  options.device = device.id;
  options.pixel_format = format;
  options.width = 640;
  options.height = 480;
  options.frames_per_second = 60.0;
  options.exposure_us = 2000;
  options.gain = 10;
  auto opened = V4l2Camera::Open(options, SystemV4l2Io());
  Check(opened.ok(), format + ": open: " + opened.status().ToString());
  if (!opened.ok()) return;
  V4l2Camera& camera = **opened;
  const CameraInfo& info = camera.info();
  std::printf(
      "probe: %s: %s opened as %dx%d %s at %.3f fps (asked 640x480 at 60), %d buffers, %s timestamps\n",
      format.c_str(),
      camera.Name().c_str(),
      info.width,
      info.height,
      info.pixel_format.c_str(),
      info.frames_per_second,
      camera.buffer_count(),
      info.timestamp_end_of_frame ? "end-of-frame" : "start-of-exposure");
  for (const V4l2Control& control : camera.controls()) {
    std::printf("probe:   control %-23s present=%d requested=%d value=%d%s%s\n",
                control.name.c_str(),
                int(control.present),
                control.requested,
                control.value,
                control.problem.empty() ? "" : " problem: ",
                control.problem.c_str());
  }
  Check(info.pixel_format == format, format + ": format set");
  Check(info.frames_per_second > 0.0, format + ": frame rate reported");

  constexpr int kFrames = 40;
  std::vector<CameraImage> frames;
  CameraImage image;
  int64_t earliest_lag_ns = INT64_MAX, latest_lag_ns = INT64_MIN;
  const int64_t give_up = NowNs() + 20'000'000'000;
  while (int(frames.size()) < kFrames && NowNs() < give_up) {
    auto got = camera.Grab(&image, 500);
    if (!got.ok()) {
      Check(false, format + ": grab: " + got.status().ToString());
      return;
    }
    if (!*got) continue;
    // The kernel's CLOCK_MONOTONIC stamp against the steady clock at dequeue: on one clock they
    // are a frame or so apart. (vivid computes its end-of-frame stamps from the stream's start,
    // so they can lie a little ahead of the dequeue.)
    const int64_t lag = NowNs() - image.exposure_ns;
    earliest_lag_ns = std::min(earliest_lag_ns, lag);
    latest_lag_ns = std::max(latest_lag_ns, lag);
    frames.push_back(image);
  }
  Check(int(frames.size()) == kFrames, format + ": " + std::to_string(frames.size()) + " frames");
  if (frames.size() < 2) return;
  // Two seconds: room for an emulated machine that stalls, and still 1.7e9 s short of what a
  // CLOCK_REALTIME stamp would show.
  Check(earliest_lag_ns > -2'000'000'000 && latest_lag_ns < 2'000'000'000,
        format + ": timestamps within two seconds of the steady clock at dequeue");
  int64_t gaps = 0, disorder = 0;
  std::vector<int64_t> intervals;
  for (size_t k = 1; k < frames.size(); ++k) {
    disorder +=
        frames[k].sequence <= frames[k - 1].sequence || frames[k].exposure_ns <= frames[k - 1].exposure_ns;
    gaps += frames[k].sequence - frames[k - 1].sequence - 1;
    intervals.push_back(frames[k].exposure_ns - frames[k - 1].exposure_ns);
  }
  std::nth_element(intervals.begin(), intervals.begin() + long(intervals.size() / 2), intervals.end());
  const double median_fps = 1e9 / double(intervals[intervals.size() / 2]);
  const CameraImage& last = frames.back();
  const auto [darkest, brightest] = std::minmax_element(last.pixels.begin(), last.pixels.end());
  std::printf(
      "probe: %s: %zu frames, sequence %lld..%lld, %lld gaps, camera counted %lld dropped; median interval "
      "%.3f fps; dequeued %.2f..%.2f ms after the stamp; luma %d..%d\n",
      format.c_str(),
      frames.size(),
      (long long)frames.front().sequence,
      (long long)last.sequence,
      (long long)gaps,
      (long long)camera.dropped(),
      median_fps,
      double(earliest_lag_ns) / 1e6,
      double(latest_lag_ns) / 1e6,
      int(*darkest),
      int(*brightest));
  Check(disorder == 0, format + ": sequence numbers and timestamps increase frame to frame");
  Check(gaps == camera.dropped(), format + ": dropped() equals the sequence gaps");
  Check(std::abs(median_fps - info.frames_per_second) < 0.05 * info.frames_per_second,
        format + ": frames come at the rate the driver set");
  Check(*brightest > *darkest, format + ": the test pattern shows");
}

void NotOffered(const V4l2DeviceInfo& device) {
  V4l2CameraOptions options;
  options.device = device.id;
  options.pixel_format = "MJPG";
  // vivid offers no MJPG, so this is never called: the open must fail before any frame.
  options.mjpeg_decoder = [](std::span<const uint8_t>, CameraImage*) { return false; };
  auto camera = V4l2Camera::Open(options, SystemV4l2Io());
  std::printf("probe: MJPG asked: %s\n", camera.ok() ? "opened" : camera.status().ToString().c_str());
  Check(!camera.ok() && camera.status().code() == StatusCode::kUnsupported &&
            Contains(camera.status().message(), device.id) && Contains(camera.status().message(), "YUYV"),
        "a format not offered is an error naming the camera and its formats");
}

void PrintHealth(const char* when, const CameraSourceHealth& health) {
  const CameraSourceHealth::Camera& camera = health.cameras[0];
  std::printf(
      "probe: set %s: streaming=%d frames=%lld dropped=%lld reconnects=%lld sets=%lld incomplete=%lld%s%s\n",
      when,
      int(camera.streaming),
      (long long)camera.frames,
      (long long)camera.dropped,
      (long long)camera.reconnects,
      (long long)health.sets,
      (long long)health.incomplete_sets,
      camera.problem.empty() ? "" : " problem: ",
      camera.problem.c_str());
}

// Streams through a set until `done` or `seconds`; counts the sets with a valid image.
template <typename Done>
int64_t StreamSet(V4l2CameraSet& set, double seconds, Done done) {
  CameraFrameSet frame_set;
  int64_t valid = 0;
  const int64_t end = NowNs() + int64_t(seconds * 1e9);
  while (NowNs() < end && !done(valid)) {
    auto got = set.Next(&frame_set, 100);
    if (!got.ok()) {
      Check(false, "set: " + got.status().ToString());
      return valid;
    }
    if (*got && frame_set.images[0].valid) ++valid;
  }
  return valid;
}

void VanishAndReturn(const V4l2DeviceInfo& device) {
  const std::string sys_device =
      SystemV4l2Io()
          .RealPath("/sys/class/video4linux/" + device.path.substr(device.path.rfind('/') + 1) + "/device")
          .value_or("");
  const std::string driver = SystemV4l2Io().RealPath(sys_device + "/driver").value_or("");
  const std::string name = sys_device.substr(sys_device.rfind('/') + 1);
  std::printf("probe: device %s, driver %s\n", sys_device.c_str(), driver.c_str());
  Check(!sys_device.empty() && !driver.empty(), "the camera's sysfs device and driver");
  if (sys_device.empty() || driver.empty()) return;

  V4l2CameraSetOptions options;
  V4l2CameraOptions camera;
  camera.device = device.path;  // by path; reopened by the identity found for it
  camera.pixel_format = "YUYV";
  camera.exposure_us = 2000;
  options.cameras = {camera};
  auto opened = V4l2CameraSet::Open(options, SystemV4l2Io());
  Check(opened.ok(), "set: open: " + opened.status().ToString());
  if (!opened.ok()) return;
  V4l2CameraSet& set = **opened;
  Check(set.cameras()[0].id == device.id, "set: the camera's identity");
  const int64_t before = StreamSet(set, 10.0, [](int64_t valid) { return valid >= 25; });
  PrintHealth("streaming", set.Health());
  Check(before >= 25, "set: 25 sets before the camera goes");

  const int busy = DeleteModule("vivid");
  std::printf("probe: rmmod vivid while streaming: %s\n", busy == 0 ? "unloaded" : std::strerror(busy));
  Check(busy == EWOULDBLOCK || busy == EBUSY, "the open camera holds its driver module");

  Check(WriteSysfs(driver + "/unbind", name), "unbind " + name);
  const int64_t t_gone = NowNs();
  StreamSet(set, 10.0, [&](int64_t) { return !set.Health().cameras[0].streaming; });
  const CameraSourceHealth gone = set.Health();
  PrintHealth("after unbind", gone);
  std::printf("probe: vanish noticed after %.1f ms\n", double(NowNs() - t_gone) / 1e6);
  Check(!gone.cameras[0].streaming, "set: the vanished camera is not streaming");
  Check(Contains(gone.cameras[0].problem, device.id) && Contains(gone.cameras[0].problem, "vanished"),
        "set: the problem names the camera");
  // Away for a while: Next() times out, it does not fail, and no frame comes.
  const int64_t frames_when_gone = set.Health().cameras[0].frames;
  StreamSet(set, 1.5, [](int64_t) { return false; });
  Check(set.Health().cameras[0].frames == frames_when_gone, "set: no frames while the camera is away");

  Check(WriteSysfs(driver + "/bind", name), "bind " + name);
  const int64_t t_back = NowNs();
  const int64_t after = StreamSet(set, 15.0, [](int64_t valid) { return valid >= 10; });
  const CameraSourceHealth back = set.Health();
  PrintHealth("after bind", back);
  std::printf("probe: reopened and 10 sets delivered %.1f ms after bind\n", double(NowNs() - t_back) / 1e6);
  Check(after >= 10 && back.cameras[0].reconnects == 1 && back.cameras[0].streaming &&
            back.cameras[0].problem.empty(),
        "set: the camera is reopened by its identity and streams again");
  const auto controls = set.controls(0);
  for (const V4l2Control& control : controls) {
    std::printf("probe:   after reopen: control %s present=%d value=%d\n",
                control.name.c_str(),
                int(control.present),
                control.value);
  }
}

int Main() {
  const std::vector<V4l2DeviceInfo> cameras = ListV4l2Cameras(SystemV4l2Io());
  const V4l2DeviceInfo* vivid = nullptr;
  for (const V4l2DeviceInfo& camera : cameras) {
    std::string formats;
    for (const std::string& format : camera.formats) formats += " " + format;
    std::printf("probe: %s id=%s card=\"%s\" driver=%s formats:%s\n",
                camera.path.c_str(),
                camera.id.c_str(),
                camera.card.c_str(),
                camera.driver.c_str(),
                formats.c_str());
    if (camera.driver == "vivid" && vivid == nullptr) vivid = &camera;
  }
  Check(vivid != nullptr, "a vivid capture node is listed");
  if (vivid != nullptr) {
    NotOffered(*vivid);
    CaptureWith(*vivid, "YUYV");
    const bool grey = std::find(vivid->formats.begin(), vivid->formats.end(), "GREY") != vivid->formats.end();
    std::printf("probe: vivid %s GREY\n", grey ? "offers" : "does not offer");
    if (grey) CaptureWith(*vivid, "GREY");
    VanishAndReturn(*vivid);
  }
  // Everything closed and unmapped: nothing holds the module any more.
  const int unload = DeleteModule("vivid");
  std::printf("probe: rmmod vivid at the end: %s\n", unload == 0 ? "unloaded" : std::strerror(unload));
  Check(unload == 0, "vivid unloads once the cameras are closed");

  if (failures.empty()) {
    std::printf("VIVID-TEST: PASS\n");
  } else {
    std::printf(
        "VIVID-TEST: FAIL: %zu checks failed, first: %s\n", failures.size(), failures.front().c_str());
  }
  std::fflush(stdout);
  return failures.empty() ? 0 : 1;
}

}  // namespace
}  // namespace mimic::capture

int main() {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  return mimic::capture::Main();
}
