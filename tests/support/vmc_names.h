// Blendshape names a VMC receiver knows, for the VMC tests and benchmark: Apple ARKit's 52
// (ARFaceAnchor.BlendShapeLocation, the "PerfectSync" convention of detailed VRM faces) and the 17
// VRM 0.x presets as VMC sends them (UniVRM's BlendShapePreset names, case-exact).
#pragma once

#include <string>
#include <vector>

#include "mimic/retarget/blendshape_mapping.h"

namespace mimic::testing {

inline std::vector<std::string> ArkitBlendNames() { return retarget::ArkitBlendshapeNames(); }

inline std::vector<std::string> Vrm0PresetNames() {
  return {"Neutral",
          "A",
          "I",
          "U",
          "E",
          "O",
          "Blink",
          "Joy",
          "Angry",
          "Sorrow",
          "Fun",
          "LookUp",
          "LookDown",
          "LookLeft",
          "LookRight",
          "Blink_L",
          "Blink_R"};
}

// Both lists, ARKit first: a frame of 69 values.
inline std::vector<std::string> ArkitAndVrm0Names() {
  std::vector<std::string> names = ArkitBlendNames();
  for (std::string& name : Vrm0PresetNames()) names.push_back(std::move(name));
  return names;
}

}  // namespace mimic::testing
