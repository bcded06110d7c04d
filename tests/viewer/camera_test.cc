#include "mimic/viewer/camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mimic::viewer {
namespace {

using ::testing::HasSubstr;

const Eigen::AlignedBox3f kHeadBox(Eigen::Vector3f(-80, -120, -90), Eigen::Vector3f(80, 110, 110));

TEST(ParseView, AcceptsTheThreeNames) {
  for (View v : {View::kFront, View::kSide, View::kThreeQuarter}) {
    auto parsed = ParseView(ViewName(v));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, v);
  }
  EXPECT_EQ(*ParseView("three-quarter"), View::kThreeQuarter);
}

TEST(ParseView, ErrorListsTheValidNames) {
  auto parsed = ParseView("top");
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(parsed.status().message(), HasSubstr("'top'"));
  EXPECT_THAT(parsed.status().message(), HasSubstr("front, side, three-quarter"));
  EXPECT_FALSE(ParseView("Front").ok());
  EXPECT_FALSE(ParseView("").ok());
}

TEST(Camera, FrontViewShowsTheSubjectsLeftOnTheRightAndUpAtTheTop) {
  auto camera = Camera::Framing(kHeadBox, View::kFront, 4.0f / 3.0f);
  ASSERT_TRUE(camera.ok());
  const Eigen::Vector3f centre = kHeadBox.center();
  const Eigen::Vector2f c = camera->ProjectToPixel(centre, 320, 240);
  EXPECT_NEAR(c.x(), 160.0f, 1e-3f);
  EXPECT_NEAR(c.y(), 120.0f, 1e-3f);
  EXPECT_GT(camera->ProjectToPixel(centre + Eigen::Vector3f(50, 0, 0), 320, 240).x(), 160.0f);
  EXPECT_LT(camera->ProjectToPixel(centre + Eigen::Vector3f(0, 50, 0), 320, 240).y(), 120.0f);
  EXPECT_GT(camera->eye_mm().z(), kHeadBox.max().z());
}

TEST(Camera, SideViewLooksAtTheSubjectsRightWithTheNoseToTheRight) {
  auto camera = Camera::Framing(kHeadBox, View::kSide, 1.0f);
  ASSERT_TRUE(camera.ok());
  EXPECT_LT(camera->eye_mm().x(), kHeadBox.min().x());
  const Eigen::Vector3f centre = kHeadBox.center();
  EXPECT_GT(camera->ProjectToPixel(centre + Eigen::Vector3f(0, 0, 50), 100, 100).x(), 50.0f);
}

TEST(Camera, ThreeQuarterViewIsFortyDegreesTowardsTheSubjectsRight) {
  auto camera = Camera::Framing(kHeadBox, View::kThreeQuarter, 1.0f);
  ASSERT_TRUE(camera.ok());
  const Eigen::Vector3f towards = (camera->eye_mm() - kHeadBox.center()).normalized();
  EXPECT_NEAR(std::atan2(-towards.x(), towards.z()) * 180.0f / 3.14159265f, 40.0f, 1e-3f);
  EXPECT_NEAR(towards.y(), 0.0f, 1e-6f);
}

TEST(Camera, EveryCornerOfTheBoxIsInsideTheImageAndOneTouchesTheMargin) {
  for (View v : {View::kFront, View::kSide, View::kThreeQuarter}) {
    for (float aspect : {0.5f, 1.0f, 16.0f / 9.0f}) {
      const int width = int(200 * aspect);
      auto camera = Camera::Framing(kHeadBox, v, aspect);
      ASSERT_TRUE(camera.ok());
      float closest_to_edge = 1.0f;  // as a fraction of the half-size
      for (int i = 0; i < 8; ++i) {
        const Eigen::Vector2f p =
            camera->ProjectToPixel(kHeadBox.corner(Eigen::AlignedBox3f::CornerType(i)), width, 200);
        const float fx = 1.0f - std::abs(p.x() - width / 2.0f) / (width / 2.0f);
        const float fy = 1.0f - std::abs(p.y() - 100.0f) / 100.0f;
        EXPECT_GE(fx, 0.0f) << ViewName(v) << " aspect " << aspect;
        EXPECT_GE(fy, 0.0f) << ViewName(v) << " aspect " << aspect;
        closest_to_edge = std::min({closest_to_edge, fx, fy});
      }
      EXPECT_NEAR(closest_to_edge, 1.0f - 1.0f / CameraOptions{}.margin, 1e-3f) << ViewName(v);
    }
  }
}

TEST(Camera, DepthRangeHoldsTheBox) {
  auto camera = Camera::Framing(kHeadBox, View::kThreeQuarter, 1.5f);
  ASSERT_TRUE(camera.ok());
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector4f clip = camera->clip_from_view() * camera->view_from_face() *
                                 kHeadBox.corner(Eigen::AlignedBox3f::CornerType(i)).homogeneous();
    EXPECT_GT(clip.z() / clip.w(), -1.0f);
    EXPECT_LT(clip.z() / clip.w(), 1.0f);
  }
}

TEST(Camera, RejectsAnEmptyBoxABadAspectAndBadOptions) {
  EXPECT_FALSE(Camera::Framing(Eigen::AlignedBox3f(), View::kFront, 1.0f).ok());
  EXPECT_FALSE(Camera::Framing(kHeadBox, View::kFront, 0.0f).ok());
  EXPECT_FALSE(Camera::Framing(kHeadBox, View::kFront, 1.0f, {.vertical_fov_deg = 0.0f}).ok());
  EXPECT_FALSE(Camera::Framing(kHeadBox, View::kFront, 1.0f, {.margin = 0.5f}).ok());
}

TEST(Camera, BoundsOfPointsIsTheirBox) {
  const std::vector<Eigen::Vector3f> points = {{1, 2, 3}, {-1, 5, 0}, {0, 0, 9}};
  const Eigen::AlignedBox3f box = BoundsOf(points);
  EXPECT_EQ(box.min(), Eigen::Vector3f(-1, 0, 0));
  EXPECT_EQ(box.max(), Eigen::Vector3f(1, 5, 9));
  EXPECT_TRUE(BoundsOf({}).isEmpty());
}

}  // namespace
}  // namespace mimic::viewer
