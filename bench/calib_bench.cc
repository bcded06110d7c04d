// Calibration solve times on the synthetic VGA rig of the calib tests (0.2 px noise): the
// board-based extrinsic calibration of 8 cameras from 200 board views of 144 points (the issue's
// budget: 10 s on this machine), and a wand-wave refinement of the same 8 cameras from 1000 wand
// frames. Counters: the solver's seconds, Levenberg-Marquardt iterations over all robust rounds,
// the final reprojection RMS, the observations used and, for the wand, the free-triangulated wand
// length's standard deviation.
#include <benchmark/benchmark.h>

#include <random>

#include "mimic/calib/bundle_adjustment.h"
#include "mimic/calib/wand.h"
#include "support/calib_scene.h"

namespace mimic::calib {
namespace {

void SetCounters(benchmark::State& state, const SolveReport& report) {
  state.counters["solve_s"] = report.seconds;
  state.counters["iterations"] = report.iterations;
  state.counters["rms_px"] = report.rms_px;
  state.counters["observations"] = report.observations;
}

// 120 views in the volume seen by two cameras or more and 10 held close to each camera.
void BM_BundleAdjust8Cameras200Views(benchmark::State& state) {
  const auto truth = testing::RingRig(8);
  const auto scene = testing::MakeBoardScene(truth, {.views = 120, .close_views = 10});
  // The start a per-camera calibration leaves: focal lengths and centres slightly off.
  auto start = truth;
  for (size_t i = 0; i < start.size(); ++i) {
    start[i].intrinsics.fx *= i % 2 ? 0.99 : 1.01;
    start[i].intrinsics.cy += 2.0;
  }
  for (auto _ : state) {
    const auto result = CalibrateExtrinsics(start, scene.views, {});
    if (!result.ok()) {
      state.SkipWithError(result.status().ToString().c_str());
      break;
    }
    SetCounters(state, result->report);
  }
  state.counters["views"] = double(scene.target_to_world.size());
}
BENCHMARK(BM_BundleAdjust8Cameras200Views)->Unit(benchmark::kMillisecond);

void BM_WandRefine8Cameras1000Frames(benchmark::State& state) {
  const auto truth = testing::RingRig(8);
  const auto sightings = testing::MakeWandWave(truth, {.frames = 1000});
  // A board calibration's errors: every camera but the gauge turned 0.2 degrees and shifted 3 mm.
  std::mt19937_64 rng(8);
  auto start = truth;
  for (size_t i = 1; i < start.size(); ++i) {
    Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
    delta.linear() = Eigen::AngleAxisd(0.2 * std::numbers::pi / 180.0,
                                       testing::Jitter(Eigen::Vector3d::UnitX(), 0.0, 180.0, rng))
                         .toRotationMatrix();
    delta.translation() = 3.0 * testing::Jitter(Eigen::Vector3d::UnitY(), 0.0, 180.0, rng);
    start[i].world_to_camera = delta * start[i].world_to_camera;
  }
  for (auto _ : state) {
    const auto result = RefineWithWand(start, sightings, {});
    if (!result.ok()) {
      state.SkipWithError(result.status().ToString().c_str());
      break;
    }
    SetCounters(state, result->report.solve);
    state.counters["wand_sd_mm"] = result->report.length_sd_mm;
    state.counters["frames"] = result->report.frames_used;
  }
}
BENCHMARK(BM_WandRefine8Cameras1000Frames)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mimic::calib
