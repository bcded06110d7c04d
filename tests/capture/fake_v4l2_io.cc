#include "fake_v4l2_io.h"

#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

namespace mimic::capture::testing {
namespace {

constexpr uint32_t kPage = 4096;  // buffer offsets are page multiples, as the kernel's cookies

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int Fail(int error) {
  errno = error;
  return -1;
}

void CopyText(const std::string& text, uint8_t* out, size_t size) {
  std::memset(out, 0, size);
  std::memcpy(out, text.data(), std::min(text.size(), size - 1));
}

}  // namespace

void FakeV4l2Io::Plug(const FakeCameraSpec& spec) {
  auto device = std::make_shared<Device>();
  device->spec = spec;
  for (const FakeControl& control : spec.controls) device->controls[control.id] = control;
  {
    std::lock_guard lock(mutex_);
    nodes_[spec.node] = std::move(device);
  }
  changed_.notify_all();
}

void FakeV4l2Io::Unplug(const std::string& node) {
  {
    std::lock_guard lock(mutex_);
    auto it = nodes_.find(node);
    if (it == nodes_.end()) return;
    it->second->plugged = false;  // open fds and mappings keep the device until released
    nodes_.erase(it);
  }
  changed_.notify_all();
}

std::shared_ptr<FakeV4l2Io::Device> FakeV4l2Io::Find(const std::string& node) const {
  auto it = nodes_.find(node);
  return it == nodes_.end() ? nullptr : it->second;
}

int32_t FakeV4l2Io::ControlValue(const std::string& node, uint32_t id) const {
  std::lock_guard lock(mutex_);
  auto device = Find(node);
  if (!device || device->controls.count(id) == 0) return -1;
  return device->controls.at(id).value;
}

std::vector<int64_t> FakeV4l2Io::Dequeues(const std::string& node) const {
  std::lock_guard lock(mutex_);
  std::vector<int64_t> counts;
  if (auto device = Find(node)) {
    for (const Buffer& buffer : device->buffers) counts.push_back(buffer.dequeues);
  }
  return counts;
}

int FakeV4l2Io::open_fds() const {
  std::lock_guard lock(mutex_);
  return int(fds_.size());
}

int FakeV4l2Io::mappings() const {
  std::lock_guard lock(mutex_);
  return int(mappings_.size());
}

int FakeV4l2Io::Open(const std::string& path, int /*flags*/) {
  std::lock_guard lock(mutex_);
  if (path.rfind("/dev/", 0) != 0) return Fail(ENOENT);
  auto device = Find(path.substr(5));
  if (!device) return Fail(ENOENT);
  const int fd = next_fd_++;
  fds_[fd] = device;
  return fd;
}

int FakeV4l2Io::Close(int fd) {
  std::lock_guard lock(mutex_);
  auto it = fds_.find(fd);
  if (it == fds_.end()) return Fail(EBADF);
  Device& device = *it->second;
  if (device.owner == fd) {
    device.streaming = false;
    device.queue.clear();
    for (Buffer& buffer : device.buffers) buffer.queued = false;
    device.owner = -1;
  }
  fds_.erase(it);
  return 0;
}

void* FakeV4l2Io::Mmap(size_t length, int /*protection*/, int /*flags*/, int fd, off_t offset) {
  std::lock_guard lock(mutex_);
  auto it = fds_.find(fd);
  if (it == fds_.end()) {
    errno = EBADF;
    return MAP_FAILED;
  }
  Device& device = *it->second;
  const size_t index = size_t(offset) / kPage;
  if (size_t(offset) % kPage != 0 || index >= device.buffers.size() ||
      device.buffers[index].memory.size() != length) {
    errno = EINVAL;
    return MAP_FAILED;
  }
  void* address = device.buffers[index].memory.data();
  mappings_[address] = it->second;
  return address;
}

int FakeV4l2Io::Munmap(void* address, size_t /*length*/) {
  std::lock_guard lock(mutex_);
  return mappings_.erase(address) == 1 ? 0 : Fail(EINVAL);
}

int64_t FakeV4l2Io::DueNs(const Device& device) const {
  return device.start_ns + int64_t(std::llround(double(device.next_frame) * 1e9 / device.fps));
}

int FakeV4l2Io::Poll(pollfd* fds, nfds_t count, int timeout_ms) {
  if (count != 1) return Fail(EINVAL);
  std::unique_lock lock(mutex_);
  auto it = fds_.find(fds[0].fd);
  if (it == fds_.end()) {
    fds[0].revents = POLLNVAL;
    return 1;
  }
  std::shared_ptr<Device> device = it->second;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    if (!device->plugged || !device->streaming) {
      fds[0].revents = POLLERR | POLLHUP | POLLPRI;  // what the V4L2 core answers for a gone device
      return 1;
    }
    if (!device->queue.empty()) {
      const int64_t due = device->spec.paced ? DueNs(*device) : 0;
      if (NowNs() >= due) {
        fds[0].revents = POLLIN;
        return 1;
      }
      const auto due_time = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(due));
      if (due_time >= deadline) {
        changed_.wait_until(lock, deadline);
      } else {
        changed_.wait_until(lock, due_time);
      }
    } else {
      changed_.wait_until(lock, deadline);
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      fds[0].revents = 0;
      return 0;
    }
  }
}

void FakeV4l2Io::SetFormat(Device& device, v4l2_pix_format* format) const {
  const FakeCameraSpec& spec = device.spec;
  if (std::find(spec.formats.begin(), spec.formats.end(), format->pixelformat) == spec.formats.end()) {
    format->pixelformat = spec.formats.front();  // drivers substitute rather than refuse
  }
  // The smallest size that covers the request, else the largest.
  std::pair<uint32_t, uint32_t> size = spec.sizes.back();
  for (const auto& candidate : spec.sizes) {
    if (candidate.first >= format->width && candidate.second >= format->height) {
      size = candidate;
      break;
    }
  }
  format->width = size.first;
  format->height = size.second;
  format->field = V4L2_FIELD_NONE;
  if (format->pixelformat == V4L2_PIX_FMT_MJPEG) {
    format->bytesperline = 0;
    format->sizeimage = size.first * size.second;
  } else {
    const uint32_t bytes_per_pixel = format->pixelformat == V4L2_PIX_FMT_YUYV ? 2 : 1;
    format->bytesperline = size.first * bytes_per_pixel + spec.row_padding;
    format->sizeimage = format->bytesperline * size.second;
  }
  device.fourcc = format->pixelformat;
  device.width = format->width;
  device.height = format->height;
  device.bytes_per_line = format->bytesperline;
  device.size_image = format->sizeimage;
}

void FakeV4l2Io::Fill(Device& device, Buffer& buffer, int64_t frame, uint32_t* bytes_used) const {
  if (device.fourcc == V4L2_PIX_FMT_MJPEG) {
    std::vector<uint8_t> payload = device.spec.payload ? device.spec.payload(frame) : std::vector<uint8_t>{};
    const size_t n = std::min(payload.size(), buffer.memory.size());
    std::copy_n(payload.begin(), n, buffer.memory.begin());
    *bytes_used = uint32_t(n);
    return;
  }
  const bool yuyv = device.fourcc == V4L2_PIX_FMT_YUYV;
  std::fill(buffer.memory.begin(), buffer.memory.end(), uint8_t(0xee));  // padding shows if copied
  for (uint32_t y = 0; y < device.height; ++y) {
    uint8_t* row = buffer.memory.data() + size_t(y) * device.bytes_per_line;
    for (uint32_t x = 0; x < device.width; ++x) {
      if (yuyv) {
        row[2 * x] = FakeLuma(x, y, frame);
        row[2 * x + 1] = 128;
      } else {
        row[x] = FakeLuma(x, y, frame);
      }
    }
  }
  *bytes_used = device.size_image;
}

int FakeV4l2Io::Ioctl(int fd, unsigned long request, void* argument) {
  int result;
  {
    std::lock_guard lock(mutex_);
    auto it = fds_.find(fd);
    if (it == fds_.end()) return Fail(EBADF);
    std::shared_ptr<Device> device = it->second;
    if (!device->plugged) return Fail(ENODEV);
    result = DoIoctl(*device, fd, request, argument);
  }
  changed_.notify_all();  // a queued buffer can wake a poll
  return result;
}

int FakeV4l2Io::DoIoctl(Device& device, int fd, unsigned long request, void* argument) {
  const FakeCameraSpec& spec = device.spec;
  switch (request) {
    case VIDIOC_QUERYCAP: {
      auto* caps = static_cast<v4l2_capability*>(argument);
      *caps = {};
      CopyText(spec.driver, caps->driver, sizeof caps->driver);
      CopyText(spec.card, caps->card, sizeof caps->card);
      CopyText(spec.bus_info, caps->bus_info, sizeof caps->bus_info);
      caps->device_caps = spec.device_caps;
      caps->capabilities = spec.device_caps | V4L2_CAP_DEVICE_CAPS;
      return 0;
    }
    case VIDIOC_ENUM_FMT: {
      auto* description = static_cast<v4l2_fmtdesc*>(argument);
      if (description->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || description->index >= spec.formats.size()) {
        return Fail(EINVAL);
      }
      description->pixelformat = spec.formats[description->index];
      return 0;
    }
    case VIDIOC_S_FMT: {
      auto* format = static_cast<v4l2_format*>(argument);
      if (device.owner >= 0 && device.owner != fd) return Fail(EBUSY);
      if (device.streaming) return Fail(EBUSY);
      SetFormat(device, &format->fmt.pix);
      return 0;
    }
    case VIDIOC_G_PARM:
    case VIDIOC_S_PARM: {
      auto* parm = static_cast<v4l2_streamparm*>(argument);
      v4l2_fract& interval = parm->parm.capture.timeperframe;
      if (request == VIDIOC_S_PARM && interval.numerator != 0 && interval.denominator != 0) {
        device.fps = std::min(spec.max_fps, double(interval.denominator) / double(interval.numerator));
      }
      parm->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
      interval.numerator = 1000;
      interval.denominator = uint32_t(std::lround(device.fps * 1000.0));
      return 0;
    }
    case VIDIOC_QUERYCTRL: {
      auto* query = static_cast<v4l2_queryctrl*>(argument);
      auto found = device.controls.find(query->id);
      if (found == device.controls.end()) return Fail(EINVAL);
      const FakeControl& control = found->second;
      query->type = control.menu.empty() ? V4L2_CTRL_TYPE_INTEGER : V4L2_CTRL_TYPE_MENU;
      query->minimum = control.minimum;
      query->maximum = control.maximum;
      query->step = 1;
      query->default_value = control.value;
      query->flags = 0;
      return 0;
    }
    case VIDIOC_S_CTRL: {
      auto* control = static_cast<v4l2_control*>(argument);
      auto found = device.controls.find(control->id);
      if (found == device.controls.end()) return Fail(EINVAL);
      FakeControl& fake = found->second;
      if (!fake.menu.empty()) {
        if (std::find(fake.menu.begin(), fake.menu.end(), control->value) == fake.menu.end())
          return Fail(EINVAL);
        fake.value = control->value;
      } else {
        fake.value = std::clamp(control->value, fake.minimum, fake.maximum);  // as the V4L2 core does
      }
      return 0;
    }
    case VIDIOC_G_CTRL: {
      auto* control = static_cast<v4l2_control*>(argument);
      auto found = device.controls.find(control->id);
      if (found == device.controls.end()) return Fail(EINVAL);
      control->value = found->second.value;
      return 0;
    }
    case VIDIOC_REQBUFS: {
      auto* request_buffers = static_cast<v4l2_requestbuffers*>(argument);
      if (request_buffers->memory != V4L2_MEMORY_MMAP) return Fail(EINVAL);
      if (device.streaming || (device.owner >= 0 && device.owner != fd)) return Fail(EBUSY);
      request_buffers->count = std::min(request_buffers->count, spec.max_buffers);
      device.buffers.assign(request_buffers->count, Buffer{});
      for (Buffer& buffer : device.buffers) buffer.memory.assign(std::max(device.size_image, 1u), 0);
      device.queue.clear();
      device.owner = request_buffers->count > 0 ? fd : -1;
      return 0;
    }
    case VIDIOC_QUERYBUF: {
      auto* buffer = static_cast<v4l2_buffer*>(argument);
      if (buffer->index >= device.buffers.size()) return Fail(EINVAL);
      buffer->length = uint32_t(device.buffers[buffer->index].memory.size());
      buffer->m.offset = buffer->index * kPage;
      buffer->flags =
          spec.timestamp_flags | (device.buffers[buffer->index].queued ? V4L2_BUF_FLAG_QUEUED : 0);
      return 0;
    }
    case VIDIOC_QBUF: {
      auto* buffer = static_cast<v4l2_buffer*>(argument);
      if (device.owner != fd || buffer->index >= device.buffers.size() ||
          device.buffers[buffer->index].queued) {
        return Fail(EINVAL);
      }
      device.buffers[buffer->index].queued = true;
      device.queue.push_back(buffer->index);
      // The kernel hands the queued buffer's state back, as the caller's struct.
      buffer->flags = spec.timestamp_flags | V4L2_BUF_FLAG_QUEUED;
      buffer->bytesused = 0;
      buffer->sequence = 0;
      buffer->timestamp = {};
      return 0;
    }
    case VIDIOC_DQBUF: {
      auto* buffer = static_cast<v4l2_buffer*>(argument);
      if (device.owner != fd || !device.streaming) return Fail(EINVAL);
      if (device.queue.empty() || (spec.paced && NowNs() < DueNs(device))) return Fail(EAGAIN);
      const uint32_t index = device.queue.front();
      device.queue.erase(device.queue.begin());
      Buffer& filled = device.buffers[index];
      filled.queued = false;
      ++filled.dequeues;
      const int64_t frame = device.next_frame++;
      const int64_t stamp_ns = device.start_ns + int64_t(std::llround(double(frame) * 1e9 / device.fps)) +
                               spec.timestamp_offset_ns;
      buffer->index = index;
      Fill(device, filled, frame, &buffer->bytesused);
      buffer->flags =
          (spec.frame_timestamp_flags ? spec.frame_timestamp_flags(frame) : spec.timestamp_flags) |
          V4L2_BUF_FLAG_DONE | (spec.bad_frame && spec.bad_frame(frame) ? V4L2_BUF_FLAG_ERROR : 0);
      buffer->sequence = spec.sequence ? spec.sequence(frame) : uint32_t(frame);
      buffer->timestamp.tv_sec = stamp_ns / 1000000000;
      buffer->timestamp.tv_usec = (stamp_ns % 1000000000) / 1000;
      buffer->field = V4L2_FIELD_NONE;
      return 0;
    }
    case VIDIOC_STREAMON:
      if (device.owner != fd || device.buffers.empty()) return Fail(EINVAL);
      device.streaming = true;
      // On a grid of the frame period, as genlocked cameras: streams at one rate line up whenever
      // they start, and only their timestamp offsets set them apart.
      {
        const int64_t period_ns = std::llround(1e9 / device.fps);
        device.start_ns = (NowNs() / period_ns + 1) * period_ns;
      }
      device.next_frame = 0;
      return 0;
    case VIDIOC_STREAMOFF:
      if (device.owner != fd) return Fail(EINVAL);
      device.streaming = false;
      device.queue.clear();
      for (Buffer& buffer : device.buffers) buffer.queued = false;
      return 0;
    default: return Fail(ENOTTY);
  }
}

std::string FakeV4l2Io::UsbDirectory(const FakeCameraSpec& spec) const {
  return "/sys/devices/pci0000:00/" + spec.host_controller + "/usb1/1-" + spec.usb_port;
}

std::vector<std::string> FakeV4l2Io::ListDirectory(const std::string& path) {
  std::lock_guard lock(mutex_);
  std::vector<std::string> names;
  if (path == "/sys/class/video4linux") {
    for (const auto& [node, device] : nodes_) names.push_back(node);
  }
  return names;
}

std::optional<std::string> FakeV4l2Io::ReadTextFile(const std::string& path) {
  std::lock_guard lock(mutex_);
  for (const auto& [node, device] : nodes_) {
    const FakeCameraSpec& spec = device->spec;
    if (spec.usb_port.empty()) continue;
    const std::string usb = UsbDirectory(spec);
    if (path == usb + "/idVendor") return spec.vendor;
    if (path == usb + "/idProduct") return spec.product;
    if (path == usb + "/devpath") return spec.usb_port;
    if (path == usb + "/serial" && !spec.serial.empty()) return spec.serial;
    // The root hub is a USB device too, without a serial here.
    if (path == "/sys/devices/pci0000:00/" + spec.host_controller + "/usb1/idVendor")
      return std::string("1d6b");
  }
  return std::nullopt;
}

std::optional<std::string> FakeV4l2Io::RealPath(const std::string& path) {
  std::lock_guard lock(mutex_);
  for (const auto& [node, device] : nodes_) {
    const FakeCameraSpec& spec = device->spec;
    if (path == "/dev/" + node) return path;
    if (path == "/sys/class/video4linux/" + node + "/device") {
      if (spec.usb_port.empty()) return "/sys/devices/platform/" + spec.driver + ".0";
      return UsbDirectory(spec) + "/1-" + spec.usb_port + ":1.0";
    }
  }
  return std::nullopt;
}

}  // namespace mimic::capture::testing
