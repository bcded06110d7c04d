#include "mimic/face/rig.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "support/ict_rig.h"

namespace mimic::face {
namespace {

using mimic::testing::ShippedIctRig;

// ICT vertices at landmarks (vertex_indices.json, Multi-PIE numbering in comments).
constexpr uint32_t kMouthCornerL = 6213;   // 54
constexpr uint32_t kUpperLipTopL = 4275;   // 52
constexpr uint32_t kUpperLipMid = 0;       // 51
constexpr uint32_t kLowerLipL = 6461;      // 56
constexpr uint32_t kInnerBrowL = 3615;     // 22
constexpr uint32_t kInnerBrowR = 1401;     // 21
constexpr uint32_t kOuterBrowL = 2734;     // 25
constexpr uint32_t kUpperLidL = 3751;      // 43
constexpr uint32_t kLowerLidL = 3732;      // 47
constexpr uint32_t kChin = 966;            // 8
constexpr uint32_t kChinBoss = 964;        // the front of the chin, 12 mm above its lowest point
constexpr uint32_t kInnerUpperLip = 5533;  // 62
constexpr uint32_t kInnerLowerLip = 5517;  // 66

// Pairs across the closed lips, upper first: they must never change order vertically.
constexpr std::array<std::array<uint32_t, 2>, 4> kLipPairs{
    {{5711, 5966}, {5533, 5517}, {6216, 6470}, {5532, 5519}}};

std::string ShippedRigText() {
  std::ifstream in(mimic::testing::ShippedIctRigPath());
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<Eigen::Vector3f> Posed(const std::string& muscle, float contraction) {
  const FaceRig& rig = ShippedIctRig();
  RigPose pose = rig.NeutralPose();
  pose.muscles[rig.FindMuscle(muscle).value()].contraction = contraction;
  EXPECT_TRUE(rig.Validate(pose).ok());
  RigState state;
  rig.Evaluate(pose, &state);
  return state.positions_mm;
}

Eigen::Vector3f Moved(const std::vector<Eigen::Vector3f>& posed, uint32_t v) {
  return posed[v] - ShippedIctRig().mesh().rest_positions_mm[v];
}

TEST(FaceRig, ShipsElevenMusclesOfTable21AndTheJaw) {
  const FaceRig& rig = ShippedIctRig();
  const std::vector<std::string> expected{"jaw",
                                          "inner_frontalis_l",
                                          "inner_frontalis_r",
                                          "outer_frontalis_l",
                                          "outer_frontalis_r",
                                          "procerus",
                                          "orbicularis_oculi_l",
                                          "orbicularis_oculi_r",
                                          "levator_labii_superioris_l",
                                          "levator_labii_superioris_r",
                                          "zygomatic_major_l",
                                          "zygomatic_major_r",
                                          "risorius_l",
                                          "risorius_r",
                                          "triangularis_l",
                                          "triangularis_r",
                                          "depressor_labii_inferioris_l",
                                          "depressor_labii_inferioris_r",
                                          "mentalis",
                                          "orbicularis_oris_outer",
                                          "orbicularis_oris_inner"};
  std::vector<std::string> names;
  for (const auto& m : rig.muscles()) names.push_back(m.name);
  EXPECT_EQ(names, expected);
  for (const auto& m : rig.muscles()) {
    EXPECT_FALSE(m.triangles.empty()) << m.name;
    EXPECT_EQ(m.pull_mm.size(), m.rest_mm.size()) << m.name;
  }
}

TEST(FaceRig, MusclesLieUnderTheSkinAtTheirOffset) {
  const FaceRig& rig = ShippedIctRig();
  const auto& rest = rig.mesh().rest_positions_mm;
  for (const auto& m : rig.muscles()) {
    const auto* def = rig.definition().FindMuscle(m.name);
    for (const auto& p : m.rest_mm) {
      float nearest = std::numeric_limits<float>::infinity();
      for (uint32_t v = 0; v < 9409; ++v) nearest = std::min(nearest, (rest[v] - p).norm());
      // The nearest skin vertex is about the offset away; vertices are ~2 mm apart on the face.
      EXPECT_LT(nearest, def->offset_mm + 3.0f) << m.name;
    }
  }
}

TEST(FaceRig, MirroredMusclesAreSymmetric) {
  const FaceRig& rig = ShippedIctRig();
  const Muscle& left = rig.muscles()[rig.FindMuscle("zygomatic_major_l").value()];
  const Muscle& right = rig.muscles()[rig.FindMuscle("zygomatic_major_r").value()];
  ASSERT_EQ(left.rest_mm.size(), right.rest_mm.size());
  for (size_t v = 0; v < left.rest_mm.size(); ++v) {
    EXPECT_NEAR(left.rest_mm[v].x(), -right.rest_mm[v].x(), 0.2f);
    EXPECT_NEAR(left.rest_mm[v].y(), right.rest_mm[v].y(), 0.2f);
  }
}

TEST(FaceRig, ZeroActivationReproducesTheNeutralMesh) {
  const FaceRig& rig = ShippedIctRig();
  RigState state;
  rig.Evaluate(rig.NeutralPose(), &state);
  const auto& rest = rig.mesh().rest_positions_mm;
  ASSERT_EQ(state.positions_mm.size(), rest.size());
  float worst = 0.0f;
  for (size_t v = 0; v < rest.size(); ++v) worst = std::max(worst, (state.positions_mm[v] - rest[v]).norm());
  EXPECT_LE(worst, 1e-6f);
}

TEST(FaceRig, EveryMuscleMovesItsRegionTheAnatomicalWay) {
  struct Expect {
    std::string muscle;
    uint32_t vertex;
    Eigen::Vector3f direction;  // the movement must point this way (cosine > 0.5)
  };
  const std::vector<Expect> expectations{
      {"zygomatic_major_l", kMouthCornerL, Eigen::Vector3f(1, 1, 0).normalized()},  // up and wider
      {"levator_labii_superioris_l", kUpperLipTopL, Eigen::Vector3f::UnitY()},
      {"depressor_labii_inferioris_l", kLowerLipL, -Eigen::Vector3f::UnitY()},
      {"inner_frontalis_l", kInnerBrowL, Eigen::Vector3f::UnitY()},
      {"outer_frontalis_l", kOuterBrowL, Eigen::Vector3f::UnitY()},
      {"procerus", kInnerBrowL, -Eigen::Vector3f::UnitY()},
      {"procerus", kInnerBrowR, -Eigen::Vector3f::UnitY()},
      {"mentalis", kChinBoss, Eigen::Vector3f::UnitY()},
      {"triangularis_l", kMouthCornerL, -Eigen::Vector3f::UnitY()},
      {"risorius_l", kMouthCornerL, Eigen::Vector3f::UnitX()},
      {"orbicularis_oris_outer", kUpperLipMid, Eigen::Vector3f::UnitZ()},                 // purses forward
      {"orbicularis_oris_outer", kMouthCornerL, Eigen::Vector3f(-1, 0, 1).normalized()},  // in and forward
      {"jaw", kChin, -Eigen::Vector3f::UnitY()},
  };
  for (const auto& e : expectations) {
    const auto posed = Posed(e.muscle, 1.0f);
    const Eigen::Vector3f d = Moved(posed, e.vertex);
    EXPECT_GT(d.norm(), 1.0f) << e.muscle << " barely moves vertex " << e.vertex;
    EXPECT_GT(d.normalized().dot(e.direction), 0.5f)
        << e.muscle << " moves vertex " << e.vertex << " by " << d.transpose();
  }
  // Sphincters: the eye narrows, the lips tighten (the red of the lips thins).
  {
    const auto& rest = ShippedIctRig().mesh().rest_positions_mm;
    const auto posed = Posed("orbicularis_oculi_l", 1.0f);
    EXPECT_LT((posed[kUpperLidL] - posed[kLowerLidL]).norm(),
              (rest[kUpperLidL] - rest[kLowerLidL]).norm() - 0.5f);
  }
  {
    // The inner ring presses the lips together and draws them in.
    const auto posed = Posed("orbicularis_oris_inner", 1.0f);
    EXPECT_LT(Moved(posed, kInnerUpperLip).z(), -0.5f);
    EXPECT_LT(Moved(posed, kInnerLowerLip).z(), -0.5f);
  }
}

TEST(FaceRig, MusclesLeaveFarRegionsStill) {
  const FaceRig& rig = ShippedIctRig();
  const auto& rest = rig.mesh().rest_positions_mm;
  for (const auto& m : rig.muscles()) {
    const auto posed = Posed(m.name, 1.0f);
    const bool upper_face = m.name.find("frontalis") != std::string::npos || m.name == "procerus" ||
                            m.name.find("oculi") != std::string::npos;
    for (uint32_t v = 0; v < 9409; ++v) {
      const Eigen::Vector3f& p = rest[v];
      const bool far = upper_face ? p.y() < -25.0f : p.y() > 45.0f;
      const bool other_side =
          (m.side == MuscleSide::kLeft && p.x() < -45.0f) || (m.side == MuscleSide::kRight && p.x() > 45.0f);
      if (far || other_side) {
        ASSERT_LT((posed[v] - p).norm(), 0.05f)
            << m.name << " moves far vertex " << v << " at " << p.transpose();
      }
    }
  }
}

TEST(FaceRig, NoNanAndNoLipCrossingAtAnySingleActivation) {
  const FaceRig& rig = ShippedIctRig();
  for (const auto& m : rig.muscles()) {
    for (int step = 1; step <= 10; ++step) {
      const float a = float(step) / 10.0f;
      const auto posed = Posed(m.name, a);
      for (const auto& p : posed) ASSERT_TRUE(p.allFinite()) << m.name << " at " << a;
      for (const auto& [upper, lower] : kLipPairs) {
        ASSERT_GT(posed[upper].y(), posed[lower].y()) << m.name << " at " << a << ": upper lip vertex "
                                                      << upper << " passed below lower lip vertex " << lower;
      }
    }
  }
}

TEST(FaceRig, UpperLipSkinNeverFollowsLowerLipMuscleAndTheReverse) {
  const FaceRig& rig = ShippedIctRig();
  const auto& rest = rig.mesh().rest_positions_mm;
  int upper = 0, lower = 0;
  for (const auto& s : rig.skin_attachments()) {
    const LipSide side = rig.LipSideOf(rest[s.vertex]);
    if (side == LipSide::kNone) continue;
    (side == LipSide::kUpper ? upper : lower)++;
    const Muscle& m = rig.muscles()[s.muscle];
    for (uint32_t mv : m.triangles[s.anchor.triangle]) {
      const LipSide muscle_side = m.lip_side[mv];
      EXPECT_TRUE(muscle_side == LipSide::kNone || muscle_side == side)
          << "skin vertex " << s.vertex << " attached across the lips to " << m.name;
    }
  }
  EXPECT_GT(upper, 100);
  EXPECT_GT(lower, 100);
}

TEST(FaceRig, PropagatesAlongConnectionsOnce) {
  const FaceRig& rig = ShippedIctRig();
  RigPose pose = rig.NeutralPose();
  pose.muscles[rig.FindMuscle("zygomatic_major_l").value()].contraction = 1.0f;
  RigState state;
  rig.Evaluate(pose, &state);
  // The smile muscle moves first, then the lip ring it pulls, then the inner ring the outer pulls
  // (`order` lists the muscles that moved, pullers first).
  ASSERT_GE(state.order.size(), 3u);
  EXPECT_EQ(rig.muscles()[state.order[0]].name, "zygomatic_major_l");
  std::vector<uint32_t> sorted = state.order;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end()) << "a muscle moved twice";
  auto position = [&](const std::string& name) {
    return std::find(state.order.begin(), state.order.end(), rig.FindMuscle(name).value()) -
           state.order.begin();
  };
  EXPECT_LT(position("orbicularis_oris_outer"), position("orbicularis_oris_inner"));
  EXPECT_EQ(std::find(state.order.begin(), state.order.end(), rig.FindMuscle("inner_frontalis_l").value()),
            state.order.end());
}

// The largest movement of any head vertex between two evaluations.
float LargestStep(const std::vector<Eigen::Vector3f>& a, const std::vector<Eigen::Vector3f>& b) {
  float worst = 0.0f;
  for (size_t v = 0; v < a.size(); ++v) worst = std::max(worst, (a[v] - b[v]).norm());
  return worst;
}

// A performance must not jump: an activation leaving zero, with the jaw open or shut, moves the
// skin by an amount proportional to the activation (it once teleported the lower lip by 11 mm when
// the lip ring left zero with the jaw at 0.3, because an active muscle stopped following the jaw).
TEST(FaceRig, EveryActivationMovesTheSkinContinuously) {
  const FaceRig& rig = ShippedIctRig();
  RigState state;
  std::vector<Eigen::Vector3f> before;
  // Evaluates `pose` with `channel` (one of its activations) at each of `levels` and returns the
  // largest step between consecutive levels.
  auto sweep = [&](const RigPose& pose, float* channel, std::initializer_list<float> levels) {
    float worst = 0.0f;
    bool first = true;
    for (float level : levels) {
      *channel = level;
      rig.Evaluate(pose, &state);
      if (!first) worst = std::max(worst, LargestStep(state.positions_mm, before));
      before = state.positions_mm;
      first = false;
    }
    return worst;
  };
  for (uint32_t m = 1; m < rig.muscles().size(); ++m) {
    for (float jaw : {0.0f, 0.1f, 0.3f}) {
      for (bool bulge : {false, true}) {
        RigPose pose = rig.NeutralPose();
        pose.muscles[0].contraction = jaw;
        MuscleActivation& a = pose.muscles[m];
        float* channel = bulge ? &a.bulge : &a.contraction;
        const std::string what =
            rig.muscles()[m].name + (bulge ? " bulge" : " contraction") + " at jaw " + std::to_string(jaw);
        // 0.2 mm per 0.0025 of activation, however the sweep is cut.
        EXPECT_LT(sweep(pose, channel, {0.0f, 0.0025f, 0.005f, 0.0075f, 0.01f}), 0.2f) << what;
        EXPECT_LT(sweep(pose, channel, {0.0f, 0.0001f}), 0.008f) << what;
        EXPECT_LT(sweep(pose, channel, {0.5f, 0.5025f}), 0.2f) << what;
      }
    }
  }
  // The jaw opening from shut and from half open, with another muscle held.
  for (const char* held : {"orbicularis_oris_outer",
                           "mentalis",
                           "zygomatic_major_l",
                           "risorius_l",
                           "depressor_labii_inferioris_l",
                           "triangularis_l"}) {
    RigPose pose = rig.NeutralPose();
    pose.muscles[rig.FindMuscle(held).value()].contraction = 0.5f;
    float* jaw = &pose.muscles[0].contraction;
    EXPECT_LT(sweep(pose, jaw, {0.0f, 0.0025f, 0.005f, 0.0075f, 0.01f}), 0.2f) << held;
    EXPECT_LT(sweep(pose, jaw, {0.0f, 0.0001f}), 0.008f) << held;
    EXPECT_LT(sweep(pose, jaw, {0.5f, 0.5025f}), 0.2f) << held;
  }
}

// Each active muscle contributes its own field (its action and what it drags along the
// connections), and the fields add: a pulled muscle that is active also follows its pullers.
TEST(FaceRig, ActiveMusclesFieldsAdd) {
  const FaceRig& rig = ShippedIctRig();
  const uint32_t outer = rig.FindMuscle("orbicularis_oris_outer").value();
  const uint32_t zyg = rig.FindMuscle("zygomatic_major_l").value();
  const uint32_t ment = rig.FindMuscle("mentalis").value();
  auto deltas = [&](std::vector<std::pair<uint32_t, float>> activations) {
    RigPose pose = rig.NeutralPose();
    for (const auto& [m, a] : activations) pose.muscles[m].contraction = a;
    RigState state;
    rig.Evaluate(pose, &state);
    return state.all_muscle_delta_mm;
  };
  const auto both = deltas({{outer, 0.4f}, {zyg, 0.7f}, {ment, 0.3f}});
  const auto a = deltas({{outer, 0.4f}}), b = deltas({{zyg, 0.7f}}), c = deltas({{ment, 0.3f}});
  for (size_t v = 0; v < both.size(); ++v) EXPECT_LT((both[v] - a[v] - b[v] - c[v]).norm(), 1e-4f) << v;
  // With the jaw open, the lip ring and chin still ride the jaw when they contract a little.
  const auto jaw = deltas({{0, 0.3f}});
  const auto jaw_and_ring = deltas({{0, 0.3f}, {outer, 0.002f}, {ment, 0.002f}});
  float moved = 0.0f;
  for (size_t v = 0; v < jaw.size(); ++v) {
    moved = std::max(moved, jaw[v].norm());
    EXPECT_LT((jaw_and_ring[v] - jaw[v]).norm(), 0.05f) << v;
  }
  EXPECT_GT(moved, 5.0f);
}

TEST(FaceRig, BulgeMovesOutwardWithoutContraction) {
  const FaceRig& rig = ShippedIctRig();
  RigPose pose = rig.NeutralPose();
  const uint32_t zyg = rig.FindMuscle("zygomatic_major_l").value();
  pose.muscles[zyg].bulge = 1.0f;
  RigState state;
  rig.Evaluate(pose, &state);
  const Muscle& m = rig.muscles()[zyg];
  const size_t middle = m.rest_mm.size() / 2;
  EXPECT_GT(state.muscle_delta_mm[zyg][middle].norm(), 0.5f);
}

TEST(FaceRig, BlinkClosesTheLidsOverAStillEyeball) {
  const FaceRig& rig = ShippedIctRig();
  const auto& rest = rig.mesh().rest_positions_mm;
  RigPose pose = rig.NeutralPose();
  pose.blink_l = 1.0f;
  RigState state;
  rig.Evaluate(pose, &state);
  const float open = rest[kUpperLidL].y() - rest[kLowerLidL].y();
  const float closed = state.positions_mm[kUpperLidL].y() - state.positions_mm[kLowerLidL].y();
  EXPECT_GT(open, 7.0f);
  EXPECT_LT(closed, 2.0f) << "the upper lid stops " << closed << " mm above the lower";
  const MeshPart& eyeball = *rig.mesh().FindPart("eyeball_l");
  for (uint32_t v = eyeball.first_vertex; v < eyeball.first_vertex + eyeball.vertex_count; ++v) {
    ASSERT_EQ(state.positions_mm[v], rest[v]);
  }
  // The lid slides over the eyeball, never into it.
  const Eyeball& eye = rig.eyeball(MuscleSide::kLeft);
  EXPECT_GT((state.positions_mm[kUpperLidL] - eye.centre_mm).norm(), eye.radius_mm);
}

TEST(FaceRig, LowerTeethGumsAndTongueRideTheJawUpperTeethStay) {
  const FaceRig& rig = ShippedIctRig();
  const auto& rest = rig.mesh().rest_positions_mm;
  const auto posed = Posed("jaw", 1.0f);
  const Eigen::Isometry3f jaw =
      JawTransform(rig.definition().jaw.hinge, rig.definition().jaw.max_opening_deg);
  const MeshPart& lower = *rig.mesh().FindPart("lower_teeth");
  const MeshPart& upper = *rig.mesh().FindPart("upper_teeth");
  for (uint32_t v = lower.first_vertex; v < lower.first_vertex + lower.vertex_count; ++v) {
    ASSERT_LT((posed[v] - jaw * rest[v]).norm(), 1e-3f);
  }
  for (uint32_t v = upper.first_vertex; v < upper.first_vertex + upper.vertex_count; ++v) {
    ASSERT_EQ(posed[v], rest[v]);
  }
  for (uint32_t v : rig.tongue_vertices()) ASSERT_LT((posed[v] - jaw * rest[v]).norm(), 1e-3f) << v;
}

TEST(FaceRig, TonguePosesMoveTheTip) {
  const FaceRig& rig = ShippedIctRig();
  ASSERT_GT(rig.tongue_vertices().size(), 300u);
  const auto& visemes = rig.definition().tongue.visemes;
  for (const char* name :
       {"A", "Ah", "Aah", "E-K", "Oh", "Ooh-Q", "B-M-P", "D-T", "Ch-J-Sh", "F-V", "L-N", "R", "S", "Th"}) {
    EXPECT_TRUE(visemes.count(name)) << "no tongue pose for viseme " << name;
  }
  RigPose pose = rig.NeutralPose();
  pose.tongue = visemes.at("D-T");
  RigState state;
  rig.Evaluate(pose, &state);
  const auto& rest = rig.mesh().rest_positions_mm;
  float tip_rise = 0.0f;
  for (uint32_t v : rig.tongue_vertices())
    tip_rise = std::max(tip_rise, state.positions_mm[v].y() - rest[v].y());
  EXPECT_GT(tip_rise, 0.8f * visemes.at("D-T").tip_up_mm);
}

TEST(FaceRig, GazeTurnsBothEyeballs) {
  const FaceRig& rig = ShippedIctRig();
  RigPose pose = rig.NeutralPose();
  pose.gaze_target_mm = Eigen::Vector3f(300.0f, 36.0f, 600.0f);  // to the subject's left
  RigState state;
  rig.Evaluate(pose, &state);
  for (MuscleSide side : {MuscleSide::kLeft, MuscleSide::kRight}) {
    const Eyeball& eye = rig.eyeball(side);
    Eigen::Vector3f iris = Eigen::Vector3f::Zero();
    for (uint32_t v = eye.part.first_vertex + 770; v < eye.part.first_vertex + eye.part.vertex_count; ++v) {
      iris += state.positions_mm[v];
    }
    iris /= float(eye.part.vertex_count - 770);
    const Eigen::Vector3f gaze = (iris - eye.centre_mm).normalized();
    EXPECT_GT(gaze.dot((*pose.gaze_target_mm - eye.centre_mm).normalized()), 0.999f);
  }
}

TEST(FaceRig, ValidateRejectsOutOfRangePoses) {
  const FaceRig& rig = ShippedIctRig();
  RigPose pose = rig.NeutralPose();
  pose.muscles[3].contraction = 1.5f;
  EXPECT_FALSE(rig.Validate(pose).ok());
  pose = rig.NeutralPose();
  pose.muscles.pop_back();
  EXPECT_FALSE(rig.Validate(pose).ok());
  pose = rig.NeutralPose();
  pose.blink_r = std::nanf("");
  EXPECT_FALSE(rig.Validate(pose).ok());
}

// Bad rig files: a clear error naming the entry, never a crash.
class BadRig : public ::testing::Test {
 protected:
  nlohmann::json rig_ = nlohmann::json::parse(ShippedRigText());

  nlohmann::json& MuscleEntry(const std::string& name) {
    for (auto& m : rig_["muscles"]) {
      if (m["name"] == name) return m;
    }
    throw std::runtime_error("no muscle " + name);
  }

  std::string Error() {
    auto parsed = ParseRigDefinition(rig_.dump(), "rig.json");
    if (!parsed.ok()) return parsed.status().message();
    auto built = FaceRig::Build(mimic::testing::ShippedIctHead(), parsed.value());
    return built.ok() ? std::string() : built.status().message();
  }
};

TEST_F(BadRig, UnknownMuscleInAConnection) {
  MuscleEntry("zygomatic_major")["connections"].push_back("buccinator");
  EXPECT_EQ(Error(), "rig.json: muscle 'zygomatic_major_l': connection 'buccinator' names no muscle");
}

TEST_F(BadRig, ConnectionsThatFormACycle) {
  MuscleEntry("orbicularis_oris_inner")["connections"] = {"zygomatic_major"};
  const std::string error = Error();
  EXPECT_NE(error.find("connections form a cycle"), std::string::npos) << error;
  EXPECT_NE(error.find("orbicularis_oris_inner"), std::string::npos) << error;
}

TEST_F(BadRig, ZeroFalloffRadius) {
  MuscleEntry("mentalis")["influence_mm"] = 0;
  EXPECT_EQ(Error(), "rig.json.muscles[9] (mentalis).influence_mm: must be greater than zero");
}

TEST_F(BadRig, FullStrengthBeyondTheFalloffRadius) {
  MuscleEntry("mentalis")["full_influence_mm"] = 20.0;
  EXPECT_EQ(
      Error(),
      "rig.json.muscles[9] (mentalis).full_influence_mm: must be at least 0 and less than influence_mm");
}

TEST_F(BadRig, MissingSkinPoints) {
  MuscleEntry("risorius").erase("skin_points");
  EXPECT_EQ(Error(), "rig.json.muscles[6] (risorius).skin_points: is missing");
}

TEST_F(BadRig, RowWithAPointMissing) {
  MuscleEntry("mentalis")["skin_points"][1].erase(0);
  EXPECT_EQ(Error(), "rig.json.muscles[9] (mentalis).skin_points[1]: has 2 points, row 0 has 3");
}

TEST_F(BadRig, SkinPointOffTheFace) {
  MuscleEntry("mentalis")["skin_points"][0][1] = {0.0, -50.0, 300.0};
  const std::string error = Error();
  EXPECT_NE(error.find("rig muscle 'mentalis': skin point row 0"), std::string::npos) << error;
}

TEST_F(BadRig, UnknownContractionType) {
  MuscleEntry("mentalis")["contraction"]["type"] = "spiral";
  EXPECT_EQ(
      Error(),
      "rig.json.muscles[9] (mentalis).contraction.type: must be \"linear\" or \"sphincter\", not \"spiral\"");
}

TEST_F(BadRig, NotJson) {
  auto parsed = ParseRigDefinition("{\"format\": \"mimic-rig\",", "rig.json");
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.status().message().find("rig.json: not valid JSON at byte"), std::string::npos);
}

TEST(BadRigMesh, MeshWithoutTheExpectedParts) {
  auto definition = ReadRigDefinition(mimic::testing::ShippedIctRigPath());
  ASSERT_TRUE(definition.ok());
  FaceMesh mesh = mimic::testing::ShippedIctHead();
  mesh.parts.erase(
      std::remove_if(
          mesh.parts.begin(), mesh.parts.end(), [](const MeshPart& p) { return p.name == "mouth_socket"; }),
      mesh.parts.end());
  auto built = FaceRig::Build(mesh, definition.value());
  ASSERT_FALSE(built.ok());
  EXPECT_EQ(built.status().message(), "rig skin_parts: the mesh has no part 'mouth_socket'");
}

TEST(BadRigMesh, MissingFile) {
  auto definition = ReadRigDefinition("/nonexistent/rig.json");
  ASSERT_FALSE(definition.ok());
  EXPECT_EQ(definition.status().message(), "/nonexistent/rig.json: cannot open the rig file");
}

// Given muscle deltas, the skin moves by its map's full-precision weights: the packed weights the
// frame runs on (and the vector kernel where the processor has one) agree with them.
TEST(FaceRig, MuscleDeltasMoveTheSkinByItsMap) {
  const FaceRig& rig = ShippedIctRig();
  RigState state;
  state.all_muscle_delta_mm.resize(rig.muscle_vertex_count());
  for (size_t v = 0; v < state.all_muscle_delta_mm.size(); ++v) {
    const float t = float(v);
    state.all_muscle_delta_mm[v] =
        Eigen::Vector3f(std::sin(0.37f * t), std::cos(0.21f * t), std::sin(0.11f * t + 1.0f));
  }
  rig.EvaluateFromMuscleDeltas(rig.NeutralPose(), &state);
  std::vector<uint8_t> in_contact(rig.mesh().rest_positions_mm.size(), 0);
  for (const auto& pair : rig.lip_contacts()) in_contact[pair[0]] = in_contact[pair[1]] = 1;
  size_t checked = 0;
  float worst = 0.0f;
  for (uint32_t v = 0; v < rig.mesh().rest_positions_mm.size(); ++v) {
    const auto row = rig.SkinWeightsOf(v);
    if (row.empty() || in_contact[v]) continue;
    Eigen::Vector3f expected = Eigen::Vector3f::Zero();
    for (const auto& w : row) expected += w.weight * state.all_muscle_delta_mm[w.muscle_vertex];
    worst = std::max(worst, (state.positions_mm[v] - rig.mesh().rest_positions_mm[v] - expected).norm());
    ++checked;
  }
  EXPECT_GT(checked, 10000u);
  EXPECT_LT(worst, 2e-3f);
}

}  // namespace
}  // namespace mimic::face
