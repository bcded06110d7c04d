// Engine blendshape weights from solved activations: ARKit's 52 and the VRM presets, each the
// clamped weighted sum of solved values or of blendshapes defined before it. The mapping is data
// (the shipped `assets/face/arkit-mapping.json`, FACS-based; docs/engine-output.md), so a studio
// can retune it for its avatars without a rebuild.
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/retarget/activation_solver.h"

namespace mimic::retarget {

// The 52 ARKit blendshape names, case-exact, in Apple's documentation order.
const std::vector<std::string>& ArkitBlendshapeNames();

class BlendshapeMapping {
 public:
  // `parameters`: the solver's, which the terms may name (e.g. "zygomatic_major_l",
  // "orbicularis_oris_outer.bulge", "jaw", "blink_l"). Errors name the source and the field.
  static Result<BlendshapeMapping> Parse(std::string_view json_text,
                                         std::string_view source,
                                         const std::vector<ActivationParameter>& parameters);
  static Result<BlendshapeMapping> Read(const std::filesystem::path& path,
                                        const std::vector<ActivationParameter>& parameters);

  // Every output, in the file's order: what a VMC frame sends.
  const std::vector<std::string>& names() const { return names_; }
  // `values`: one per parameter (ActivationFrame::values); `weights`: one per name, in [0, 1].
  void Evaluate(std::span<const double> values, std::span<float> weights) const;

 private:
  struct Term {
    bool from_output = false;  // an earlier blendshape rather than a solved value
    uint32_t source = 0;
    float weight = 0.0f;
  };
  std::vector<std::string> names_;
  std::vector<uint32_t> term_begin_;  // per name, into terms_; one past the end last
  std::vector<Term> terms_;
};

}  // namespace mimic::retarget
