// The shipped ICT rig on the shipped head, built once per test binary.
#pragma once

#include <cstdlib>
#include <iostream>

#include "mimic/face/rig.h"
#include "support/ict_head.h"

namespace mimic::testing {

inline std::filesystem::path ShippedIctRigPath() {
  return std::filesystem::path(MIMIC_ASSET_DIR) / "face" / "ict" / "rig.json";
}

inline const face::FaceRig& ShippedIctRig() {
  static const face::FaceRig* rig = [] {
    auto definition = face::ReadRigDefinition(ShippedIctRigPath());
    if (!definition.ok()) {
      std::cerr << definition.status().ToString() << "\n";
      std::abort();
    }
    auto built = face::FaceRig::Build(ShippedIctHead(), definition.value());
    if (!built.ok()) {
      std::cerr << built.status().ToString() << "\n";
      std::abort();
    }
    return new face::FaceRig(std::move(built.value()));
  }();
  return *rig;
}

}  // namespace mimic::testing
