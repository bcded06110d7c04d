// A fake USB bus behind UsbTransport: devices with ids, port chains, string descriptors and
// interfaces, that can be unplugged and plugged back. A device can be a sync box: it answers
// GET_INFO with the bytes it is given, records every control request, and sends the interrupt
// packets the test queues (each with its arrival time), or pulses of its own on the steady
// clock's grid of a period, in real time.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "mimic/capture/sync_box_protocol.h"
#include "mimic/capture/usb_transport.h"

namespace mimic::capture::testing {

struct FakeUsbDeviceSpec {
  UsbDeviceInfo info;
  std::map<uint8_t, std::string> strings;  // string descriptors by index
  std::vector<UsbInterface> interfaces;
  UsbStatus open_status = UsbStatus::kOk;  // kAccessDenied: a device node the user cannot open
  std::vector<uint8_t> info_reply;         // what GET_INFO answers
  // > 0: the device sends a pulse (box clock = steady clock, in microseconds) at every multiple
  // of this period, arriving `pulse_delay_ns` later, instead of the queued packets.
  int64_t pulse_period_ns = 0;
  int64_t pulse_delay_ns = 100000;
};

// A sync box as mimic's protocol describes it: 1209:0001, serial "BOX1", vendor interface 0 with
// interrupt endpoint 0x81, at bus 1 port 2, reporting microseconds and making 1 to 1000 Hz.
FakeUsbDeviceSpec FakeSyncBoxSpec(uint16_t protocol_version = kSyncBoxProtocolVersion);

struct FakeControlRequest {
  uint8_t request_type = 0, request = 0;
  uint16_t value = 0, index = 0;
  std::vector<uint8_t> data;  // OUT requests' data
};

class FakeUsbTransport final : public UsbTransport {
 public:
  void Plug(const std::string& name, const FakeUsbDeviceSpec& spec);
  void Unplug(const std::string& name);
  // Queues an interrupt packet, delivered as arriving at `arrival_ns`.
  void Send(const std::string& name, std::vector<uint8_t> packet, int64_t arrival_ns);
  void SendPulse(const std::string& name, uint32_t number, uint64_t ticks, int64_t arrival_ns);

  // Every control request the device got since it was last plugged in.
  std::vector<FakeControlRequest> Requests(const std::string& name) const;
  size_t queued(const std::string& name) const;  // packets not read yet
  int opens() const;

  std::vector<UsbDeviceInfo> List() override;
  UsbStatus Open(const UsbDeviceInfo& device, std::unique_ptr<UsbDevice>* out) override;

 private:
  struct Packet {
    std::vector<uint8_t> bytes;
    int64_t arrival_ns = 0;
  };
  // One plugging-in of a device; a handle keeps it, and finds it gone once unplugged.
  struct Device {
    FakeUsbDeviceSpec spec;
    bool plugged = true;
    std::deque<Packet> packets;
    std::vector<FakeControlRequest> requests;
    int64_t next_pulse = -1;  // for spec.pulse_period_ns: the next grid index
    uint32_t pulse_number = 0;
  };
  class Handle;

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::string, std::shared_ptr<Device>> devices_;  // plugged in
  int opens_ = 0;
};

}  // namespace mimic::capture::testing
