// The V4L2 cameras against a fake kernel (fake_v4l2_io.h): identity from sysfs, format, size and
// rate negotiation, controls, buffer cycling, drops, timestamp rules, MJPEG, frame grouping, and
// a camera that vanishes and comes back while another keeps streaming. tests/vivid runs the same
// code against the kernel's own virtual camera.
#include "mimic/capture/v4l2_camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>

#include "fake_usb_transport.h"
#include "fake_v4l2_io.h"
#include "mimic/capture/exposure_grouper.h"
#include "mimic/capture/sync_box.h"
#include "mimic/capture/v4l2_camera_set.h"

namespace mimic::capture {
namespace {

using ::testing::AllOf;
using testing::FakeCameraSpec;
using testing::FakeControl;
using testing::FakeLuma;
using testing::FakeV4l2Io;
using ::testing::HasSubstr;

// A UVC-like IR camera: menu exposure (manual or aperture priority), absolute exposure, gain.
FakeCameraSpec UvcCamera(const std::string& node, const std::string& serial, const std::string& port) {
  FakeCameraSpec spec;
  spec.node = node;
  spec.serial = serial;
  spec.usb_port = port;
  spec.bus_info = "usb-0000:00:14.0-" + port;
  spec.controls = {
      {V4L2_CID_EXPOSURE_AUTO, 0, 3, 3, {1, 3}},
      {V4L2_CID_EXPOSURE_AUTO_PRIORITY, 0, 1, 1, {}},
      {V4L2_CID_EXPOSURE_ABSOLUTE, 3, 2047, 156, {}},
      {V4L2_CID_GAIN, 0, 64, 32, {}},
  };
  return spec;
}

V4l2CameraOptions Options(const std::string& device, const std::string& format = "YUYV") {
  V4l2CameraOptions options;
  options.device = device;
  options.pixel_format = format;
  return options;
}

const V4l2Control* FindControl(const std::vector<V4l2Control>& controls, const std::string& name) {
  for (const V4l2Control& control : controls) {
    if (control.name == name) return &control;
  }
  return nullptr;
}

// Grabs until `n` frames came or a few seconds passed.
std::vector<CameraImage> GrabFrames(V4l2Camera& camera, int n) {
  std::vector<CameraImage> frames;
  CameraImage image;
  for (int attempt = 0; attempt < 200 && int(frames.size()) < n; ++attempt) {
    auto got = camera.Grab(&image, 50);
    EXPECT_TRUE(got.ok()) << got.status().ToString();
    if (!got.ok()) break;
    if (*got) frames.push_back(image);
  }
  return frames;
}

TEST(V4l2Camera, ListsCaptureNodesWithStableIdentities) {
  FakeV4l2Io io;
  io.Plug(UvcCamera("video0", "A1B2C3", "1"));
  io.Plug(UvcCamera("video2", "", "3.2"));
  FakeCameraSpec metadata = UvcCamera("video1", "A1B2C3", "1");
  metadata.device_caps = V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING;  // uvcvideo's second node
  io.Plug(metadata);
  FakeCameraSpec platform;
  platform.node = "video4";
  platform.driver = "vivid";
  platform.bus_info = "platform:vivid-000";
  platform.usb_port = "";
  io.Plug(platform);

  const std::vector<V4l2DeviceInfo> cameras = ListV4l2Cameras(io);
  ASSERT_EQ(cameras.size(), 3u);
  EXPECT_EQ(cameras[0].path, "/dev/video0");
  EXPECT_EQ(cameras[0].id, "serial:1d6b:0102:A1B2C3");
  EXPECT_EQ(cameras[1].path, "/dev/video2");
  EXPECT_EQ(cameras[1].id, "usb-0000:00:14.0-3.2");
  EXPECT_EQ(cameras[2].id, "platform:vivid-000");
  EXPECT_EQ(cameras[2].driver, "vivid");
  EXPECT_EQ(cameras[0].card, "Fake IR camera");
  EXPECT_EQ(cameras[0].formats, (std::vector<std::string>{"YUYV", "GREY"}));
  EXPECT_EQ(io.open_fds(), 0);
}

TEST(V4l2Camera, CamerasSharingASerialAreToldApartByPort) {
  FakeV4l2Io io;
  io.Plug(UvcCamera("video0", "0001", "1"));
  io.Plug(UvcCamera("video2", "0001", "2"));
  const std::vector<V4l2DeviceInfo> cameras = ListV4l2Cameras(io);
  ASSERT_EQ(cameras.size(), 2u);
  EXPECT_EQ(cameras[0].id, "usb-0000:00:14.0-1");
  EXPECT_EQ(cameras[1].id, "usb-0000:00:14.0-2");
}

TEST(V4l2Camera, ASerialNumberSysfsLacksIsReadFromTheDevice) {
  FakeV4l2Io io;
  testing::FakeUsbTransport usb;
  io.SetUsb(&usb);
  io.Plug(UvcCamera("video0", "", "3.2"));  // sysfs shows no serial for any of them
  io.Plug(UvcCamera("video2", "", "4"));
  io.Plug(UvcCamera("video4", "", "5"));
  testing::FakeUsbDeviceSpec device;
  device.info = {1, {3, 2}, 0x1d6b, 0x0102, 2};
  device.strings = {{2, "IRCAM42"}};
  usb.Plug("has one", device);
  device.info = {1, {4}, 0x1d6b, 0x0102, 0};
  usb.Plug("has none", device);
  device.info = {1, {5}, 0x1d6b, 0x0102, 2};
  device.open_status = UsbStatus::kAccessDenied;
  usb.Plug("cannot be opened", device);

  const std::vector<V4l2DeviceInfo> cameras = ListV4l2Cameras(io);
  ASSERT_EQ(cameras.size(), 3u);
  EXPECT_EQ(cameras[0].id, "serial:1d6b:0102:IRCAM42");
  EXPECT_EQ(cameras[1].id, "usb-0000:00:14.0-4");
  EXPECT_EQ(cameras[2].id, "usb-0000:00:14.0-5");
  EXPECT_EQ(usb.opens(), 1);  // a device without a serial string is not opened
}

TEST(V4l2Camera, OpensByIdentityOrPathAndNamesWhatIsConnected) {
  FakeV4l2Io io;
  io.Plug(UvcCamera("video3", "CAM7", "4"));
  auto by_id = V4l2Camera::Open(Options("serial:1d6b:0102:CAM7"), io);
  ASSERT_TRUE(by_id.ok()) << by_id.status().ToString();
  EXPECT_EQ((*by_id)->path(), "/dev/video3");
  EXPECT_EQ((*by_id)->info().id, "serial:1d6b:0102:CAM7");
  EXPECT_THAT((*by_id)->info().label, HasSubstr("Fake IR camera"));
  by_id.value().reset();

  auto by_path = V4l2Camera::Open(Options("/dev/video3"), io);
  ASSERT_TRUE(by_path.ok()) << by_path.status().ToString();
  EXPECT_EQ((*by_path)->info().id, "serial:1d6b:0102:CAM7");
  by_path.value().reset();

  auto missing = V4l2Camera::Open(Options("serial:1d6b:0102:OTHER"), io);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(),
              AllOf(HasSubstr("OTHER"), HasSubstr("serial:1d6b:0102:CAM7 (/dev/video3)")));
  auto no_node = V4l2Camera::Open(Options("/dev/video9"), io);
  ASSERT_FALSE(no_node.ok());
  EXPECT_THAT(no_node.status().message(), HasSubstr("/dev/video9"));
  EXPECT_EQ(io.open_fds(), 0);
  EXPECT_EQ(io.mappings(), 0);
}

TEST(V4l2Camera, ReportsTheSizeAndRateTheDriverSet) {
  FakeV4l2Io io;
  io.Plug(UvcCamera("video0", "S", "1"));
  V4l2CameraOptions options = Options("/dev/video0");
  options.width = 1000;
  options.height = 700;
  options.frames_per_second = 100.0;
  auto camera = V4l2Camera::Open(options, io);
  ASSERT_TRUE(camera.ok()) << camera.status().ToString();
  const CameraInfo& info = (*camera)->info();
  EXPECT_EQ(info.width, 1280);
  EXPECT_EQ(info.height, 720);
  EXPECT_DOUBLE_EQ(info.frames_per_second, 60.0);
  EXPECT_EQ(info.pixel_format, "YUYV");
  EXPECT_TRUE(info.timestamp_end_of_frame);
  EXPECT_EQ((*camera)->buffer_count(), 4);
}

TEST(V4l2Camera, AFormatNotOfferedNamesTheCameraAndWhatItOffers) {
  FakeV4l2Io io;
  FakeCameraSpec spec = UvcCamera("video0", "CAM1", "1");
  spec.formats = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG};
  io.Plug(spec);
  auto camera = V4l2Camera::Open(Options("/dev/video0", "GREY"), io);
  ASSERT_FALSE(camera.ok());
  EXPECT_EQ(camera.status().code(), StatusCode::kUnsupported);
  EXPECT_THAT(camera.status().message(),
              AllOf(HasSubstr("serial:1d6b:0102:CAM1"), HasSubstr("GREY"), HasSubstr("YUYV, MJPG")));
  EXPECT_EQ(io.open_fds(), 0);

  // Left to choose, it takes YUYV: MJPG without a decoder is no choice.
  auto chosen = V4l2Camera::Open(Options("/dev/video0", ""), io);
  ASSERT_TRUE(chosen.ok()) << chosen.status().ToString();
  EXPECT_EQ((*chosen)->info().pixel_format, "YUYV");
  chosen.value().reset();
  V4l2CameraOptions with_decoder = Options("/dev/video0", "");
  with_decoder.mjpeg_decoder = DecodeMjpegToGrey;
  auto mjpeg = V4l2Camera::Open(with_decoder, io);
  ASSERT_TRUE(mjpeg.ok()) << mjpeg.status().ToString();
  EXPECT_EQ((*mjpeg)->info().pixel_format, "MJPG");

  EXPECT_FALSE(Options("/dev/video0", "RGB3").Validate().ok());
  EXPECT_FALSE(Options("/dev/video0", "MJPG").Validate().ok());  // no decoder
}

TEST(V4l2Camera, SetsManualExposureAndGainAndReadsThemBack) {
  FakeV4l2Io io;
  io.Plug(UvcCamera("video0", "S", "1"));
  V4l2CameraOptions options = Options("/dev/video0");
  options.exposure_us = 800;
  options.gain = 100;  // above the camera's 64
  auto camera = V4l2Camera::Open(options, io);
  ASSERT_TRUE(camera.ok()) << camera.status().ToString();
  const auto& controls = (*camera)->controls();

  const V4l2Control* mode = FindControl(controls, "exposure_auto");
  ASSERT_NE(mode, nullptr);
  EXPECT_TRUE(mode->present);
  EXPECT_EQ(mode->value, V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(mode->problem, "");
  const V4l2Control* exposure = FindControl(controls, "exposure_absolute");
  ASSERT_NE(exposure, nullptr);
  EXPECT_EQ(exposure->requested, 8);  // 100 us units
  EXPECT_EQ(exposure->value, 8);
  const V4l2Control* priority = FindControl(controls, "exposure_auto_priority");
  ASSERT_NE(priority, nullptr);
  EXPECT_EQ(priority->value, 0);
  const V4l2Control* gain = FindControl(controls, "gain");
  ASSERT_NE(gain, nullptr);
  EXPECT_EQ(gain->requested, 100);
  EXPECT_EQ(gain->value, 64);
  EXPECT_THAT(gain->problem, AllOf(HasSubstr("64"), HasSubstr("0..64")));
  const V4l2Control* autogain = FindControl(controls, "autogain");
  ASSERT_NE(autogain, nullptr);
  EXPECT_FALSE(autogain->present);
  EXPECT_EQ(autogain->problem, "");  // nothing to switch off

  EXPECT_EQ(io.ControlValue("video0", V4L2_CID_EXPOSURE_AUTO), V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(io.ControlValue("video0", V4L2_CID_EXPOSURE_ABSOLUTE), 8);
  EXPECT_EQ(io.ControlValue("video0", V4L2_CID_GAIN), 64);
}

TEST(V4l2Camera, ControlsTheCameraLacksAreReportedNotFatal) {
  FakeV4l2Io io;
  FakeCameraSpec spec = UvcCamera("video0", "S", "1");
  spec.controls = {{V4L2_CID_AUTOGAIN, 0, 1, 1, {}}, {V4L2_CID_GAIN, 0, 255, 10, {}}};
  io.Plug(spec);
  V4l2CameraOptions options = Options("/dev/video0");
  options.exposure_us = 1000;
  options.gain = 40;
  auto camera = V4l2Camera::Open(options, io);
  ASSERT_TRUE(camera.ok()) << camera.status().ToString();
  const auto& controls = (*camera)->controls();
  for (const char* name : {"exposure_auto", "exposure_absolute", "exposure_auto_priority"}) {
    const V4l2Control* control = FindControl(controls, name);
    ASSERT_NE(control, nullptr) << name;
    EXPECT_FALSE(control->present) << name;
    EXPECT_THAT(control->problem, HasSubstr(std::string("no ") + name));
  }
  EXPECT_EQ(FindControl(controls, "autogain")->value, 0);
  EXPECT_EQ(FindControl(controls, "gain")->value, 40);
  EXPECT_EQ(FindControl(controls, "gain")->problem, "");
  EXPECT_EQ(GrabFrames(**camera, 3).size(), 3u);
}

TEST(V4l2Camera, CyclesItsBuffersAndTakesTheLumaOfYuyv) {
  FakeV4l2Io io;
  FakeCameraSpec spec = UvcCamera("video0", "S", "1");
  spec.paced = false;
  spec.row_padding = 24;
  io.Plug(spec);
  V4l2CameraOptions options = Options("/dev/video0", "YUYV");
  options.width = 320;
  options.height = 240;
  auto camera = V4l2Camera::Open(options, io);
  ASSERT_TRUE(camera.ok()) << camera.status().ToString();
  const std::vector<CameraImage> frames = GrabFrames(**camera, 20);
  ASSERT_EQ(frames.size(), 20u);
  EXPECT_EQ(io.Dequeues("video0"), (std::vector<int64_t>{5, 5, 5, 5}));
  for (size_t k = 0; k < frames.size(); ++k) {
    const CameraImage& image = frames[k];
    ASSERT_TRUE(image.valid);
    ASSERT_EQ(image.width, 320);
    ASSERT_EQ(image.stride, 320);
    ASSERT_EQ(image.pixels.size(), 320u * 240u);
    EXPECT_EQ(image.sequence, int64_t(k));
    if (k > 0) {
      EXPECT_GT(image.exposure_ns, frames[k - 1].exposure_ns);
    }
    for (int y : {0, 1, 117, 239}) {
      for (int x : {0, 1, 160, 319})
        ASSERT_EQ(image.row(y)[x], FakeLuma(uint32_t(x), uint32_t(y), int64_t(k)));
    }
  }
  EXPECT_EQ((*camera)->frames(), 20);
  EXPECT_EQ((*camera)->dropped(), 0);
}

TEST(V4l2Camera, CopiesGreyRowsPastTheDriversPadding) {
  FakeV4l2Io io;
  FakeCameraSpec spec = UvcCamera("video0", "S", "1");
  spec.paced = false;
  spec.row_padding = 64;
  spec.sizes = {{300, 200}};
  io.Plug(spec);
  V4l2CameraOptions options = Options("/dev/video0", "Y8");
  auto camera = V4l2Camera::Open(options, io);
  ASSERT_TRUE(camera.ok()) << camera.status().ToString();
  EXPECT_EQ((*camera)->info().pixel_format, "GREY");
  const std::vector<CameraImage> frames = GrabFrames(**camera, 2);
  ASSERT_EQ(frames.size(), 2u);
  const CameraImage& image = frames[1];
  ASSERT_EQ(image.width, 300);
  ASSERT_EQ(image.height, 200);
  for (int y = 0; y < 200; y += 7) {
    for (int x = 0; x < 300; x += 13) ASSERT_EQ(image.row(y)[x], FakeLuma(uint32_t(x), uint32_t(y), 1));
  }
  EXPECT_EQ(image.row(199)[299], FakeLuma(299, 199, 1));
}

TEST(V4l2Camera, SequenceGapsAndBadFramesCountAsDrops) {
  FakeV4l2Io io;
  FakeCameraSpec spec = UvcCamera("video0", "S", "1");
  spec.paced = false;
  // Three frames lost after the 5th, two after the 12th; the driver flags the 16th bad.
  spec.sequence = [](int64_t k) { return uint32_t(k + (k >= 5 ? 3 : 0) + (k >= 12 ? 2 : 0)); };
  spec.bad_frame = [](int64_t k) { return k == 15; };
  io.Plug(spec);
  auto camera = V4l2Camera::Open(Options("/dev/video0"), io);
  ASSERT_TRUE(camera.ok()) << camera.status().ToString();
  const std::vector<CameraImage> frames = GrabFrames(**camera, 19);
  ASSERT_EQ(frames.size(), 19u);
  EXPECT_EQ((*camera)->dropped(), 3 + 2 + 1);
  EXPECT_EQ(frames[4].sequence, 4);
  EXPECT_EQ(frames[5].sequence, 8);
  EXPECT_EQ(frames[12].sequence, 17);
  EXPECT_EQ(frames[15].sequence, 21);  // frame 15 (sequence 20) was the bad one
}

TEST(V4l2Camera, SequenceCountsAcrossTheDriversWrap) {
  FakeV4l2Io io;
  FakeCameraSpec spec = UvcCamera("video0", "S", "1");
  spec.paced = false;
  spec.sequence = [](int64_t k) { return uint32_t(0xfffffffd + uint64_t(k)); };
  io.Plug(spec);
  auto camera = V4l2Camera::Open(Options("/dev/video0"), io);
  ASSERT_TRUE(camera.ok());
  const std::vector<CameraImage> frames = GrabFrames(**camera, 6);
  ASSERT_EQ(frames.size(), 6u);
  EXPECT_EQ(frames[5].sequence - frames[0].sequence, 5);
  EXPECT_EQ((*camera)->dropped(), 0);
}

TEST(V4l2Camera, RefusesTimestampsThatAreNotMonotonic) {
  FakeV4l2Io io;
  FakeCameraSpec copied = UvcCamera("video0", "M2M", "1");
  copied.timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_COPY;
  io.Plug(copied);
  auto camera = V4l2Camera::Open(Options("/dev/video0"), io);
  ASSERT_FALSE(camera.ok());
  EXPECT_THAT(camera.status().message(),
              AllOf(HasSubstr("serial:1d6b:0102:M2M"), HasSubstr("CLOCK_MONOTONIC")));
  EXPECT_EQ(io.open_fds(), 0);
  EXPECT_EQ(io.mappings(), 0);

  // A driver that changes its mind mid-stream: the frame is refused, the camera has not vanished.
  FakeCameraSpec changing = UvcCamera("video1", "CHG", "2");
  changing.paced = false;
  changing.frame_timestamp_flags = [](int64_t k) {
    return k < 3 ? uint32_t(V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) : uint32_t(V4L2_BUF_FLAG_TIMESTAMP_UNKNOWN);
  };
  io.Plug(changing);
  auto second = V4l2Camera::Open(Options("/dev/video1"), io);
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  CameraImage image;
  for (int k = 0; k < 3; ++k) {
    auto got = (*second)->Grab(&image, 100);
    ASSERT_TRUE(got.ok() && *got);
  }
  auto refused = (*second)->Grab(&image, 100);
  ASSERT_FALSE(refused.ok());
  EXPECT_THAT(refused.status().message(), AllOf(HasSubstr("CHG"), HasSubstr("CLOCK_MONOTONIC")));
  EXPECT_FALSE((*second)->vanished());
}

TEST(V4l2Camera, AVanishedCameraIsNamedAndReleasesEverything) {
  FakeV4l2Io io;
  io.Plug(UvcCamera("video0", "GONE", "1"));
  auto camera = V4l2Camera::Open(Options("/dev/video0"), io);
  ASSERT_TRUE(camera.ok());
  ASSERT_EQ(GrabFrames(**camera, 3).size(), 3u);
  io.Unplug("video0");
  CameraImage image;
  auto got = (*camera)->Grab(&image, 100);
  ASSERT_FALSE(got.ok());
  EXPECT_TRUE((*camera)->vanished());
  EXPECT_THAT(got.status().message(), AllOf(HasSubstr("serial:1d6b:0102:GONE"), HasSubstr("vanished")));
  EXPECT_EQ(io.mappings(), 4);
  camera.value().reset();
  EXPECT_EQ(io.open_fds(), 0);
  EXPECT_EQ(io.mappings(), 0);
}

// 32 x 16 grey ramp, luma 16 + 6x + 2y, JPEG 4:2:0 with its Huffman tables left out as UVC cameras
// send MJPEG.
constexpr uint8_t kRampJpeg[] = {
    0xff, 0xd8, 0xff, 0xe0, 0x00, 0x10, 0x4a, 0x46, 0x49, 0x46, 0x00, 0x01, 0x01, 0x00, 0x00, 0x01, 0x00,
    0x01, 0x00, 0x00, 0xff, 0xdb, 0x00, 0x43, 0x00, 0x02, 0x01, 0x01, 0x01, 0x01, 0x01, 0x02, 0x01, 0x01,
    0x01, 0x02, 0x02, 0x02, 0x02, 0x02, 0x04, 0x03, 0x02, 0x02, 0x02, 0x02, 0x05, 0x04, 0x04, 0x03, 0x04,
    0x06, 0x05, 0x06, 0x06, 0x06, 0x05, 0x06, 0x06, 0x06, 0x07, 0x09, 0x08, 0x06, 0x07, 0x09, 0x07, 0x06,
    0x06, 0x08, 0x0b, 0x08, 0x09, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x06, 0x08, 0x0b, 0x0c, 0x0b, 0x0a, 0x0c,
    0x09, 0x0a, 0x0a, 0x0a, 0xff, 0xdb, 0x00, 0x43, 0x01, 0x02, 0x02, 0x02, 0x02, 0x02, 0x02, 0x05, 0x03,
    0x03, 0x05, 0x0a, 0x07, 0x06, 0x07, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a,
    0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a,
    0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a,
    0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0xff, 0xc0, 0x00, 0x11, 0x08, 0x00, 0x10, 0x00, 0x20, 0x03, 0x01, 0x22,
    0x00, 0x02, 0x11, 0x01, 0x03, 0x11, 0x01, 0xff, 0xda, 0x00, 0x0c, 0x03, 0x01, 0x00, 0x02, 0x11, 0x03,
    0x11, 0x00, 0x3f, 0x00, 0xfc, 0xaf, 0xf8, 0x25, 0xe1, 0xaf, 0xf5, 0x3f, 0xbb, 0xf4, 0xed, 0x5f, 0x60,
    0x7c, 0x12, 0xf0, 0xd7, 0xfa, 0x9f, 0xdd, 0xfa, 0x76, 0xaf, 0x9f, 0xfe, 0x09, 0x78, 0x6b, 0xfd, 0x4f,
    0xee, 0xfd, 0x3b, 0x57, 0xd8, 0x1f, 0x04, 0xbc, 0x35, 0xfe, 0xa7, 0xf7, 0x7e, 0x9d, 0xa8, 0x03, 0xe8,
    0x0f, 0x82, 0x5e, 0x1a, 0xff, 0x00, 0x53, 0xfb, 0xbf, 0x4e, 0xd5, 0xf6, 0x07, 0xc1, 0x2f, 0x0d, 0x7f,
    0xa9, 0xfd, 0xdf, 0xa7, 0x6a, 0xf9, 0xff, 0x00, 0xe0, 0x97, 0x86, 0xbf, 0xd4, 0xfe, 0xef, 0xd3, 0xb5,
    0x7d, 0x81, 0xf0, 0x4b, 0xc3, 0x5f, 0xea, 0x7f, 0x77, 0xe9, 0xda, 0x80, 0x3f, 0xff, 0xd9,
};

TEST(V4l2Camera, DecodesMjpegToGrey) {
  CameraImage image;
  ASSERT_TRUE(DecodeMjpegToGrey(kRampJpeg, &image));
  ASSERT_EQ(image.width, 32);
  ASSERT_EQ(image.height, 16);
  for (int y = 0; y < 16; ++y) {
    for (int x = 0; x < 32; ++x) ASSERT_NEAR(int(image.row(y)[x]), 16 + 6 * x + 2 * y, 2) << x << "," << y;
  }
  EXPECT_FALSE(DecodeMjpegToGrey(std::span(kRampJpeg, 100), &image));  // cut short
  const uint8_t garbage[] = {0x12, 0x34, 0x56, 0x78, 0x9a};
  EXPECT_FALSE(DecodeMjpegToGrey(garbage, &image));
}

TEST(V4l2Camera, StreamsMjpegAndDropsFramesThatDoNotDecode) {
  FakeV4l2Io io;
  FakeCameraSpec spec = UvcCamera("video0", "MJ", "1");
  spec.paced = false;
  spec.formats = {V4L2_PIX_FMT_MJPEG};
  spec.sizes = {{32, 16}};
  spec.payload = [](int64_t k) {
    const size_t n = k == 2 ? 120 : sizeof kRampJpeg;  // the third one cut short in transfer
    return std::vector<uint8_t>(kRampJpeg, kRampJpeg + n);
  };
  io.Plug(spec);
  V4l2CameraOptions options = Options("/dev/video0", "MJPG");
  options.mjpeg_decoder = DecodeMjpegToGrey;
  auto camera = V4l2Camera::Open(options, io);
  ASSERT_TRUE(camera.ok()) << camera.status().ToString();
  const std::vector<CameraImage> frames = GrabFrames(**camera, 4);
  ASSERT_EQ(frames.size(), 4u);
  EXPECT_EQ((*camera)->dropped(), 1);
  EXPECT_EQ(frames[2].sequence, 3);
  EXPECT_NEAR(int(frames[3].row(15)[31]), 16 + 6 * 31 + 2 * 15, 2);
}

CameraImage Stamped(int64_t t_ns) {
  CameraImage image;
  image.exposure_ns = t_ns;
  image.valid = true;
  image.pixels.assign(4, uint8_t(t_ns & 255));
  return image;
}

constexpr int64_t kMs = 1000000;

TEST(ExposureGrouper, GroupsFramesWithinHalfAPeriod) {
  ExposureGrouper grouper({10 * kMs, 10 * kMs}, 20 * kMs);
  CameraFrameSet set;
  for (int k = 0; k < 5; ++k) {
    CameraImage a = Stamped(k * 10 * kMs), b = Stamped(k * 10 * kMs + 4 * kMs);
    grouper.Add(0, &a);
    grouper.Add(1, &b);
  }
  for (int k = 0; k < 5; ++k) {
    ASSERT_TRUE(grouper.Next(k * 10 * kMs, &set));
    EXPECT_EQ(set.number, k);
    ASSERT_EQ(set.images.size(), 2u);
    ASSERT_TRUE(set.images[0].valid && set.images[1].valid);
    EXPECT_EQ(set.images[0].exposure_ns, k * 10 * kMs);
    EXPECT_EQ(set.images[1].exposure_ns, k * 10 * kMs + 4 * kMs);
    EXPECT_EQ(set.exposure_ns, k * 10 * kMs + 2 * kMs);  // the median of two: their middle
  }
  EXPECT_FALSE(grouper.Next(100 * kMs, &set));
  EXPECT_EQ(grouper.incomplete_sets(), 0);
}

TEST(ExposureGrouper, ACameraWithNothingMatchingLeavesItsImageInvalid) {
  ExposureGrouper grouper({10 * kMs, 10 * kMs, 10 * kMs}, 20 * kMs);
  CameraFrameSet set;
  // Camera 1 lost its frames at 10 and 20 ms and the next is 6 ms late, past half a period;
  // camera 2 lost the one at 10 ms.
  for (int64_t t : {0, 10, 20}) {
    CameraImage a = Stamped(t * kMs);
    grouper.Add(0, &a);
  }
  for (int64_t t : {0, 26}) {
    CameraImage b = Stamped(t * kMs);
    grouper.Add(1, &b);
  }
  for (int64_t t : {1, 21}) {
    CameraImage c = Stamped(t * kMs);
    grouper.Add(2, &c);
  }
  ASSERT_TRUE(grouper.Next(30 * kMs, &set));
  EXPECT_TRUE(set.images[0].valid && set.images[1].valid && set.images[2].valid);
  EXPECT_EQ(set.exposure_ns, 0);  // the median of 0, 0 and 1 ms
  ASSERT_TRUE(grouper.Next(30 * kMs, &set));
  EXPECT_EQ(set.images[0].exposure_ns, 10 * kMs);
  EXPECT_FALSE(set.images[1].valid);
  EXPECT_FALSE(set.images[2].valid);
  ASSERT_TRUE(grouper.Next(30 * kMs, &set));
  EXPECT_EQ(set.images[0].exposure_ns, 20 * kMs);
  EXPECT_FALSE(set.images[1].valid);  // 26 ms is 6 ms from 20 ms
  EXPECT_EQ(set.images[2].exposure_ns, 21 * kMs);
  EXPECT_EQ(set.exposure_ns, 20 * kMs + kMs / 2);
  // Alone, once the others have had their time to deliver.
  EXPECT_FALSE(grouper.Next(30 * kMs, &set));
  ASSERT_TRUE(grouper.Next(46 * kMs, &set));
  EXPECT_FALSE(set.images[0].valid);
  EXPECT_EQ(set.images[1].exposure_ns, 26 * kMs);
  EXPECT_EQ(grouper.sets(), 4);
  EXPECT_EQ(grouper.incomplete_sets(), 3);
}

TEST(ExposureGrouper, WaitsForASilentLiveCameraOnlyUntilTheDeadline) {
  ExposureGrouper grouper({10 * kMs, 10 * kMs}, 20 * kMs);
  CameraFrameSet set;
  CameraImage a = Stamped(100 * kMs);
  grouper.Add(0, &a);
  EXPECT_FALSE(grouper.Next(110 * kMs, &set));  // camera 1 may still deliver
  EXPECT_EQ(grouper.due_ns(), 120 * kMs);
  ASSERT_TRUE(grouper.Next(120 * kMs, &set));
  EXPECT_FALSE(set.images[1].valid);

  CameraImage b = Stamped(130 * kMs);
  grouper.Add(0, &b);
  grouper.SetLive(1, false);  // vanished: nothing to wait for
  ASSERT_TRUE(grouper.Next(130 * kMs, &set));
  EXPECT_EQ(set.images[0].exposure_ns, 130 * kMs);
  EXPECT_EQ(grouper.incomplete_sets(), 2);
}

TEST(ExposureGrouper, AFullQueueDropsItsOldestFrame) {
  ExposureGrouper grouper({10 * kMs}, 20 * kMs, /*max_pending=*/3);
  CameraFrameSet set;
  for (int k = 0; k < 5; ++k) {
    CameraImage a = Stamped(k * 10 * kMs);
    grouper.Add(0, &a);
  }
  EXPECT_EQ(grouper.dropped(0), 2);
  ASSERT_TRUE(grouper.Next(50 * kMs, &set));
  EXPECT_EQ(set.images[0].exposure_ns, 20 * kMs);
  EXPECT_EQ(set.images[0].pixels, std::vector<uint8_t>(4, uint8_t((20 * kMs) & 255)));
}

// Sets until `done` says so or `seconds` pass.
template <typename Done>
void Stream(V4l2CameraSet& set, double seconds, Done done, std::vector<CameraFrameSet>* sets) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  CameraFrameSet frame_set;
  while (std::chrono::steady_clock::now() < end && !done()) {
    auto got = set.Next(&frame_set, 50);
    ASSERT_TRUE(got.ok()) << got.status().ToString();
    if (*got) sets->push_back(frame_set);
  }
}

V4l2CameraSetOptions TwoCameras() {
  V4l2CameraSetOptions options;
  options.cameras = {Options("serial:1d6b:0102:LEFT"), Options("serial:1d6b:0102:RIGHT")};
  for (V4l2CameraOptions& camera : options.cameras) {
    camera.width = 64;
    camera.height = 48;
    camera.frames_per_second = 100.0;
    camera.exposure_us = 500;
  }
  options.reopen_interval_s = 0.1;
  return options;
}

// 100 fps of small frames: quick to stream, and light enough for the sanitizers' builds to keep
// up with in real time.
FakeCameraSpec Fast(FakeCameraSpec spec) {
  spec.max_fps = 100.0;
  spec.sizes = {{64, 48}};
  return spec;
}

TEST(V4l2CameraSet, GroupsTwoCamerasByExposureTime) {
  FakeV4l2Io io;
  io.Plug(Fast(UvcCamera("video0", "LEFT", "1")));
  FakeCameraSpec right = Fast(UvcCamera("video2", "RIGHT", "2"));
  right.timestamp_offset_ns = 2 * kMs;
  io.Plug(right);
  V4l2CameraSetOptions options = TwoCameras();
  // Generous, so that a camera thread the machine holds up for a while is still waited for.
  options.max_wait_periods = 10.0;
  auto set = V4l2CameraSet::Open(options, io);
  ASSERT_TRUE(set.ok()) << set.status().ToString();
  ASSERT_EQ((*set)->cameras().size(), 2u);
  EXPECT_EQ((*set)->cameras()[1].id, "serial:1d6b:0102:RIGHT");
  EXPECT_DOUBLE_EQ((*set)->cameras()[0].frames_per_second, 100.0);
  std::vector<CameraFrameSet> sets;
  auto complete = [](const CameraFrameSet& s) { return s.images[0].valid && s.images[1].valid; };
  Stream(
      **set, 5.0, [&] { return std::count_if(sets.begin(), sets.end(), complete) >= 30; }, &sets);
  ASSERT_GE(std::count_if(sets.begin(), sets.end(), complete), 30);
  // The left camera streams from its open, the right from a little later: the first sets may be
  // the left's alone; from the first pair on, every set is a pair, 2 ms apart.
  const auto first_pair = std::find_if(sets.begin(), sets.end(), complete);
  for (auto it = first_pair; it != sets.end(); ++it) {
    ASSERT_TRUE(complete(*it)) << "set " << it->number;
    EXPECT_EQ(it->images[1].exposure_ns - it->images[0].exposure_ns, 2 * kMs);
    EXPECT_EQ(it->exposure_ns, it->images[0].exposure_ns + 1 * kMs);
  }
  for (auto it = sets.begin(); it != first_pair; ++it) EXPECT_TRUE(it->images[0].valid);
  for (size_t i = 0; i < sets.size(); ++i) EXPECT_EQ(sets[i].number, int64_t(i));
  const CameraSourceHealth health = (*set)->Health();
  ASSERT_EQ(health.cameras.size(), 2u);
  EXPECT_TRUE(health.cameras[0].streaming && health.cameras[1].streaming);
  EXPECT_GE(health.cameras[0].frames, 30);
  EXPECT_EQ(health.cameras[0].problem, "");
  EXPECT_EQ(health.sets, int64_t(sets.size()));
  const auto controls = (*set)->controls(0);
  ASSERT_NE(FindControl(controls, "exposure_absolute"), nullptr);
  EXPECT_EQ(FindControl(controls, "exposure_absolute")->value, 5);
}

TEST(V4l2CameraSet, ASyncBoxsPulsesTimeTheSets) {
  // Triggered cameras: frames on the pulses' 10 ms grid, stamped 1 and 3 ms after them.
  FakeV4l2Io io;
  FakeCameraSpec left = Fast(UvcCamera("video0", "LEFT", "1"));
  left.timestamp_offset_ns = 1 * kMs;
  FakeCameraSpec right = Fast(UvcCamera("video2", "RIGHT", "2"));
  right.timestamp_offset_ns = 3 * kMs;
  io.Plug(left);
  io.Plug(right);
  testing::FakeUsbTransport usb;
  testing::FakeUsbDeviceSpec box_spec = testing::FakeSyncBoxSpec();
  box_spec.pulse_period_ns = 10 * kMs;
  box_spec.pulse_delay_ns = 0;
  usb.Plug("box", box_spec);
  SyncBoxOptions box_options;
  box_options.device = "1209:0001";
  box_options.rate_hz = 100.0;
  auto box = SyncBox::Open(box_options, usb);
  ASSERT_TRUE(box.ok()) << box.status().ToString();
  V4l2CameraSetOptions options = TwoCameras();
  options.max_wait_periods = 10.0;
  options.sync_box = std::move(box.value());
  auto set = V4l2CameraSet::Open(options, io);
  ASSERT_TRUE(set.ok()) << set.status().ToString();

  std::vector<CameraFrameSet> sets;
  auto on_pulse = [](const CameraFrameSet& s) { return s.exposure_ns % (10 * kMs) == 0; };
  Stream(
      **set, 10.0, [&] { return std::count_if(sets.begin(), sets.end(), on_pulse) >= 30; }, &sets);
  ASSERT_GE(std::count_if(sets.begin(), sets.end(), on_pulse), 30);
  // Frames from before the first pulse are grouped by their timestamps; from then on every set
  // has its pulse's instant, and each camera's frame its lag after it.
  for (auto it = std::find_if(sets.begin(), sets.end(), on_pulse); it != sets.end(); ++it) {
    ASSERT_TRUE(on_pulse(*it)) << "set " << it->number << " at " << it->exposure_ns;
    for (int c = 0; c < 2; ++c) {
      if (it->images[c].valid) {
        EXPECT_EQ(it->images[c].exposure_ns - it->exposure_ns, (1 + 2 * c) * kMs) << "camera " << c;
      }
    }
  }
  const CameraSourceHealth health = (*set)->Health();
  EXPECT_EQ(health.cameras[0].problem, "");
  EXPECT_EQ(health.cameras[1].problem, "");
  EXPECT_TRUE(options.sync_box->connected());
  EXPECT_GE(options.sync_box->Health().pulses, 30);
}

TEST(V4l2CameraSet, SurvivesAVanishedCameraAndReopensItByIdentity) {
  FakeV4l2Io io;
  io.Plug(Fast(UvcCamera("video0", "LEFT", "1")));
  io.Plug(Fast(UvcCamera("video2", "RIGHT", "2")));
  auto opened = V4l2CameraSet::Open(TwoCameras(), io);
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  V4l2CameraSet& set = **opened;
  std::vector<CameraFrameSet> sets;
  Stream(
      set, 5.0, [&] { return sets.size() >= 10; }, &sets);
  ASSERT_GE(sets.size(), 10u);

  io.Unplug("video0");
  auto left_gone = [&] { return !set.Health().cameras[0].streaming; };
  Stream(set, 5.0, left_gone, &sets);
  ASSERT_TRUE(left_gone());
  CameraSourceHealth health = set.Health();
  EXPECT_THAT(health.cameras[0].problem, AllOf(HasSubstr("serial:1d6b:0102:LEFT"), HasSubstr("vanished")));
  // The right camera goes on alone.
  sets.clear();
  size_t counted = 0;
  int right_alone = 0;
  auto enough_alone = [&] {
    for (; counted < sets.size(); ++counted)
      right_alone += !sets[counted].images[0].valid && sets[counted].images[1].valid;
    return right_alone >= 15;
  };
  Stream(set, 5.0, enough_alone, &sets);
  EXPECT_TRUE(enough_alone());
  health = set.Health();
  EXPECT_TRUE(health.cameras[1].streaming);
  EXPECT_EQ(health.cameras[1].problem, "");
  EXPECT_GE(health.incomplete_sets, 15);

  // Back on another port's node number, as a re-plug can give: found by its serial.
  io.Plug(Fast(UvcCamera("video5", "LEFT", "1")));
  sets.clear();
  counted = 0;
  int both = 0;
  auto both_again = [&] {
    for (; counted < sets.size(); ++counted)
      both += sets[counted].images[0].valid && sets[counted].images[1].valid;
    return both >= 5;
  };
  Stream(set, 5.0, both_again, &sets);
  ASSERT_TRUE(both_again());
  health = set.Health();
  EXPECT_EQ(health.cameras[0].reconnects, 1);
  EXPECT_TRUE(health.cameras[0].streaming);
  EXPECT_EQ(health.cameras[0].problem, "");
  EXPECT_EQ(health.cameras[1].reconnects, 0);
  // Its controls were applied again.
  EXPECT_EQ(io.ControlValue("video5", V4L2_CID_EXPOSURE_AUTO), V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(io.ControlValue("video5", V4L2_CID_EXPOSURE_ABSOLUTE), 5);
  EXPECT_EQ(FindControl(set.controls(0), "exposure_absolute")->value, 5);
  opened.value().reset();
  EXPECT_EQ(io.open_fds(), 0);
  EXPECT_EQ(io.mappings(), 0);
}

TEST(V4l2CameraSet, FailsWhenEveryCameraIsBrokenForGood) {
  FakeV4l2Io io;
  FakeCameraSpec spec = Fast(UvcCamera("video0", "LEFT", "1"));
  spec.frame_timestamp_flags = [](int64_t k) {
    return k < 2 ? uint32_t(V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) : uint32_t(V4L2_BUF_FLAG_TIMESTAMP_COPY);
  };
  io.Plug(spec);
  V4l2CameraSetOptions options = TwoCameras();
  options.cameras.resize(1);
  auto set = V4l2CameraSet::Open(options, io);
  ASSERT_TRUE(set.ok()) << set.status().ToString();
  CameraFrameSet frame_set;
  Status failure;
  for (int attempt = 0; attempt < 100 && failure.ok(); ++attempt) {
    auto got = (*set)->Next(&frame_set, 50);
    if (!got.ok()) failure = got.status();
  }
  ASSERT_FALSE(failure.ok());
  EXPECT_THAT(failure.message(), AllOf(HasSubstr("LEFT"), HasSubstr("CLOCK_MONOTONIC")));
  EXPECT_FALSE((*set)->Health().cameras[0].streaming);
}

TEST(V4l2CameraSet, RefusesACameraGivenTwice) {
  FakeV4l2Io io;
  io.Plug(Fast(UvcCamera("video0", "LEFT", "1")));
  V4l2CameraSetOptions options = TwoCameras();
  options.cameras[1].device = "/dev/video0";
  auto set = V4l2CameraSet::Open(options, io);
  ASSERT_FALSE(set.ok());
  EXPECT_THAT(set.status().message(), AllOf(HasSubstr("serial:1d6b:0102:LEFT"), HasSubstr("twice")));
  EXPECT_EQ(io.open_fds(), 0);
}

TEST(V4l2CameraSet, ValidatesItsOptions) {
  EXPECT_FALSE(V4l2CameraSetOptions{}.Validate().ok());  // no cameras
  V4l2CameraSetOptions options = TwoCameras();
  EXPECT_TRUE(options.Validate().ok());
  options.cameras[1].buffers = 2;
  EXPECT_THAT(options.Validate().message(), HasSubstr("RIGHT"));
  options = TwoCameras();
  options.max_wait_periods = 0.0;
  EXPECT_FALSE(options.Validate().ok());
  options = TwoCameras();
  options.reopen_interval_s = -1.0;
  EXPECT_FALSE(options.Validate().ok());
}

TEST(V4l2CameraSet, OpenNamesACameraThatIsNotThere) {
  FakeV4l2Io io;
  io.Plug(Fast(UvcCamera("video0", "LEFT", "1")));
  auto set = V4l2CameraSet::Open(TwoCameras(), io);
  ASSERT_FALSE(set.ok());
  EXPECT_THAT(set.status().message(), HasSubstr("RIGHT"));
  EXPECT_EQ(io.open_fds(), 0);
}

}  // namespace
}  // namespace mimic::capture
