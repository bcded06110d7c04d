// The shipped marker layout and simulated takes on the shipped rig, made once per test binary.
#pragma once

#include <cstdlib>
#include <iostream>

#include "mimic/app/simulation.h"
#include "support/ict_rig.h"

namespace mimic::testing {

inline const app::MarkerLayout& ShippedLayout() {
  static const app::MarkerLayout* layout = [] {
    auto read =
        app::ReadMarkerLayoutCsv(std::filesystem::path(MIMIC_ASSET_DIR) / "face" / "ict" / "markers.csv",
                                 ShippedIctRig().mesh().rest_positions_mm.size());
    if (!read.ok()) {
      std::cerr << read.status().ToString() << "\n";
      std::abort();
    }
    return new app::MarkerLayout(std::move(read.value()));
  }();
  return *layout;
}

inline app::SimulatedCapture Simulate(double seconds, uint64_t seed, app::FaultLevel faults) {
  app::SimulationOptions options;
  options.seconds = seconds;
  options.seed = seed;
  options.faults = faults;
  auto capture = app::SimulateCapture(ShippedIctRig(), ShippedLayout(), options);
  if (!capture.ok()) {
    std::cerr << capture.status().ToString() << "\n";
    std::abort();
  }
  return std::move(capture.value());
}

// The 30 s takes most tests read.
inline const app::SimulatedCapture& DefaultTake() {
  static const auto* take = new app::SimulatedCapture(Simulate(30.0, 1, app::FaultLevel::kDefault));
  return *take;
}
inline const app::SimulatedCapture& HeavyTake() {
  static const auto* take = new app::SimulatedCapture(Simulate(30.0, 1, app::FaultLevel::kHeavy));
  return *take;
}

}  // namespace mimic::testing
