// Retargeting cost per frame, single core: Retargeter::Drive for the shipped layout (99 face and 7
// head markers) on the full 26,719-vertex head (head pose, fill, the projection onto the muscles,
// the skin fit, jaw and blinks, the rig's skin map and its other parts, the virtual markers);
// face_bench's BM_CopyHeadVertexBuffer, in the same run, is the floor of touching every vertex
// once. Also the one-off set-up (marker mesh, morph, rig rebuild) and the marker set fit, and the
// activation solve per frame (what VMC output costs the live pipeline), with its iterations.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>

#include "mimic/retarget/activation_solver.h"
#include "mimic/retarget/marker_set_fit.h"
#include "mimic/retarget/retargeter.h"
#include "support/retarget_fixtures.h"

namespace mimic::retarget {
namespace {

const app::SimulatedCapture& Take() {
  static const auto* take = new app::SimulatedCapture(testing::SimulateActor(10.0, 7));
  return *take;
}

// The take's retargeter; null, with the benchmark skipped, when it cannot be made.
std::unique_ptr<Retargeter> TakeRetargeter(benchmark::State& state) {
  auto created = Retargeter::Create(
      testing::ShippedIctRig(), testing::ShippedLayoutMarkerSet(), Take().marker_template, {});
  if (!created.ok()) {
    state.SkipWithError(created.status().ToString().c_str());
    return nullptr;
  }
  return std::move(created.value());
}

void BM_RetargetFrame(benchmark::State& state) {
  const app::SimulatedCapture& take = Take();
  const auto created = TakeRetargeter(state);
  if (!created) return;
  Retargeter& r = *created;
  const Session& truth = take.truth;
  const size_t n = truth.marker_count();
  std::vector<std::vector<Eigen::Vector3d>> frames(size_t(truth.frame_count()),
                                                   std::vector<Eigen::Vector3d>(n));
  for (int64_t f = 0; f < truth.frame_count(); ++f) {
    for (size_t m = 0; m < n; ++m) frames[size_t(f)][m] = truth.At(f, m).position_mm;
  }
  const std::vector<uint8_t> valid(n, 1);
  DrivenFrame driven;
  std::vector<double> micros;
  size_t f = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    r.Drive(frames[f], valid, &driven);
    benchmark::DoNotOptimize(driven.state.positions_mm.data());
    micros.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
    f = (f + 1) % frames.size();
  }
  std::sort(micros.begin(), micros.end());
  state.counters["p50_us"] = micros[micros.size() / 2];
  state.counters["p99_us"] = micros[micros.size() * 99 / 100];
  state.counters["vertices"] = double(driven.state.positions_mm.size());
}
BENCHMARK(BM_RetargetFrame)->Unit(benchmark::kMicrosecond);

void BM_ActivationSolveFrame(benchmark::State& state) {
  const app::SimulatedCapture& take = Take();
  const auto created = TakeRetargeter(state);
  if (!created) return;
  Retargeter& r = *created;
  auto solver = ActivationSolver::Create(r, {});
  if (!solver.ok()) {
    state.SkipWithError(solver.status().ToString().c_str());
    return;
  }
  const Session& raw = take.truth;
  const size_t n = raw.marker_count();
  std::vector<StabilizedFrame> frames(size_t(raw.frame_count()));
  std::vector<Eigen::Vector3d> points(n);
  const std::vector<uint8_t> valid(n, 1);
  for (int64_t f = 0; f < raw.frame_count(); ++f) {
    for (size_t m = 0; m < n; ++m) points[m] = raw.At(f, m).position_mm;
    r.Stabilize(points, valid, &frames[size_t(f)]);
  }
  ActivationFrame solved;
  std::vector<double> micros;
  int64_t iterations = 0, max_iterations = 0;
  size_t f = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    (*solver)->Solve(frames[f], &solved);
    benchmark::DoNotOptimize(solved.values.data());
    micros.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
    iterations += solved.iterations;
    max_iterations = std::max<int64_t>(max_iterations, solved.iterations);
    f = (f + 1) % frames.size();
  }
  std::sort(micros.begin(), micros.end());
  state.counters["p50_us"] = micros[micros.size() / 2];
  state.counters["p99_us"] = micros[micros.size() * 99 / 100];
  state.counters["iterations"] = double(iterations) / double(micros.size());
  state.counters["max_iterations"] = double(max_iterations);
  state.counters["values"] = double((*solver)->parameters().size());
  state.counters["markers"] = double((*solver)->markers().size());
}
BENCHMARK(BM_ActivationSolveFrame)->Unit(benchmark::kMicrosecond);

void BM_RetargetSetUp(benchmark::State& state) {
  const app::SimulatedCapture& take = Take();
  for (auto _ : state) {
    auto created = Retargeter::Create(
        testing::ShippedIctRig(), testing::ShippedLayoutMarkerSet(), take.marker_template, {});
    benchmark::DoNotOptimize(created.ok());
  }
}
BENCHMARK(BM_RetargetSetUp)->Unit(benchmark::kMillisecond);

void BM_MarkerSetFit(benchmark::State& state) {
  const app::SimulatedCapture& take = Take();
  for (auto _ : state) {
    auto fit = FitMarkerSet(testing::ShippedIctRig().mesh(), take.marker_template, {}, {});
    benchmark::DoNotOptimize(fit.ok());
  }
}
BENCHMARK(BM_MarkerSetFit)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mimic::retarget
