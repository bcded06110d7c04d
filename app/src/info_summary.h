// The summary `mimic info` prints, shared with `mimic demo`.
#pragma once

#include <nlohmann/json.hpp>

#include "mimic/capture/c3d_reader.h"

namespace mimic::app {

nlohmann::json SummarizeTake(const capture::C3dTake& take);
void PrintTakeSummary(const capture::C3dTake& take);

}  // namespace mimic::app
