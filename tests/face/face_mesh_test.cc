#include "mimic/face/face_mesh.h"

#include <gtest/gtest.h>

#include <fstream>

#include "support/ict_head.h"
#include "support/temp_dir.h"

namespace mimic::face {
namespace {

class ShippedHeadTest : public ::testing::Test {
 protected:
  const FaceMesh* mesh_ = &mimic::testing::ShippedIctHead();
};

TEST_F(ShippedHeadTest, HasTheIctPartsAndCounts) {
  EXPECT_EQ(mesh_->rest_positions_mm.size(), 26719u);
  // 25,836 quads and 548 triangles.
  EXPECT_EQ(mesh_->triangles.size(), 25836u * 2 + 548u);
  EXPECT_EQ(mesh_->triangle_uvs.size(), mesh_->triangles.size());
  EXPECT_EQ(mesh_->materials.size(), 12u);
  const MeshPart* teeth = mesh_->FindPart("lower_teeth");
  ASSERT_NE(teeth, nullptr);
  EXPECT_EQ(teeth->first_vertex, 19247u);
  EXPECT_TRUE(teeth->Contains(21450));
  EXPECT_FALSE(teeth->Contains(21451));
  EXPECT_FALSE(teeth->Contains(19246));
  EXPECT_EQ(mesh_->FindPart("no_such_part"), nullptr);
}

TEST_F(ShippedHeadTest, IsInMillimetresInTheFaceFrame) {
  // The nose tip (Multi-PIE landmark 30) sits forward on the mid-line, 130.7 mm out.
  const Eigen::Vector3f nose = mesh_->rest_positions_mm[4857];
  EXPECT_NEAR(nose.x(), 0.0f, 0.5f);
  EXPECT_NEAR(nose.z(), 130.7f, 1.0f);
  // Outer eye corners (landmarks 36 and 45): the subject's right at -x, left at +x, ~9 cm apart.
  const Eigen::Vector3f right_eye = mesh_->rest_positions_mm[1507];
  const Eigen::Vector3f left_eye = mesh_->rest_positions_mm[3721];
  EXPECT_LT(right_eye.x(), 0.0f);
  EXPECT_GT(left_eye.x(), 0.0f);
  EXPECT_NEAR((left_eye - right_eye).norm(), 90.0f, 15.0f);
  EXPECT_GT(left_eye.y(), nose.y());
}

TEST_F(ShippedHeadTest, NormalsPointOutOfTheFace) {
  std::vector<Eigen::Vector3f> normals;
  ComputeVertexNormals(mesh_->rest_positions_mm, mesh_->triangles, &normals);
  ASSERT_EQ(normals.size(), mesh_->rest_positions_mm.size());
  EXPECT_GT(normals[4857].z(), 0.7f) << "nose tip faces forward";
  EXPECT_NEAR(normals[4857].norm(), 1.0f, 1e-5f);
}

TEST(LoadFaceMesh, NamesTheMissingPart) {
  mimic::testing::TempDir dir;
  { std::ofstream(dir / "small.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"; }
  auto mesh = LoadFaceMesh(dir / "small.obj", IctFaceParts(), 10.0f);
  ASSERT_FALSE(mesh.ok());
  EXPECT_NE(mesh.status().message().find("has 3 vertices, its parts need 26719"), std::string::npos)
      << mesh.status().message();
  EXPECT_NE(mesh.status().message().find("eyelashes_r"), std::string::npos);
  std::vector<MeshPart> gap = {{"a", 0, 2}, {"b", 3, 1}};
  EXPECT_EQ(LoadFaceMesh(dir / "small.obj", gap, 10.0f).status().code(), StatusCode::kInvalidArgument);
  std::vector<MeshPart> fits = {{"tri", 0, 3}};
  EXPECT_TRUE(LoadFaceMesh(dir / "small.obj", fits, 10.0f).ok());
  EXPECT_FALSE(LoadFaceMesh(dir / "small.obj", fits, 0.0f).ok());
}

}  // namespace
}  // namespace mimic::face
