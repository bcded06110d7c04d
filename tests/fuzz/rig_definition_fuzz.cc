// libFuzzer target for the rig definition parser: any text must parse or fail with a message
// naming the source, and a parsed definition must hold what FaceRig::Build relies on without
// checking again. No mesh is loaded: the parser is the part that takes outside input.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "mimic/face/rig_definition.h"

namespace {

constexpr std::string_view kName = "fuzz-rig.json";

void Check(bool condition) {
  if (!condition) std::abort();
}

void CheckMuscle(const mimic::face::RigDefinition& rig, const mimic::face::MuscleDefinition& m) {
  Check(m.skin_points_mm.size() >= 2);
  for (const auto& row : m.skin_points_mm) Check(row.size() >= 2 && row.size() == m.skin_points_mm[0].size());
  Check(m.subdivisions >= 0 && m.subdivisions <= 3);
  Check(m.influence_mm > 0.0f);
  Check(m.contraction.row_weights.empty() || m.contraction.row_weights.size() == m.skin_points_mm.size());
  for (const auto& c : m.connections) Check(c != m.name && rig.FindMuscle(c) != nullptr);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto rig = mimic::face::ParseRigDefinition(text, kName);
  if (!rig.ok()) {
    Check(rig.status().message().starts_with(std::string(kName)));
    return 0;
  }
  CheckMuscle(rig.value(), rig->jaw.muscle);
  for (const auto& m : rig->muscles) CheckMuscle(rig.value(), m);
  Check(!rig->skin_parts.empty());
  Check(rig->smoothing_passes >= 0 && rig->smoothing_passes <= 50);
  const auto& line = rig->lips.line_xy_mm;
  Check(line.size() >= 2);
  for (size_t i = 1; i < line.size(); ++i) Check(line[i].x() > line[i - 1].x());
  return 0;
}
