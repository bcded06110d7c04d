#include "mimic/face/pose_library.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "mimic/core/json_text.h"
#include "mimic/core/text_file.h"

namespace mimic::face {
namespace {

using json = nlohmann::json;

std::string EmotionList() {
  std::string list = "neutral";
  for (std::string_view e : kEmotions) list += ", " + std::string(e);
  return list;
}

Status ReadActivations(const json& object,
                       const std::string& where,
                       const FaceRig& rig,
                       std::map<std::string, float>* out) {
  if (!object.is_object()) return InvalidArgument(where + ": must be an object of muscle name -> 0..1");
  for (const auto& [name, value] : object.items()) {
    const std::vector<uint32_t> muscles = rig.FindMuscles(name);
    if (muscles.empty())
      return InvalidArgument(where + "." + name + ": the rig has no muscle '" + name + "'");
    for (uint32_t m : muscles) {
      if (!rig.muscles()[m].driving)
        return InvalidArgument(where + "." + name + ": '" + name + "' is not a driving muscle");
    }
    if (!value.is_number() || !(value.get<double>() >= 0.0 && value.get<double>() <= 1.0)) {
      return InvalidArgument(where + "." + name + ": must be a number within [0, 1]");
    }
    (*out)[name] = value.get<float>();
  }
  return Status::Ok();
}

Result<Eigen::Vector3f> ReadVector(const json& value, const std::string& where) {
  if (!value.is_array() || value.size() != 3 ||
      !std::all_of(value.begin(), value.end(), [](const json& v) { return v.is_number(); })) {
    return InvalidArgument(where + ": must be [x, y, z]");
  }
  Eigen::Vector3f v(value[0].get<float>(), value[1].get<float>(), value[2].get<float>());
  if (!v.allFinite()) return InvalidArgument(where + ": must be finite");
  return v;
}

Result<float> ReadPositive(const json& object, const char* key, float fallback, const std::string& where) {
  if (!object.contains(key)) return fallback;
  const json& value = object[key];
  if (!value.is_number() || !(value.get<double>() > 0.0 && value.get<double>() <= 100.0)) {
    return InvalidArgument(where + "." + key + ": must be a number within (0, 100]");
  }
  return value.get<float>();
}

Result<FacePose> ReadPose(const json& object, const std::string& where, const FaceRig& rig) {
  if (!object.is_object()) return InvalidArgument(where + ": must be an object");
  FacePose pose;
  if (object.contains("name")) {
    if (!object["name"].is_string() || object["name"].get<std::string>().empty())
      return InvalidArgument(where + ".name: must be a non-empty string");
    pose.name = object["name"].get<std::string>();
  }
  if (object.contains("emotion")) {
    if (!object["emotion"].is_string() || !IsEmotion(object["emotion"].get<std::string>())) {
      return InvalidArgument(where + ".emotion: must be one of " + EmotionList());
    }
    pose.emotion = object["emotion"].get<std::string>();
  }
  if (object.contains("muscles"))
    MIMIC_RETURN_IF_ERROR(ReadActivations(object["muscles"], where + ".muscles", rig, &pose.contraction));
  if (object.contains("bulge"))
    MIMIC_RETURN_IF_ERROR(ReadActivations(object["bulge"], where + ".bulge", rig, &pose.bulge));
  if (object.contains("tongue")) {
    if (!object["tongue"].is_string() ||
        !rig.definition().tongue.visemes.count(object["tongue"].get<std::string>())) {
      return InvalidArgument(where + ".tongue: must name one of the rig's tongue visemes");
    }
    pose.tongue = object["tongue"].get<std::string>();
  }
  if (object.contains("head")) {
    const json& head = object["head"];
    if (!head.is_object()) return InvalidArgument(where + ".head: must be an object");
    HeadMotion motion;
    if (head.contains("rotation_deg")) {
      auto v = ReadVector(head["rotation_deg"], where + ".head.rotation_deg");
      if (!v.ok()) return v.status();
      motion.rotation_deg = *v;
    }
    if (head.contains("translation_mm")) {
      auto v = ReadVector(head["translation_mm"], where + ".head.translation_mm");
      if (!v.ok()) return v.status();
      motion.translation_mm = *v;
    }
    pose.head = motion;
  }
  if (object.contains("dominance")) {
    const json& d = object["dominance"];
    if (!d.is_object()) return InvalidArgument(where + ".dominance: must be an object of lips, jaw, tongue");
    for (auto [key, field] : {std::pair{"lips", &pose.lip_dominance},
                              std::pair{"jaw", &pose.jaw_dominance},
                              std::pair{"tongue", &pose.tongue_dominance}}) {
      auto v = ReadPositive(d, key, 1.0f, where + ".dominance");
      if (!v.ok()) return v.status();
      *field = *v;
    }
  }
  if (object.contains("segment_s")) {
    const json& s = object["segment_s"];
    if (!s.is_array() || s.size() != 2 || !s[0].is_number() || !s[1].is_number() ||
        !(s[0].get<double>() >= 0.0 && s[1].get<double>() >= s[0].get<double>())) {
      return InvalidArgument(where + ".segment_s: must be [start, end], 0 <= start <= end");
    }
    pose.start_s = s[0].get<double>();
    pose.end_s = s[1].get<double>();
  }
  if (object.contains("frame")) {
    if (!object["frame"].is_number_integer() || object["frame"].get<int64_t>() < 0 ||
        object["frame"].get<int64_t>() > INT32_MAX) {
      return InvalidArgument(where + ".frame: must be a non-negative whole number");
    }
    pose.frame = object["frame"].get<int>();
  }
  if (object.contains("fit_rms_mm")) {
    if (!object["fit_rms_mm"].is_number() || !(object["fit_rms_mm"].get<double>() >= 0.0))
      return InvalidArgument(where + ".fit_rms_mm: must be a non-negative number");
    pose.fit_rms_mm = object["fit_rms_mm"].get<float>();
  }
  return pose;
}

double Rounded(double v) { return std::round(v * 1e6) / 1e6; }

json ActivationsJson(const std::map<std::string, float>& activations) {
  json out = json::object();
  for (const auto& [name, value] : activations) out[name] = Rounded(value);
  return out;
}

json PoseJson(const FacePose& pose, bool with_name) {
  json out = json::object();
  if (with_name) out["name"] = pose.name;
  if (with_name || pose.emotion != "neutral") out["emotion"] = pose.emotion;
  out["muscles"] = ActivationsJson(pose.contraction);
  if (!pose.bulge.empty()) out["bulge"] = ActivationsJson(pose.bulge);
  if (!pose.tongue.empty()) out["tongue"] = pose.tongue;
  if (pose.head) {
    const auto vec = [](const Eigen::Vector3f& v) {
      return json{Rounded(v.x()), Rounded(v.y()), Rounded(v.z())};
    };
    out["head"] = {{"rotation_deg", vec(pose.head->rotation_deg)},
                   {"translation_mm", vec(pose.head->translation_mm)}};
  }
  if (pose.lip_dominance != 1.0f || pose.jaw_dominance != 1.0f || pose.tongue_dominance != 1.0f) {
    // Unrounded: any positive value reads back, however small.
    out["dominance"] = {
        {"lips", pose.lip_dominance}, {"jaw", pose.jaw_dominance}, {"tongue", pose.tongue_dominance}};
  }
  if (pose.end_s > 0.0) out["segment_s"] = {Rounded(pose.start_s), Rounded(pose.end_s)};
  if (pose.frame >= 0) out["frame"] = pose.frame;
  if (pose.fit_rms_mm > 0.0f) out["fit_rms_mm"] = Rounded(pose.fit_rms_mm);
  return out;
}

}  // namespace

bool IsEmotion(std::string_view name) {
  return name == "neutral" || std::find(kEmotions.begin(), kEmotions.end(), name) != kEmotions.end();
}

const FacePose* PoseLibrary::Find(std::string_view name, std::string_view emotion) const {
  for (const FacePose& pose : poses) {
    if (pose.name == name && pose.emotion == emotion) return &pose;
  }
  return nullptr;
}

const EmotionStyle* PoseLibrary::FindStyle(std::string_view emotion) const {
  for (const EmotionStyle& style : styles) {
    if (style.emotion == emotion) return &style;
  }
  return nullptr;
}

void PoseLibrary::Merge(const PoseLibrary& other) {
  // A name `other` has replaces every pose of that name here: its emotional variants belong to
  // the face they were made for, so only those `other` brings itself are kept.
  std::erase_if(poses, [&](const FacePose& p) {
    return std::any_of(
        other.poses.begin(), other.poses.end(), [&](const FacePose& o) { return o.name == p.name; });
  });
  poses.insert(poses.end(), other.poses.begin(), other.poses.end());
  for (const EmotionStyle& style : other.styles) {
    auto same = std::find_if(
        styles.begin(), styles.end(), [&](const EmotionStyle& s) { return s.emotion == style.emotion; });
    if (same != styles.end()) {
      *same = style;
    } else {
      styles.push_back(style);
    }
  }
}

Result<PoseLibrary> ParsePoseLibrary(std::string_view text, std::string_view source, const FaceRig& rig) {
  auto parsed = ParseJsonText(text, source);
  if (!parsed.ok()) return parsed.status();
  const json& doc = *parsed;
  const std::string path(source);
  if (!doc.is_object() || !doc.contains("format") || doc["format"] != "mimic-poses") {
    return InvalidArgument(path + ": not a mimic poses file (needs \"format\": \"mimic-poses\")");
  }
  if (!doc.contains("version") || doc["version"] != 1)
    return InvalidArgument(path + ".version: must be 1 (this mimic reads version 1)");
  PoseLibrary library;
  if (doc.contains("poses")) {
    const json& poses = doc["poses"];
    if (!poses.is_array()) return InvalidArgument(path + ".poses: must be a list of poses");
    for (size_t i = 0; i < poses.size(); ++i) {
      const std::string where = path + ".poses[" + std::to_string(i) + "]";
      auto pose = ReadPose(poses[i], where, rig);
      if (!pose.ok()) return pose.status();
      if (pose->name.empty()) return InvalidArgument(where + ".name: every pose needs a name");
      if (library.Find(pose->name, pose->emotion)) {
        return InvalidArgument(where + ": a second pose '" + pose->name + "' under " + pose->emotion);
      }
      library.poses.push_back(std::move(*pose));
    }
  }
  if (doc.contains("emotions")) {
    const json& emotions = doc["emotions"];
    if (!emotions.is_object())
      return InvalidArgument(path + ".emotions: must be an object of emotion -> style");
    for (const auto& [emotion, style_json] : emotions.items()) {
      const std::string where = path + ".emotions." + emotion;
      if (!IsEmotion(emotion)) return InvalidArgument(where + ": not an emotion; they are " + EmotionList());
      if (!style_json.is_object()) return InvalidArgument(where + ": must be an object");
      EmotionStyle style;
      style.emotion = emotion;
      if (style_json.contains("expression")) {
        auto expression = ReadPose(style_json["expression"], where + ".expression", rig);
        if (!expression.ok()) return expression.status();
        style.expression = std::move(*expression);
      }
      style.expression.name = "expression";
      style.expression.emotion = emotion;
      for (auto [key, field] :
           {std::pair{"jaw_scale", &style.jaw_scale}, std::pair{"lip_scale", &style.lip_scale}}) {
        auto v = ReadPositive(style_json, key, 1.0f, where);
        if (!v.ok()) return v.status();
        *field = *v;
      }
      library.styles.push_back(std::move(style));
    }
  }
  return library;
}

Result<PoseLibrary> ReadPoseLibrary(const std::filesystem::path& path, const FaceRig& rig) {
  auto text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParsePoseLibrary(*text, path.string(), rig);
}

std::string PoseLibraryJson(const PoseLibrary& library) {
  json doc = {{"format", "mimic-poses"}, {"version", 1}};
  json poses = json::array();
  for (const FacePose& pose : library.poses) poses.push_back(PoseJson(pose, true));
  doc["poses"] = std::move(poses);
  if (!library.styles.empty()) {
    json emotions = json::object();
    for (const EmotionStyle& style : library.styles) {
      emotions[style.emotion] = {{"expression", PoseJson(style.expression, false)},
                                 {"jaw_scale", style.jaw_scale},
                                 {"lip_scale", style.lip_scale}};
      emotions[style.emotion]["expression"].erase("emotion");
    }
    doc["emotions"] = std::move(emotions);
  }
  return doc.dump(1) + "\n";
}

Status WritePoseLibrary(const std::filesystem::path& path, const PoseLibrary& library) {
  return WriteTextFile(path, PoseLibraryJson(library));
}

void ApplyFacePose(const FaceRig& rig, const FacePose& face_pose, RigPose* pose) {
  for (auto [activations, bulge] :
       {std::pair{&face_pose.contraction, false}, std::pair{&face_pose.bulge, true}}) {
    for (const auto& [name, value] : *activations) {
      for (uint32_t m : rig.FindMuscles(name)) {
        (bulge ? pose->muscles[m].bulge : pose->muscles[m].contraction) = value;
      }
    }
  }
}

FacePose FacePoseFromRigPose(const FaceRig& rig, const RigPose& pose, float threshold) {
  FacePose out;
  const auto& muscles = rig.muscles();
  for (bool bulge : {false, true}) {
    auto& activations = bulge ? out.bulge : out.contraction;
    for (uint32_t m = 0; m < muscles.size(); ++m) {
      if (!muscles[m].driving) continue;
      const float value = bulge ? pose.muscles[m].bulge : pose.muscles[m].contraction;
      const std::string& name = muscles[m].name;
      if (muscles[m].side == MuscleSide::kLeft && name.ends_with("_l")) {
        const std::string base = name.substr(0, name.size() - 2);
        const auto right = rig.FindMuscle(base + "_r");
        if (right) {
          const float other = bulge ? pose.muscles[*right].bulge : pose.muscles[*right].contraction;
          if (std::abs(other - value) <= 1e-4f) {
            if (value > threshold) activations[base] = value;
            continue;
          }
        }
      }
      if (muscles[m].side == MuscleSide::kRight && name.ends_with("_r")) {
        const auto left = rig.FindMuscle(name.substr(0, name.size() - 2) + "_l");
        const float other =
            left ? (bulge ? pose.muscles[*left].bulge : pose.muscles[*left].contraction) : -1.0f;
        if (left && std::abs(other - value) <= 1e-4f) continue;  // written once with its left side
      }
      if (value > threshold) activations[name] = value;
    }
  }
  return out;
}

}  // namespace mimic::face
