// The rig against the ICT artist targets: with the best single activation level, how much of each
// target's displacement field the rig explains. Normalised residual = |d_rig - d_target| / |d_target|
// over every vertex of the head.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "mimic/face/rig.h"
#include "mimic/face/rig_fit.h"
#include "support/ict_rig.h"
#include "support/test_data.h"

namespace mimic::face {
namespace {

class RigTargets : public ::testing::Test {
 protected:
  void SetUp() override {
    shared_ = mimic::testing::SharedFaceDir();
    if (shared_.empty())
      GTEST_SKIP() << "the ICT targets are kept outside the repository; set MIMIC_SHARED_FACE_DIR";
  }

  TargetFit FitTarget(const std::string& target_name,
                      const std::vector<std::string>& muscles,
                      bool blink = false) {
    const FaceRig& rig = mimic::testing::ShippedIctRig();
    auto mesh = LoadFaceMesh(shared_ / "ict-facekit" / (target_name + ".obj"), IctFaceParts(), 10.0f);
    EXPECT_TRUE(mesh.ok()) << mesh.status().ToString();
    if (!mesh.ok()) return {};
    TargetShape target{target_name, muscles, blink, 0.5, std::move(mesh.value())};
    auto fit = FitTargetShape(rig, target);
    EXPECT_TRUE(fit.ok()) << fit.status().ToString();
    if (!fit.ok()) return {};
    std::cout << target_name << ": normalised residual " << fit->residual << " at activation "
              << fit->activation << "\n";
    RecordProperty(target_name + "_residual", std::to_string(fit->residual));
    return fit.value();
  }

  std::filesystem::path shared_;
};

TEST_F(RigTargets, JawExplainsJawOpen) {
  const TargetFit fit = FitTarget("jawOpen", {"jaw"});
  EXPECT_LE(fit.residual, 0.15);
  // At the opening fitted on the teeth, the rig's lower teeth sit on the artist's.
  const FaceRig& rig = mimic::testing::ShippedIctRig();
  auto target = LoadFaceMesh(shared_ / "ict-facekit" / "jawOpen.obj", IctFaceParts(), 10.0f);
  ASSERT_TRUE(target.ok());
  const MeshPart& lower = *rig.mesh().FindPart("lower_teeth");
  RigState state;
  auto worst_at = [&](float opening) {
    RigPose pose = rig.NeutralPose();
    pose.muscles[0].contraction = opening;
    rig.Evaluate(pose, &state);
    float worst = 0.0f;
    for (uint32_t v = lower.first_vertex; v < lower.first_vertex + lower.vertex_count; ++v) {
      worst = std::max(worst, (state.positions_mm[v] - target->rest_positions_mm[v]).norm());
    }
    return worst;
  };
  const float opening = GoldenSectionMinimum(worst_at, 0.0f, 1.0f, 40);
  const float worst = worst_at(opening);
  std::cout << "jawOpen: lower teeth within " << worst << " mm at "
            << opening * rig.definition().jaw.max_opening_deg << " degrees\n";
  EXPECT_LT(worst, 0.5f);
}

TEST_F(RigTargets, ZygomaticMajorExplainsMouthSmile) {
  EXPECT_LE(FitTarget("mouthSmile_L", {"zygomatic_major_l"}).residual, 0.5);
}

TEST_F(RigTargets, OrbicularisOrisExplainsMouthPucker) {
  EXPECT_LE(FitTarget("mouthPucker", {"orbicularis_oris_outer"}).residual, 0.5);
}

TEST_F(RigTargets, InnerFrontalisExplainsBrowInnerUp) {
  EXPECT_LE(FitTarget("browInnerUp_L", {"inner_frontalis_l"}).residual, 0.5);
}

TEST_F(RigTargets, OrbicularisOculiAndLidExplainEyeBlink) {
  EXPECT_LE(FitTarget("eyeBlink_L", {"orbicularis_oculi_l"}, /*blink=*/true).residual, 0.5);
}

// The tuner finds its way back: with the smile muscle's pull cut, tuning that one number on the
// smile target raises it again and lowers the residual.
TEST_F(RigTargets, TuningRestoresADetunedPull) {
  std::ifstream in(mimic::testing::ShippedIctRigPath());
  std::stringstream text;
  text << in.rdbuf();
  auto doc = nlohmann::ordered_json::parse(text.str());
  size_t zygomatic = 0;
  while (doc["muscles"][zygomatic]["name"] != "zygomatic_major") ++zygomatic;
  const std::string pointer = "/muscles/" + std::to_string(zygomatic) + "/contraction/pull_mm";
  const double shipped = doc[nlohmann::ordered_json::json_pointer(pointer)].get<double>();
  doc[nlohmann::ordered_json::json_pointer(pointer)] = shipped - 6.0;

  const FaceMesh& neutral = mimic::testing::ShippedIctHead();
  auto targets = ReadFitTargets(doc.dump(), "rig.json", shared_ / "ict-facekit", neutral, 10.0f);
  ASSERT_TRUE(targets.ok()) << targets.status().ToString();
  ASSERT_EQ(targets->size(), 5u);
  std::vector<TargetShape> smile;
  for (auto& t : targets.value()) {
    if (t.name == "mouthSmile_L") smile.push_back(std::move(t));
  }
  ASSERT_EQ(smile.size(), 1u);
  auto detuned = ParseRigDefinition(doc.dump(), "rig.json");
  ASSERT_TRUE(detuned.ok());
  auto detuned_rig = FaceRig::Build(neutral, detuned.value());
  ASSERT_TRUE(detuned_rig.ok());
  const double before = FitTargetShape(detuned_rig.value(), smile[0]).value().residual;

  TuningOptions options;
  options.rounds = 1;
  options.only = {pointer};
  auto tuned = TuneRig(doc.dump(), "rig.json", neutral, smile, options);
  ASSERT_TRUE(tuned.ok()) << tuned.status().ToString();
  const auto result = nlohmann::json::parse(tuned->rig_json);
  EXPECT_GT(result[nlohmann::json::json_pointer(pointer)].get<double>(), shipped - 6.0);
  EXPECT_LT(tuned->fits[0].residual, before);
  // The tuned file is a rig file again, in its author's order, with points on one line.
  EXPECT_TRUE(ParseRigDefinition(tuned->rig_json, "tuned.json").ok());
  EXPECT_EQ(tuned->rig_json.rfind("{\n  \"format\": \"mimic-rig\"", 0), 0u) << tuned->rig_json.substr(0, 80);
  EXPECT_NE(tuned->rig_json.find("\"pivot_mm\": [0"), std::string::npos);
}

TEST(RigFit, TargetsMustMatchTheRigMesh) {
  const FaceRig& rig = mimic::testing::ShippedIctRig();
  TargetShape target{"tiny", {"jaw"}, false, 0.5, FaceMesh{}};
  target.mesh.rest_positions_mm.resize(3);
  auto fit = FitTargetShape(rig, target);
  ASSERT_FALSE(fit.ok());
  EXPECT_EQ(fit.status().message(), "target 'tiny' has 3 vertices, the rig's mesh 26719");
  target.mesh = rig.mesh();
  target.muscles = {"buccinator"};
  EXPECT_EQ(FitTargetShape(rig, target).status().message(),
            "target 'tiny': the rig has no muscle 'buccinator'");
}

}  // namespace
}  // namespace mimic::face
