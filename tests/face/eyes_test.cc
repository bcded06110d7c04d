#include "mimic/face/eyes.h"

#include <gtest/gtest.h>

#include <cmath>

#include "support/ict_head.h"

namespace mimic::face {
namespace {

// ICT eyeballs: 770 vertices of the clear shell, then 800 of the eyeball with its iris.
constexpr uint32_t kIctShell = 770;

class EyesTest : public ::testing::Test {
 protected:
  const FaceMesh* mesh_ = &mimic::testing::ShippedIctHead();
};

TEST_F(EyesTest, FitsTheIctEyeballs) {
  auto left = FitEyeball(*mesh_, *mesh_->FindPart("eyeball_l"), kIctShell);
  auto right = FitEyeball(*mesh_, *mesh_->FindPart("eyeball_r"), kIctShell);
  ASSERT_TRUE(left.ok()) << left.status().ToString();
  ASSERT_TRUE(right.ok());
  // Measured on the files: centres (+-31.16, 36.02, 79.82) mm, radius about 15.8 mm.
  EXPECT_NEAR(left->centre_mm.x(), 31.16f, 0.5f);
  EXPECT_NEAR(right->centre_mm.x(), -31.16f, 0.5f);
  EXPECT_NEAR(left->centre_mm.y(), 36.02f, 0.5f);
  EXPECT_NEAR(left->centre_mm.z(), 79.82f, 0.5f);
  EXPECT_NEAR(left->radius_mm, 15.8f, 0.5f);
  // At rest the corneas face ahead and about 8 degrees outward (the model's eyes diverge, as the
  // optical axes of real eyes do), level, mirror images of each other.
  const float outward_deg = std::atan2(left->rest_gaze.x(), left->rest_gaze.z()) * 180.0f / 3.14159265f;
  EXPECT_GT(outward_deg, 5.0f);
  EXPECT_LT(outward_deg, 11.0f);
  EXPECT_LT(std::abs(left->rest_gaze.y()), 0.02f);
  EXPECT_NEAR(left->rest_gaze.x(), -right->rest_gaze.x(), 1e-3f);
}

TEST_F(EyesTest, TurnsTowardsATargetAboutTheCentre) {
  auto eye = FitEyeball(*mesh_, *mesh_->FindPart("eyeball_l"), kIctShell);
  ASSERT_TRUE(eye.ok());
  const Eigen::Vector3f target =
      eye->centre_mm + Eigen::Vector3f(300.0f, 0.0f, 500.0f);  // to the subject's left
  const Eigen::Quaternionf q = GazeRotation(*eye, target);
  EXPECT_TRUE((q * eye->rest_gaze).isApprox((target - eye->centre_mm).normalized(), 1e-5f));
  std::vector<Eigen::Vector3f> posed = mesh_->rest_positions_mm;
  RotateEyeball(*eye, q, mesh_->rest_positions_mm, posed);
  const uint32_t first = eye->part.first_vertex;
  float worst_radius_change = 0.0f;
  Eigen::Vector3f iris_rest = Eigen::Vector3f::Zero(), iris_posed = Eigen::Vector3f::Zero();
  for (uint32_t v = first; v < first + eye->part.vertex_count; ++v) {
    worst_radius_change = std::max(
        worst_radius_change,
        std::abs((posed[v] - eye->centre_mm).norm() - (mesh_->rest_positions_mm[v] - eye->centre_mm).norm()));
    if (v >= first + kIctShell) {
      iris_rest += mesh_->rest_positions_mm[v];
      iris_posed += posed[v];
    }
  }
  EXPECT_LT(worst_radius_change, 1e-3f);
  EXPECT_GT(iris_posed.x(), iris_rest.x()) << "the iris moves towards the target";
  // Nothing outside the eyeball moves.
  EXPECT_EQ(posed[first - 1], mesh_->rest_positions_mm[first - 1]);
  EXPECT_EQ(posed[first + eye->part.vertex_count], mesh_->rest_positions_mm[first + eye->part.vertex_count]);
  EXPECT_TRUE(GazeRotation(*eye, eye->centre_mm).isApprox(Eigen::Quaternionf::Identity()));
}

TEST_F(EyesTest, RejectsAPartWithoutAnIris) {
  const MeshPart& part = *mesh_->FindPart("eyeball_l");
  EXPECT_EQ(FitEyeball(*mesh_, part, part.vertex_count).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(FitEyeball(*mesh_, part, 3).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace mimic::face
