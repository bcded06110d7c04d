#include "mimic/capture/v4l2_camera.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>

#include "mimic/capture/usb_transport.h"

namespace mimic::capture {
namespace {

constexpr const char* kSysClass = "/sys/class/video4linux";

// "YUYV"; the big-endian flag in the top bit as a suffix ("Y16-BE"), as v4l2-ctl shows it.
std::string FourccName(uint32_t fourcc) {
  const bool big_endian = (fourcc & (1u << 31)) != 0;
  fourcc &= ~(1u << 31);
  std::string name;
  for (int i = 0; i < 4; ++i) {
    const char c = char((fourcc >> (8 * i)) & 0xff);
    name += c >= 0x20 && c < 0x7f ? c : '?';
  }
  while (!name.empty() && name.back() == ' ') name.pop_back();
  return big_endian ? name + "-BE" : name;
}

// The options' format name as a FourCC; 0 for "the camera's best".
uint32_t FormatFourcc(const std::string& name) {
  if (name == "GREY" || name == "Y8") return V4L2_PIX_FMT_GREY;
  if (name == "YUYV") return V4L2_PIX_FMT_YUYV;
  if (name == "MJPG") return V4L2_PIX_FMT_MJPEG;
  return 0;
}

std::string Join(const std::vector<std::string>& items) {
  std::string text;
  for (const std::string& item : items) text += (text.empty() ? "" : ", ") + item;
  return text.empty() ? "none" : text;
}

std::string Errno(int error) { return std::strerror(error); }

// ioctl, retried when a signal interrupts it.
int Xioctl(V4l2Io& io, int fd, unsigned long request, void* argument) {
  int result;
  do {
    result = io.Ioctl(fd, request, argument);
  } while (result < 0 && errno == EINTR);
  return result;
}

std::string CString(const uint8_t* text, size_t size) {
  const auto* begin = reinterpret_cast<const char*>(text);
  return std::string(begin, strnlen(begin, size));
}

std::string Parent(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos || slash == 0 ? std::string() : path.substr(0, slash);
}

std::string Basename(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// "12" -> 12; nullopt for anything but a few decimal digits.
std::optional<int> DecimalNumber(const std::string& text) {
  if (text.empty()) return std::nullopt;
  int number = 0;
  for (char c : text) {
    if (c < '0' || c > '9' || number > 1000000) return std::nullopt;
    number = number * 10 + (c - '0');
  }
  return number;
}

// "videoN" -> N; -1 for other names.
int NodeNumber(const std::string& name) {
  if (name.size() <= 5 || name.compare(0, 5, "video") != 0) return -1;
  return DecimalNumber(name.substr(5)).value_or(-1);
}

// sysfs devpath "3.2" -> {3, 2}.
std::optional<std::vector<int>> PortChain(const std::string& devpath) {
  std::vector<int> ports;
  for (size_t start = 0; start <= devpath.size();) {
    const size_t dot = std::min(devpath.find('.', start), devpath.size());
    const std::optional<int> port = DecimalNumber(devpath.substr(start, dot - start));
    if (!port) return std::nullopt;
    ports.push_back(*port);
    start = dot + 1;
  }
  return ports;
}

// The identities a node could go by, from sysfs: the USB device above the video interface carries
// the serial number and its port chain; the root hub (usbN, of bus N) has the host controller as
// its parent. A serial number sysfs does not show is read from the device (io.Usb()).
struct NodeIdentity {
  std::string serial_id;  // "serial:VID:PID:SERIAL"
  std::string port_id;    // "usb-HOSTCONTROLLER-PORTCHAIN"
};

NodeIdentity SysfsIdentity(V4l2Io& io, const std::string& node) {
  NodeIdentity identity;
  const auto device = io.RealPath(std::string(kSysClass) + "/" + node + "/device");
  if (!device) return identity;
  std::string usb;
  for (std::string dir = *device; !dir.empty() && dir != "/sys/devices"; dir = Parent(dir)) {
    if (io.ReadTextFile(dir + "/idVendor")) {
      usb = dir;
      break;
    }
  }
  if (usb.empty()) return identity;
  const auto vendor = io.ReadTextFile(usb + "/idVendor");
  const auto product = io.ReadTextFile(usb + "/idProduct");
  auto serial = io.ReadTextFile(usb + "/serial");
  const auto devpath = io.ReadTextFile(usb + "/devpath");
  std::string hub = usb;
  while (!hub.empty() && Basename(hub).compare(0, 3, "usb") != 0) hub = Parent(hub);
  if ((!serial || serial->empty()) && io.Usb() != nullptr && devpath && !hub.empty()) {
    const std::optional<int> bus = DecimalNumber(Basename(hub).substr(3));
    const std::optional<std::vector<int>> ports = PortChain(*devpath);
    const std::optional<uint16_t> vendor_id = ParseUsbId(vendor.value_or(""));
    const std::optional<uint16_t> product_id = ParseUsbId(product.value_or(""));
    if (bus && ports && vendor_id && product_id) {
      serial = ReadUsbSerialNumber(*io.Usb(), *bus, *ports, *vendor_id, *product_id);
    }
  }
  if (serial && !serial->empty()) {
    identity.serial_id = "serial:" + vendor.value_or("") + ":" + product.value_or("") + ":" + *serial;
  }
  if (devpath && !devpath->empty() && !hub.empty() && !Parent(hub).empty()) {
    identity.port_id = "usb-" + Basename(Parent(hub)) + "-" + *devpath;
  }
  return identity;
}

std::vector<std::string> EnumerateFormats(V4l2Io& io, int fd) {
  std::vector<std::string> formats;
  for (uint32_t index = 0; index < 64; ++index) {
    v4l2_fmtdesc description{};
    description.index = index;
    description.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Xioctl(io, fd, VIDIOC_ENUM_FMT, &description) < 0) break;
    formats.push_back(FourccName(description.pixelformat));
  }
  return formats;
}

uint32_t DeviceCaps(const v4l2_capability& caps) {
  return (caps.capabilities & V4L2_CAP_DEVICE_CAPS) != 0 ? caps.device_caps : caps.capabilities;
}

bool IsStreamingCapture(const v4l2_capability& caps) {
  const uint32_t device_caps = DeviceCaps(caps);
  return (device_caps & V4L2_CAP_VIDEO_CAPTURE) != 0 && (device_caps & V4L2_CAP_STREAMING) != 0;
}

// A V4L2 control as V4L2Camera sets it.
struct ControlSpec {
  uint32_t id;
  const char* name;
};
constexpr ControlSpec kExposureAuto{V4L2_CID_EXPOSURE_AUTO, "exposure_auto"};
constexpr ControlSpec kExposureAutoPriority{V4L2_CID_EXPOSURE_AUTO_PRIORITY, "exposure_auto_priority"};
constexpr ControlSpec kExposureAbsolute{V4L2_CID_EXPOSURE_ABSOLUTE, "exposure_absolute"};
constexpr ControlSpec kAutogain{V4L2_CID_AUTOGAIN, "autogain"};
constexpr ControlSpec kGain{V4L2_CID_GAIN, "gain"};

// Sets one control and reads it back. `optional` controls (switching an automatic mode off that
// the camera may not have) report no problem when absent.
V4l2Control SetControl(V4l2Io& io, int fd, const ControlSpec& spec, int32_t value, bool optional) {
  V4l2Control control;
  control.name = spec.name;
  control.requested = value;
  v4l2_queryctrl query{};
  query.id = spec.id;
  if (Xioctl(io, fd, VIDIOC_QUERYCTRL, &query) < 0 || (query.flags & V4L2_CTRL_FLAG_DISABLED) != 0) {
    if (!optional) control.problem = std::string("the camera has no ") + spec.name + " control";
    return control;
  }
  control.present = true;
  v4l2_control set{spec.id, value};
  if (Xioctl(io, fd, VIDIOC_S_CTRL, &set) < 0) {
    control.problem =
        std::string("setting ") + spec.name + " to " + std::to_string(value) + ": " + Errno(errno);
  }
  v4l2_control get{spec.id, 0};
  if (Xioctl(io, fd, VIDIOC_G_CTRL, &get) < 0) {
    if (control.problem.empty())
      control.problem = std::string("reading ") + spec.name + " back: " + Errno(errno);
    return control;
  }
  control.value = get.value;
  if (control.problem.empty() && get.value != value) {
    control.problem = std::string(spec.name) + " is " + std::to_string(get.value) + ", not " +
                      std::to_string(value) + " (camera limits " + std::to_string(query.minimum) + ".." +
                      std::to_string(query.maximum) + ")";
  }
  return control;
}

}  // namespace

Status V4l2CameraOptions::Validate() const {
  const std::string name = "v4l2: camera " + (device.empty() ? std::string("(unnamed)") : device);
  if (device.empty()) return InvalidArgument("v4l2: a camera needs a device path or identity");
  if (!pixel_format.empty() && FormatFourcc(pixel_format) == 0) {
    return InvalidArgument(name + ": pixel_format \"" + pixel_format + "\" is not GREY, Y8, YUYV or MJPG");
  }
  if (FormatFourcc(pixel_format) == V4L2_PIX_FMT_MJPEG && mjpeg_decoder == nullptr) {
    return InvalidArgument(name + ": MJPG needs an mjpeg_decoder (DecodeMjpegToGrey)");
  }
  if (width <= 0 || height <= 0 || width > 16384 || height > 16384) {
    return InvalidArgument(name + ": width and height must be in 1..16384");
  }
  if (!(frames_per_second > 0.0) || frames_per_second > 10000.0) {
    return InvalidArgument(name + ": frames_per_second must be in (0, 10000]");
  }
  if (exposure_us < -1 || gain < -1)
    return InvalidArgument(name + ": exposure_us and gain must be >= 0, or -1");
  if (buffers < 4 || buffers > 32) return InvalidArgument(name + ": buffers must be in 4..32");
  return Status::Ok();
}

std::vector<V4l2DeviceInfo> ListV4l2Cameras(V4l2Io& io) {
  struct Found {
    int number;
    V4l2DeviceInfo info;
    NodeIdentity identity;
  };
  std::vector<Found> found;
  for (const std::string& node : io.ListDirectory(kSysClass)) {
    const int number = NodeNumber(node);
    if (number < 0) continue;
    Found entry{number, {}, {}};
    entry.info.path = "/dev/" + node;
    const int fd = io.Open(entry.info.path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) continue;
    v4l2_capability caps{};
    const bool capture = Xioctl(io, fd, VIDIOC_QUERYCAP, &caps) == 0 && IsStreamingCapture(caps);
    if (capture) entry.info.formats = EnumerateFormats(io, fd);
    io.Close(fd);
    if (!capture) continue;
    entry.info.card = CString(caps.card, sizeof caps.card);
    entry.info.driver = CString(caps.driver, sizeof caps.driver);
    entry.info.bus_info = CString(caps.bus_info, sizeof caps.bus_info);
    entry.identity = SysfsIdentity(io, node);
    found.push_back(std::move(entry));
  }
  std::sort(found.begin(), found.end(), [](const Found& a, const Found& b) { return a.number < b.number; });

  for (Found& entry : found) {
    const NodeIdentity& identity = entry.identity;
    entry.info.id = !identity.serial_id.empty()    ? identity.serial_id
                    : !identity.port_id.empty()    ? identity.port_id
                    : !entry.info.bus_info.empty() ? entry.info.bus_info
                                                   : entry.info.path;
  }
  auto shared_ids = [&found] {
    std::map<std::string, std::vector<Found*>> by_id;
    for (Found& entry : found) by_id[entry.info.id].push_back(&entry);
    std::vector<std::vector<Found*>> groups;
    for (auto& [id, members] : by_id) {
      if (members.size() > 1) groups.push_back(members);
    }
    return groups;
  };
  // Cheap cameras often share one serial number; their ports still tell them apart.
  for (auto& group : shared_ids()) {
    for (Found* entry : group) {
      if (!entry->identity.port_id.empty()) entry->info.id = entry->identity.port_id;
    }
  }
  // Several capture nodes of one device: the driver creates them in the same order every time.
  for (auto& group : shared_ids()) {
    for (size_t i = 0; i < group.size(); ++i) group[i]->info.id += "#" + std::to_string(i);
  }

  std::vector<V4l2DeviceInfo> cameras;
  for (Found& entry : found) cameras.push_back(std::move(entry.info));
  return cameras;
}

std::string V4l2Camera::Name() const {
  if (info_.id.empty() || info_.id == path_) return "camera " + path_;
  return "camera " + info_.id + " (" + path_ + ")";
}

Result<std::unique_ptr<V4l2Camera>> V4l2Camera::Open(const V4l2CameraOptions& options, V4l2Io& io) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  const std::vector<V4l2DeviceInfo> cameras = ListV4l2Cameras(io);
  V4l2DeviceInfo device;
  if (options.device.front() == '/') {
    const std::string real = io.RealPath(options.device).value_or(options.device);
    auto it =
        std::find_if(cameras.begin(), cameras.end(), [&](const V4l2DeviceInfo& c) { return c.path == real; });
    // A node the listing passed over still gets opened: the checks below say what is wrong with it.
    if (it != cameras.end()) {
      device = *it;
    } else {
      device.path = real;
    }
  } else {
    auto it = std::find_if(
        cameras.begin(), cameras.end(), [&](const V4l2DeviceInfo& c) { return c.id == options.device; });
    if (it == cameras.end()) {
      std::vector<std::string> ids;
      for (const V4l2DeviceInfo& camera : cameras) ids.push_back(camera.id + " (" + camera.path + ")");
      return NotFound("v4l2: no camera " + options.device + " is connected (connected: " + Join(ids) + ")");
    }
    device = *it;
  }
  std::unique_ptr<V4l2Camera> camera(new V4l2Camera(io, options));
  MIMIC_RETURN_IF_ERROR(camera->Configure(device));
  return camera;
}

Status V4l2Camera::Configure(const V4l2DeviceInfo& device) {
  path_ = device.path;
  info_.id = device.id;
  fd_ = io_.Open(path_, O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    const int error = errno;
    const std::string message = "v4l2: " + Name() + ": cannot open: " + Errno(error) +
                                (error == EACCES ? " (is the user in the video group?)" : "");
    return error == ENOENT ? NotFound(message) : IoError(message);
  }
  v4l2_capability caps{};
  if (Xioctl(io_, fd_, VIDIOC_QUERYCAP, &caps) < 0) {
    return IoError("v4l2: " + Name() + ": not a V4L2 device (VIDIOC_QUERYCAP: " + Errno(errno) + ")");
  }
  if (!IsStreamingCapture(caps)) {
    return Unsupported("v4l2: " + Name() + ": not a video capture device with streaming I/O");
  }
  const std::string card = CString(caps.card, sizeof caps.card);
  if (info_.id.empty()) info_.id = CString(caps.bus_info, sizeof caps.bus_info);
  if (info_.id.empty()) info_.id = path_;
  info_.label = path_ + " " + card;
  formats_ = EnumerateFormats(io_, fd_);
  MIMIC_RETURN_IF_ERROR(SetFormat());
  SetFrameRate();
  ApplyControls();
  return StartStreaming();
}

Status V4l2Camera::SetFormat() {
  uint32_t wanted = FormatFourcc(options_.pixel_format);
  auto offered = [this](uint32_t fourcc) {
    return std::find(formats_.begin(), formats_.end(), FourccName(fourcc)) != formats_.end();
  };
  if (wanted == 0) {
    for (uint32_t candidate :
         {uint32_t(V4L2_PIX_FMT_GREY), uint32_t(V4L2_PIX_FMT_MJPEG), uint32_t(V4L2_PIX_FMT_YUYV)}) {
      if (candidate == V4L2_PIX_FMT_MJPEG && options_.mjpeg_decoder == nullptr) continue;
      if (offered(candidate)) {
        wanted = candidate;
        break;
      }
    }
    if (wanted == 0) {
      return Unsupported("v4l2: " + Name() + " offers none of GREY, " +
                         (options_.mjpeg_decoder != nullptr ? "MJPG, " : "") + "YUYV; it offers " +
                         Join(formats_));
    }
  } else if (!offered(wanted)) {
    return Unsupported("v4l2: " + Name() + " does not offer " + FourccName(wanted) + "; it offers " +
                       Join(formats_));
  }
  v4l2_format format{};
  format.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  format.fmt.pix.width = uint32_t(options_.width);
  format.fmt.pix.height = uint32_t(options_.height);
  format.fmt.pix.pixelformat = wanted;
  format.fmt.pix.field = V4L2_FIELD_NONE;
  if (Xioctl(io_, fd_, VIDIOC_S_FMT, &format) < 0) {
    const int error = errno;
    if (error == EBUSY) {
      return FailedPrecondition("v4l2: " + Name() + " is busy: another program is streaming from it");
    }
    return IoError("v4l2: " + Name() + ": setting " + FourccName(wanted) + " " +
                   std::to_string(options_.width) + "x" + std::to_string(options_.height) + ": " +
                   Errno(error));
  }
  const v4l2_pix_format& set = format.fmt.pix;
  if (set.pixelformat != wanted) {
    return Unsupported("v4l2: " + Name() + ": asked for " + FourccName(wanted) + ", the driver set " +
                       FourccName(set.pixelformat));
  }
  const uint32_t bytes_per_pixel = wanted == V4L2_PIX_FMT_YUYV ? 2 : 1;
  if (set.width == 0 || set.height == 0 || set.width > 16384 || set.height > 16384 ||
      (wanted != V4L2_PIX_FMT_MJPEG && set.bytesperline != 0 &&
       set.bytesperline < set.width * bytes_per_pixel)) {
    return DataLoss("v4l2: " + Name() + ": the driver set an impossible format (" +
                    std::to_string(set.width) + "x" + std::to_string(set.height) + ", " +
                    std::to_string(set.bytesperline) + " bytes per line)");
  }
  fourcc_ = wanted;
  bytes_per_line_ = set.bytesperline != 0 ? set.bytesperline : set.width * bytes_per_pixel;
  info_.width = int(set.width);
  info_.height = int(set.height);
  info_.pixel_format = FourccName(wanted);
  return Status::Ok();
}

void V4l2Camera::SetFrameRate() {
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(io_, fd_, VIDIOC_G_PARM, &parm) < 0) return;
  if ((parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME) != 0) {
    // The interval as a fraction in microseconds' resolution, so 59.94 fps stays 59.94.
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator = uint32_t(std::lround(options_.frames_per_second * 1000.0));
    if (Xioctl(io_, fd_, VIDIOC_S_PARM, &parm) < 0) {
      parm = {};
      parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      if (Xioctl(io_, fd_, VIDIOC_G_PARM, &parm) < 0) return;
    }
  }
  const v4l2_fract& interval = parm.parm.capture.timeperframe;
  if (interval.numerator != 0 && interval.denominator != 0) {
    info_.frames_per_second = double(interval.denominator) / double(interval.numerator);
  }
}

void V4l2Camera::ApplyControls() {
  controls_.clear();
  // Auto priority lets an automatic exposure stretch the frame interval; the rate must hold.
  controls_.push_back(SetControl(io_, fd_, kExposureAutoPriority, 0, /*optional=*/false));
  if (options_.exposure_us >= 0) {
    controls_.push_back(SetControl(io_, fd_, kExposureAuto, V4L2_EXPOSURE_MANUAL, false));
    const int32_t units = std::max<int32_t>(1, int32_t(std::lround(options_.exposure_us / 100.0)));
    controls_.push_back(SetControl(io_, fd_, kExposureAbsolute, units, false));
  }
  if (options_.gain >= 0) {
    controls_.push_back(SetControl(io_, fd_, kAutogain, 0, /*optional=*/true));
    controls_.push_back(SetControl(io_, fd_, kGain, options_.gain, false));
  }
}

Status V4l2Camera::CheckTimestampFlags(uint32_t flags) const {
  if ((flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) return Status::Ok();
  char hex[16];
  std::snprintf(hex, sizeof hex, "0x%x", flags);
  return Unsupported("v4l2: " + Name() + ": buffer timestamps are not CLOCK_MONOTONIC (flags " + hex +
                     "), so its frames cannot be matched with the other cameras'");
}

Status V4l2Camera::StartStreaming() {
  v4l2_requestbuffers request{};
  request.count = uint32_t(options_.buffers);
  request.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  request.memory = V4L2_MEMORY_MMAP;
  if (Xioctl(io_, fd_, VIDIOC_REQBUFS, &request) < 0) {
    return IoError("v4l2: " + Name() + ": VIDIOC_REQBUFS: " + Errno(errno));
  }
  if (request.count < 2) {
    return IoError("v4l2: " + Name() + ": the driver granted " + std::to_string(request.count) +
                   " buffers; streaming needs at least 2");
  }
  for (uint32_t index = 0; index < request.count; ++index) {
    v4l2_buffer buffer{};
    buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buffer.memory = V4L2_MEMORY_MMAP;
    buffer.index = index;
    if (Xioctl(io_, fd_, VIDIOC_QUERYBUF, &buffer) < 0) {
      return IoError("v4l2: " + Name() + ": VIDIOC_QUERYBUF: " + Errno(errno));
    }
    if (index == 0) {
      MIMIC_RETURN_IF_ERROR(CheckTimestampFlags(buffer.flags));
      info_.timestamp_end_of_frame =
          (buffer.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) != V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
    }
    void* data = io_.Mmap(buffer.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, off_t(buffer.m.offset));
    if (data == MAP_FAILED) return IoError("v4l2: " + Name() + ": mmap of a buffer: " + Errno(errno));
    buffers_.push_back({data, buffer.length});
  }
  for (uint32_t index = 0; index < buffers_.size(); ++index) {
    v4l2_buffer buffer{};
    buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buffer.memory = V4L2_MEMORY_MMAP;
    buffer.index = index;
    if (Xioctl(io_, fd_, VIDIOC_QBUF, &buffer) < 0) {
      return IoError("v4l2: " + Name() + ": VIDIOC_QBUF: " + Errno(errno));
    }
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(io_, fd_, VIDIOC_STREAMON, &type) < 0) {
    const int error = errno;
    // ENOSPC: the USB controller has no isochronous bandwidth left for this camera.
    return IoError("v4l2: " + Name() + ": VIDIOC_STREAMON: " + Errno(error) +
                   (error == ENOSPC ? " (not enough USB bandwidth: use MJPG or GREY, a lower rate, or "
                                      "another USB controller)"
                                    : ""));
  }
  streaming_ = true;
  return Status::Ok();
}

V4l2Camera::~V4l2Camera() {
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    (void)Xioctl(io_, fd_, VIDIOC_STREAMOFF, &type);  // fails harmlessly when the device is gone
  }
  for (const Buffer& buffer : buffers_) io_.Munmap(buffer.data, buffer.length);
  if (fd_ >= 0) io_.Close(fd_);
}

Status V4l2Camera::Vanished(const char* call) {
  vanished_ = IoError("v4l2: " + Name() + " vanished (" + call + ": " + Errno(errno) + ")");
  return *vanished_;
}

Result<bool> V4l2Camera::Grab(CameraImage* out, int timeout_ms) {
  if (vanished_) return *vanished_;
  if (!streaming_) return FailedPrecondition("v4l2: " + Name() + " is not streaming");
  pollfd poll_fd{fd_, POLLIN, 0};
  const int ready = io_.Poll(&poll_fd, 1, timeout_ms);
  if (ready < 0) {
    if (errno == EINTR) return false;
    return IoError("v4l2: " + Name() + ": poll: " + Errno(errno));
  }
  if (ready == 0) return false;

  v4l2_buffer buffer{};
  buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buffer.memory = V4L2_MEMORY_MMAP;
  if (Xioctl(io_, fd_, VIDIOC_DQBUF, &buffer) < 0) {
    const int error = errno;
    if (error == EAGAIN) {
      // An unregistered device polls as an error; a streaming one never does without a reason.
      if ((poll_fd.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) {
        errno = ENODEV;
        return Vanished("poll");
      }
      return false;
    }
    // ENODEV: unplugged; EIO: the driver gave the stream up (USB errors). Both call for a reopen.
    if (error == ENODEV || error == EIO || error == EPIPE) return Vanished("VIDIOC_DQBUF");
    return IoError("v4l2: " + Name() + ": VIDIOC_DQBUF: " + Errno(error));
  }
  if (buffer.index >= buffers_.size()) {
    return DataLoss("v4l2: " + Name() + ": the driver returned buffer " + std::to_string(buffer.index) +
                    " of " + std::to_string(buffers_.size()));
  }
  // Its own struct: QBUF writes the buffer's new state back, over this frame's timestamp.
  auto requeue = [&] {
    v4l2_buffer queued{};
    queued.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    queued.memory = V4L2_MEMORY_MMAP;
    queued.index = buffer.index;
    if (Xioctl(io_, fd_, VIDIOC_QBUF, &queued) < 0) (void)Vanished("VIDIOC_QBUF");  // said at the next Grab
  };
  Status timestamps = CheckTimestampFlags(buffer.flags);
  if (!timestamps.ok()) {
    requeue();
    return timestamps;
  }
  if (have_sequence_) {
    // Unsigned difference: right across the 32-bit wrap; a counter that went back (a driver
    // restarting it) is taken up from where it is.
    const uint32_t step = buffer.sequence - last_sequence_;
    if (step > 1 && step < 0x80000000u) dropped_ += int64_t(step) - 1;
    sequence_ += step < 0x80000000u ? int64_t(step) : 1;
  } else {
    sequence_ = buffer.sequence;
    have_sequence_ = true;
  }
  last_sequence_ = buffer.sequence;
  const bool bad = (buffer.flags & V4L2_BUF_FLAG_ERROR) != 0;
  const size_t bytes = std::min<size_t>(buffer.bytesused, buffers_[buffer.index].length);
  const bool copied = !bad && CopyFrame(static_cast<const uint8_t*>(buffers_[buffer.index].data), bytes, out);
  requeue();
  if (!copied) {
    ++dropped_;
    return false;
  }
  out->sequence = sequence_;
  out->exposure_ns = int64_t(buffer.timestamp.tv_sec) * 1000000000 + int64_t(buffer.timestamp.tv_usec) * 1000;
  out->valid = true;
  ++frames_;
  return true;
}

bool V4l2Camera::CopyFrame(const uint8_t* data, size_t bytes, CameraImage* out) {
  const size_t width = size_t(info_.width), height = size_t(info_.height);
  if (fourcc_ == V4L2_PIX_FMT_MJPEG) {
    if (bytes == 0 || !options_.mjpeg_decoder(std::span(data, bytes), out)) return false;
    return out->width == info_.width && out->height == info_.height;
  }
  const size_t bytes_per_pixel = fourcc_ == V4L2_PIX_FMT_YUYV ? 2 : 1;
  if (bytes < bytes_per_line_ * (height - 1) + width * bytes_per_pixel) return false;
  out->width = info_.width;
  out->height = info_.height;
  out->stride = info_.width;
  out->pixels.resize(width * height);
  for (size_t y = 0; y < height; ++y) {
    const uint8_t* row = data + y * bytes_per_line_;
    uint8_t* grey = out->pixels.data() + y * width;
    if (bytes_per_pixel == 1) {
      std::memcpy(grey, row, width);
    } else {
      for (size_t x = 0; x < width; ++x) grey[x] = row[2 * x];  // Y0 U Y1 V: luma at even bytes
    }
  }
  return true;
}

}  // namespace mimic::capture
