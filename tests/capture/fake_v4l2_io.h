// A fake kernel behind V4l2Io for the camera tests: capture nodes with formats, sizes, frame
// rates and controls, mmap buffers that cycle through QBUF/DQBUF, frames paced in real time (or
// all ready at once), scripted sequence numbers and timestamp flags, and sysfs entries that give
// each node its USB serial or port. Cameras can be unplugged and plugged back mid-stream.
#pragma once

#include <linux/videodev2.h>

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "mimic/capture/v4l2_io.h"

namespace mimic::capture::testing {

struct FakeControl {
  uint32_t id = 0;
  int32_t minimum = 0, maximum = 0, value = 0;
  std::vector<int32_t> menu;  // a menu control's valid values; empty: an integer control
};

struct FakeCameraSpec {
  std::string node = "video0";  // /dev/video0 and /sys/class/video4linux/video0
  std::string card = "Fake IR camera";
  std::string driver = "uvcvideo";
  std::string bus_info = "usb-0000:00:14.0-1";
  uint32_t device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  // The USB device above the video interface; an empty port makes it a platform device.
  std::string host_controller = "0000:00:14.0";
  std::string usb_port = "1";  // the port chain, sysfs devpath: "1", "3.2"
  std::string serial;          // empty: the device has none
  std::string vendor = "1d6b", product = "0102";
  std::vector<uint32_t> formats = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_GREY};
  std::vector<std::pair<uint32_t, uint32_t>> sizes = {{320, 240}, {640, 480}, {1280, 720}};
  uint32_t row_padding = 0;  // bytes past each row of an uncompressed frame
  double max_fps = 60.0;
  std::vector<FakeControl> controls;
  // What QUERYBUF reports, and each frame unless `frame_timestamp_flags` says otherwise.
  uint32_t timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_EOF;
  std::function<uint32_t(int64_t frame)> frame_timestamp_flags;
  std::function<uint32_t(int64_t frame)> sequence;  // default: the frame's index
  std::function<bool(int64_t frame)> bad_frame;     // flagged V4L2_BUF_FLAG_ERROR
  // A compressed frame's bytes (MJPG); uncompressed frames carry luma (x + 2y + frame) & 255.
  std::function<std::vector<uint8_t>(int64_t frame)> payload;
  int64_t timestamp_offset_ns = 0;
  // Frames fall due at the rate set, in real time, on the steady clock's grid of the frame period
  // (as genlocked cameras); false: each one at once.
  bool paced = true;
  uint32_t max_buffers = 8;
};

// Luma of an uncompressed fake frame.
inline uint8_t FakeLuma(uint32_t x, uint32_t y, int64_t frame) {
  return uint8_t((x + 2 * y + uint64_t(frame)) & 255);
}

class FakeV4l2Io final : public V4l2Io {
 public:
  void Plug(const FakeCameraSpec& spec);
  void Unplug(const std::string& node);
  // The USB bus that serial numbers sysfs lacks are read from; none at first. Set before use.
  void SetUsb(UsbTransport* usb) { usb_ = usb; }

  // What the fake saw, for assertions.
  int32_t ControlValue(const std::string& node, uint32_t id) const;
  std::vector<int64_t> Dequeues(const std::string& node) const;  // per buffer
  int open_fds() const;
  int mappings() const;

  int Open(const std::string& path, int flags) override;
  int Close(int fd) override;
  int Ioctl(int fd, unsigned long request, void* argument) override;
  void* Mmap(size_t length, int protection, int flags, int fd, off_t offset) override;
  int Munmap(void* address, size_t length) override;
  int Poll(pollfd* fds, nfds_t count, int timeout_ms) override;
  std::vector<std::string> ListDirectory(const std::string& path) override;
  std::optional<std::string> ReadTextFile(const std::string& path) override;
  std::optional<std::string> RealPath(const std::string& path) override;
  UsbTransport* Usb() override { return usb_; }

 private:
  struct Buffer {
    std::vector<uint8_t> memory;
    bool queued = false;
    int64_t dequeues = 0;
  };
  struct Device {
    FakeCameraSpec spec;
    bool plugged = true;
    uint32_t fourcc = 0, width = 0, height = 0, bytes_per_line = 0, size_image = 0;
    double fps = 30.0;
    std::map<uint32_t, FakeControl> controls;
    std::vector<Buffer> buffers;
    std::vector<uint32_t> queue;  // queued buffer indices, oldest first
    int owner = -1;               // the fd that allocated the buffers
    bool streaming = false;
    int64_t start_ns = 0;
    int64_t next_frame = 0;
  };

  int DoIoctl(Device& device, int fd, unsigned long request, void* argument);
  int64_t DueNs(const Device& device) const;
  void Fill(Device& device, Buffer& buffer, int64_t frame, uint32_t* bytes_used) const;
  void SetFormat(Device& device, v4l2_pix_format* format) const;
  std::shared_ptr<Device> Find(const std::string& node) const;
  std::string UsbDirectory(const FakeCameraSpec& spec) const;

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::string, std::shared_ptr<Device>> nodes_;  // plugged
  std::map<int, std::shared_ptr<Device>> fds_;
  std::map<void*, std::shared_ptr<Device>> mappings_;
  int next_fd_ = 100;
  UsbTransport* usb_ = nullptr;
};

}  // namespace mimic::capture::testing
