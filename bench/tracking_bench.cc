// Offline cleaning and online tracking throughput: frames per second of the whole cleaner (merge,
// two tracking passes, swap check, gap fill, smoothing, head restore) and the per-frame latency
// distribution of the live tracker, on synthetic takes of 106, 300 and 1000 markers with broken
// trajectories, and on the simulated face take (106 markers, 30 s at default faults: about 900
// raw trajectories).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "mimic/app/simulation.h"
#include "mimic/tracking/cleaner.h"
#include "mimic/tracking/online_tracker.h"
#include "support/simulated_takes.h"
#include "support/synthetic_take.h"

namespace mimic::tracking {
namespace {

testing::SyntheticTake TakeWithMarkers(int markers) {
  testing::SyntheticOptions options;
  options.head_markers = 7;
  options.face_markers = markers - 7;
  options.frames = 2400;
  // A larger surface for more markers, so they stay about 20 mm apart as on a face.
  options.cap_radius_mm = 90.0 * std::sqrt(double(markers - 7) / 99.0);
  // Breaks that give about ten raw trajectories per marker, as in the report's takes.
  options.hide_probability = 0.004;
  return testing::MakeSyntheticTake(options);
}

template <typename Take>
void CleanTake(benchmark::State& state, const Take& take) {
  for (auto _ : state) {
    auto result = CleanSession(take.raw, take.marker_template, {});
    if (!result.ok()) {
      state.SkipWithError(result.status().ToString().c_str());
      break;
    }
    benchmark::DoNotOptimize(result->cleaned.Frame(0).data());
  }
  state.counters["frames/s"] = benchmark::Counter(double(take.raw.frame_count()) * double(state.iterations()),
                                                  benchmark::Counter::kIsRate);
  state.counters["raw_trajectories"] = double(take.raw.marker_count());
}

void BM_CleanSyntheticTake(benchmark::State& state) {
  CleanTake(state, TakeWithMarkers(int(state.range(0))));
}
BENCHMARK(BM_CleanSyntheticTake)->Arg(106)->Arg(300)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_CleanSimulatedTake(benchmark::State& state) { CleanTake(state, mimic::testing::DefaultTake()); }
BENCHMARK(BM_CleanSimulatedTake)->Unit(benchmark::kMillisecond);

// Per-frame latency of OnlineTracker::Process over the whole take; p50 and p99 in microseconds.
template <typename Take>
void TrackOnline(benchmark::State& state, const Take& take) {
  std::vector<MarkerFrame> frames(size_t(take.raw.frame_count()));
  for (int64_t f = 0; f < take.raw.frame_count(); ++f) {
    for (const MarkerPoint& p : take.raw.Frame(f)) {
      if (p.valid) frames[size_t(f)].points.push_back(p);
    }
  }
  std::vector<double> micros;
  for (auto _ : state) {
    OnlineTracker tracker(take.marker_template, {});
    for (const MarkerFrame& frame : frames) {
      const auto start = std::chrono::steady_clock::now();
      benchmark::DoNotOptimize(&tracker.Process(frame));
      micros.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
    }
  }
  std::sort(micros.begin(), micros.end());
  state.counters["p50_us"] = micros[micros.size() / 2];
  state.counters["p99_us"] = micros[micros.size() * 99 / 100];
  state.counters["max_us"] = micros.back();
}
void BM_OnlineTrackerFrame(benchmark::State& state) {
  TrackOnline(state, TakeWithMarkers(int(state.range(0))));
}
BENCHMARK(BM_OnlineTrackerFrame)->Arg(106)->Arg(300)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_OnlineTrackerSimulatedTake(benchmark::State& state) {
  TrackOnline(state, mimic::testing::DefaultTake());
}
BENCHMARK(BM_OnlineTrackerSimulatedTake)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mimic::tracking
