// Time-varying input for the rig: keyed muscle tracks (a KEYS.json file), procedural eyes (blinks
// and saccades, seeded so a render is reproducible) and a tongue that moves between viseme poses
// under speed and acceleration limits.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/rig.h"

namespace mimic::face {

struct Key {
  double time_s = 0.0;
  float value = 0.0f;
};

// A value over time from its keys (strictly increasing times), interpolated by a monotone cubic
// so it never overshoots them (and so stays within [0, 1]); before the first key the first value,
// after the last the last.
float SampleKeys(std::span<const Key> keys, double time_s);

// The fewest of `dense` keys (a value sampled every frame, as solved from motion capture) whose
// curve stays within `tolerance` of every one of them: what an animator can edit. The first and
// last keys are always kept.
std::vector<Key> ReduceKeys(std::span<const Key> dense, float tolerance);

// One muscle's contraction or bulge over time.
struct MuscleTrack {
  uint32_t muscle = 0;
  bool bulge = false;
  std::vector<Key> keys;  // strictly increasing times
  float Sample(double time_s) const { return SampleKeys(keys, time_s); }
};

struct TongueKey {
  double time_s = 0.0;
  std::string viseme;
};

struct KeyedAnimation {
  double duration_s = 0.0;
  std::vector<MuscleTrack> tracks;
  std::vector<TongueKey> tongue;  // the pose to move towards from each key's time on
  // Keyed blinks (KEYS.json's eyes.blink_l / blink_r), which replace the procedural ones.
  std::vector<Key> blink_l, blink_r;
  uint32_t eye_seed = 1;
  bool procedural_eyes = true;

  // Sets the pose's muscle activations and keyed blinks at `time_s` (other fields untouched).
  void SampleMuscles(double time_s, RigPose* pose) const;
  bool keyed_blinks() const { return !blink_l.empty() || !blink_r.empty(); }
};

// Reads KEYS.json against `rig` (muscle and viseme names must exist in it); `source` names the
// text in error messages.
Result<KeyedAnimation> ParseKeyedAnimation(std::string_view json_text,
                                           std::string_view source,
                                           const FaceRig& rig);
Result<KeyedAnimation> ReadKeyedAnimation(const std::filesystem::path& path, const FaceRig& rig);
// KEYS.json text that ParseKeyedAnimation reads back to the same animation (times and values to
// the microsecond and 1e-6).
std::string KeyedAnimationJson(const KeyedAnimation& animation, const FaceRig& rig);
Status WriteKeyedAnimation(const std::filesystem::path& path,
                           const KeyedAnimation& animation,
                           const FaceRig& rig);

// Blinks and saccades as a deterministic function of time for a given seed. Blinks come every
// 2-6 s (close in 0.1 s, open in 0.2 s); saccades every 0.4-2.5 s to within +-10 degrees yaw and
// +-6 pitch, taking 20 ms plus 2.5 ms per degree (the main sequence).
class EyeMotion {
 public:
  explicit EyeMotion(uint32_t seed);

  struct Sample {
    float blink = 0.0f;
    float yaw_deg = 0.0f;    // towards the subject's left
    float pitch_deg = 0.0f;  // up
  };
  // Times must not go backwards by more than what was already scheduled; any order works in
  // practice because the schedule is kept.
  Sample At(double time_s);

  // Where the eyes look for a sample: a point 600 mm in front of the face.
  static Eigen::Vector3f GazeTarget(const Sample& s);

 private:
  struct Saccade {
    double start_s, duration_s;
    float yaw_deg, pitch_deg;
  };
  void ScheduleUntil(double time_s);

  std::mt19937 random_;
  std::vector<double> blink_starts_;
  std::vector<Saccade> saccades_;
  double blinks_until_s_ = 0.0, saccades_until_s_ = 0.0;
};

// A value that chases its target no faster than `max_speed` and with at most `max_acceleration`,
// arriving without overshoot: the tongue's motion between viseme poses.
class LimitedFollower {
 public:
  LimitedFollower(float max_speed, float max_acceleration)
      : max_speed_(max_speed), max_acceleration_(max_acceleration) {}
  float Step(float target, float dt_s);
  float value() const { return value_; }

 private:
  float max_speed_, max_acceleration_;
  float value_ = 0.0f, velocity_ = 0.0f;
};

class TongueMotion {
 public:
  explicit TongueMotion(const TongueDefinition& tongue);
  const TonguePose& Step(const TonguePose& target, float dt_s);

 private:
  std::array<LimitedFollower, 4> followers_;
  TonguePose pose_;
};

}  // namespace mimic::face
