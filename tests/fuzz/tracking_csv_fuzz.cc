// libFuzzer target for the tracking formats read from users: template.csv and head.csv. Any text
// must parse or fail with a message naming the source; what parses must hold what the formats
// promise (unique non-empty labels, finite positions, unit quaternions, frames counting from 0).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <set>
#include <string_view>

#include "mimic/tracking/marker_template.h"
#include "mimic/tracking/rigid_transform.h"

namespace {

void Check(bool condition, const char* what) {
  if (!condition) {
    std::cerr << "broken promise: " << what << "\n";
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto marker_template = mimic::tracking::ParseTemplateCsv(text, "fuzz-template.csv");
  if (marker_template.ok()) {
    std::set<std::string> labels;
    for (const auto& m : marker_template->markers) {
      Check(!m.label.empty() && labels.insert(m.label).second, "template labels unique and non-empty");
      Check(m.position_mm.allFinite(), "template positions finite");
    }
  } else {
    Check(marker_template.status().message().find("fuzz-template.csv") != std::string::npos,
          "error names the source");
  }
  auto head = mimic::tracking::ParseHeadCsv(text, "fuzz-head.csv");
  if (head.ok()) {
    Check(head->poses.size() == head->valid.size(), "one validity flag a frame");
    for (size_t f = 0; f < head->size(); ++f) {
      if (!head->valid[f]) continue;
      Check(std::abs(head->poses[f].rotation.norm() - 1.0) < 1e-9, "unit quaternions");
      Check(head->poses[f].translation.allFinite(), "finite translations");
    }
  } else {
    Check(head.status().message().find("fuzz-head.csv") != std::string::npos, "error names the source");
  }
  return 0;
}
