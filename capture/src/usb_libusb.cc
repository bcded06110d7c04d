// SystemUsbTransport: libusb's synchronous API on one context for the process.
#include <libusb.h>

#include "mimic/capture/replay_source.h"
#include "mimic/capture/usb_transport.h"

namespace mimic::capture {
namespace {

UsbStatus FromLibusb(int error) {
  switch (error) {
    case LIBUSB_SUCCESS: return UsbStatus::kOk;
    case LIBUSB_ERROR_TIMEOUT: return UsbStatus::kTimeout;
    case LIBUSB_ERROR_NO_DEVICE: return UsbStatus::kNoDevice;
    case LIBUSB_ERROR_ACCESS: return UsbStatus::kAccessDenied;
    case LIBUSB_ERROR_BUSY: return UsbStatus::kBusy;
    case LIBUSB_ERROR_NOT_FOUND: return UsbStatus::kNotFound;
    case LIBUSB_ERROR_PIPE: return UsbStatus::kStall;
    case LIBUSB_ERROR_OVERFLOW: return UsbStatus::kOverflow;
    default: return UsbStatus::kIoError;
  }
}

UsbDeviceInfo Describe(libusb_device* device) {
  UsbDeviceInfo info;
  info.bus = libusb_get_bus_number(device);
  uint8_t ports[8];
  const int count = libusb_get_port_numbers(device, ports, int(sizeof ports));
  for (int i = 0; i < count; ++i) info.ports.push_back(ports[i]);
  libusb_device_descriptor descriptor{};
  if (libusb_get_device_descriptor(device, &descriptor) == LIBUSB_SUCCESS) {
    info.vendor_id = descriptor.idVendor;
    info.product_id = descriptor.idProduct;
    info.serial_index = descriptor.iSerialNumber;
  }
  return info;
}

class LibusbDevice final : public UsbDevice {
 public:
  explicit LibusbDevice(libusb_device_handle* handle) : handle_(handle) {}
  ~LibusbDevice() override {
    for (uint8_t number : claimed_) libusb_release_interface(handle_, number);
    libusb_close(handle_);
  }
  LibusbDevice(const LibusbDevice&) = delete;
  LibusbDevice& operator=(const LibusbDevice&) = delete;

  std::vector<UsbInterface> Interfaces() override {
    std::vector<UsbInterface> interfaces;
    libusb_config_descriptor* config = nullptr;
    if (libusb_get_active_config_descriptor(libusb_get_device(handle_), &config) != LIBUSB_SUCCESS) {
      return interfaces;
    }
    for (int i = 0; i < config->bNumInterfaces; ++i) {
      if (config->interface[i].num_altsetting < 1) continue;
      const libusb_interface_descriptor& setting = config->interface[i].altsetting[0];
      UsbInterface& interface = interfaces.emplace_back();
      interface.number = setting.bInterfaceNumber;
      interface.class_code = setting.bInterfaceClass;
      for (int e = 0; e < setting.bNumEndpoints; ++e) {
        const libusb_endpoint_descriptor& endpoint = setting.endpoint[e];
        interface.endpoints.push_back(
            {endpoint.bEndpointAddress, endpoint.bmAttributes, endpoint.wMaxPacketSize});
      }
    }
    libusb_free_config_descriptor(config);
    return interfaces;
  }

  std::optional<std::string> ReadString(uint8_t index) override {
    unsigned char text[256];
    const int length = libusb_get_string_descriptor_ascii(handle_, index, text, int(sizeof text));
    if (length < 0) return std::nullopt;
    return std::string(reinterpret_cast<const char*>(text), size_t(length));
  }

  UsbStatus ClaimInterface(uint8_t number) override {
    // Unsupported on some platforms, where nothing needs detaching anyway.
    libusb_set_auto_detach_kernel_driver(handle_, 1);
    const UsbStatus status = FromLibusb(libusb_claim_interface(handle_, number));
    if (status == UsbStatus::kOk) claimed_.push_back(number);
    return status;
  }

  UsbTransfer Control(uint8_t request_type,
                      uint8_t request,
                      uint16_t value,
                      uint16_t index,
                      std::span<uint8_t> data,
                      int timeout_ms) override {
    const int result = libusb_control_transfer(handle_,
                                               request_type,
                                               request,
                                               value,
                                               index,
                                               data.data(),
                                               uint16_t(data.size()),
                                               unsigned(timeout_ms));
    UsbTransfer transfer;
    transfer.done_ns = SteadyNowNs();
    if (result < 0) {
      transfer.status = FromLibusb(result);
    } else {
      transfer.bytes = size_t(result);
    }
    return transfer;
  }

  UsbTransfer InterruptIn(uint8_t endpoint, std::span<uint8_t> data, int timeout_ms) override {
    int transferred = 0;
    const int result = libusb_interrupt_transfer(
        handle_, endpoint, data.data(), int(data.size()), &transferred, unsigned(timeout_ms));
    UsbTransfer transfer;
    transfer.done_ns = SteadyNowNs();
    transfer.status = FromLibusb(result);
    transfer.bytes = size_t(transferred);
    return transfer;
  }

 private:
  libusb_device_handle* handle_;
  std::vector<uint8_t> claimed_;
};

class LibusbTransport final : public UsbTransport {
 public:
  LibusbTransport() {
    if (libusb_init(&context_) != LIBUSB_SUCCESS) context_ = nullptr;
  }
  // The context lives as long as the process: a device may still be closed from a static's
  // destructor.

  std::vector<UsbDeviceInfo> List() override {
    std::vector<UsbDeviceInfo> devices;
    libusb_device** list = nullptr;
    if (context_ == nullptr) return devices;
    const ssize_t count = libusb_get_device_list(context_, &list);
    for (ssize_t i = 0; i < count; ++i) devices.push_back(Describe(list[i]));
    if (count >= 0) libusb_free_device_list(list, 1);
    return devices;
  }

  UsbStatus Open(const UsbDeviceInfo& wanted, std::unique_ptr<UsbDevice>* out) override {
    if (context_ == nullptr) return UsbStatus::kNotFound;
    libusb_device** list = nullptr;
    const ssize_t count = libusb_get_device_list(context_, &list);
    if (count < 0) return FromLibusb(int(count));
    UsbStatus status = UsbStatus::kNotFound;
    for (ssize_t i = 0; i < count; ++i) {
      const UsbDeviceInfo info = Describe(list[i]);
      if (info.bus != wanted.bus || info.ports != wanted.ports) continue;
      libusb_device_handle* handle = nullptr;
      status = FromLibusb(libusb_open(list[i], &handle));
      if (status == UsbStatus::kOk) *out = std::make_unique<LibusbDevice>(handle);
      break;
    }
    libusb_free_device_list(list, 1);
    return status;
  }

 private:
  libusb_context* context_ = nullptr;
};

}  // namespace

UsbTransport& SystemUsbTransport() {
  static LibusbTransport* transport = new LibusbTransport;  // never destroyed, as its context
  return *transport;
}

}  // namespace mimic::capture
