// The optional USB sync box (docs/sync-box.md): a microcontroller that drives the cameras' trigger
// inputs at the capture rate and reports each pulse with its number and the time on its own clock.
// The box's clock is mapped to the host's steady clock by a running fit of offset and drift to the
// lower envelope of (box time, arrival time): USB only ever delays a report, so the earliest
// arrivals show the mapping, and the pulses come out as instants on the cameras' clock.
//
// A box that vanishes is reported, naming it, and looked for again about once a second; when it
// is back it is set up and started again. Meanwhile the cameras run free and frames are grouped by
// their own timestamps.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "mimic/capture/sync_box_protocol.h"
#include "mimic/capture/usb_transport.h"
#include "mimic/core/status.h"

namespace mimic::capture {

struct SyncBoxOptions {
  // "VID:PID" or "VID:PID:SERIAL", vendor and product id in hex ("1209:0001:A1"); without a serial
  // the first box with those ids.
  std::string device;
  double rate_hz = 120.0;          // pulses per second: the cameras' frame rate
  int pulse_width_us = 100;        // how long the trigger line stays high
  double reopen_interval_s = 1.0;  // how often a vanished box is looked for
  double clock_window_s = 20.0;    // the clock fit follows the box over this much of the newest pulses

  Status Validate() const;
};

// A trigger pulse on the host's steady clock (SteadyNowNs, the cameras' timestamps' clock).
struct SyncPulse {
  int64_t number = 0;  // every pulse since Open, on across reconnects; never wraps
  int64_t t_ns = 0;    // the rising edge
};

struct SyncBoxHealth {
  bool connected = false;
  int64_t pulses = 0;         // reported by the box
  int64_t missed_pulses = 0;  // gaps in its numbers: pulses made whose reports never came
  int64_t bad_packets = 0;    // cut short, or numbers or clock going backwards; skipped
  int64_t reconnects = 0;
  double drift_ppm = 0.0;   // how much faster the box's clock runs than the host's
  double jitter_us = 0.0;   // how far a pulse's instant moves from one fit to the next, RMS
  double latency_us = 0.0;  // median delay of the reports past the fastest ones
  std::string problem;      // empty while pulses come; else what is wrong, naming the box
};

// Owns a thread that reads the pulses. Thread safety: every member from any thread.
class SyncBox {
 public:
  // Finds the box, checks its protocol version, sets the rate and pulse width, starts it and the
  // thread. Errors name the box: not connected (with what is), no permission, a version mimic
  // does not speak, a rate or width it cannot make.
  static Result<std::unique_ptr<SyncBox>> Open(const SyncBoxOptions& options,
                                               UsbTransport& usb = SystemUsbTransport());
  ~SyncBox();  // stops the pulses and the thread
  SyncBox(const SyncBox&) = delete;
  SyncBox& operator=(const SyncBox&) = delete;

  const SyncBoxInfo& info() const { return info_; }  // as the box reported it at Open
  double rate_hz() const { return options_.rate_hz; }
  bool connected() const;
  // "sync box 1209:0001:A1 (bus 1 port 3.2)", how errors and problems name it.
  std::string Name() const;

  // Pulses numbered above `after`, oldest first, appended to `out`: of the last few thousand, the
  // instants of the current connection as the newest fit maps them. A pulse whose report was
  // lost is there too, between its neighbours.
  void PulsesAfter(int64_t after, std::vector<SyncPulse>* out) const;
  // The pulse nearest `t_ns`; nullopt before the first.
  std::optional<SyncPulse> NearestPulse(int64_t t_ns) const;
  SyncBoxHealth Health() const;
  // Called from the box's thread after each pulse and when the box goes or comes back; an empty
  // function removes it. Returns once no call is running.
  void SetListener(std::function<void()> listener);

 private:
  struct State;
  SyncBox(const SyncBoxOptions& options, UsbTransport& usb);
  Status Connect();  // finds the box
  // Claims its interface, checks what it says of itself, starts it.
  Status SetUp(const UsbDeviceInfo& where, std::unique_ptr<UsbDevice> device);
  void Run(std::stop_token stop);
  void Lost(const std::string& why);
  void OnPacket(std::span<const uint8_t> packet, int64_t arrival_ns);
  void Notify();

  SyncBoxOptions options_;
  UsbTransport& usb_;
  uint16_t vendor_id_ = 0, product_id_ = 0;
  std::string serial_;
  SyncBoxInfo info_;
  // The thread's own once it runs.
  std::unique_ptr<UsbDevice> device_;
  uint8_t interface_ = 0, endpoint_ = 0;
  std::unique_ptr<State> state_;
  std::jthread thread_;  // last: joined before the rest goes
};

}  // namespace mimic::capture
