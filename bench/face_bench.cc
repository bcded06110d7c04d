// Loading the shipped head, building its rig, and what runs every frame: one rig evaluation
// (muscle propagation, skin, lids, eyes, jaw, tongue) beside a plain copy of the same vertex
// buffer, the memory-bound floor, and the normals the renderer recomputes.
#include <benchmark/benchmark.h>

#include <algorithm>

#include "mimic/face/face_mesh.h"
#include "mimic/face/rig.h"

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

const FaceMesh& Mesh() {
  static const FaceMesh mesh = LoadFaceMesh(Head(), IctFaceParts(), 10.0f).value();
  return mesh;
}

Result<FaceRig> BuildRig() {
  auto definition = ReadRigDefinition(std::filesystem::path(MIMIC_ASSET_DIR) / "face/ict/rig.json");
  if (!definition.ok()) return definition.status();
  return FaceRig::Build(Mesh(), definition.value());
}

void BM_BuildIctRig(benchmark::State& state) {
  for (auto _ : state) {
    auto rig = BuildRig();
    if (!rig.ok()) {
      state.SkipWithError(rig.status().ToString().c_str());
      break;
    }
    benchmark::DoNotOptimize(rig->skin_attachments().data());
  }
}

void BM_CopyHeadVertexBuffer(benchmark::State& state) {
  const auto& rest = Mesh().rest_positions_mm;
  std::vector<Eigen::Vector3f> out(rest.size());
  for (auto _ : state) {
    std::copy(rest.begin(), rest.end(), out.begin());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.counters["vertices"] = double(rest.size());
}

// A busy speech frame: both smiles, the jaw, the lip ring, a brow, a half blink, a gaze and a
// tongue pose, so every stage of the evaluation runs.
void BM_EvaluateIctRig(benchmark::State& state) {
  auto rig = BuildRig();
  if (!rig.ok()) {
    state.SkipWithError(rig.status().ToString().c_str());
    return;
  }
  RigPose pose = rig->NeutralPose();
  for (const char* name :
       {"zygomatic_major_l", "zygomatic_major_r", "orbicularis_oris_outer", "inner_frontalis_l"}) {
    pose.muscles[rig->FindMuscle(name).value()].contraction = 0.6f;
  }
  pose.muscles[0].contraction = 0.4f;
  pose.blink_l = pose.blink_r = 0.5f;
  pose.gaze_target_mm = Eigen::Vector3f(100.0f, 40.0f, 600.0f);
  pose.tongue = rig->definition().tongue.visemes.at("L-N");
  RigState rig_state;
  for (auto _ : state) {
    rig->Evaluate(pose, &rig_state);
    benchmark::DoNotOptimize(rig_state.positions_mm.data());
  }
  state.counters["vertices"] = double(rig_state.positions_mm.size());
  state.counters["skin_attachments"] = double(rig->skin_attachments().size());
}

BENCHMARK(BM_LoadIctHead)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BuildIctRig)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CopyHeadVertexBuffer)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_EvaluateIctRig)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_VertexNormals)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mimic::face
