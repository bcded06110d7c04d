// How the commands that drive the face report marker errors (DisplacementErrors), as text and JSON.
#pragma once

#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "mimic/retarget/evaluation.h"

namespace mimic::app {

inline nlohmann::json ErrorsJson(const retarget::DisplacementErrors& e) {
  return {{"samples", e.samples},
          {"median_mm", e.median_mm},
          {"p95_mm", e.p95_mm},
          {"max_mm", e.max_mm},
          {"mean_mm", e.mean_mm},
          {"mean_captured_mm", e.mean_captured_mm},
          {"ratio", e.ratio}};
}

inline std::string ErrorsText(const retarget::DisplacementErrors& e) {
  std::ostringstream out;
  out.precision(3);
  out << "median " << e.median_mm << " mm, p95 " << e.p95_mm << " mm, max " << e.max_mm << " mm; mean "
      << e.mean_mm << " mm = " << e.ratio << " of the mean captured displacement " << e.mean_captured_mm
      << " mm (" << e.samples << " samples)";
  return out.str();
}

}  // namespace mimic::app
