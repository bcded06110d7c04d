// The USB calls mimic makes (the sync box, and camera serial numbers sysfs does not show), behind an
// interface so that tests can stand a fake bus in, as V4l2Io does for the cameras. The calls are
// libusb's, thinly: devices listed without opening them, opened by bus and port, descriptors read,
// an interface claimed, control and interrupt transfers. Failures are UsbStatus values, which the
// callers turn into messages naming the device.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace mimic::capture {

enum class UsbStatus {
  kOk,
  kTimeout,
  kNoDevice,      // unplugged
  kAccessDenied,  // no permission on the device node (a udev rule is missing)
  kBusy,          // another program or driver holds the interface
  kNotFound,      // no such device, interface or endpoint
  kStall,         // the device refused the request
  kOverflow,      // the device sent more than asked for
  kIoError,
};

const char* UsbStatusName(UsbStatus status);  // "timed out", "no permission", ...

// A device as the bus lists it.
struct UsbDeviceInfo {
  int bus = 0;             // sysfs busnum: N of the root hub usbN
  std::vector<int> ports;  // the port chain from the root hub; sysfs devpath "3.2" is {3, 2}
  uint16_t vendor_id = 0, product_id = 0;
  uint8_t serial_index = 0;  // iSerialNumber: 0 when the device has no serial number string

  std::string PortPath() const;  // "3.2", as sysfs devpath
};

struct UsbEndpoint {
  uint8_t address = 0;     // bit 7 set: IN
  uint8_t attributes = 0;  // the transfer type in bits 0-1: 3 is interrupt
  uint16_t max_packet = 0;
};

// An interface of the active configuration, in its first alternate setting.
struct UsbInterface {
  uint8_t number = 0;
  uint8_t class_code = 0;  // 0xff: vendor-specific
  std::vector<UsbEndpoint> endpoints;
};

struct UsbTransfer {
  UsbStatus status = UsbStatus::kOk;
  size_t bytes = 0;     // transferred
  int64_t done_ns = 0;  // steady clock when the transfer completed: an interrupt packet's arrival
};

// An open device. One thread at a time; closing releases what was claimed.
class UsbDevice {
 public:
  virtual ~UsbDevice() = default;

  virtual std::vector<UsbInterface> Interfaces() = 0;
  // String descriptor `index` as ASCII (others as '?'); nullopt when it cannot be read.
  virtual std::optional<std::string> ReadString(uint8_t index) = 0;
  // Claims an interface, detaching a kernel driver that holds it.
  virtual UsbStatus ClaimInterface(uint8_t number) = 0;
  // A control transfer; the direction is bit 7 of `request_type` (IN fills `data`).
  virtual UsbTransfer Control(uint8_t request_type,
                              uint8_t request,
                              uint16_t value,
                              uint16_t index,
                              std::span<uint8_t> data,
                              int timeout_ms) = 0;
  // One interrupt IN transfer into `data`.
  virtual UsbTransfer InterruptIn(uint8_t endpoint, std::span<uint8_t> data, int timeout_ms) = 0;
};

// Implementations are thread-safe: the sync box's thread and the camera threads call in.
class UsbTransport {
 public:
  virtual ~UsbTransport() = default;

  virtual std::vector<UsbDeviceInfo> List() = 0;
  // Opens the device at `device`'s bus and port chain.
  virtual UsbStatus Open(const UsbDeviceInfo& device, std::unique_ptr<UsbDevice>* out) = 0;
};

// The machine's USB through libusb. A machine without USB (or where libusb cannot start) lists
// no devices.
UsbTransport& SystemUsbTransport();

// A vendor or product id in hex, as sysfs and lsusb show it: "046d" (1 to 4 digits, either case).
std::optional<uint16_t> ParseUsbId(const std::string& hex);

// The serial number string of the device at `bus` and `ports` when it is `vendor_id`:`product_id`;
// nullopt when it has none or it cannot be read (no permission, say).
std::optional<std::string> ReadUsbSerialNumber(
    UsbTransport& usb, int bus, const std::vector<int>& ports, uint16_t vendor_id, uint16_t product_id);

}  // namespace mimic::capture
