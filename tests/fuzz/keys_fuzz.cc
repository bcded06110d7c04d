// libFuzzer target for KEYS.json, read against the shipped rig: any text must parse or fail with a
// message naming the source, and a parsed animation must pose the rig validly at any time.
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <string_view>

#include "mimic/face/animation.h"

namespace {

constexpr std::string_view kName = "fuzz-keys.json";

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

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  Rig();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const mimic::face::FaceRig& rig = *Rig().rig;
  const std::string text(reinterpret_cast<const char*>(data), size);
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
