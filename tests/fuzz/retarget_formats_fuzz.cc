// libFuzzer target for the retarget formats read from users: markerset.json, hints.csv and the
// blendshape mapping. Any
// text must parse or fail with a message naming the source; what parses must hold what the
// formats promise (unique non-empty labels, triangles within the mesh, barycentric coordinates
// that are non-negative and sum to one, finite offsets and hint positions, blendshape weights
// within [0, 1] whatever the solved values).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <set>
#include <string_view>

#include "mimic/retarget/blendshape_mapping.h"
#include "mimic/retarget/marker_set.h"
#include "mimic/retarget/marker_set_fit.h"

namespace {

void Check(bool condition, const char* what) {
  if (!condition) {
    std::cerr << "broken promise: " << what << "\n";
    std::abort();
  }
}

// A small mesh for hints given as vertices.
const mimic::face::FaceMesh& TinyMesh() {
  static const mimic::face::FaceMesh* mesh = [] {
    auto* m = new mimic::face::FaceMesh();
    for (int i = 0; i < 16; ++i) m->rest_positions_mm.emplace_back(float(i), float(i * i), 1.0f);
    return m;
  }();
  return *mesh;
}

// Solved values a mapping may name, as the shipped rig's solver has them.
const std::vector<mimic::retarget::ActivationParameter>& Parameters() {
  static const auto* parameters = [] {
    auto* p = new std::vector<mimic::retarget::ActivationParameter>();
    for (const char* name :
         {"jaw", "zygomatic_major_l", "zygomatic_major_l.bulge", "mentalis", "blink_l", "blink_r"})
      p->push_back({mimic::retarget::ActivationParameter::Kind::kContraction, 0, name});
    return p;
  }();
  return *parameters;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  constexpr size_t kTriangles = 1000;
  auto set = mimic::retarget::ParseMarkerSetJson(text, "fuzz-markerset.json", kTriangles);
  if (set.ok()) {
    std::set<std::string> labels;
    for (const auto& m : set->markers) {
      Check(!m.label.empty() && labels.insert(m.label).second, "unique non-empty labels");
      Check(m.triangle < kTriangles, "triangle within the mesh");
      Check(m.barycentric.allFinite() && m.barycentric.minCoeff() >= 0.0f, "non-negative barycentric");
      Check(std::abs(m.barycentric.sum() - 1.0f) < 1e-4f, "barycentric sums to one");
      Check(std::isfinite(m.offset_mm), "finite offset");
    }
  } else {
    Check(set.status().message().starts_with("fuzz-markerset.json"), "errors name the source");
  }
  auto hints = mimic::retarget::ParseHintsCsv(text, "fuzz-hints.csv", TinyMesh());
  if (hints.ok()) {
    std::set<std::string> labels;
    for (const auto& h : *hints) {
      Check(!h.label.empty() && labels.insert(h.label).second, "unique non-empty hint labels");
      Check(h.model_mm.allFinite(), "finite hint positions");
    }
  } else {
    Check(hints.status().message().starts_with("fuzz-hints.csv"), "hint errors name the source");
  }
  auto mapping = mimic::retarget::BlendshapeMapping::Parse(text, "fuzz-mapping.json", Parameters());
  if (mapping.ok()) {
    std::vector<float> weights(mapping->names().size());
    for (double value : {0.0, 1.0, 1e30}) {
      const std::vector<double> values(Parameters().size(), value);
      mapping->Evaluate(values, weights);
      for (float w : weights) Check(w >= 0.0f && w <= 1.0f, "weights within [0, 1]");
    }
  } else {
    Check(mapping.status().message().starts_with("fuzz-mapping.json"), "mapping errors name the source");
  }
  return 0;
}
