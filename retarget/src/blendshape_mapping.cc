#include "mimic/retarget/blendshape_mapping.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <unordered_map>

#include "mimic/core/json_text.h"
#include "mimic/core/text_file.h"

namespace mimic::retarget {

const std::vector<std::string>& ArkitBlendshapeNames() {
  static const std::vector<std::string> names = {
      "eyeBlinkLeft",      "eyeLookDownLeft",    "eyeLookInLeft",
      "eyeLookOutLeft",    "eyeLookUpLeft",      "eyeSquintLeft",
      "eyeWideLeft",       "eyeBlinkRight",      "eyeLookDownRight",
      "eyeLookInRight",    "eyeLookOutRight",    "eyeLookUpRight",
      "eyeSquintRight",    "eyeWideRight",       "jawForward",
      "jawLeft",           "jawRight",           "jawOpen",
      "mouthClose",        "mouthFunnel",        "mouthPucker",
      "mouthLeft",         "mouthRight",         "mouthSmileLeft",
      "mouthSmileRight",   "mouthFrownLeft",     "mouthFrownRight",
      "mouthDimpleLeft",   "mouthDimpleRight",   "mouthStretchLeft",
      "mouthStretchRight", "mouthRollLower",     "mouthRollUpper",
      "mouthShrugLower",   "mouthShrugUpper",    "mouthPressLeft",
      "mouthPressRight",   "mouthLowerDownLeft", "mouthLowerDownRight",
      "mouthUpperUpLeft",  "mouthUpperUpRight",  "browDownLeft",
      "browDownRight",     "browInnerUp",        "browOuterUpLeft",
      "browOuterUpRight",  "cheekPuff",          "cheekSquintLeft",
      "cheekSquintRight",  "noseSneerLeft",      "noseSneerRight",
      "tongueOut"};
  return names;
}

Result<BlendshapeMapping> BlendshapeMapping::Parse(std::string_view text,
                                                   std::string_view source,
                                                   const std::vector<ActivationParameter>& parameters) {
  using nlohmann::json;
  const std::string path(source);
  auto parsed = ParseJsonText(text, source);
  if (!parsed.ok()) return parsed.status();
  json doc = std::move(*parsed);
  if (!doc.is_object() || !doc.contains("format") || doc["format"] != "mimic-blendshapes")
    return InvalidArgument(path +
                           ": not a mimic blendshape mapping (needs \"format\": \"mimic-blendshapes\")");
  if (!doc.contains("blendshapes") || !doc["blendshapes"].is_array())
    return InvalidArgument(path + ".blendshapes: must be a list of {\"name\", \"from\"}");

  std::unordered_map<std::string, uint32_t> parameter_index, output_index;
  for (size_t k = 0; k < parameters.size(); ++k) parameter_index[parameters[k].name] = uint32_t(k);
  BlendshapeMapping mapping;
  const json& list = doc["blendshapes"];
  for (size_t i = 0; i < list.size(); ++i) {
    const json& entry = list[i];
    const std::string at = path + ".blendshapes[" + std::to_string(i) + "]";
    if (!entry.is_object() || !entry.contains("name") || !entry["name"].is_string() || entry["name"] == "")
      return InvalidArgument(at + ".name: must be a non-empty string");
    const std::string name = entry["name"];
    if (output_index.count(name)) return InvalidArgument(at + ".name: '" + name + "' is defined twice");
    mapping.term_begin_.push_back(uint32_t(mapping.terms_.size()));
    if (entry.contains("from")) {
      const json& from = entry["from"];
      if (!from.is_object()) return InvalidArgument(at + ".from: must be an object of source -> weight");
      for (const auto& [what, weight] : from.items()) {
        const std::string where = at + ".from." + what;
        if (!weight.is_number() || !std::isfinite(weight.get<double>()))
          return InvalidArgument(where + ": the weight must be a finite number");
        Term term;
        term.weight = weight.get<float>();
        if (auto p = parameter_index.find(what); p != parameter_index.end()) {
          term.source = p->second;
        } else if (auto o = output_index.find(what); o != output_index.end()) {
          term.from_output = true;
          term.source = o->second;
        } else {
          return InvalidArgument(where + ": '" + what +
                                 "' is neither a solved value (a driving muscle, MUSCLE.bulge, jaw, blink_l, "
                                 "blink_r) nor a blendshape defined earlier in the list");
        }
        mapping.terms_.push_back(term);
      }
    }
    output_index[name] = uint32_t(mapping.names_.size());
    mapping.names_.push_back(name);
  }
  mapping.term_begin_.push_back(uint32_t(mapping.terms_.size()));
  return mapping;
}

Result<BlendshapeMapping> BlendshapeMapping::Read(const std::filesystem::path& path,
                                                  const std::vector<ActivationParameter>& parameters) {
  auto text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return Parse(*text, path.string(), parameters);
}

void BlendshapeMapping::Evaluate(std::span<const double> values, std::span<float> weights) const {
  for (size_t i = 0; i < names_.size(); ++i) {
    float sum = 0.0f;
    for (uint32_t t = term_begin_[i]; t < term_begin_[i + 1]; ++t) {
      const Term& term = terms_[t];
      sum += term.weight * (term.from_output ? weights[term.source] : float(values[term.source]));
    }
    weights[i] = sum > 0.0f ? std::min(sum, 1.0f) : 0.0f;  // NaN (inf - inf) too gives 0
  }
}

}  // namespace mimic::retarget
