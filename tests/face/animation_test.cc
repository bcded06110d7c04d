#include "mimic/face/animation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "support/ict_rig.h"

namespace mimic::face {
namespace {

using mimic::testing::ShippedIctRig;

TEST(MuscleTrack, InterpolatesThroughKeysWithoutOvershoot) {
  MuscleTrack track{0, false, {{0.0, 0.0f}, {1.0, 1.0f}, {2.0, 1.0f}, {3.0, 0.0f}}};
  EXPECT_FLOAT_EQ(track.Sample(-1.0), 0.0f);
  EXPECT_FLOAT_EQ(track.Sample(1.0), 1.0f);
  EXPECT_FLOAT_EQ(track.Sample(5.0), 0.0f);
  float previous = 0.0f;
  for (double t = 0.0; t <= 3.0; t += 0.01) {
    const float v = track.Sample(t);
    ASSERT_GE(v, 0.0f);
    ASSERT_LE(v, 1.0f);  // the plateau between 1 s and 2 s stays at 1, never above
    if (t < 1.0) {
      ASSERT_GE(v, previous);  // monotone where the keys are
    }
    previous = v;
  }
  EXPECT_FLOAT_EQ(track.Sample(1.5), 1.0f);
  EXPECT_GT(track.Sample(0.5), 0.2f);
  EXPECT_LT(track.Sample(0.5), 0.8f);
}

TEST(KeyedAnimation, ParsesMusclesBulgeTongueAndEyes) {
  const FaceRig& rig = ShippedIctRig();
  auto keys = ParseKeyedAnimation(R"({"format": "mimic-keys",
      "muscles": {"zygomatic_major_l": [[0, 0], [0.5, 1], [1.0, 0]], "jaw": [[0, 0], [1.5, 0.4]]},
      "bulge": {"zygomatic_major_l": [[0, 0], [0.5, 0.5]]},
      "tongue": [[0, "rest"], [0.4, "D-T"]],
      "eyes": {"seed": 7}})",
                                  "keys.json",
                                  rig);
  ASSERT_TRUE(keys.ok()) << keys.status().ToString();
  EXPECT_DOUBLE_EQ(keys->duration_s, 1.5);
  EXPECT_EQ(keys->eye_seed, 7u);
  RigPose pose = rig.NeutralPose();
  keys->SampleMuscles(0.5, &pose);
  const uint32_t zyg = rig.FindMuscle("zygomatic_major_l").value();
  EXPECT_FLOAT_EQ(pose.muscles[zyg].contraction, 1.0f);
  EXPECT_FLOAT_EQ(pose.muscles[zyg].bulge, 0.5f);
  EXPECT_GT(pose.muscles[0].contraction, 0.0f);
  EXPECT_TRUE(rig.Validate(pose).ok());
}

TEST(KeyedAnimation, BadKeysNameTheEntry) {
  const FaceRig& rig = ShippedIctRig();
  auto error = [&](const std::string& text) {
    auto keys = ParseKeyedAnimation(text, "keys.json", rig);
    return keys.ok() ? std::string() : keys.status().message();
  };
  EXPECT_EQ(error(R"({"format": "mimic-keys", "muscles": {"buccinator_l": [[0, 1]]}})"),
            "keys.json.muscles.buccinator_l: the rig has no muscle 'buccinator_l'");
  EXPECT_EQ(error(R"({"format": "mimic-keys", "muscles": {"jaw": [[0, 0], [1, 1.5]]}})"),
            "keys.json.muscles.jaw[1]: value must be within [0, 1]");
  EXPECT_EQ(error(R"({"format": "mimic-keys", "muscles": {"jaw": [[1, 0], [0.5, 1]]}})"),
            "keys.json.muscles.jaw[1]: times must be non-negative and increasing");
  EXPECT_EQ(error(R"({"format": "mimic-keys", "tongue": [[0, "Zh"]]})"),
            "keys.json.tongue[0]: the rig has no tongue pose for viseme 'Zh'");
  EXPECT_EQ(error(R"({"format": "mimic-keys"})"), "keys.json: has no keys after time 0 and no duration_s");
  EXPECT_EQ(error(R"([1, 2])"), "keys.json: not a mimic keys file (needs \"format\": \"mimic-keys\")");
  // Found by the fuzzer: a format that is not a string.
  EXPECT_EQ(error(R"({"format": 777779700000})"),
            "keys.json: not a mimic keys file (needs \"format\": \"mimic-keys\")");
  EXPECT_NE(error("{").find("keys.json: not valid JSON"), std::string::npos);
}

TEST(ReduceKeys, KeepsTheCurveWithinTheToleranceWithFewKeys) {
  // A smile rising and falling, sampled at 120 Hz with a little solver noise.
  std::vector<Key> dense;
  for (int f = 0; f <= 480; ++f) {
    const double t = f / 120.0;
    const double smile = 0.8 * std::exp(-std::pow((t - 1.5) / 0.5, 2.0)) + 0.002 * std::sin(37.0 * t);
    dense.push_back({t, float(std::clamp(smile, 0.0, 1.0))});
  }
  const std::vector<Key> keys = ReduceKeys(dense, 0.01f);
  EXPECT_LT(keys.size(), dense.size() / 10);
  EXPECT_EQ(keys.front().time_s, dense.front().time_s);
  EXPECT_EQ(keys.back().time_s, dense.back().time_s);
  for (const Key& k : dense) ASSERT_NEAR(SampleKeys(keys, k.time_s), k.value, 0.01f) << k.time_s;
  // A zero tolerance keeps what a curve through fewer keys cannot give exactly.
  EXPECT_GT(ReduceKeys(dense, 0.0f).size(), keys.size());
  EXPECT_EQ(ReduceKeys(std::vector<Key>{{0.0, 0.5f}}, 0.01f).size(), 1u);
}

TEST(KeyedAnimation, WritesWhatItReadsWithKeyedBlinks) {
  const FaceRig& rig = ShippedIctRig();
  auto keys = ParseKeyedAnimation(R"({"format": "mimic-keys",
      "muscles": {"zygomatic_major_l": [[0, 0], [0.5, 1], [1.0, 0]], "jaw": [[0, 0], [1.5, 0.4]]},
      "bulge": {"mentalis": [[0, 0.25]]},
      "tongue": [[0, "rest"], [0.4, "D-T"]],
      "eyes": {"seed": 3, "procedural": true, "blink_l": [[0, 0], [0.2, 1], [0.4, 0]], "blink_r": [[0, 0.5]]}})",
                                  "keys.json",
                                  rig);
  ASSERT_TRUE(keys.ok()) << keys.status().ToString();
  EXPECT_TRUE(keys->keyed_blinks());
  RigPose pose = rig.NeutralPose();
  keys->SampleMuscles(0.2, &pose);
  EXPECT_FLOAT_EQ(pose.blink_l, 1.0f);
  EXPECT_FLOAT_EQ(pose.blink_r, 0.5f);
  auto again = ParseKeyedAnimation(KeyedAnimationJson(*keys, rig), "written.json", rig);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_DOUBLE_EQ(again->duration_s, keys->duration_s);
  EXPECT_EQ(again->eye_seed, 3u);
  ASSERT_EQ(again->tracks.size(), keys->tracks.size());
  ASSERT_EQ(again->tongue.size(), 2u);
  for (double t = 0.0; t <= 1.6; t += 0.05) {
    RigPose a = rig.NeutralPose(), b = rig.NeutralPose();
    keys->SampleMuscles(t, &a);
    again->SampleMuscles(t, &b);
    for (size_t m = 0; m < a.muscles.size(); ++m) {
      ASSERT_NEAR(a.muscles[m].contraction, b.muscles[m].contraction, 1e-6);
      ASSERT_NEAR(a.muscles[m].bulge, b.muscles[m].bulge, 1e-6);
    }
    ASSERT_NEAR(a.blink_l, b.blink_l, 1e-6);
    ASSERT_NEAR(a.blink_r, b.blink_r, 1e-6);
  }
  auto bad =
      ParseKeyedAnimation(R"({"format": "mimic-keys", "eyes": {"blink_l": [[0, 2]]}})", "keys.json", rig);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "keys.json.eyes.blink_l[0]: value must be within [0, 1]");
}

TEST(EyeMotion, BlinksAndSaccadesAreSeededAndPlausible) {
  EyeMotion a(3), b(3), c(4);
  int blink_frames = 0, moving = 0;
  EyeMotion::Sample previous;
  for (int frame = 0; frame < 60 * 30; ++frame) {  // 30 s at 60 fps
    const double t = frame / 60.0;
    const auto sa = a.At(t), sb = b.At(t);
    ASSERT_EQ(sa.blink, sb.blink);
    ASSERT_EQ(sa.yaw_deg, sb.yaw_deg);
    ASSERT_GE(sa.blink, 0.0f);
    ASSERT_LE(sa.blink, 1.0f);
    ASSERT_LE(std::abs(sa.yaw_deg), 10.0f);
    ASSERT_LE(std::abs(sa.pitch_deg), 6.0f);
    blink_frames += sa.blink > 0.5f;
    moving += sa.yaw_deg != previous.yaw_deg;
    previous = sa;
  }
  // 5-15 blinks in 30 s, each about 0.2 s above half closed; the eyes rest between saccades.
  EXPECT_GT(blink_frames, 5 * 8);
  EXPECT_LT(blink_frames, 15 * 16);
  EXPECT_GT(moving, 10);
  EXPECT_LT(moving, 60 * 30 / 4);
  bool differs = false;
  for (int frame = 0; frame < 600; ++frame)
    differs |= c.At(frame / 60.0).yaw_deg != a.At(frame / 60.0).yaw_deg;
  EXPECT_TRUE(differs);
}

TEST(LimitedFollower, ReachesTheTargetWithinItsLimits) {
  LimitedFollower f(100.0f, 4000.0f);
  float previous = 0.0f, previous_speed = 0.0f;
  const float dt = 1.0f / 120.0f;
  for (int i = 0; i < 120; ++i) {
    const float v = f.Step(8.0f, dt);
    const float speed = (v - previous) / dt;
    ASSERT_LE(v, 8.0f + 1e-4f);  // never overshoots
    ASSERT_LE(speed, 100.0f + 1e-3f);
    if (v < 8.0f) {
      ASSERT_LE(std::abs(speed - previous_speed), 4000.0f * dt + 1e-2f);
    }
    previous = v;
    previous_speed = speed;
  }
  EXPECT_FLOAT_EQ(f.value(), 8.0f);
}

TEST(TongueMotion, MovesBetweenVisemePoses) {
  const FaceRig& rig = ShippedIctRig();
  TongueMotion tongue(rig.definition().tongue);
  const TonguePose& target = rig.definition().tongue.visemes.at("L-N");
  TonguePose pose;
  pose = tongue.Step(target, 1.0f / 60.0f);
  EXPECT_GT(pose.tip_up_mm, 0.0f);
  EXPECT_LT(pose.tip_up_mm, target.tip_up_mm);
  for (int i = 0; i < 60; ++i) pose = tongue.Step(target, 1.0f / 60.0f);
  EXPECT_FLOAT_EQ(pose.tip_up_mm, target.tip_up_mm);
}

}  // namespace
}  // namespace mimic::face
