#include "mimic/face/jaw.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "mimic/face/rig_fit.h"
#include "support/ict_head.h"
#include "support/test_data.h"

namespace mimic::face {
namespace {

TEST(JawTransform, RotatesAboutTheHinge) {
  const JawHinge hinge = IctJawHinge();
  const Eigen::Isometry3f t = JawTransform(hinge, 25.0f);
  // Points on the axis stay; a chin point below and in front goes down and back.
  EXPECT_TRUE((t * hinge.pivot_mm).isApprox(hinge.pivot_mm, 1e-5f));
  EXPECT_TRUE((t * (hinge.pivot_mm + 40.0f * Eigen::Vector3f::UnitX()))
                  .isApprox(hinge.pivot_mm + 40.0f * Eigen::Vector3f::UnitX(), 1e-4f));
  const Eigen::Vector3f chin = hinge.pivot_mm + Eigen::Vector3f(0.0f, -60.0f, 80.0f);
  const Eigen::Vector3f moved = t * chin;
  EXPECT_LT(moved.y(), chin.y());
  EXPECT_LT(moved.z(), chin.z());
  EXPECT_NEAR((moved - hinge.pivot_mm).norm(), (chin - hinge.pivot_mm).norm(), 1e-3f);
  EXPECT_TRUE(JawTransform(hinge, 0.0f).isApprox(Eigen::Isometry3f::Identity()));
}

// The hinge against the artist's jawOpen target: at the best single angle the rig's lower teeth
// lie within 0.5 mm of the target's, and the upper teeth do not move.
TEST(RotateWithJaw, LowerTeethFollowTheIctJawOpenTarget) {
  const auto shared = mimic::testing::SharedFaceDir();
  if (shared.empty())
    GTEST_SKIP() << "the ICT targets are kept outside the repository; set MIMIC_SHARED_FACE_DIR";
  const FaceMesh* neutral = &mimic::testing::ShippedIctHead();
  auto target = LoadFaceMesh(shared / "ict-facekit" / "jawOpen.obj", IctFaceParts(), 10.0f);
  ASSERT_TRUE(target.ok()) << target.status().ToString();
  const MeshPart& lower = *neutral->FindPart("lower_teeth");
  const MeshPart& upper = *neutral->FindPart("upper_teeth");
  const JawHinge hinge = IctJawHinge();

  std::vector<Eigen::Vector3f> posed = neutral->rest_positions_mm;
  auto squared_error = [&](float degrees) {
    RotateWithJaw(hinge, degrees, lower, neutral->rest_positions_mm, posed);
    double sum = 0.0;
    for (uint32_t v = lower.first_vertex; v < lower.first_vertex + lower.vertex_count; ++v) {
      sum += (posed[v] - target->rest_positions_mm[v]).squaredNorm();
    }
    return sum;
  };
  // The error is unimodal in the angle.
  const float angle = GoldenSectionMinimum(squared_error, 0.0f, 45.0f, 60);
  EXPECT_NEAR(angle, 25.3f, 0.5f);
  RotateWithJaw(hinge, angle, lower, neutral->rest_positions_mm, posed);
  float worst = 0.0f;
  for (uint32_t v = lower.first_vertex; v < lower.first_vertex + lower.vertex_count; ++v) {
    worst = std::max(worst, (posed[v] - target->rest_positions_mm[v]).norm());
  }
  EXPECT_LE(worst, 0.5f) << "at " << angle << " degrees";
  float upper_motion = 0.0f;
  for (uint32_t v = upper.first_vertex; v < upper.first_vertex + upper.vertex_count; ++v) {
    upper_motion =
        std::max(upper_motion, (neutral->rest_positions_mm[v] - target->rest_positions_mm[v]).norm());
  }
  EXPECT_LT(upper_motion, 0.01f);
  std::printf("jaw fit: %.2f degrees, lower teeth max error %.3f mm\n", angle, worst);
}

}  // namespace
}  // namespace mimic::face
