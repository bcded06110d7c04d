// Finding the calibration board in one 640 x 480 camera image (the 6 x 6 board of 30 mm tags at
// 500 mm, tilted 30 degrees, 0.8 px blur and 2 grey levels of noise): libapriltag alone, and with
// the edge refinement the detector uses by default. Counters: tags found and the corners' RMS
// error against the truth (px).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include "calib/board_views.h"
#include "mimic/calib/tag_detector.h"

namespace mimic::calib {
namespace {

void BM_TagDetect640x480(benchmark::State& state) {
  const BoardOptions board;
  auto rendered = RenderBoard(board, 3.6);
  const board_views::SyntheticView view =
      board_views::WarpBoard(*rendered, board_views::BoardPose(board, 500.0, 30.0, 10.0, 20.0), {});
  TagDetectorOptions options;
  options.refine_edges = state.range(0) != 0;
  auto detector = TagDetector::Create(board, options);
  if (!detector.ok()) {
    state.SkipWithError(detector.status().ToString().c_str());
    return;
  }
  for (auto _ : state) {
    auto detection = detector->Detect(view.view(), "bench");
    if (!detection.ok()) {
      state.SkipWithError(detection.status().ToString().c_str());
      break;
    }
    double sum = 0.0;
    for (size_t i = 0; i < detection->point_ids.size(); ++i) {
      sum += (detection->pixels[i] - view.truth[size_t(detection->point_ids[i])]).squaredNorm();
    }
    state.counters["tags"] = double(detection->tag_ids.size());
    state.counters["rms_px"] = std::sqrt(sum / double(std::max<size_t>(1, detection->point_ids.size())));
  }
}
BENCHMARK(BM_TagDetect640x480)->ArgName("refine_edges")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mimic::calib
