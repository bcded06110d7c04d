#include "mimic/core/json_text.h"

#include <string>

namespace mimic {

Result<nlohmann::json> ParseJsonText(std::string_view text, std::string_view source, StatusCode code) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    return Status(
        code, std::string(source) + ": not valid JSON at byte " + std::to_string(e.byte) + ": " + e.what());
  } catch (const nlohmann::json::exception& e) {
    // A number beyond double's range is an out_of_range error, not a parse_error.
    return Status(code, std::string(source) + ": not valid JSON: " + e.what());
  }
}

}  // namespace mimic
