#include "mimic/capture/sync_box.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <utility>

#include "little_endian.h"
#include "reconnect_pacer.h"

namespace mimic::capture {
namespace {

constexpr uint8_t kVendorClass = 0xff;
constexpr uint8_t kInterruptTransfer = 3;
constexpr uint8_t kVendorToInterface = 0x41;    // OUT, vendor, interface recipient
constexpr uint8_t kVendorFromInterface = 0xc1;  // IN, vendor, interface recipient
constexpr int kControlTimeoutMs = 500;
constexpr int kReadTimeoutMs = 100;      // how soon the thread sees a stop request
constexpr size_t kHistory = 4096;        // pulses kept for queries: half a minute at 120 Hz
constexpr int64_t kMaxFilledGap = 1024;  // a longer gap in the numbers is not filled in
// Below this span of pulses the drift is not fitted: a few reports delayed by a millisecond would
// tilt the line by hundreds of ppm.
constexpr int64_t kMinDriftSpanNs = 2'000'000'000;
constexpr double kJitterWeight = 0.01;  // of each new fit's move, in the running mean square
constexpr double kMaxDrift = 1e-3;      // a box's clock against the host's: far beyond any crystal's
// Reports in a row that do not follow on from the last good one before they are taken as the box
// having started over.
constexpr int kStartOverAfter = 8;

// Host steady-clock time of the box's clock, fitted to the lower envelope of the reports'
// arrivals: host = origin_host + x + intercept + skew * x, with x the box time since the oldest
// point kept. Not thread-safe; State's mutex guards it.
class ClockFit {
 public:
  ClockFit(int64_t window_ns, size_t capacity) : window_ns_(window_ns), points_(capacity) {
    xs_.reserve(capacity);
    ys_.reserve(capacity);
    hull_.reserve(capacity);
  }

  // The drift is kept: a box coming back is most likely the same one.
  void Reset() {
    count_ = 0;
    fitted_ = false;
    jitter_sq_ = 0.0;
  }

  void Add(int64_t device_ns, int64_t arrival_ns) {
    const bool had_fit = fitted_;
    const int64_t before_ns = had_fit ? HostNs(device_ns) : 0;
    while (count_ > 0 && (count_ == points_.size() || device_ns - At(0).device_ns > window_ns_)) {
      first_ = (first_ + 1) % points_.size();
      --count_;
    }
    points_[(first_ + count_) % points_.size()] = {device_ns, arrival_ns};
    ++count_;
    Refit();
    if (had_fit) {
      const double moved_ns = double(HostNs(device_ns) - before_ns);
      jitter_sq_ += kJitterWeight * (moved_ns * moved_ns - jitter_sq_);
    }
  }

  int64_t HostNs(int64_t device_ns) const {
    const int64_t x = device_ns - origin_device_ns_;
    return origin_host_ns_ + x + std::llround(intercept_ns_ + skew_ * double(x));
  }
  double drift_ppm() const { return (1.0 / (1.0 + skew_) - 1.0) * 1e6; }
  double jitter_us() const { return std::sqrt(jitter_sq_) * 1e-3; }
  double MedianLatencyUs() const {
    if (count_ == 0) return 0.0;
    std::vector<int64_t> delays;
    for (size_t i = 0; i < count_; ++i) delays.push_back(At(i).arrival_ns - HostNs(At(i).device_ns));
    std::nth_element(delays.begin(), delays.begin() + long(count_ / 2), delays.end());
    return double(delays[count_ / 2]) * 1e-3;
  }

 private:
  struct Point {
    int64_t device_ns = 0, arrival_ns = 0;
  };
  const Point& At(size_t i) const { return points_[(first_ + i) % points_.size()]; }

  // The line below every point that is highest at the points' mean box time: it minimises the
  // summed delays, and lies on the lower convex hull's edge over that mean.
  void Refit() {
    origin_device_ns_ = At(0).device_ns;
    origin_host_ns_ = At(0).arrival_ns;
    xs_.clear();
    ys_.clear();
    double sum_x = 0.0;
    for (size_t i = 0; i < count_; ++i) {
      const int64_t x = At(i).device_ns - origin_device_ns_;
      // Less the nominal slope, so that the hull works on small numbers.
      xs_.push_back(double(x));
      ys_.push_back(double(At(i).arrival_ns - origin_host_ns_ - x));
      sum_x += double(x);
    }
    fitted_ = true;
    if (count_ < 3 || xs_.back() < double(kMinDriftSpanNs)) {
      intercept_ns_ = std::numeric_limits<double>::max();
      for (size_t i = 0; i < count_; ++i) intercept_ns_ = std::min(intercept_ns_, ys_[i] - skew_ * xs_[i]);
      return;
    }
    hull_.clear();
    for (size_t i = 0; i < count_; ++i) {
      while (hull_.size() >= 2 && Cross(hull_[hull_.size() - 2], hull_.back(), i) <= 0.0) hull_.pop_back();
      hull_.push_back(i);
    }
    const double mean_x = sum_x / double(count_);
    size_t edge = 0;
    while (edge + 2 < hull_.size() && xs_[hull_[edge + 1]] < mean_x) ++edge;
    const size_t a = hull_[edge], b = hull_[edge + 1];
    skew_ = (ys_[b] - ys_[a]) / (xs_[b] - xs_[a]);
    intercept_ns_ = ys_[a] - skew_ * xs_[a];
  }

  double Cross(size_t o, size_t a, size_t b) const {
    return (xs_[a] - xs_[o]) * (ys_[b] - ys_[o]) - (ys_[a] - ys_[o]) * (xs_[b] - xs_[o]);
  }

  int64_t window_ns_;
  std::vector<Point> points_;  // a ring, oldest at first_
  size_t first_ = 0, count_ = 0;
  bool fitted_ = false;
  int64_t origin_device_ns_ = 0, origin_host_ns_ = 0;
  double intercept_ns_ = 0.0;
  double skew_ = 0.0;  // host nanoseconds per box nanosecond, less 1
  double jitter_sq_ = 0.0;
  std::vector<double> xs_, ys_;  // scratch
  std::vector<size_t> hull_;
};

// "1209:0001[:SERIAL]".
bool ParseDevice(const std::string& text, uint16_t* vendor, uint16_t* product, std::string* serial) {
  const size_t first = text.find(':');
  if (first == std::string::npos) return false;
  const size_t second = text.find(':', first + 1);
  const auto vendor_id = ParseUsbId(text.substr(0, first));
  const auto product_id = ParseUsbId(
      text.substr(first + 1, second == std::string::npos ? std::string::npos : second - first - 1));
  if (!vendor_id || !product_id) return false;
  *vendor = *vendor_id;
  *product = *product_id;
  *serial = second == std::string::npos ? "" : text.substr(second + 1);
  return second == std::string::npos || !serial->empty();
}

std::string Where(const UsbDeviceInfo& device) {
  return "bus " + std::to_string(device.bus) + " port " + device.PortPath();
}

// Box ticks in nanoseconds; false for a clock past any real box's (30 years).
bool TicksToNs(uint64_t ticks, uint32_t clock_hz, int64_t* ns) {
  const uint64_t seconds = ticks / clock_hz;
  if (seconds > 1'000'000'000) return false;
  *ns = int64_t(seconds) * 1'000'000'000 + int64_t((ticks % clock_hz) * 1'000'000'000 / clock_hz);
  return true;
}

}  // namespace

struct SyncBox::State {
  explicit State(int64_t window_ns) : fit(window_ns, kHistory), history(kHistory) {}

  struct Entry {
    int64_t number = 0;
    int64_t device_ns = 0;
    int64_t t_ns = 0;  // as mapped when it came, or when its connection ended
    int64_t connection = 0;
  };
  const Entry& At(size_t i) const { return history[(history_first + i) % history.size()]; }
  int64_t InstantNs(const Entry& entry) const {
    return entry.connection == connection ? fit.HostNs(entry.device_ns) : entry.t_ns;
  }
  // The pulses so far keep the instants the fit gave them; the fit starts over.
  void EndConnection() {
    for (size_t i = 0; i < history_count; ++i) {
      Entry& entry = history[(history_first + i) % history.size()];
      if (entry.connection == connection) entry.t_ns = fit.HostNs(entry.device_ns);
    }
    ++connection;
    fit.Reset();
    have_last = false;
  }
  void Push(const Entry& entry) {
    if (history_count == history.size()) {
      history_first = (history_first + 1) % history.size();
      --history_count;
    }
    history[(history_first + history_count) % history.size()] = entry;
    ++history_count;
  }

  mutable std::mutex mutex;  // everything below but the listener
  ClockFit fit;
  std::vector<Entry> history;  // a ring, oldest at history_first
  size_t history_first = 0, history_count = 0;
  int64_t connection = 0;  // counts connections: the fit maps only the current one's pulses
  SyncBoxHealth health;
  std::string location;  // "bus 1 port 3.2" while connected or last seen
  // The thread's: the box's last report, to unwrap its numbers.
  bool have_last = false;
  uint32_t last_box_number = 0;
  int64_t last_number = -1;
  int64_t last_device_ns = 0;
  int unfit_in_row = 0;
  uint32_t clock_hz = 1;
  std::chrono::steady_clock::time_point last_report;  // or the connection, before any

  std::mutex listener_mutex;
  std::function<void()> listener;
};

Status SyncBoxOptions::Validate() const {
  uint16_t vendor, product;
  std::string serial;
  if (!ParseDevice(device, &vendor, &product, &serial)) {
    return InvalidArgument("sync box: \"" + device +
                           "\" is not VID:PID or VID:PID:SERIAL (hex ids, 1209:0001)");
  }
  if (!(rate_hz > 0.0) || rate_hz > 10000.0)
    return InvalidArgument("sync box: rate_hz must be in (0, 10000]");
  if (pulse_width_us < 1 || double(pulse_width_us) * 1e-6 * rate_hz >= 1.0) {
    return InvalidArgument("sync box: pulse_width_us must be at least 1 and shorter than the pulse period");
  }
  if (!(reopen_interval_s > 0.0) || reopen_interval_s > 3600.0) {
    return InvalidArgument("sync box: reopen_interval_s must be in (0, 3600]");
  }
  if (!(clock_window_s >= 2.0) || clock_window_s > 3600.0) {
    return InvalidArgument("sync box: clock_window_s must be in [2, 3600]");
  }
  return Status::Ok();
}

SyncBox::SyncBox(const SyncBoxOptions& options, UsbTransport& usb)
    : options_(options), usb_(usb), state_(std::make_unique<State>(int64_t(options.clock_window_s * 1e9))) {
  ParseDevice(options.device, &vendor_id_, &product_id_, &serial_);
}

SyncBox::~SyncBox() {
  thread_.request_stop();
  if (thread_.joinable()) thread_.join();
}

Result<std::unique_ptr<SyncBox>> SyncBox::Open(const SyncBoxOptions& options, UsbTransport& usb) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<SyncBox> box(new SyncBox(options, usb));
  MIMIC_RETURN_IF_ERROR(box->Connect());
  box->thread_ = std::jthread([self = box.get()](std::stop_token stop) { self->Run(stop); });
  return box;
}

std::string SyncBox::Name() const {
  std::string location;
  {
    std::lock_guard lock(state_->mutex);
    location = state_->location;
  }
  return "sync box " + options_.device + (location.empty() ? "" : " (" + location + ")");
}

bool SyncBox::connected() const {
  std::lock_guard lock(state_->mutex);
  return state_->health.connected;
}

Status SyncBox::Connect() {
  Status failure = NotFound("sync box " + options_.device + " is not connected");
  std::string others;  // boxes with these ids but another serial number
  for (const UsbDeviceInfo& candidate : usb_.List()) {
    if (candidate.vendor_id != vendor_id_ || candidate.product_id != product_id_) continue;
    const std::string name = "sync box " + options_.device + " (" + Where(candidate) + ")";
    std::unique_ptr<UsbDevice> device;
    if (const UsbStatus opened = usb_.Open(candidate, &device); opened != UsbStatus::kOk) {
      failure = IoError(name + ": cannot open it: " + UsbStatusName(opened));
      continue;
    }
    if (!serial_.empty()) {
      const auto serial =
          candidate.serial_index != 0 ? device->ReadString(candidate.serial_index) : std::nullopt;
      if (serial != serial_) {
        others += (others.empty() ? "" : ", ") + serial.value_or("(no serial)") + " at " + Where(candidate);
        continue;
      }
    }
    return SetUp(candidate, std::move(device));
  }
  if (!others.empty()) failure = NotFound(failure.message() + " (with those ids: " + others + ")");
  return failure;
}

Status SyncBox::SetUp(const UsbDeviceInfo& where, std::unique_ptr<UsbDevice> device) {
  const std::string name = "sync box " + options_.device + " (" + Where(where) + ")";
  uint8_t interface = 0, endpoint = 0;
  bool found = false;
  for (const UsbInterface& candidate_interface : device->Interfaces()) {
    if (candidate_interface.class_code != kVendorClass) continue;
    for (const UsbEndpoint& e : candidate_interface.endpoints) {
      if ((e.address & 0x80) != 0 && (e.attributes & 3) == kInterruptTransfer) {
        interface = candidate_interface.number;
        endpoint = e.address;
        found = true;
        break;
      }
    }
    if (found) break;
  }
  if (!found) return Unsupported(name + ": has no vendor-specific interface with an interrupt IN endpoint");
  if (const UsbStatus claimed = device->ClaimInterface(interface); claimed != UsbStatus::kOk) {
    return IoError(name + ": cannot claim interface " + std::to_string(interface) + ": " +
                   UsbStatusName(claimed));
  }
  auto request = [&](SyncBoxRequest what, uint8_t type, std::span<uint8_t> data) {
    return device->Control(type, uint8_t(what), 0, interface, data, kControlTimeoutMs);
  };
  uint8_t reply[64] = {};
  const UsbTransfer got = request(SyncBoxRequest::kGetInfo, kVendorFromInterface, reply);
  if (got.status != UsbStatus::kOk) return IoError(name + ": GET_INFO: " + UsbStatusName(got.status));
  auto info = ParseSyncBoxInfo(std::span<const uint8_t>(reply, got.bytes));
  if (!info.ok()) return Status(info.status().code(), name + ": " + info.status().message());
  if (info->protocol_version != kSyncBoxProtocolVersion) {
    return Unsupported(name + " speaks sync box protocol version " + std::to_string(info->protocol_version) +
                       "; this mimic speaks version " + std::to_string(kSyncBoxProtocolVersion) +
                       " (docs/sync-box.md): update the one that is behind");
  }
  const auto rate_mhz = uint32_t(std::llround(options_.rate_hz * 1000.0));
  if (rate_mhz < info->min_rate_mhz || rate_mhz > info->max_rate_mhz) {
    char text[160];
    std::snprintf(text,
                  sizeof text,
                  ": cannot pulse at %.3f Hz; it makes %.3f to %.3f Hz",
                  options_.rate_hz,
                  info->min_rate_mhz * 1e-3,
                  info->max_rate_mhz * 1e-3);
    return InvalidArgument(name + text);
  }
  if (uint32_t(options_.pulse_width_us) > info->max_pulse_width_us) {
    return InvalidArgument(name + ": cannot make pulses of " + std::to_string(options_.pulse_width_us) +
                           " us; at most " + std::to_string(info->max_pulse_width_us));
  }
  uint8_t word[4];
  for (const auto& [what, value] :
       {std::pair{SyncBoxRequest::kSetRate, rate_mhz},
        std::pair{SyncBoxRequest::kSetPulseWidth, uint32_t(options_.pulse_width_us)}}) {
    StoreLittleEndian<uint32_t>(word, value);
    const UsbTransfer set = request(what, kVendorToInterface, word);
    if (set.status != UsbStatus::kOk) {
      return IoError(name + (what == SyncBoxRequest::kSetRate ? ": SET_RATE: " : ": SET_PULSE_WIDTH: ") +
                     UsbStatusName(set.status));
    }
  }
  const UsbTransfer started = request(SyncBoxRequest::kStart, kVendorToInterface, {});
  if (started.status != UsbStatus::kOk) return IoError(name + ": START: " + UsbStatusName(started.status));

  if (info_.protocol_version == 0) info_ = *info;  // at Open, before the thread reads it
  device_ = std::move(device);
  interface_ = interface;
  endpoint_ = endpoint;
  State& state = *state_;
  std::lock_guard lock(state.mutex);
  state.location = Where(where);
  state.EndConnection();
  state.unfit_in_row = 0;
  state.clock_hz = info->clock_hz;
  state.last_report = std::chrono::steady_clock::now();
  state.health.connected = true;
  state.health.problem.clear();
  return Status::Ok();
}

void SyncBox::Notify() {
  std::lock_guard lock(state_->listener_mutex);
  if (state_->listener) state_->listener();
}

void SyncBox::SetListener(std::function<void()> listener) {
  std::lock_guard lock(state_->listener_mutex);
  state_->listener = std::move(listener);
}

void SyncBox::Lost(const std::string& why) {
  device_.reset();
  char every[64];
  std::snprintf(every, sizeof every, "; looking for it every %.1f s", options_.reopen_interval_s);
  const std::string problem = Name() + ": " + why + every;
  State& state = *state_;
  {
    std::lock_guard lock(state.mutex);
    state.EndConnection();
    state.health.connected = false;
    state.health.problem = problem;
  }
  Notify();
}

void SyncBox::Run(std::stop_token stop) {
  try {
    uint8_t packet[64];
    ReconnectPacer reconnect(options_.reopen_interval_s);
    std::string gone;
    while (!stop.stop_requested()) {
      if (!device_) {
        if (!reconnect.AttemptDue()) continue;
        if (Status connected = Connect(); !connected.ok()) {
          // Still away, or back but unusable: the problem says which.
          if (connected.code() != StatusCode::kNotFound) {
            std::lock_guard lock(state_->mutex);
            state_->health.problem = gone + "; found again, but: " + connected.message();
          }
          continue;
        }
        {
          std::lock_guard lock(state_->mutex);
          ++state_->health.reconnects;
        }
        Notify();
        continue;
      }
      const UsbTransfer read = device_->InterruptIn(endpoint_, packet, kReadTimeoutMs);
      if (read.status == UsbStatus::kTimeout) continue;
      if (read.status != UsbStatus::kOk) {
        Lost(read.status == UsbStatus::kNoDevice
                 ? std::string("vanished")
                 : std::string("reading pulses: ") + UsbStatusName(read.status));
        std::lock_guard lock(state_->mutex);
        gone = state_->health.problem;
        reconnect.Lost();
        continue;
      }
      OnPacket(std::span<const uint8_t>(packet, std::min(read.bytes, sizeof packet)), read.done_ns);
    }
    if (device_)
      device_->Control(
          kVendorToInterface, uint8_t(SyncBoxRequest::kStop), 0, interface_, {}, kControlTimeoutMs);
  } catch (...) {
    std::lock_guard lock(state_->mutex);
    state_->health.connected = false;
    state_->health.problem = "sync box " + options_.device + ": internal error in its thread";
  }
}

void SyncBox::OnPacket(std::span<const uint8_t> packet, int64_t arrival_ns) {
  State& state = *state_;
  {
    std::lock_guard lock(state.mutex);
    const auto pulse = ParseSyncBoxPulse(packet);
    int64_t device_ns = 0;
    if (!pulse.ok() || !TicksToNs(pulse->device_ticks, state.clock_hz, &device_ns)) {
      ++state.health.bad_packets;
      return;
    }
    int64_t number = state.last_number + 1;
    const uint32_t step = pulse->number - state.last_box_number;
    if (state.have_last) {
      // A repeat, a number or clock going backwards, or a clock that does not go on with the
      // numbers at the box's rate: nothing a box that counts would send.
      const double period_ns = 1e9 / options_.rate_hz;
      const double expected_ns = double(step) * period_ns;
      const bool follows = step != 0 && step < (1u << 31) && device_ns > state.last_device_ns &&
                           std::abs(double(device_ns - state.last_device_ns) - expected_ns) <=
                               period_ns / 2 + expected_ns * kMaxDrift;
      if (!follows) {
        if (++state.unfit_in_row < kStartOverAfter) {
          ++state.health.bad_packets;
          return;
        }
        state.EndConnection();  // the box started over: its count, its clock, or both
      }
    }
    state.unfit_in_row = 0;
    if (state.have_last) {
      state.health.missed_pulses += step - 1;
      // The box made the pulses whose reports were lost, on its steady rate: their instants lie
      // evenly between the neighbours.
      if (step <= kMaxFilledGap) {
        for (uint32_t k = 1; k < step; ++k) {
          const int64_t filled_ns = state.last_device_ns + (device_ns - state.last_device_ns) * k / step;
          state.Push({state.last_number + k, filled_ns, 0, state.connection});
        }
      }
      number = state.last_number + step;
    }
    state.fit.Add(device_ns, arrival_ns);
    state.Push({number, device_ns, state.fit.HostNs(device_ns), state.connection});
    state.have_last = true;
    state.last_box_number = pulse->number;
    state.last_number = number;
    state.last_device_ns = device_ns;
    state.last_report = std::chrono::steady_clock::now();
    ++state.health.pulses;
  }
  Notify();
}

void SyncBox::PulsesAfter(int64_t after, std::vector<SyncPulse>* out) const {
  const State& state = *state_;
  std::lock_guard lock(state.mutex);
  for (size_t i = 0; i < state.history_count; ++i) {
    const State::Entry& entry = state.At(i);
    if (entry.number > after) out->push_back({entry.number, state.InstantNs(entry)});
  }
}

std::optional<SyncPulse> SyncBox::NearestPulse(int64_t t_ns) const {
  const State& state = *state_;
  std::lock_guard lock(state.mutex);
  if (state.history_count == 0) return std::nullopt;
  // The instants rise with the numbers: binary search for the first at or after t_ns.
  size_t low = 0, high = state.history_count;
  while (low < high) {
    const size_t middle = (low + high) / 2;
    if (state.InstantNs(state.At(middle)) < t_ns) {
      low = middle + 1;
    } else {
      high = middle;
    }
  }
  size_t best = std::min(low, state.history_count - 1);
  if (low > 0 && (low == state.history_count ||
                  t_ns - state.InstantNs(state.At(low - 1)) < state.InstantNs(state.At(low)) - t_ns)) {
    best = low - 1;
  }
  return SyncPulse{state.At(best).number, state.InstantNs(state.At(best))};
}

SyncBoxHealth SyncBox::Health() const {
  const State& state = *state_;
  std::lock_guard lock(state.mutex);
  SyncBoxHealth health = state.health;
  health.drift_ppm = state.fit.drift_ppm();
  health.jitter_us = state.fit.jitter_us();
  health.latency_us = state.fit.MedianLatencyUs();
  const double silent_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - state.last_report).count();
  if (health.connected && silent_s > std::max(0.5, 10.0 / options_.rate_hz)) {
    char text[96];
    std::snprintf(text, sizeof text, ": no pulse reported for %.1f s", silent_s);
    health.problem = "sync box " + options_.device + " (" + state.location + ")" + text;
  }
  return health;
}

}  // namespace mimic::capture
