#include "mimic/app/natnet_replay.h"

#include <chrono>
#include <random>
#include <thread>

#include "mimic/capture/replay_source.h"

namespace mimic::app {
namespace {

// Motive numbers point-cloud markers from here up.
constexpr int32_t kFirstPointCloudId = 50000;

Status CheckChance(const char* name, double chance) {
  if (!(chance >= 0.0 && chance <= 1.0)) {
    return InvalidArgument(std::string("replay faults: ") + name + " must be a chance from 0 to 1");
  }
  return Status::Ok();
}

}  // namespace

Status StreamFaults::Validate() const {
  MIMIC_RETURN_IF_ERROR(CheckChance("loss", loss));
  MIMIC_RETURN_IF_ERROR(CheckChance("duplicate", duplicate));
  MIMIC_RETURN_IF_ERROR(CheckChance("reorder", reorder));
  MIMIC_RETURN_IF_ERROR(CheckChance("truncate", truncate));
  MIMIC_RETURN_IF_ERROR(CheckChance("garbage", garbage));
  if (restart_after_frames < 0 || pause_after_frames < 0 || !(pause_s >= 0.0)) {
    return InvalidArgument("replay faults: frame counts and the pause must be >= 0");
  }
  return Status::Ok();
}

Result<NatNetReplayCounts> ReplayToNatNet(const std::filesystem::path& take,
                                          const NatNetReplayOptions& options,
                                          const std::atomic<bool>& stop,
                                          const std::function<void(const NatNetReplayCounts&)>& on_frame) {
  MIMIC_RETURN_IF_ERROR(options.faults.Validate());
  capture::ReplayOptions replay_options;
  replay_options.speed = options.speed;
  replay_options.loop = options.loop;
  auto source = capture::ReplaySource::Open(take, replay_options);
  if (!source.ok()) return source.status();
  natnet::ModelDefinitions models;
  auto server = capture::NatNetServer::Open(options.server, std::move(models));
  if (!server.ok()) return server.status();
  auto& sender = **server;

  const StreamFaults& faults = options.faults;
  std::mt19937_64 random(faults.seed);
  std::uniform_real_distribution<double> chance(0.0, 1.0);
  auto roll = [&](double p) { return p > 0.0 && chance(random) < p; };

  NatNetReplayCounts counts;
  LabeledFrame labeled;
  natnet::FrameOfData frame;
  std::vector<uint8_t> datagram, held;
  const capture::UdpEndpoint& to = options.server.destination;
  auto destination = capture::ResolveEndpoint(to);
  if (!destination.ok()) return destination.status();
  // Faults are sent from a socket of their own: the server's encodes only well-formed frames.
  auto fault_socket = capture::UdpSocket::Bind("0.0.0.0", 0);
  if (!fault_socket.ok()) return fault_socket.status();
  auto send_raw = [&](std::span<const uint8_t> bytes) {
    if (fault_socket->SendTo(bytes, *destination).ok()) {
      ++counts.datagrams;
    } else {
      ++counts.send_errors;
    }
  };
  const double rate_hz = std::max(source->layout().point_rate_hz, 1.0);
  int64_t number_offset = 0;
  while (!stop.load(std::memory_order_relaxed)) {
    auto more = source->Next(&labeled);
    if (!more.ok()) return more.status();
    if (!*more) break;
    if (faults.restart_after_frames > 0 && counts.frames == faults.restart_after_frames) {
      number_offset = 1 - labeled.frame_number;
      ++counts.restarts;
    }
    if (faults.pause_after_frames > 0 && counts.frames == faults.pause_after_frames && faults.pause_s > 0.0) {
      // Commands are still answered during the pause, as a paused Motive would.
      const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(faults.pause_s);
      while (std::chrono::steady_clock::now() < until && !stop.load()) {
        sender.ServeCommands();
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    ++counts.frames;
    frame.frame_number = int32_t(labeled.frame_number + number_offset);
    frame.timestamp_s = double(labeled.frame_number + number_offset) / rate_hz;
    frame.labeled_markers.clear();
    frame.other_markers_m.clear();
    for (size_t i = 0; i < labeled.markers.size(); ++i) {
      const MarkerPoint& p = labeled.markers[i];
      if (!p.valid) continue;
      natnet::LabeledMarker m;
      m.id = kFirstPointCloudId + int32_t(i) + 1;
      m.position_m = (p.position_mm * 1e-3).cast<float>();
      m.size_m = 0.003f;
      m.flags = natnet::kPointCloudSolved | natnet::kUnlabeled;
      m.residual_m = float(std::max(p.residual_mm, 0.0) * 1e-3);
      frame.labeled_markers.push_back(m);
      frame.other_markers_m.push_back(m.position_m);
    }
    frame.mid_exposure_ticks = frame.data_received_ticks = uint64_t(labeled.arrival_time_ns);
    if (roll(faults.garbage)) {
      // A frame-of-data header over random bytes, so the receiver must decode it to reject it.
      datagram.resize(8 + random() % 400);
      for (uint8_t& b : datagram) b = uint8_t(random());
      datagram[0] = uint8_t(natnet::MessageId::kFrameOfData);
      datagram[1] = 0;
      datagram[2] = uint8_t((datagram.size() - 4) & 0xff);
      datagram[3] = uint8_t((datagram.size() - 4) >> 8);
      send_raw(datagram);
      ++counts.garbage;
    }
    bool sent_intact = false;
    if (roll(faults.loss)) {
      ++counts.lost;
      sender.ServeCommands();
    } else if (roll(faults.truncate)) {
      frame.transmit_ticks = uint64_t(capture::SteadyNowNs());
      MIMIC_RETURN_IF_ERROR(natnet::EncodeFrameOfData(frame, sender.version(), &datagram));
      datagram.resize(random() % datagram.size());
      send_raw(datagram);
      ++counts.truncated;
    } else if (roll(faults.reorder) && held.empty()) {
      frame.transmit_ticks = uint64_t(capture::SteadyNowNs());
      MIMIC_RETURN_IF_ERROR(natnet::EncodeFrameOfData(frame, sender.version(), &held));
      continue;
    } else {
      const bool twice = roll(faults.duplicate);
      if (sender.Send(&frame).ok()) {
        ++counts.datagrams;
        sent_intact = true;
      } else {
        ++counts.send_errors;
      }
      if (twice) {
        (void)sender.Send(&frame);
        ++counts.datagrams;
        ++counts.duplicated;
      }
    }
    if (!held.empty()) {
      // Out of order only if a later frame went out intact before it.
      send_raw(held);
      held.clear();
      if (sent_intact) ++counts.reordered;
    }
    if (on_frame) on_frame(counts);
  }
  if (!held.empty()) send_raw(held);
  return counts;
}

}  // namespace mimic::app
