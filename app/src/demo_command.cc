// `mimic demo`: the bundled facial take replayed through the live pipeline. A capture thread
// replays the take at its own rate into two rings: one to the pipeline thread, which reports the
// pipeline's health once a second, and a deep one (over 10 s) to the recorder thread, so disk
// syncs never stall the live path. Later stages (tracking, retargeting, the face) join the
// pipeline thread as they land.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "commands.h"
#include "mimic/capture/c3d_writer.h"
#include "mimic/capture/replay_source.h"
#include "mimic/core/spsc_ring.h"

namespace mimic::app {
namespace {

struct DemoArgs {
  std::string take;
  std::string out = "mimic-demo";
  double speed = 1.0;
};

// Counters the capture thread publishes; the pipeline thread reads them for the health line.
struct CaptureCounters {
  std::atomic<int64_t> delivered{0};
  std::atomic<int64_t> dropped{0};
  std::atomic<int64_t> record_dropped{0};  // the recorder fell 10 s behind: reported loudly
  std::atomic<bool> done{false};
  std::atomic<bool> failed{false};
};

std::string TakeName() {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  char name[64];
  std::strftime(name, sizeof name, "demo-%Y%m%d-%H%M%S.c3d", &local);
  return name;
}

double Percentile(std::vector<double>* values, double q) {
  if (values->empty()) return 0.0;
  const size_t k = std::min(values->size() - 1, size_t(q * double(values->size())));
  std::nth_element(values->begin(), values->begin() + long(k), values->end());
  return (*values)[k];
}

int RunDemo(const DemoArgs& args) {
  const std::filesystem::path take_path =
      args.take.empty() ? AssetDir() / "takes" / "facial-sing.c3d" : std::filesystem::path(args.take);
  capture::ReplayOptions replay_options;
  replay_options.speed = args.speed;
  // Streamed, never loaded whole: a take of any length replays in bounded memory.
  auto source = capture::ReplaySource::Open(take_path, replay_options);
  if (!source.ok()) {
    std::cerr << "mimic demo: " << source.status().ToString() << "\n";
    return 1;
  }
  const Session& layout = source->layout();
  std::printf(
      "mimic demo: replaying %s through the live pipeline: %zu markers, %lld frames at %g Hz (%.1f s)%s\n",
      take_path.string().c_str(),
      layout.marker_count(),
      static_cast<long long>(source->info().frame_count),
      layout.point_rate_hz,
      double(source->info().frame_count) / layout.point_rate_hz,
      layout.analog.channels.empty() ? "" : "; analog channels are not replayed");
  for (const auto& w : source->info().warnings) std::printf("warning: %s\n", w.c_str());
  std::error_code ec;
  std::filesystem::create_directories(args.out, ec);
  const std::filesystem::path record_path = std::filesystem::path(args.out) / TakeName();
  capture::C3dWriteOptions record_options;
  record_options.point_scale = std::max(std::fabs(source->info().point_scale), 0.01);
  Session record_layout = layout.WithoutFrames();
  record_layout.analog = {};  // the replay carries markers only
  auto recorder = capture::C3dStreamWriter::Create(record_path, record_layout, record_options);
  if (!recorder.ok()) {
    std::cerr << "mimic demo: " << recorder.status().ToString() << "\n";
    return 1;
  }

  const size_t markers = source->layout().marker_count();
  LabeledFrame prototype;
  prototype.markers.resize(markers);
  SpscRing<LabeledFrame> ring(256, prototype);
  const double rate_hz = std::max(source->layout().point_rate_hz, 1.0);
  SpscRing<LabeledFrame> record_ring(size_t(rate_hz * 10.0 * std::max(args.speed, 1.0)) + 1, prototype);
  CaptureCounters counters;
  std::string capture_error;
  std::jthread capture([&] {
    LabeledFrame frame = prototype;
    while (true) {
      auto more = source->Next(&frame);
      if (!more.ok()) {
        capture_error = more.status().ToString();
        counters.failed = true;
        break;
      }
      if (!*more) break;
      if (args.speed == 0.0) {
        // As fast as possible: a file can wait for the pipeline, so nothing is dropped.
        while (!ring.TryPush(frame)) std::this_thread::yield();
        while (!record_ring.TryPush(frame)) std::this_thread::yield();
      } else {
        // Live: stages keep up or lose frames; they never stall capture.
        if (!ring.TryPush(frame)) counters.dropped.fetch_add(1, std::memory_order_relaxed);
        if (!record_ring.TryPush(frame)) counters.record_dropped.fetch_add(1, std::memory_order_relaxed);
      }
      counters.delivered.fetch_add(1, std::memory_order_relaxed);
    }
    counters.done = true;
  });

  Status record_status;
  std::jthread record([&] {
    LabeledFrame frame = prototype;
    while (true) {
      if (!record_ring.TryPop(&frame)) {
        if (counters.done && record_ring.size() == 0) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        continue;
      }
      if (record_status.ok()) record_status = recorder->Append(frame);
    }
    if (record_status.ok()) record_status = recorder->Close();
  });

  LabeledFrame frame = prototype;
  MarkerFrame unlabeled;
  unlabeled.points.reserve(markers);
  std::vector<double> latencies_ms;
  // A second's worth of samples at most: the health line never allocates on the pipeline thread.
  latencies_ms.reserve(16384);
  int64_t processed = 0, processed_at_report = 0, points_seen = 0;
  auto last_report = std::chrono::steady_clock::now();
  const auto start = last_report;
  auto report = [&](bool final_line) {
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - last_report).count();
    const double fps = dt > 0 ? double(processed - processed_at_report) / dt : 0.0;
    std::printf(
        "%s t=%6.1fs  frames %6lld  fps %6.1f  latency p50 %.3f ms  p99 %.3f ms  dropped %lld  "
        "ring %zu/%zu  recorder behind %zu, dropped %lld\n",
        final_line ? "total" : "live ",
        std::chrono::duration<double>(now - start).count(),
        static_cast<long long>(processed),
        fps,
        Percentile(&latencies_ms, 0.5),
        Percentile(&latencies_ms, 0.99),
        static_cast<long long>(counters.dropped.load()),
        ring.size(),
        ring.capacity(),
        record_ring.size(),
        static_cast<long long>(counters.record_dropped.load()));
    std::fflush(stdout);
    latencies_ms.clear();
    processed_at_report = processed;
    last_report = now;
  };
  while (true) {
    if (!ring.TryPop(&frame)) {
      if (counters.done && ring.size() == 0) break;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      continue;
    }
    capture::Unlabel(frame, &unlabeled);
    points_seen += int64_t(unlabeled.points.size());
    if (latencies_ms.size() < latencies_ms.capacity()) {
      latencies_ms.push_back(double(capture::SteadyNowNs() - frame.arrival_time_ns) * 1e-6);
    }
    ++processed;
    if (std::chrono::steady_clock::now() - last_report >= std::chrono::seconds(1)) report(false);
  }
  capture.join();
  record.join();
  report(true);
  if (counters.failed) {
    std::cerr << "mimic demo: capture stopped: " << capture_error << "\n";
    return 1;
  }
  if (!record_status.ok() || counters.record_dropped > 0) {
    if (record_status.ok()) record_status = DataLoss("the recorder fell behind and lost frames");
    std::cerr << "mimic demo: recording stopped: " << record_status.ToString() << "\n";
    return 1;
  }
  std::cout << "replayed " << processed << " frames (" << points_seen << " marker observations); recorded "
            << recorder->frames_written() << " frames to " << record_path.string() << "\n";
  return 0;
}

}  // namespace

void AddDemoCommand(CLI::App& cli, int* exit_code) {
  auto* cmd =
      cli.add_subcommand("demo", "Replay the bundled facial take through the live pipeline and record it");
  static DemoArgs args;
  cmd->add_option("--take", args.take, "C3D take to replay instead of the bundled one");
  cmd->add_option("--speed", args.speed, "Playback speed: 1 real time, 0 as fast as possible")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--out", args.out, "Folder for the recording and other output")->capture_default_str();
  cmd->callback([exit_code] { *exit_code = RunDemo(args); });
}

}  // namespace mimic::app
