// libFuzzer target for the face's two animation inputs, KEYS.json and POSES.json, each read
// against the shipped rig: any text must parse or fail with a message naming the source. A parsed
// animation must pose the rig validly at any time; a parsed pose library must give valid poses,
// read back what it writes, and speak its poses (one segment each) into valid poses.
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <string_view>

#include "mimic/face/animation.h"
#include "mimic/face/pose_library.h"
#include "mimic/face/speech_animation.h"

namespace {

constexpr std::string_view kName = "fuzz-keys.json";
constexpr std::string_view kPosesName = "fuzz-poses.json";

struct ShippedRig {
  mimic::face::FaceMesh mesh;
  std::unique_ptr<mimic::face::FaceRig> rig;
};

const ShippedRig& Rig() {
  static const ShippedRig* shipped = [] {
    const std::filesystem::path dir = std::filesystem::path(MIMIC_ASSET_DIR) / "face" / "ict";
    auto definition = mimic::face::ReadRigDefinition(dir / "rig.json");
    if (!definition.ok()) {
      std::cerr << definition.status().ToString() << "\n";
      std::abort();
    }
    auto* out = new ShippedRig;
    auto mesh = mimic::face::LoadFaceMesh(
        dir / definition->mesh, mimic::face::IctFaceParts(), definition->unit_to_mm);
    if (!mesh.ok()) std::abort();
    out->mesh = std::move(mesh.value());
    auto rig = mimic::face::FaceRig::Build(out->mesh, definition.value());
    if (!rig.ok()) std::abort();
    out->rig = std::make_unique<mimic::face::FaceRig>(std::move(rig.value()));
    return out;
  }();
  return *shipped;
}

void FuzzPoses(const mimic::face::FaceRig& rig, const std::string& text) {
  using namespace mimic::face;
  auto library = ParsePoseLibrary(text, kPosesName, rig);
  if (!library.ok()) {
    if (library.status().message().rfind(kPosesName, 0) != 0) std::abort();
    return;
  }
  SpeechAnimationOptions options;
  if (!library->styles.empty()) options.emotion = library->styles.front().emotion;
  SpeechTimeline timeline;
  for (const FacePose& face_pose : library->poses) {
    RigPose pose = rig.NeutralPose();
    ApplyFacePose(rig, face_pose, &pose);
    if (!rig.Validate(pose).ok()) std::abort();
    const bool speakable = face_pose.emotion == "neutral" || face_pose.emotion == options.emotion;
    if (speakable && timeline.segments.size() < 8) {
      const double start = 0.1 * double(timeline.segments.size());
      timeline.segments.push_back({start, start + 0.1, face_pose.name});
    }
  }
  if (!ParsePoseLibrary(PoseLibraryJson(*library), kPosesName, rig).ok()) std::abort();
  timeline.duration_s = 0.1 * double(timeline.segments.size()) + 0.1;
  auto animation = SpeechAnimation::Build(rig, *library, timeline, options);
  if (!animation.ok()) std::abort();  // every segment names a pose the library has
  RigPose pose = rig.NeutralPose();
  Eigen::Isometry3f head;
  for (double t = 0.0; t <= timeline.duration_s; t += 0.05) {
    animation->Sample(t, &pose, &head);
    if (!rig.Validate(pose).ok() || !head.matrix().allFinite()) std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  Rig();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const mimic::face::FaceRig& rig = *Rig().rig;
  const std::string text(reinterpret_cast<const char*>(data), size);
  FuzzPoses(rig, text);
  auto keys = mimic::face::ParseKeyedAnimation(text, kName, rig);
  if (!keys.ok()) {
    if (keys.status().message().rfind(kName, 0) != 0) std::abort();
    return 0;
  }
  for (double t : {-1.0, 0.0, 0.5 * keys->duration_s, keys->duration_s, keys->duration_s + 1.0}) {
    mimic::face::RigPose pose = rig.NeutralPose();
    keys->SampleMuscles(t, &pose);
    if (!rig.Validate(pose).ok()) std::abort();
  }
  return 0;
}
