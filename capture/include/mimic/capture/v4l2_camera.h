// One V4L2 camera (a USB marker camera, or any capture node): opened by device path or by its
// stable identity, a pixel format and size negotiated, manual exposure and gain applied and read
// back, and frames streamed through mmap buffers with their kernel timestamps and sequence
// numbers. Every frame comes out as 8-bit grey: GREY as delivered, the Y plane of YUYV, or MJPEG
// decoded to grey by the decoder the options name.
//
// A camera's identity survives re-plugging and reboots, so a calibration can be tied to it: the
// USB serial number ("serial:046d:0825:1A2B3C4D", vendor and product included) when the device has
// one, else the USB port it sits in ("usb-0000:00:14.0-3.2": host controller and port chain),
// else the driver's bus_info ("platform:vivid-000").
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mimic/capture/camera_source.h"
#include "mimic/capture/v4l2_io.h"
#include "mimic/core/status.h"

namespace mimic::capture {

// Decodes one compressed frame to 8-bit grey into `out` (width, height, stride, pixels; storage
// reused). False when the data is not a decodable image.
using MjpegDecoder = bool (*)(std::span<const uint8_t> jpeg, CameraImage* out);

// OpenCV's decoder (libjpeg-turbo), luma only. UVC cameras often leave out the Huffman tables;
// libjpeg-turbo then uses the standard ones, as the MJPEG format intends.
bool DecodeMjpegToGrey(std::span<const uint8_t> jpeg, CameraImage* out);

struct V4l2CameraOptions {
  // A device node ("/dev/video0", "/dev/v4l/by-path/...") or a camera identity as
  // ListV4l2Cameras reports it.
  std::string device;
  // "GREY" (or "Y8"), "YUYV" or "MJPG". Empty: the first of GREY, MJPG (when a decoder is given)
  // and YUYV that the camera offers.
  std::string pixel_format;
  int width = 640, height = 480;    // pixels, asked; the driver sets its nearest size
  double frames_per_second = 60.0;  // asked; the driver sets what it can
  int exposure_us = -1;  // manual exposure in microseconds (V4L2 counts 100 us); -1: the camera's own
  int gain = -1;         // manual gain in the camera's units; -1: the camera's own
  int buffers = 4;       // mmap buffers asked for, at least 4
  MjpegDecoder mjpeg_decoder = nullptr;  // required for MJPG, e.g. DecodeMjpegToGrey

  Status Validate() const;
};

// A control as applied at open and read back from the driver.
struct V4l2Control {
  std::string name;      // "exposure_auto", "exposure_auto_priority", "exposure_absolute", "autogain", "gain"
  bool present = false;  // the camera has it
  int32_t requested = 0;
  int32_t value = 0;    // read back after setting (VIDIOC_G_CTRL)
  std::string problem;  // empty when set as asked; else why not (absent, refused, changed)
};

// A capture node as ListV4l2Cameras finds it.
struct V4l2DeviceInfo {
  std::string path;  // "/dev/video0"
  std::string id;    // the stable identity
  std::string card;  // the model as the driver names it
  std::string driver;
  std::string bus_info;
  std::vector<std::string> formats;  // FourCCs the node offers, in the driver's order
};

// Every video capture node that streams, in node order. Nodes that cannot be opened (permissions)
// are left out. When two nodes would share an identity (two cameras with one serial number), the
// USB port path is used for them instead, and a node number suffix ("#1") as a last resort.
std::vector<V4l2DeviceInfo> ListV4l2Cameras(V4l2Io& io = SystemV4l2Io());

// Owned by one thread at a time; the destructor stops streaming and releases every buffer.
class V4l2Camera {
 public:
  // Opens, negotiates the format, size and rate, applies the controls and starts streaming.
  // Errors name the camera: a node that is not a streaming capture device, a format it does not
  // offer (with the ones it does), timestamps that are not CLOCK_MONOTONIC. A control the camera
  // lacks or refuses is reported in controls(), not an error.
  static Result<std::unique_ptr<V4l2Camera>> Open(const V4l2CameraOptions& options,
                                                  V4l2Io& io = SystemV4l2Io());
  ~V4l2Camera();
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  // Waits up to `timeout_ms` for the next frame and copies its grey plane into `out` (storage
  // reused; exposure_ns is the kernel's CLOCK_MONOTONIC stamp, the steady clock's time base).
  // Returns false on timeout and for a frame the driver marked bad or cut short (counted in
  // dropped()). An error when the camera vanished (vanished() then says so) or broke the stream's
  // rules (timestamps not CLOCK_MONOTONIC).
  Result<bool> Grab(CameraImage* out, int timeout_ms);

  const CameraInfo& info() const { return info_; }  // frames_per_second 0: the driver does not say
  const std::string& path() const { return path_; }
  const std::vector<V4l2Control>& controls() const { return controls_; }
  const std::vector<std::string>& offered_formats() const { return formats_; }
  int buffer_count() const { return int(buffers_.size()); }
  bool vanished() const { return vanished_.has_value(); }
  int64_t frames() const { return frames_; }    // delivered by Grab
  int64_t dropped() const { return dropped_; }  // sequence gaps, bad and short frames
  // "camera serial:046d:0825:1A2B3C4D (/dev/video2)", how errors name it.
  std::string Name() const;

 private:
  struct Buffer {
    void* data = nullptr;
    size_t length = 0;
  };

  V4l2Camera(V4l2Io& io, const V4l2CameraOptions& options) : io_(io), options_(options) {}
  Status Configure(const V4l2DeviceInfo& device);
  Status SetFormat();
  void SetFrameRate();
  void ApplyControls();
  Status StartStreaming();
  Status CheckTimestampFlags(uint32_t flags) const;
  bool CopyFrame(const uint8_t* data, size_t bytes, CameraImage* out);
  Status Vanished(const char* call);

  V4l2Io& io_;
  V4l2CameraOptions options_;
  std::string path_;
  int fd_ = -1;
  uint32_t fourcc_ = 0;
  uint32_t bytes_per_line_ = 0;
  bool streaming_ = false;
  std::optional<Status> vanished_;  // why, once the device is gone
  CameraInfo info_;
  std::vector<std::string> formats_;
  std::vector<V4l2Control> controls_;
  std::vector<Buffer> buffers_;
  int64_t frames_ = 0;
  int64_t dropped_ = 0;
  bool have_sequence_ = false;
  uint32_t last_sequence_ = 0;
  int64_t sequence_ = 0;  // the driver's 32-bit counter, unwrapped
};

}  // namespace mimic::capture
