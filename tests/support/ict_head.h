// The shipped ICT head, loaded once per test binary.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "mimic/face/face_mesh.h"

namespace mimic::testing {

inline std::filesystem::path ShippedIctHeadPath() {
  return std::filesystem::path(MIMIC_ASSET_DIR) / "face" / "ict" / "generic_neutral_mesh.obj";
}

inline const face::FaceMesh& ShippedIctHead() {
  static const face::FaceMesh* mesh = [] {
    auto loaded = face::LoadFaceMesh(ShippedIctHeadPath(), face::IctFaceParts(), 10.0f);
    if (!loaded.ok()) {
      std::cerr << loaded.status().ToString() << "\n";
      std::abort();
    }
    return new face::FaceMesh(std::move(loaded.value()));
  }();
  return *mesh;
}

}  // namespace mimic::testing
