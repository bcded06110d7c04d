#include "mimic/face/animation.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "mimic/core/json_text.h"
#include "mimic/core/text_file.h"

namespace mimic::face {

float SampleKeys(std::span<const Key> keys, double t) {
  if (keys.empty()) return 0.0f;
  if (t <= keys.front().time_s) return keys.front().value;
  if (t >= keys.back().time_s) return keys.back().value;
  const size_t i =
      size_t(
          std::upper_bound(keys.begin(), keys.end(), t, [](double x, const Key& k) { return x < k.time_s; }) -
          keys.begin()) -
      1;
  // Fritsch-Carlson tangents: the harmonic mean of neighbouring slopes, zero at extrema.
  auto slope = [&](size_t j) {
    return double(keys[j + 1].value - keys[j].value) / (keys[j + 1].time_s - keys[j].time_s);
  };
  auto tangent = [&](size_t j) {
    if (j == 0) return slope(0);
    if (j + 1 == keys.size()) return slope(j - 1);
    const double a = slope(j - 1), b = slope(j);
    return a * b <= 0.0 ? 0.0 : 2.0 * a * b / (a + b);
  };
  const double h = keys[i + 1].time_s - keys[i].time_s;
  const double s = (t - keys[i].time_s) / h;
  const double s2 = s * s, s3 = s2 * s;
  const double value = (2 * s3 - 3 * s2 + 1) * keys[i].value + (s3 - 2 * s2 + s) * h * tangent(i) +
                       (-2 * s3 + 3 * s2) * keys[i + 1].value + (s3 - s2) * h * tangent(i + 1);
  return float(std::clamp(value, 0.0, 1.0));
}

std::vector<Key> ReduceKeys(std::span<const Key> dense, float tolerance) {
  if (dense.size() <= 2) return {dense.begin(), dense.end()};
  // Greedy refinement: from the two ends, keep adding the worst-fitted sample until none is off by
  // more than the tolerance. The curve is the one playback draws (the monotone cubic), whose
  // tangent at a key depends on its neighbours only, so a new key changes the error of the four
  // intervals around it and the rest stay cached: long takes reduce in time linear in their keys.
  std::vector<size_t> kept{0, dense.size() - 1};  // indices into dense, increasing
  struct Worst {
    float error = 0.0f;
    size_t sample = 0;
  };
  std::vector<Worst> worst;  // per interval between kept[j] and kept[j + 1]
  std::vector<Key> local;
  auto measure = [&](size_t j) {
    local.clear();
    for (size_t k = j == 0 ? 0 : j - 1; k <= std::min(j + 2, kept.size() - 1); ++k)
      local.push_back(dense[kept[k]]);
    Worst w;
    for (size_t i = kept[j] + 1; i < kept[j + 1]; ++i) {
      const float error = std::abs(SampleKeys(local, dense[i].time_s) - dense[i].value);
      if (error > w.error) w = {error, i};
    }
    return w;
  };
  worst.push_back(measure(0));
  while (true) {
    size_t j = 0;
    for (size_t k = 1; k < worst.size(); ++k) {
      if (worst[k].error > worst[j].error) j = k;
    }
    if (!(worst[j].error > tolerance)) break;
    kept.insert(kept.begin() + long(j) + 1, worst[j].sample);
    worst.insert(worst.begin() + long(j) + 1, Worst{});
    for (size_t k = j == 0 ? 0 : j - 1; k <= std::min(j + 2, worst.size() - 1); ++k) worst[k] = measure(k);
  }
  std::vector<Key> keys;
  for (size_t i : kept) keys.push_back(dense[i]);
  return keys;
}

void KeyedAnimation::SampleMuscles(double t, RigPose* pose) const {
  for (const MuscleTrack& track : tracks) {
    auto& a = pose->muscles[track.muscle];
    (track.bulge ? a.bulge : a.contraction) = track.Sample(t);
  }
  if (!blink_l.empty()) pose->blink_l = SampleKeys(blink_l, t);
  if (!blink_r.empty()) pose->blink_r = SampleKeys(blink_r, t);
}

namespace {

using nlohmann::json;

Result<std::vector<Key>> ReadKeys(const json& keys, const std::string& where) {
  if (!keys.is_array() || keys.empty())
    return InvalidArgument(where + ": must be a list of [time_s, value] keys");
  std::vector<Key> out;
  for (size_t i = 0; i < keys.size(); ++i) {
    const json& k = keys[i];
    const std::string at = where + "[" + std::to_string(i) + "]";
    if (!k.is_array() || k.size() != 2 || !k[0].is_number() || !k[1].is_number()) {
      return InvalidArgument(at + ": must be [time_s, value]");
    }
    const Key key{k[0].get<double>(), k[1].get<float>()};
    if (!(key.value >= 0.0f && key.value <= 1.0f))
      return InvalidArgument(at + ": value must be within [0, 1]");
    if (!(key.time_s >= 0.0) || (!out.empty() && !(key.time_s > out.back().time_s))) {
      return InvalidArgument(at + ": times must be non-negative and increasing");
    }
    out.push_back(key);
  }
  return out;
}

Status ReadTracks(
    const json& object, bool bulge, const std::string& path, const FaceRig& rig, KeyedAnimation* animation) {
  if (!object.is_object()) return InvalidArgument(path + ": must be an object of muscle name -> keys");
  for (const auto& [name, keys] : object.items()) {
    const std::string where = path + "." + name;
    const auto muscle = rig.FindMuscle(name);
    if (!muscle) return InvalidArgument(where + ": the rig has no muscle '" + name + "'");
    if (!rig.muscles()[*muscle].driving)
      return InvalidArgument(where + ": '" + name + "' is not a driving muscle");
    auto read = ReadKeys(keys, where);
    if (!read.ok()) return read.status();
    MuscleTrack track{*muscle, bulge, std::move(read.value())};
    animation->duration_s = std::max(animation->duration_s, track.keys.back().time_s);
    animation->tracks.push_back(std::move(track));
  }
  return Status::Ok();
}

}  // namespace

Result<KeyedAnimation> ParseKeyedAnimation(std::string_view text,
                                           std::string_view source,
                                           const FaceRig& rig) {
  auto parsed = ParseJsonText(text, source);
  if (!parsed.ok()) return parsed.status();
  json doc = std::move(*parsed);
  const std::string path(source);
  if (!doc.is_object() || !doc.contains("format") || doc["format"] != "mimic-keys") {
    return InvalidArgument(path + ": not a mimic keys file (needs \"format\": \"mimic-keys\")");
  }
  KeyedAnimation animation;
  if (doc.contains("muscles"))
    MIMIC_RETURN_IF_ERROR(ReadTracks(doc["muscles"], false, path + ".muscles", rig, &animation));
  if (doc.contains("bulge"))
    MIMIC_RETURN_IF_ERROR(ReadTracks(doc["bulge"], true, path + ".bulge", rig, &animation));
  if (doc.contains("tongue")) {
    const json& tongue = doc["tongue"];
    if (!tongue.is_array()) return InvalidArgument(path + ".tongue: must be a list of [time_s, viseme] keys");
    for (size_t i = 0; i < tongue.size(); ++i) {
      const json& k = tongue[i];
      const std::string at = path + ".tongue[" + std::to_string(i) + "]";
      if (!k.is_array() || k.size() != 2 || !k[0].is_number() || !k[1].is_string()) {
        return InvalidArgument(at + ": must be [time_s, \"viseme\"]");
      }
      TongueKey key{k[0].get<double>(), k[1].get<std::string>()};
      if (!rig.definition().tongue.visemes.count(key.viseme)) {
        return InvalidArgument(at + ": the rig has no tongue pose for viseme '" + key.viseme + "'");
      }
      if (!(key.time_s >= 0.0) ||
          (!animation.tongue.empty() && !(key.time_s > animation.tongue.back().time_s))) {
        return InvalidArgument(at + ": times must be non-negative and increasing");
      }
      animation.duration_s = std::max(animation.duration_s, key.time_s);
      animation.tongue.push_back(std::move(key));
    }
  }
  if (doc.contains("eyes")) {
    const json& eyes = doc["eyes"];
    if (!eyes.is_object()) return InvalidArgument(path + ".eyes: must be an object");
    if (eyes.contains("seed") && !eyes["seed"].is_number_unsigned()) {
      return InvalidArgument(path + ".eyes.seed: must be a non-negative whole number");
    }
    if (eyes.contains("procedural") && !eyes["procedural"].is_boolean()) {
      return InvalidArgument(path + ".eyes.procedural: must be true or false");
    }
    animation.eye_seed = eyes.value("seed", 1u);
    animation.procedural_eyes = eyes.value("procedural", true);
    for (auto [name, track] :
         {std::pair{"blink_l", &animation.blink_l}, std::pair{"blink_r", &animation.blink_r}}) {
      if (!eyes.contains(name)) continue;
      auto read = ReadKeys(eyes[name], path + ".eyes." + name);
      if (!read.ok()) return read.status();
      *track = std::move(read.value());
      animation.duration_s = std::max(animation.duration_s, track->back().time_s);
    }
  }
  if (doc.contains("duration_s")) {
    if (!doc["duration_s"].is_number() || !(doc["duration_s"].get<double>() > 0.0)) {
      return InvalidArgument(path + ".duration_s: must be a positive number");
    }
    animation.duration_s = doc["duration_s"].get<double>();
  }
  if (!(animation.duration_s > 0.0))
    return InvalidArgument(path + ": has no keys after time 0 and no duration_s");
  return animation;
}

Result<KeyedAnimation> ReadKeyedAnimation(const std::filesystem::path& path, const FaceRig& rig) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path.string() + ": cannot open the keys file");
  std::stringstream text;
  text << in.rdbuf();
  return ParseKeyedAnimation(text.str(), path.string(), rig);
}

std::string KeyedAnimationJson(const KeyedAnimation& animation, const FaceRig& rig) {
  // Rounded so the file stays readable: microseconds and millionths are far below what a frame or
  // an activation can show.
  auto keys_json = [](const std::vector<Key>& keys) {
    json list = json::array();
    for (const Key& k : keys) {
      list.push_back({std::round(k.time_s * 1e6) / 1e6, std::round(double(k.value) * 1e6) / 1e6});
    }
    return list;
  };
  json doc = {{"format", "mimic-keys"}, {"duration_s", animation.duration_s}};
  json muscles = json::object(), bulge = json::object();
  for (const MuscleTrack& track : animation.tracks) {
    (track.bulge ? bulge : muscles)[rig.muscles()[track.muscle].name] = keys_json(track.keys);
  }
  doc["muscles"] = std::move(muscles);
  doc["bulge"] = std::move(bulge);
  if (!animation.tongue.empty()) {
    json tongue = json::array();
    for (const TongueKey& k : animation.tongue) tongue.push_back({k.time_s, k.viseme});
    doc["tongue"] = std::move(tongue);
  }
  json eyes = {{"seed", animation.eye_seed}, {"procedural", animation.procedural_eyes}};
  if (!animation.blink_l.empty()) eyes["blink_l"] = keys_json(animation.blink_l);
  if (!animation.blink_r.empty()) eyes["blink_r"] = keys_json(animation.blink_r);
  doc["eyes"] = std::move(eyes);
  return doc.dump(1) + "\n";
}

Status WriteKeyedAnimation(const std::filesystem::path& path,
                           const KeyedAnimation& animation,
                           const FaceRig& rig) {
  return WriteTextFile(path, KeyedAnimationJson(animation, rig));
}

EyeMotion::EyeMotion(uint32_t seed) : random_(seed) {}

void EyeMotion::ScheduleUntil(double t) {
  while (blinks_until_s_ <= t) {
    blinks_until_s_ += std::uniform_real_distribution<double>(2.0, 6.0)(random_);
    blink_starts_.push_back(blinks_until_s_);
  }
  while (saccades_until_s_ <= t) {
    saccades_until_s_ += std::uniform_real_distribution<double>(0.4, 2.5)(random_);
    const float yaw = std::uniform_real_distribution<float>(-10.0f, 10.0f)(random_);
    const float pitch = std::uniform_real_distribution<float>(-6.0f, 6.0f)(random_);
    const Saccade& last = saccades_.empty() ? Saccade{0, 0, 0, 0} : saccades_.back();
    const float amplitude = std::hypot(yaw - last.yaw_deg, pitch - last.pitch_deg);
    saccades_.push_back({saccades_until_s_, 0.020 + 0.0025 * amplitude, yaw, pitch});
  }
}

EyeMotion::Sample EyeMotion::At(double t) {
  ScheduleUntil(t + 1.0);
  Sample s;
  // The latest blink that started before t.
  auto blink = std::upper_bound(blink_starts_.begin(), blink_starts_.end(), t);
  if (blink != blink_starts_.begin()) {
    const double since = t - *(blink - 1);
    constexpr double kClose = 0.1, kHold = 0.05, kOpen = 0.2;
    if (since < kClose) {
      s.blink = float(since / kClose);
    } else if (since < kClose + kHold) {
      s.blink = 1.0f;
    } else if (since < kClose + kHold + kOpen) {
      s.blink = float(1.0 - (since - kClose - kHold) / kOpen);
    }
  }
  auto next = std::upper_bound(
      saccades_.begin(), saccades_.end(), t, [](double x, const Saccade& sac) { return x < sac.start_s; });
  if (next != saccades_.begin()) {
    const Saccade& current = *(next - 1);
    const Saccade from = next - 1 == saccades_.begin() ? Saccade{0, 0, 0, 0} : *(next - 2);
    const double u = std::clamp((t - current.start_s) / current.duration_s, 0.0, 1.0);
    const float w = float(0.5 - 0.5 * std::cos(std::numbers::pi * u));
    s.yaw_deg = from.yaw_deg + w * (current.yaw_deg - from.yaw_deg);
    s.pitch_deg = from.pitch_deg + w * (current.pitch_deg - from.pitch_deg);
  }
  return s;
}

Eigen::Vector3f EyeMotion::GazeTarget(const Sample& s) {
  constexpr float kDeg = std::numbers::pi_v<float> / 180.0f;
  const float yaw = s.yaw_deg * kDeg, pitch = s.pitch_deg * kDeg;
  const Eigen::Vector3f between_eyes(0.0f, 36.0f, 80.0f);
  return between_eyes + 600.0f * Eigen::Vector3f(std::sin(yaw) * std::cos(pitch),
                                                 std::sin(pitch),
                                                 std::cos(yaw) * std::cos(pitch));
}

float LimitedFollower::Step(float target, float dt) {
  if (!(dt > 0.0f)) return value_;
  const float error = target - value_;
  // The fastest speed from which we can still stop at the target, capped by the top speed.
  const float stoppable = std::sqrt(2.0f * max_acceleration_ * std::abs(error));
  const float wanted = std::copysign(std::min(max_speed_, stoppable), error);
  const float dv = std::clamp(wanted - velocity_, -max_acceleration_ * dt, max_acceleration_ * dt);
  velocity_ += dv;
  const float step = velocity_ * dt;
  // Landing: the speed near the target is already down to what one step of braking removes.
  if (std::abs(step) >= std::abs(error) && step * error >= 0.0f) {
    value_ = target;
    velocity_ = 0.0f;
  } else {
    value_ += step;
  }
  return value_;
}

TongueMotion::TongueMotion(const TongueDefinition& t)
    : followers_{LimitedFollower(t.max_speed_mm_s, t.max_acceleration_mm_s2),
                 LimitedFollower(t.max_speed_mm_s, t.max_acceleration_mm_s2),
                 LimitedFollower(t.max_speed_mm_s, t.max_acceleration_mm_s2),
                 LimitedFollower(t.max_speed_mm_s, t.max_acceleration_mm_s2)} {}

const TonguePose& TongueMotion::Step(const TonguePose& target, float dt) {
  pose_.tip_up_mm = followers_[0].Step(target.tip_up_mm, dt);
  pose_.tip_forward_mm = followers_[1].Step(target.tip_forward_mm, dt);
  pose_.body_up_mm = followers_[2].Step(target.body_up_mm, dt);
  pose_.body_back_mm = followers_[3].Step(target.body_back_mm, dt);
  return pose_;
}

}  // namespace mimic::face
