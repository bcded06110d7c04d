// The operating-system calls the V4L2 cameras make, behind an interface so that tests can stand a
// fake kernel in: device nodes with their ioctls, mmap'ed buffers and poll, and the sysfs files
// that give a camera its stable identity, and the USB bus for the serial numbers sysfs lacks. Every
// call keeps its system call's convention (-1 and errno on failure, MAP_FAILED from Mmap), so the
// camera code reads like plain V4L2 code.
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace mimic::capture {

class UsbTransport;

// Implementations are thread-safe: each camera thread of a V4l2CameraSet calls in.
class V4l2Io {
 public:
  virtual ~V4l2Io() = default;

  virtual int Open(const std::string& path, int flags) = 0;
  virtual int Close(int fd) = 0;
  virtual int Ioctl(int fd, unsigned long request, void* argument) = 0;
  virtual void* Mmap(size_t length, int protection, int flags, int fd, off_t offset) = 0;
  virtual int Munmap(void* address, size_t length) = 0;
  virtual int Poll(pollfd* fds, nfds_t count, int timeout_ms) = 0;

  // sysfs: the entries of a directory (empty when it does not exist), a small text file with
  // surrounding white space trimmed (nullopt when absent), a path with symbolic links resolved.
  virtual std::vector<std::string> ListDirectory(const std::string& path) = 0;
  virtual std::optional<std::string> ReadTextFile(const std::string& path) = 0;
  virtual std::optional<std::string> RealPath(const std::string& path) = 0;
  // Where a camera's USB device has no serial attribute in sysfs, its iSerialNumber is read from
  // the device itself through this; nullptr: sysfs alone.
  virtual UsbTransport* Usb() { return nullptr; }
};

// The running kernel.
V4l2Io& SystemV4l2Io();

}  // namespace mimic::capture
