// The VMC sender's cost per frame with the 52 ARKit and 17 VRM 0.x names (three datagrams) to a
// loopback receiver whose thread drains its socket, as a receiving app would: on loopback the
// sending call itself delivers each datagram into that socket, so this is the whole send. A socket
// nobody reads would measure less, the kernel dropping datagrams at a full buffer. Budget: 50 us a
// frame. Counters: datagrams received per frame (3 when none was lost) and failed frames.
#include <benchmark/benchmark.h>
#include <poll.h>
#include <sys/socket.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "mimic/capture/udp.h"
#include "mimic/capture/vmc.h"
#include "support/vmc_names.h"

namespace mimic::capture {
namespace {

constexpr uint64_t kDatagramsPerFrame = 3;  // 69 names take about 3.4 kB

void BM_VmcSend(benchmark::State& state) {
  UdpSocketOptions options;
  options.receive_buffer_bytes = 8 << 20;
  auto receiver = UdpSocket::Bind("127.0.0.1", 0, options);
  if (!receiver.ok()) return state.SkipWithError(receiver.status().ToString().c_str());
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> received{0};
  // Drains with one recv per datagram, waiting only when the queue is empty, so that it keeps up.
  std::thread drain([&] {
    std::vector<uint8_t> buffer(65536);
    pollfd waiting{receiver->fd(), POLLIN, 0};
    while (!stop.load(std::memory_order_relaxed)) {
      if (::poll(&waiting, 1, 10) <= 0) continue;
      while (::recv(receiver->fd(), buffer.data(), buffer.size(), MSG_DONTWAIT) > 0) {
        received.fetch_add(1, std::memory_order_relaxed);
      }
    }
  });

  const std::vector<std::string> names = mimic::testing::ArkitAndVrm0Names();
  auto sender = VmcSender::Create("udp://127.0.0.1:" + std::to_string(receiver->local_port()), names);
  if (!sender.ok()) {
    stop = true;
    drain.join();
    return state.SkipWithError(sender.status().ToString().c_str());
  }
  std::vector<float> values(names.size());
  for (size_t i = 0; i < values.size(); ++i) values[i] = float(i % 10) / 10.0f;
  VmcHeadPose head;
  head.rotation = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY());
  head.translation_mm = {3.0, -2.0, 5.0};
  int64_t frame = 0;
  for (auto _ : state) {
    (*sender)->Send(double(frame) / 120.0, values, head);
    ++frame;
  }

  // Let the receiver catch up before counting what arrived.
  const uint64_t sent = (*sender)->frames_sent();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(500);
  while (received.load() < kDatagramsPerFrame * sent && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  stop = true;
  drain.join();
  state.counters["datagrams_received_per_frame"] =
      double(received.load()) / double(std::max<int64_t>(frame, 1));
  state.counters["send_failures"] = double((*sender)->send_failures());
}
BENCHMARK(BM_VmcSend)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace mimic::capture
