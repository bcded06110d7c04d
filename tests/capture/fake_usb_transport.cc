#include "fake_usb_transport.h"

#include <algorithm>
#include <chrono>

#include "mimic/capture/replay_source.h"

namespace mimic::capture::testing {
namespace {

constexpr uint8_t kVendorFromInterface = 0xc1;

std::chrono::steady_clock::time_point AtNs(int64_t ns) {
  return std::chrono::steady_clock::time_point(std::chrono::nanoseconds(ns));
}

}  // namespace

FakeUsbDeviceSpec FakeSyncBoxSpec(uint16_t protocol_version) {
  FakeUsbDeviceSpec spec;
  spec.info.bus = 1;
  spec.info.ports = {2};
  spec.info.vendor_id = 0x1209;
  spec.info.product_id = 0x0001;
  spec.info.serial_index = 3;
  spec.strings = {{1, "mimic"}, {2, "sync box"}, {3, "BOX1"}};
  spec.interfaces = {{0, 0xff, {{0x81, 3, 16}}}};
  SyncBoxInfo info;
  info.protocol_version = protocol_version;
  info.clock_hz = 1000000;
  info.min_rate_mhz = 1000;
  info.max_rate_mhz = 1000000;
  info.max_pulse_width_us = 10000;
  info.firmware = "fake-box 1.0";
  spec.info_reply = EncodeSyncBoxInfo(info);
  return spec;
}

class FakeUsbTransport::Handle final : public UsbDevice {
 public:
  Handle(FakeUsbTransport& bus, std::shared_ptr<Device> device) : bus_(bus), device_(std::move(device)) {}

  std::vector<UsbInterface> Interfaces() override {
    std::lock_guard lock(bus_.mutex_);
    return device_->spec.interfaces;
  }

  std::optional<std::string> ReadString(uint8_t index) override {
    std::lock_guard lock(bus_.mutex_);
    const auto found = device_->spec.strings.find(index);
    if (!device_->plugged || found == device_->spec.strings.end()) return std::nullopt;
    return found->second;
  }

  UsbStatus ClaimInterface(uint8_t number) override {
    std::lock_guard lock(bus_.mutex_);
    if (!device_->plugged) return UsbStatus::kNoDevice;
    for (const UsbInterface& interface : device_->spec.interfaces) {
      if (interface.number == number) return UsbStatus::kOk;
    }
    return UsbStatus::kNotFound;
  }

  UsbTransfer Control(uint8_t request_type,
                      uint8_t request,
                      uint16_t value,
                      uint16_t index,
                      std::span<uint8_t> data,
                      int) override {
    std::lock_guard lock(bus_.mutex_);
    UsbTransfer transfer;
    transfer.done_ns = SteadyNowNs();
    if (!device_->plugged) {
      transfer.status = UsbStatus::kNoDevice;
      return transfer;
    }
    FakeControlRequest& recorded = device_->requests.emplace_back();
    recorded.request_type = request_type;
    recorded.request = request;
    recorded.value = value;
    recorded.index = index;
    if (request_type == kVendorFromInterface) {
      if (request != uint8_t(SyncBoxRequest::kGetInfo)) {
        transfer.status = UsbStatus::kStall;
        return transfer;
      }
      transfer.bytes = std::min(data.size(), device_->spec.info_reply.size());
      std::copy_n(device_->spec.info_reply.begin(), transfer.bytes, data.begin());
      return transfer;
    }
    recorded.data.assign(data.begin(), data.end());
    if (request == uint8_t(SyncBoxRequest::kStart)) device_->pulse_number = 0;
    transfer.bytes = data.size();
    return transfer;
  }

  UsbTransfer InterruptIn(uint8_t, std::span<uint8_t> data, int timeout_ms) override {
    std::unique_lock lock(bus_.mutex_);
    Device& device = *device_;
    const int64_t deadline_ns = SteadyNowNs() + int64_t(timeout_ms) * 1000000;
    UsbTransfer transfer;
    for (;;) {
      if (!device.plugged) {
        transfer.status = UsbStatus::kNoDevice;
        return transfer;
      }
      const int64_t now_ns = SteadyNowNs();
      int64_t wake_ns = deadline_ns;
      if (const int64_t period = device.spec.pulse_period_ns; period > 0) {
        if (device.next_pulse < 0) device.next_pulse = now_ns / period + 1;
        const int64_t edge_ns = device.next_pulse * period;
        if (now_ns >= edge_ns + device.spec.pulse_delay_ns) {
          ++device.next_pulse;
          const std::vector<uint8_t> packet =
              EncodeSyncBoxPulse({device.pulse_number++, uint64_t(edge_ns / 1000)});
          transfer.bytes = std::min(data.size(), packet.size());
          std::copy_n(packet.begin(), transfer.bytes, data.begin());
          transfer.done_ns = edge_ns + device.spec.pulse_delay_ns;
          return transfer;
        }
        wake_ns = std::min(wake_ns, edge_ns + device.spec.pulse_delay_ns);
      } else if (!device.packets.empty()) {
        const Packet packet = std::move(device.packets.front());
        device.packets.pop_front();
        transfer.bytes = std::min(data.size(), packet.bytes.size());
        std::copy_n(packet.bytes.begin(), transfer.bytes, data.begin());
        transfer.done_ns = packet.arrival_ns;
        transfer.status = transfer.bytes < packet.bytes.size() ? UsbStatus::kOverflow : UsbStatus::kOk;
        return transfer;
      }
      if (now_ns >= deadline_ns) {
        transfer.status = UsbStatus::kTimeout;
        return transfer;
      }
      bus_.changed_.wait_until(lock, AtNs(wake_ns));
    }
  }

 private:
  FakeUsbTransport& bus_;
  std::shared_ptr<Device> device_;
};

void FakeUsbTransport::Plug(const std::string& name, const FakeUsbDeviceSpec& spec) {
  {
    std::lock_guard lock(mutex_);
    auto device = std::make_shared<Device>();
    device->spec = spec;
    devices_[name] = device;
  }
  changed_.notify_all();
}

void FakeUsbTransport::Unplug(const std::string& name) {
  {
    std::lock_guard lock(mutex_);
    const auto found = devices_.find(name);
    if (found == devices_.end()) return;
    found->second->plugged = false;
    devices_.erase(found);
  }
  changed_.notify_all();
}

void FakeUsbTransport::Send(const std::string& name, std::vector<uint8_t> packet, int64_t arrival_ns) {
  {
    std::lock_guard lock(mutex_);
    const auto found = devices_.find(name);
    if (found == devices_.end()) return;
    found->second->packets.push_back({std::move(packet), arrival_ns});
  }
  changed_.notify_all();
}

void FakeUsbTransport::SendPulse(const std::string& name,
                                 uint32_t number,
                                 uint64_t ticks,
                                 int64_t arrival_ns) {
  Send(name, EncodeSyncBoxPulse({number, ticks}), arrival_ns);
}

std::vector<FakeControlRequest> FakeUsbTransport::Requests(const std::string& name) const {
  std::lock_guard lock(mutex_);
  const auto found = devices_.find(name);
  return found == devices_.end() ? std::vector<FakeControlRequest>() : found->second->requests;
}

size_t FakeUsbTransport::queued(const std::string& name) const {
  std::lock_guard lock(mutex_);
  const auto found = devices_.find(name);
  return found == devices_.end() ? 0 : found->second->packets.size();
}

int FakeUsbTransport::opens() const {
  std::lock_guard lock(mutex_);
  return opens_;
}

std::vector<UsbDeviceInfo> FakeUsbTransport::List() {
  std::lock_guard lock(mutex_);
  std::vector<UsbDeviceInfo> devices;
  for (const auto& [name, device] : devices_) devices.push_back(device->spec.info);
  return devices;
}

UsbStatus FakeUsbTransport::Open(const UsbDeviceInfo& wanted, std::unique_ptr<UsbDevice>* out) {
  std::lock_guard lock(mutex_);
  for (const auto& [name, device] : devices_) {
    const UsbDeviceInfo& info = device->spec.info;
    if (info.bus != wanted.bus || info.ports != wanted.ports) continue;
    if (device->spec.open_status != UsbStatus::kOk) return device->spec.open_status;
    ++opens_;
    *out = std::make_unique<Handle>(*this, device);
    return UsbStatus::kOk;
  }
  return UsbStatus::kNotFound;
}

}  // namespace mimic::capture::testing
