// JSON that users write (rig.json, KEYS.json, markerset.json, blendshape mappings), parsed with
// one wording of the error: "<source>: not valid JSON at byte N: <what the parser saw>".
#pragma once

#include <nlohmann/json.hpp>
#include <string_view>

#include "mimic/core/status.h"

namespace mimic {

// Numbers beyond double's range (1e400) fail too, as "<source>: not valid JSON: ...". Errors carry
// `code`.
Result<nlohmann::json> ParseJsonText(std::string_view text,
                                     std::string_view source,
                                     StatusCode code = StatusCode::kInvalidArgument);

}  // namespace mimic
