// The rig against the ICT artist targets: with the best single activation level, how much of each
// target's displacement field the rig explains. Normalised residual = |d_rig - d_target| / |d_target|
// over every vertex of the head.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "mimic/face/rig.h"
#include "support/ict_rig.h"
#include "support/test_data.h"

namespace mimic::face {
namespace {

struct Fit {
  float activation = 0.0f;
  double residual = 0.0;
};

// `pose_at(a)` poses the rig at activation a; the residual is unimodal enough in a for a coarse
// scan followed by golden-section refinement.
Fit BestFit(const FaceRig& rig, const FaceMesh& target, const std::function<RigPose(float)>& pose_at) {
  const auto& rest = rig.mesh().rest_positions_mm;
  double target_norm = 0.0;
  for (size_t v = 0; v < rest.size(); ++v)
    target_norm += (target.rest_positions_mm[v] - rest[v]).squaredNorm();
  RigState state;
  auto residual = [&](float a) {
    rig.Evaluate(pose_at(a), &state);
    double sum = 0.0;
    for (size_t v = 0; v < rest.size(); ++v) {
      sum += (state.positions_mm[v] - target.rest_positions_mm[v]).squaredNorm();
    }
    return std::sqrt(sum / target_norm);
  };
  Fit best{0.0f, residual(0.0f)};
  for (int i = 1; i <= 20; ++i) {
    const double r = residual(float(i) / 20.0f);
    if (r < best.residual) best = {float(i) / 20.0f, r};
  }
  float lo = std::max(0.0f, best.activation - 0.05f), hi = std::min(1.0f, best.activation + 0.05f);
  for (int i = 0; i < 30; ++i) {
    const float c = hi - 0.618034f * (hi - lo), d = lo + 0.618034f * (hi - lo);
    if (residual(c) < residual(d)) {
      hi = d;
    } else {
      lo = c;
    }
  }
  const float a = 0.5f * (lo + hi);
  const double r = residual(a);
  return r < best.residual ? Fit{a, r} : best;
}

class RigTargets : public ::testing::Test {
 protected:
  void SetUp() override {
    shared_ = mimic::testing::SharedFaceDir();
    if (shared_.empty())
      GTEST_SKIP() << "the ICT targets are kept outside the repository; set MIMIC_SHARED_FACE_DIR";
  }

  Fit FitTarget(const std::string& target_name, const std::vector<std::string>& muscles, bool blink = false) {
    const FaceRig& rig = mimic::testing::ShippedIctRig();
    auto target = LoadFaceMesh(shared_ / "ict-facekit" / (target_name + ".obj"), IctFaceParts(), 10.0f);
    EXPECT_TRUE(target.ok()) << target.status().ToString();
    if (!target.ok()) return {};
    std::vector<uint32_t> indices;
    for (const auto& m : muscles) indices.push_back(rig.FindMuscle(m).value());
    const Fit fit = BestFit(rig, target.value(), [&](float a) {
      RigPose pose = rig.NeutralPose();
      for (uint32_t i : indices) pose.muscles[i].contraction = a;
      if (blink) pose.blink_l = a;
      return pose;
    });
    std::cout << target_name << ": normalised residual " << fit.residual << " at activation "
              << fit.activation << "\n";
    RecordProperty(target_name + "_residual", std::to_string(fit.residual));
    return fit;
  }

  std::filesystem::path shared_;
};

TEST_F(RigTargets, JawExplainsJawOpen) {
  const Fit fit = FitTarget("jawOpen", {"jaw"});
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
  float lo = 0.0f, hi = 1.0f;
  for (int i = 0; i < 40; ++i) {
    const float c = hi - 0.618034f * (hi - lo), d = lo + 0.618034f * (hi - lo);
    if (worst_at(c) < worst_at(d)) {
      hi = d;
    } else {
      lo = c;
    }
  }
  const float worst = worst_at(0.5f * (lo + hi));
  std::cout << "jawOpen: lower teeth within " << worst << " mm at "
            << 0.5f * (lo + hi) * rig.definition().jaw.max_opening_deg << " degrees\n";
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

}  // namespace
}  // namespace mimic::face
