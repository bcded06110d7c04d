#include "mimic/capture/usb_transport.h"

namespace mimic::capture {

const char* UsbStatusName(UsbStatus status) {
  switch (status) {
    case UsbStatus::kOk: return "ok";
    case UsbStatus::kTimeout: return "timed out";
    case UsbStatus::kNoDevice: return "the device is gone";
    case UsbStatus::kAccessDenied: return "no permission (is there a udev rule for it?)";
    case UsbStatus::kBusy: return "busy: another program holds it";
    case UsbStatus::kNotFound: return "not found";
    case UsbStatus::kStall: return "the device refused the request";
    case UsbStatus::kOverflow: return "the device sent more than asked for";
    case UsbStatus::kIoError: return "input/output error";
  }
  return "unknown error";
}

std::string UsbDeviceInfo::PortPath() const {
  std::string path;
  for (int port : ports) path += (path.empty() ? "" : ".") + std::to_string(port);
  return path;
}

std::optional<uint16_t> ParseUsbId(const std::string& hex) {
  if (hex.empty() || hex.size() > 4) return std::nullopt;
  unsigned id = 0;
  for (char c : hex) {
    const int digit = c >= '0' && c <= '9'   ? c - '0'
                      : c >= 'a' && c <= 'f' ? c - 'a' + 10
                      : c >= 'A' && c <= 'F' ? c - 'A' + 10
                                             : -1;
    if (digit < 0) return std::nullopt;
    id = id * 16 + unsigned(digit);
  }
  return uint16_t(id);
}

std::optional<std::string> ReadUsbSerialNumber(
    UsbTransport& usb, int bus, const std::vector<int>& ports, uint16_t vendor_id, uint16_t product_id) {
  for (const UsbDeviceInfo& device : usb.List()) {
    if (device.bus != bus || device.ports != ports) continue;
    if (device.vendor_id != vendor_id || device.product_id != product_id || device.serial_index == 0) {
      return std::nullopt;
    }
    std::unique_ptr<UsbDevice> opened;
    if (usb.Open(device, &opened) != UsbStatus::kOk) return std::nullopt;
    auto serial = opened->ReadString(device.serial_index);
    if (!serial || serial->empty()) return std::nullopt;
    return serial;
  }
  return std::nullopt;
}

}  // namespace mimic::capture
