// Drawing the shipped head at 1280x720 offscreen (EGL surfaceless; llvmpipe on a machine without a
// GPU): positions and normals streamed and the head drawn every iteration.
#include <benchmark/benchmark.h>

#include "mimic/face/face_mesh.h"
#include "mimic/viewer/offscreen.h"

namespace mimic::viewer {
namespace {

constexpr int kWidth = 1280;
constexpr int kHeight = 720;

// Draws `state`'s iterations; `read_back` adds resolving and reading the image, as recording a
// video would.
void RenderLoop(benchmark::State& state, bool read_back) {
  auto mesh = face::LoadFaceMesh(std::filesystem::path(MIMIC_ASSET_DIR) / "face/ict/generic_neutral_mesh.obj",
                                 face::IctFaceParts(),
                                 10.0f);
  if (!mesh.ok()) {
    state.SkipWithError(mesh.status().ToString().c_str());
    return;
  }
  auto context = OffscreenContext::Create(kWidth, kHeight);
  if (!context.ok()) {
    state.SkipWithError(context.status().ToString().c_str());
    return;
  }
  auto renderer = FaceRenderer::Create(*mesh);
  if (!renderer.ok()) {
    state.SkipWithError(renderer.status().ToString().c_str());
    return;
  }
  std::vector<Eigen::Vector3f> normals;
  face::ComputeVertexNormals(mesh->rest_positions_mm, mesh->triangles, &normals);
  auto camera =
      Camera::Framing(BoundsOf(mesh->rest_positions_mm), View::kThreeQuarter, float(kWidth) / float(kHeight));
  const FaceFrame frame{.positions_mm = mesh->rest_positions_mm, .normals = normals};
  Image image;
  for (auto _ : state) {
    (*renderer)->Draw(frame, *camera, kWidth, kHeight);
    if (read_back) {
      (*context)->ReadPixels(&image);
      benchmark::DoNotOptimize(image.rgba.data());
    } else {
      (*context)->Finish();
    }
  }
  state.counters["fps"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_RenderFace1280x720(benchmark::State& state) { RenderLoop(state, false); }
void BM_RenderFace1280x720ReadBack(benchmark::State& state) { RenderLoop(state, true); }

BENCHMARK(BM_RenderFace1280x720)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RenderFace1280x720ReadBack)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace mimic::viewer
