// The guest has no USB bus, and libusb does not link statically (it needs libudev): the probe
// stands in a bus without devices for the USB look-ups of the V4L2 code (serial numbers).
#include "mimic/capture/usb_transport.h"

namespace mimic::capture {
namespace {

class NoUsb final : public UsbTransport {
 public:
  std::vector<UsbDeviceInfo> List() override { return {}; }
  UsbStatus Open(const UsbDeviceInfo&, std::unique_ptr<UsbDevice>*) override { return UsbStatus::kNotFound; }
};

}  // namespace

UsbTransport& SystemUsbTransport() {
  static NoUsb usb;
  return usb;
}

}  // namespace mimic::capture
