// Loading the shipped head and recomputing its normals, which the renderer does every frame.
#include <benchmark/benchmark.h>

#include "mimic/face/face_mesh.h"

namespace mimic::face {
namespace {

std::filesystem::path Head() {
  return std::filesystem::path(MIMIC_ASSET_DIR) / "face/ict/generic_neutral_mesh.obj";
}

void BM_LoadIctHead(benchmark::State& state) {
  for (auto _ : state) {
    auto mesh = LoadFaceMesh(Head(), IctFaceParts(), 10.0f);
    if (!mesh.ok()) {
      state.SkipWithError(mesh.status().ToString().c_str());
      break;
    }
    benchmark::DoNotOptimize(mesh->rest_positions_mm.data());
  }
}

void BM_VertexNormals(benchmark::State& state) {
  auto mesh = LoadFaceMesh(Head(), IctFaceParts(), 10.0f);
  if (!mesh.ok()) {
    state.SkipWithError(mesh.status().ToString().c_str());
    return;
  }
  std::vector<Eigen::Vector3f> normals;
  for (auto _ : state) {
    ComputeVertexNormals(mesh->rest_positions_mm, mesh->triangles, &normals);
    benchmark::DoNotOptimize(normals.data());
  }
  state.counters["vertices/s"] = benchmark::Counter(
      double(state.iterations()) * double(mesh->rest_positions_mm.size()), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_LoadIctHead)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VertexNormals)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mimic::face
