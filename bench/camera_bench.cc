// mimic's own cameras per frame set: blobs in 4 x 640x480 images and the triangulation of 106 face
// markers (the budget: 4 ms for both, 120 Hz real time), tracked and from scratch, and the
// synthetic rig's rendering that the tests and a camera-less live run depend on.
#include <benchmark/benchmark.h>

#include <cmath>

#include "mimic/capture/blob_detector.h"
#include "mimic/capture/synthetic_cameras.h"
#include "mimic/capture/triangulation.h"
#include "support/face_camera_rig.h"

namespace mimic::capture {
namespace {

constexpr int kSets = 60;

// 106 markers on a face-sized cap a metre from four cameras in an arc before it, turning.
SyntheticRigOptions FaceRig() {
  SyntheticRigOptions o;
  o.cameras = mimic::testing::FaceCameraArc(4, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  o.image.marker_diameter_mm = 4.0;
  o.sets = kSets;
  o.image.noise_sigma_dn = 2.0;
  o.markers = [](int64_t time_ns, std::vector<Eigen::Vector3d>* out) {
    const double t = double(time_ns) * 1e-9;
    const Eigen::Matrix3d turn =
        Eigen::AngleAxisd(0.3 * std::sin(2.0 * t), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    out->clear();
    for (int row = 0; row < 11 && out->size() < 106; ++row) {
      for (int col = 0; col < 10 && out->size() < 106; ++col) {
        const double y = (col - 4.5) * 18.0 + (row % 2) * 9.0, z = (row - 5.0) * 20.0;
        out->push_back(turn * Eigen::Vector3d(90.0 - y * y / 300.0 - z * z / 500.0, y, z));
      }
    }
  };
  return o;
}

const std::vector<CameraFrameSet>& RenderedSets() {
  static const std::vector<CameraFrameSet> sets = [] {
    auto rig = SyntheticCameraRig::Create(FaceRig()).value();
    std::vector<CameraFrameSet> out(kSets);
    for (CameraFrameSet& set : out) (void)rig->Next(&set, 0);
    return out;
  }();
  return sets;
}

void BlobsAndTriangulation(benchmark::State& state, bool tracked) {
  const std::vector<CameraFrameSet>& sets = RenderedSets();
  auto triangulator = MultiViewTriangulator::Create(FaceRig().cameras).value();
  std::vector<BlobDetector> detectors(4);
  std::vector<CameraBlobs> blobs(4);
  const ReflectionMask no_mask;
  MarkerFrame out;
  size_t i = 0;
  int64_t points = 0, frames = 0;
  for (auto _ : state) {
    const CameraFrameSet& set = sets[i++ % sets.size()];
    if (!tracked || i % sets.size() == 1) triangulator.Reset();  // the take restarts: no jump
    for (size_t c = 0; c < 4; ++c) {
      blobs[c].valid = set.images[c].valid;
      (void)detectors[c].Detect(set.images[c], no_mask, &blobs[c].blobs);
    }
    (void)triangulator.Triangulate(blobs, set.exposure_ns, &out);
    points += int64_t(out.points.size());
    ++frames;
  }
  state.counters["points"] = double(points) / double(std::max<int64_t>(1, frames));
}

void BM_CameraSetTracked(benchmark::State& state) { BlobsAndTriangulation(state, true); }
void BM_CameraSetFromScratch(benchmark::State& state) { BlobsAndTriangulation(state, false); }
BENCHMARK(BM_CameraSetTracked)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CameraSetFromScratch)->Unit(benchmark::kMillisecond);

void BM_BlobsOneImage(benchmark::State& state) {
  const CameraImage& image = RenderedSets()[0].images[0];
  BlobDetector detector;
  std::vector<Blob> blobs;
  for (auto _ : state) (void)detector.Detect(image, {}, &blobs);
  state.counters["blobs"] = double(blobs.size());
}
BENCHMARK(BM_BlobsOneImage)->Unit(benchmark::kMicrosecond);

void BM_SyntheticRigRenderSet(benchmark::State& state) {
  SyntheticRigOptions options = FaceRig();
  options.sets = 0;
  auto rig = SyntheticCameraRig::Create(options).value();
  CameraFrameSet set;
  for (auto _ : state) (void)rig->Next(&set, 0);
}
BENCHMARK(BM_SyntheticRigRenderSet)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mimic::capture
