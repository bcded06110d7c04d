// The sync box against a fake USB bus (fake_usb_transport.h): its protocol's bytes, set-up and
// the errors that name the box, pulse numbers with gaps and wraps, the clock mapping against
// arrivals delayed at random, unplugging and plugging back; and the frame grouping that takes the
// pulses' instants as the sets'.
#include "mimic/capture/sync_box.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include "fake_usb_transport.h"
#include "mimic/capture/exposure_grouper.h"

namespace mimic::capture {
namespace {

using testing::FakeSyncBoxSpec;
using testing::FakeUsbTransport;
using ::testing::HasSubstr;

constexpr int64_t kMs = 1000000;

// Waits until `done` holds, a few seconds at most; whether it did.
template <typename Done>
bool WaitFor(Done done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

SyncBoxOptions BoxOptions(const std::string& device = "1209:0001:BOX1") {
  SyncBoxOptions options;
  options.device = device;
  options.rate_hz = 120.0;
  options.reopen_interval_s = 0.05;
  return options;
}

uint32_t Word(const std::vector<uint8_t>& data) {
  return data.size() < 4
             ? 0
             : uint32_t(data[0]) | uint32_t(data[1]) << 8 | uint32_t(data[2]) << 16 | uint32_t(data[3]) << 24;
}

TEST(SyncBoxProtocol, InfoAndPulsesRoundTrip) {
  SyncBoxInfo info;
  info.protocol_version = 1;
  info.clock_hz = 1000000;
  info.min_rate_mhz = 1000;
  info.max_rate_mhz = 500000;
  info.max_pulse_width_us = 2000;
  info.firmware = "rp2040-sync 0.3\x01";
  const std::vector<uint8_t> bytes = EncodeSyncBoxInfo(info);
  ASSERT_EQ(bytes.size(), kSyncBoxInfoBytes);
  auto parsed = ParseSyncBoxInfo(bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(parsed->clock_hz, 1000000u);
  EXPECT_EQ(parsed->min_rate_mhz, 1000u);
  EXPECT_EQ(parsed->max_rate_mhz, 500000u);
  EXPECT_EQ(parsed->max_pulse_width_us, 2000u);
  EXPECT_EQ(parsed->firmware, "rp2040-sync 0.3?");

  const std::vector<uint8_t> pulse = EncodeSyncBoxPulse({0xfffffffe, 0x0123456789abcdefull});
  ASSERT_EQ(pulse.size(), kSyncBoxPulseBytes);
  EXPECT_EQ(pulse[0], 0xfe);  // little-endian
  EXPECT_EQ(pulse[4], 0xef);
  auto back = ParseSyncBoxPulse(pulse);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->number, 0xfffffffeu);
  EXPECT_EQ(back->device_ticks, 0x0123456789abcdefull);
}

TEST(SyncBoxProtocol, BadBlocksAreNamedByTheirByte) {
  SyncBoxInfo info;
  info.protocol_version = 1;
  info.clock_hz = 1000000;
  info.max_rate_mhz = 1000;
  std::vector<uint8_t> good = EncodeSyncBoxInfo(info);

  auto cut = ParseSyncBoxInfo(std::span<const uint8_t>(good).first(40));
  ASSERT_FALSE(cut.ok());
  EXPECT_EQ(cut.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(cut.status().message(), HasSubstr("40 bytes"));
  EXPECT_FALSE(ParseSyncBoxInfo(std::span<const uint8_t>(good).first(3)).ok());

  std::vector<uint8_t> other = good;
  other[0] = 'X';
  EXPECT_THAT(ParseSyncBoxInfo(other).status().message(), HasSubstr("not a mimic sync box"));

  std::vector<uint8_t> slow = good;
  slow[8] = slow[9] = slow[10] = slow[11] = 0;
  EXPECT_THAT(ParseSyncBoxInfo(slow).status().message(), HasSubstr("byte 8"));

  info.min_rate_mhz = 2000;
  EXPECT_THAT(ParseSyncBoxInfo(EncodeSyncBoxInfo(info)).status().message(), HasSubstr("byte 12"));

  // Another version parses as far as its number, and no further: its layout is its own.
  std::vector<uint8_t> newer(8, 0);
  std::copy_n(good.begin(), 4, newer.begin());
  newer[4] = 2;
  auto version = ParseSyncBoxInfo(newer);
  ASSERT_TRUE(version.ok());
  EXPECT_EQ(version->protocol_version, 2);

  const std::vector<uint8_t> pulse = EncodeSyncBoxPulse({1, 2});
  EXPECT_THAT(ParseSyncBoxPulse(std::span<const uint8_t>(pulse).first(11)).status().message(),
              HasSubstr("11 bytes"));
}

TEST(SyncBox, SetsTheRateStartsAndStopsWhenClosed) {
  FakeUsbTransport usb;
  usb.Plug("box", FakeSyncBoxSpec());
  SyncBoxOptions options = BoxOptions();
  options.pulse_width_us = 250;
  auto box = SyncBox::Open(options, usb);
  ASSERT_TRUE(box.ok()) << box.status().ToString();
  EXPECT_EQ((*box)->info().firmware, "fake-box 1.0");
  EXPECT_EQ((*box)->Name(), "sync box 1209:0001:BOX1 (bus 1 port 2)");
  EXPECT_TRUE((*box)->connected());

  std::vector<testing::FakeControlRequest> requests = usb.Requests("box");
  ASSERT_EQ(requests.size(), 4u);
  EXPECT_EQ(requests[0].request_type, 0xc1);
  EXPECT_EQ(requests[0].request, uint8_t(SyncBoxRequest::kGetInfo));
  EXPECT_EQ(requests[1].request, uint8_t(SyncBoxRequest::kSetRate));
  EXPECT_EQ(Word(requests[1].data), 120000u);  // millihertz
  EXPECT_EQ(requests[2].request, uint8_t(SyncBoxRequest::kSetPulseWidth));
  EXPECT_EQ(Word(requests[2].data), 250u);
  EXPECT_EQ(requests[3].request, uint8_t(SyncBoxRequest::kStart));
  for (const auto& request : requests) EXPECT_EQ(request.index, 0);  // the vendor interface

  box->reset();
  requests = usb.Requests("box");
  ASSERT_EQ(requests.size(), 5u);
  EXPECT_EQ(requests[4].request_type, 0x41);
  EXPECT_EQ(requests[4].request, uint8_t(SyncBoxRequest::kStop));
}

TEST(SyncBox, AVersionItDoesNotSpeakNamesTheBox) {
  FakeUsbTransport usb;
  usb.Plug("box", FakeSyncBoxSpec(/*protocol_version=*/2));
  auto box = SyncBox::Open(BoxOptions(), usb);
  ASSERT_FALSE(box.ok());
  EXPECT_EQ(box.status().code(), StatusCode::kUnsupported);
  EXPECT_THAT(box.status().message(), HasSubstr("sync box 1209:0001:BOX1 (bus 1 port 2)"));
  EXPECT_THAT(box.status().message(), HasSubstr("version 2"));
  EXPECT_THAT(box.status().message(), HasSubstr("version 1"));
}

TEST(SyncBox, ErrorsNameTheBoxAndWhatIsThere) {
  FakeUsbTransport usb;
  auto absent = SyncBox::Open(BoxOptions(), usb);
  ASSERT_FALSE(absent.ok());
  EXPECT_EQ(absent.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(absent.status().message(), HasSubstr("sync box 1209:0001:BOX1 is not connected"));

  usb.Plug("box", FakeSyncBoxSpec());
  auto other = SyncBox::Open(BoxOptions("1209:0001:BOX2"), usb);
  ASSERT_FALSE(other.ok());
  EXPECT_THAT(other.status().message(), HasSubstr("BOX1 at bus 1 port 2"));

  SyncBoxOptions fast = BoxOptions();
  fast.rate_hz = 2000.0;
  auto rate = SyncBox::Open(fast, usb);
  ASSERT_FALSE(rate.ok());
  EXPECT_EQ(rate.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(rate.status().message(), HasSubstr("(bus 1 port 2): cannot pulse at 2000.000 Hz"));

  testing::FakeUsbDeviceSpec locked = FakeSyncBoxSpec();
  locked.open_status = UsbStatus::kAccessDenied;
  usb.Plug("box", locked);
  auto denied = SyncBox::Open(BoxOptions(), usb);
  ASSERT_FALSE(denied.ok());
  EXPECT_THAT(denied.status().message(), HasSubstr("cannot open it: no permission"));

  EXPECT_FALSE(SyncBox::Open(BoxOptions("1209"), usb).ok());
  EXPECT_FALSE(SyncBox::Open(BoxOptions("1209:00g1"), usb).ok());
  EXPECT_FALSE(SyncBox::Open(BoxOptions("1209:0001:"), usb).ok());
}

TEST(SyncBox, CountsMissedPulsesAndPlacesThemBetweenTheirNeighbours) {
  FakeUsbTransport usb;
  usb.Plug("box", FakeSyncBoxSpec());
  SyncBoxOptions options = BoxOptions();
  options.rate_hz = 100.0;
  auto box = SyncBox::Open(options, usb);
  ASSERT_TRUE(box.ok()) << box.status().ToString();
  const int64_t host_ns = 5'000'000 * kMs;
  // 10 ms apart; the reports of pulses 3 and 4 never came, one packet is cut short, one repeated.
  for (uint32_t n : {0u, 1u, 2u, 5u, 6u}) {
    if (n == 5) usb.Send("box", {1, 2, 3}, host_ns);
    usb.SendPulse("box", n, 1000000 + uint64_t(n) * 10000, host_ns + int64_t(n) * 10 * kMs);
    if (n == 6) usb.SendPulse("box", n, 1000000 + uint64_t(n) * 10000, host_ns + int64_t(n) * 10 * kMs);
  }
  ASSERT_TRUE(WaitFor([&] { return usb.queued("box") == 0 && (*box)->Health().pulses == 5; }));
  const SyncBoxHealth health = (*box)->Health();
  EXPECT_EQ(health.missed_pulses, 2);
  ASSERT_TRUE(WaitFor([&] { return (*box)->Health().bad_packets == 2; }));

  std::vector<SyncPulse> pulses;
  (*box)->PulsesAfter(-1, &pulses);
  ASSERT_EQ(pulses.size(), 7u);
  for (int64_t n = 0; n < 7; ++n) {
    EXPECT_EQ(pulses[size_t(n)].number, n);
    EXPECT_NEAR(double(pulses[size_t(n)].t_ns - host_ns), double(n * 10 * kMs), 1000.0) << n;
  }
  pulses.clear();
  (*box)->PulsesAfter(4, &pulses);
  ASSERT_EQ(pulses.size(), 2u);
  EXPECT_EQ(pulses[0].number, 5);

  auto nearest = (*box)->NearestPulse(host_ns + 34 * kMs);
  ASSERT_TRUE(nearest.has_value());
  EXPECT_EQ(nearest->number, 3);
  EXPECT_EQ((*box)->NearestPulse(0)->number, 0);
  EXPECT_EQ((*box)->NearestPulse(host_ns + 999 * kMs)->number, 6);
}

TEST(SyncBox, AStrayReportIsSkippedAndABoxThatStartedOverIsFollowed) {
  FakeUsbTransport usb;
  usb.Plug("box", FakeSyncBoxSpec());
  SyncBoxOptions options = BoxOptions();
  options.rate_hz = 100.0;
  auto box = SyncBox::Open(options, usb);
  ASSERT_TRUE(box.ok());
  const int64_t host_ns = 1000 * kMs;
  // Pulse 3's report says an hour later: it does not go on from pulse 2 at 100 Hz.
  for (uint32_t n = 0; n < 6; ++n) {
    const uint64_t ticks = 5000 + n * 10000 + (n == 3 ? 3'600'000'000ull : 0);
    usb.SendPulse("box", n, ticks, host_ns + n * 10 * kMs);
  }
  ASSERT_TRUE(WaitFor([&] { return (*box)->Health().pulses == 5; }));
  SyncBoxHealth health = (*box)->Health();
  EXPECT_EQ(health.bad_packets, 1);
  EXPECT_EQ(health.missed_pulses, 1);
  // Then the box counts from 0 on a clock of its own without leaving the bus: after a few reports
  // that do not go on from the last, mimic follows it from there.
  for (uint32_t n = 0; n < 12; ++n)
    usb.SendPulse("box", n, 500000777 + n * 10000, host_ns + (60 + n * 10) * kMs);
  ASSERT_TRUE(WaitFor([&] { return (*box)->Health().pulses == 10; }));
  health = (*box)->Health();
  EXPECT_EQ(health.bad_packets, 1 + 7);
  std::vector<SyncPulse> pulses;
  (*box)->PulsesAfter(5, &pulses);
  ASSERT_EQ(pulses.size(), 5u);
  EXPECT_EQ(pulses[0].number, 6);
  EXPECT_NEAR(double(pulses[0].t_ns), double(host_ns + 130 * kMs), 1000.0);  // the box's pulse 7
  EXPECT_NEAR(double(pulses[4].t_ns), double(host_ns + 170 * kMs), 1000.0);
}

TEST(SyncBox, PulseNumbersGoOnAcrossTheBoxsWrap) {
  FakeUsbTransport usb;
  usb.Plug("box", FakeSyncBoxSpec());
  auto box = SyncBox::Open(BoxOptions(), usb);
  ASSERT_TRUE(box.ok());
  uint32_t number = 0xfffffffe;
  for (int k = 0; k < 4; ++k)
    usb.SendPulse("box", number++, 1000 + uint64_t(k) * 8333, 1000 * kMs + k * 8 * kMs);
  ASSERT_TRUE(WaitFor([&] { return (*box)->Health().pulses == 4; }));
  std::vector<SyncPulse> pulses;
  (*box)->PulsesAfter(-1, &pulses);
  ASSERT_EQ(pulses.size(), 4u);
  EXPECT_EQ(pulses.back().number, 3);
  EXPECT_EQ((*box)->Health().missed_pulses, 0);
}

TEST(SyncBox, MapsTheBoxClockWithinMicrosecondsThroughRandomDelays) {
  FakeUsbTransport usb;
  usb.Plug("box", FakeSyncBoxSpec());
  auto box = SyncBox::Open(BoxOptions(), usb);
  ASSERT_TRUE(box.ok());
  // The box's clock runs 50 ppm fast and started 3 s before the host's origin here; reports
  // arrive 0 to 1 ms late, and one in twenty a few milliseconds later still.
  constexpr double kDriftPpm = 50.0;
  const int64_t host_origin_ns = 7'000'000 * kMs;
  const uint64_t box_origin_us = 3'000'000;
  auto true_host_ns = [&](uint64_t ticks_us) {
    return host_origin_ns +
           int64_t(std::llround(double(ticks_us - box_origin_us) * 1000.0 / (1.0 + kDriftPpm * 1e-6)));
  };
  std::mt19937 random(7);
  std::uniform_int_distribution<int64_t> delay_ns(0, kMs), spike_ns(2 * kMs, 8 * kMs);
  constexpr int kPulses = 2400;  // 20 s at 120 Hz
  std::vector<int64_t> truth;
  for (int k = 0; k < kPulses; ++k) {
    const uint64_t ticks = box_origin_us + uint64_t(std::llround(k * 1e6 / 120.0));
    truth.push_back(true_host_ns(ticks));
    const int64_t late_ns = delay_ns(random) + (k % 20 == 7 ? spike_ns(random) : 0);
    usb.SendPulse("box", uint32_t(k), ticks, truth.back() + late_ns);
  }
  ASSERT_TRUE(WaitFor([&] { return (*box)->Health().pulses == kPulses; }));

  std::vector<SyncPulse> pulses;
  (*box)->PulsesAfter(-1, &pulses);
  ASSERT_EQ(pulses.size(), size_t(kPulses));
  double worst_ns = 0.0;
  for (int k = 0; k < kPulses; ++k)
    worst_ns = std::max(worst_ns, std::abs(double(pulses[size_t(k)].t_ns - truth[size_t(k)])));
  EXPECT_LT(worst_ns, 5000.0);
  const SyncBoxHealth health = (*box)->Health();
  EXPECT_NEAR(health.drift_ppm, kDriftPpm, 0.5);
  EXPECT_GT(health.latency_us, 200.0);  // about half the uniform delay: the fit is below it
  EXPECT_LT(health.latency_us, 800.0);
  EXPECT_LT(health.jitter_us, 50.0);
  std::printf("clock mapping: worst %.2f us, drift %.3f ppm, jitter %.2f us, median delay %.0f us\n",
              worst_ns * 1e-3,
              health.drift_ppm,
              health.jitter_us,
              health.latency_us);
}

TEST(SyncBox, AnUnpluggedBoxIsReportedAndFoundAgain) {
  FakeUsbTransport usb;
  usb.Plug("box", FakeSyncBoxSpec());
  auto box = SyncBox::Open(BoxOptions(), usb);
  ASSERT_TRUE(box.ok());
  for (uint32_t n = 0; n < 3; ++n) usb.SendPulse("box", n, 1000 + n * 8000, 1000 * kMs + n * 8 * kMs);
  ASSERT_TRUE(WaitFor([&] { return (*box)->Health().pulses == 3; }));

  usb.Unplug("box");
  ASSERT_TRUE(WaitFor([&] { return !(*box)->connected(); }));
  SyncBoxHealth health = (*box)->Health();
  EXPECT_THAT(health.problem,
              HasSubstr("sync box 1209:0001:BOX1 (bus 1 port 2): vanished; looking for it every"));

  usb.Plug("box", FakeSyncBoxSpec());
  ASSERT_TRUE(WaitFor([&] { return (*box)->connected(); }));
  health = (*box)->Health();
  EXPECT_EQ(health.reconnects, 1);
  EXPECT_EQ(health.problem, "");
  const std::vector<testing::FakeControlRequest> requests = usb.Requests("box");
  ASSERT_EQ(requests.size(), 4u);  // set up afresh
  EXPECT_EQ(requests[3].request, uint8_t(SyncBoxRequest::kStart));

  // The box counts from 0 again, on a clock of its own: the pulses go on after the earlier ones.
  for (uint32_t n = 0; n < 2; ++n) usb.SendPulse("box", n, 50 + n * 8000, 2000 * kMs + n * 8 * kMs);
  ASSERT_TRUE(WaitFor([&] { return (*box)->Health().pulses == 5; }));
  std::vector<SyncPulse> pulses;
  (*box)->PulsesAfter(-1, &pulses);
  ASSERT_EQ(pulses.size(), 5u);
  EXPECT_EQ(pulses[3].number, 3);
  EXPECT_EQ(pulses[4].number, 4);
  EXPECT_NEAR(double(pulses[2].t_ns), double(1000 * kMs + 16 * kMs), 1000.0);  // kept from before
  EXPECT_NEAR(double(pulses[3].t_ns), double(2000 * kMs), 1000.0);
  EXPECT_EQ((*box)->Health().missed_pulses, 0);
}

// Hands the grouper a frame of camera `camera` stamped `exposure_ns`.
void AddFrame(ExposureGrouper& grouper, int camera, int64_t exposure_ns) {
  CameraImage image;
  image.valid = true;
  image.exposure_ns = exposure_ns;
  grouper.Add(camera, &image);
}

// Its frames' timestamps come `lag_ns` after their pulse, give or take the test's jitter.
struct TriggeredCamera {
  int64_t lag_ns;
  int drop_every;  // its frame for every drop_every-th pulse is lost (0: none)
};

TEST(ExposureGrouper, TakesEachFrameToItsPulseAndThePulsesInstant) {
  constexpr int64_t kPeriod = 8'333'333;
  constexpr int kPulses = 200;
  // Lags within the first guess's range, [-1/4, 3/4) of a period, jitter included.
  const std::vector<TriggeredCamera> cameras = {{300000, 0}, {2500000, 17}, {5000000, 23}};
  ExposureGrouper grouper({kPeriod, kPeriod, kPeriod}, 2 * kPeriod);
  grouper.SetPulsePeriod(kPeriod);
  std::mt19937 random(3);
  std::uniform_int_distribution<int64_t> jitter_ns(-kMs, kMs), pulse_jitter_ns(-5000, 5000);
  std::vector<int64_t> pulse_ns;
  std::vector<std::vector<int64_t>> frame_ns(cameras.size());
  std::vector<CameraFrameSet> sets;
  CameraFrameSet set;
  int expected_incomplete = 0;
  for (int k = 0; k < kPulses; ++k) {
    pulse_ns.push_back(100 * kMs + k * kPeriod + pulse_jitter_ns(random));
    grouper.AddPulse(k, pulse_ns.back());
    bool complete = true;
    for (size_t c = 0; c < cameras.size(); ++c) {
      const bool lost = cameras[c].drop_every > 0 && k % cameras[c].drop_every == 5;
      frame_ns[c].push_back(lost ? -1 : pulse_ns.back() + cameras[c].lag_ns + jitter_ns(random));
      complete = complete && !lost;
      if (lost) continue;
      AddFrame(grouper, int(c), frame_ns[c].back());
    }
    expected_incomplete += complete ? 0 : 1;
    while (grouper.Next(pulse_ns.back() + 7 * kMs, &set)) sets.push_back(set);
  }
  while (grouper.Next(pulse_ns.back() + 100 * kMs, &set)) sets.push_back(set);

  ASSERT_EQ(sets.size(), size_t(kPulses));
  EXPECT_EQ(grouper.pulse_sets(), kPulses);
  EXPECT_EQ(grouper.incomplete_sets(), expected_incomplete);
  for (int k = 0; k < kPulses; ++k) {
    const CameraFrameSet& s = sets[size_t(k)];
    EXPECT_EQ(s.exposure_ns, pulse_ns[size_t(k)]) << k;
    for (size_t c = 0; c < cameras.size(); ++c) {
      const int64_t expected = frame_ns[c][size_t(k)];
      ASSERT_EQ(s.images[c].valid, expected >= 0) << "pulse " << k << " camera " << c;
      if (expected >= 0) {
        EXPECT_EQ(s.images[c].exposure_ns, expected) << "pulse " << k << " camera " << c;
      }
    }
  }
  for (size_t c = 0; c < cameras.size(); ++c) {
    EXPECT_NEAR(double(grouper.lag_ns(int(c))), double(cameras[c].lag_ns), 0.5 * kMs) << c;
    EXPECT_EQ(grouper.off_pulse(int(c)), 0) << c;
    EXPECT_EQ(grouper.dropped(int(c)), 0) << c;
  }
}

TEST(ExposureGrouper, ACameraOnItsOwnClockIsFoundOffThePulses) {
  constexpr int64_t kPeriod = 10 * kMs;
  ExposureGrouper grouper({kPeriod, kPeriod}, 2 * kPeriod);
  grouper.SetPulsePeriod(kPeriod);
  CameraFrameSet set;
  // Camera 1 runs free, 0.2 % slow: 20 us a frame further from the pulses.
  for (int k = 0; k < 400; ++k) {
    const int64_t pulse_ns = 1000 * kMs + k * kPeriod;
    grouper.AddPulse(k, pulse_ns);
    AddFrame(grouper, 0, pulse_ns + kMs);
    AddFrame(grouper, 1, 1000 * kMs + 2 * kMs + k * (kPeriod + 20000));
    while (grouper.Next(pulse_ns + 5 * kMs, &set)) {
    }
  }
  EXPECT_EQ(grouper.off_pulse(0), 0);
  EXPECT_EQ(grouper.off_pulse(1), int(ExposureGrouper::kLagFrames));
}

TEST(ExposureGrouper, WithoutPulsesCoveringThemFramesGoByTheirOwnTimestamps) {
  constexpr int64_t kPeriod = 10 * kMs;
  ExposureGrouper grouper({kPeriod, kPeriod}, 2 * kPeriod);
  grouper.SetPulsePeriod(kPeriod);
  CameraFrameSet set;
  AddFrame(grouper, 0, 100 * kMs);
  AddFrame(grouper, 1, 103 * kMs);
  // The box is there but no pulse has come: the frames wait for theirs, up to the deadline.
  EXPECT_FALSE(grouper.Next(110 * kMs, &set));
  EXPECT_EQ(grouper.due_ns(), 120 * kMs);
  ASSERT_TRUE(grouper.Next(123 * kMs, &set));
  EXPECT_EQ(set.exposure_ns, 101 * kMs + kMs / 2);  // their median: grouped as without a box
  EXPECT_TRUE(set.images[0].valid && set.images[1].valid);

  // The box is away: nothing to wait for.
  grouper.SetPulsesLive(false);
  AddFrame(grouper, 0, 110 * kMs);
  AddFrame(grouper, 1, 111 * kMs);
  ASSERT_TRUE(grouper.Next(112 * kMs, &set));
  EXPECT_EQ(set.exposure_ns, 110 * kMs + kMs / 2);
  EXPECT_EQ(grouper.pulse_sets(), 0);
}

TEST(ExposureGrouper, AFrameAfterItsPulsesSetWentIsDropped) {
  constexpr int64_t kPeriod = 10 * kMs;
  ExposureGrouper grouper({kPeriod, kPeriod}, 2 * kPeriod);
  grouper.SetPulsePeriod(kPeriod);
  CameraFrameSet set;
  for (int k = 0; k < 3; ++k) grouper.AddPulse(k, 100 * kMs + k * kPeriod);
  for (int k = 0; k < 3; ++k) AddFrame(grouper, 0, 101 * kMs + k * kPeriod);
  ASSERT_TRUE(grouper.Next(125 * kMs, &set));  // camera 1 had its time
  EXPECT_EQ(set.exposure_ns, 100 * kMs);
  EXPECT_FALSE(set.images[1].valid);
  AddFrame(grouper, 1, 101 * kMs);  // pulse 0's
  AddFrame(grouper, 1, 111 * kMs);  // pulse 1's
  ASSERT_TRUE(grouper.Next(125 * kMs, &set));
  EXPECT_EQ(set.exposure_ns, 110 * kMs);
  EXPECT_TRUE(set.images[0].valid && set.images[1].valid);
  EXPECT_EQ(set.images[1].exposure_ns, 111 * kMs);
  EXPECT_EQ(grouper.dropped(1), 1);
}

}  // namespace
}  // namespace mimic::capture
