#include "mimic/viewer/camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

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

void ExpectSameCamera(const Camera& a, const Camera& b, const std::string& what) {
  EXPECT_TRUE(a.view_from_face().isApprox(b.view_from_face(), 1e-5f)) << what << "\n"
                                                                      << a.view_from_face() << "\n"
                                                                      << b.view_from_face();
  EXPECT_TRUE(a.clip_from_view().isApprox(b.clip_from_view(), 1e-5f)) << what;
  EXPECT_LT((a.eye_mm() - b.eye_mm()).norm(), 1e-3f) << what;
}

TEST(Orbit, ThePoseOfEachViewIsThatViewsFraming) {
  EXPECT_EQ(OrbitPose::Of(View::kSide).yaw_deg, 90.0f);
  for (View v : {View::kFront, View::kSide, View::kThreeQuarter}) {
    for (float aspect : {0.75f, 16.0f / 9.0f}) {
      auto framing = Camera::Framing(kHeadBox, v, aspect);
      auto orbit = Camera::Orbit(kHeadBox, OrbitPose::Of(v), aspect);
      ASSERT_TRUE(framing.ok());
      ASSERT_TRUE(orbit.ok());
      ExpectSameCamera(*orbit, *framing, std::string(ViewName(v)));
    }
  }
  auto front = Camera::Orbit(kHeadBox, {}, 1.5f);
  ASSERT_TRUE(front.ok());
  ExpectSameCamera(*front, *Camera::Framing(kHeadBox, View::kFront, 1.5f), "default pose");
}

TEST(Orbit, PitchRaisesTheCameraAndKeepsUpUp) {
  auto camera = Camera::Orbit(kHeadBox, {.pitch_deg = 30.0f}, 1.0f);
  ASSERT_TRUE(camera.ok());
  const Eigen::Vector3f towards = (camera->eye_mm() - kHeadBox.center()).normalized();
  EXPECT_NEAR(std::asin(towards.y()) * 180.0f / 3.14159265f, 30.0f, 1e-3f);
  EXPECT_NEAR(towards.x(), 0.0f, 1e-6f);
  const Eigen::Vector3f centre = kHeadBox.center();
  EXPECT_LT(camera->ProjectToPixel(centre + Eigen::Vector3f(0, 50, 0), 100, 100).y(), 50.0f);
  EXPECT_GT(camera->ProjectToPixel(centre + Eigen::Vector3f(50, 0, 0), 100, 100).x(), 50.0f);
}

TEST(Orbit, ZoomDividesTheDistanceAndPanMovesTheImage) {
  const Eigen::Vector3f centre = kHeadBox.center();
  auto framed = Camera::Orbit(kHeadBox, {}, 1.0f);
  auto zoomed = Camera::Orbit(kHeadBox, {.zoom = 2.0f}, 1.0f);
  ASSERT_TRUE(framed.ok());
  ASSERT_TRUE(zoomed.ok());
  EXPECT_NEAR((zoomed->eye_mm() - centre).norm(), (framed->eye_mm() - centre).norm() / 2.0f, 1e-3f);

  // Panning 10 mm right and up moves the camera so: the centre lands left of and below the middle.
  auto panned = Camera::Orbit(kHeadBox, {.pan_mm = {10.0f, 10.0f}}, 1.0f);
  ASSERT_TRUE(panned.ok());
  const Eigen::Vector2f c = panned->ProjectToPixel(centre, 200, 200);
  const float px = 10.0f / panned->MmPerPixelAt(centre, 200);
  EXPECT_NEAR(c.x(), 100.0f - px, 1e-2f);
  EXPECT_NEAR(c.y(), 100.0f + px, 1e-2f);
}

TEST(Orbit, RejectsABadPose) {
  EXPECT_FALSE(Camera::Orbit(kHeadBox, {.pitch_deg = 90.0f}, 1.0f).ok());
  EXPECT_FALSE(Camera::Orbit(kHeadBox, {.zoom = 0.0f}, 1.0f).ok());
  EXPECT_FALSE(Camera::Orbit(kHeadBox, {.yaw_deg = std::nanf("")}, 1.0f).ok());
  EXPECT_FALSE(Camera::Orbit(Eigen::AlignedBox3f(), {}, 1.0f).ok());
  EXPECT_FALSE(Camera::Orbit(kHeadBox, {}, -1.0f).ok());
}

TEST(Camera, MmPerPixelIsWhatAPixelCoversAtThatDepth) {
  auto camera = Camera::Framing(kHeadBox, View::kThreeQuarter, 1.5f);
  ASSERT_TRUE(camera.ok());
  const Eigen::Vector3f p = kHeadBox.center() + Eigen::Vector3f(10, 20, 30);
  const Eigen::Vector3f right = camera->view_from_face().block<1, 3>(0, 0).transpose();
  const float mm_per_px = camera->MmPerPixelAt(p, 240);
  const Eigen::Vector2f a = camera->ProjectToPixel(p, 360, 240);
  const Eigen::Vector2f b = camera->ProjectToPixel(p + right * mm_per_px * 25.0f, 360, 240);
  EXPECT_NEAR((b - a).norm(), 25.0f, 1e-2f);
}

TEST(OrbitControl, DraggingRightTurnsTheFaceTowardsTheSideView) {
  OrbitControl control;
  control.Turn({90.0f / OrbitControl::kDegreesPerPixel, 0.0f});
  EXPECT_NEAR(control.pose.yaw_deg, OrbitPose::Of(View::kSide).yaw_deg, 1e-3f);
  control.Turn({360.0f / OrbitControl::kDegreesPerPixel, 0.0f});
  EXPECT_NEAR(control.pose.yaw_deg, 90.0f, 1e-2f) << "a whole turn comes back round";
}

TEST(OrbitControl, DraggingDownLooksFromAboveUpToALimit) {
  OrbitControl control;
  control.Turn({0.0f, 25.0f});
  EXPECT_NEAR(control.pose.pitch_deg, 25.0f * OrbitControl::kDegreesPerPixel, 1e-4f);
  control.Turn({0.0f, 1e4f});
  EXPECT_EQ(control.pose.pitch_deg, OrbitControl::kMaxPitchDeg);
  control.Turn({0.0f, -1e5f});
  EXPECT_EQ(control.pose.pitch_deg, -OrbitControl::kMaxPitchDeg);
  EXPECT_TRUE(Camera::Orbit(kHeadBox, control.pose, 1.0f).ok());
}

TEST(OrbitControl, ScrollingZoomsInAndOutWithinLimits) {
  OrbitControl control;
  control.Zoom(1.0f);
  EXPECT_NEAR(control.pose.zoom, OrbitControl::kZoomPerStep, 1e-6f);
  control.Zoom(-1.0f);
  EXPECT_NEAR(control.pose.zoom, 1.0f, 1e-6f);
  control.Zoom(1000.0f);
  EXPECT_EQ(control.pose.zoom, OrbitControl::kMaxZoom);
  control.Zoom(-1000.0f);
  EXPECT_EQ(control.pose.zoom, OrbitControl::kMinZoom);
}

TEST(OrbitControl, PanningKeepsThePointUnderThePointer) {
  OrbitControl control;
  control.pose = {.yaw_deg = 30.0f, .pitch_deg = 10.0f, .zoom = 1.5f};
  const Eigen::Vector3f centre = kHeadBox.center();
  auto before = Camera::Orbit(kHeadBox, control.pose, 1.5f);
  ASSERT_TRUE(before.ok());
  const Eigen::Vector2f drag(30.0f, -20.0f);
  control.Pan(drag, before->MmPerPixelAt(centre, 240));
  auto after = Camera::Orbit(kHeadBox, control.pose, 1.5f);
  ASSERT_TRUE(after.ok());
  const Eigen::Vector2f moved =
      after->ProjectToPixel(centre, 360, 240) - before->ProjectToPixel(centre, 360, 240);
  EXPECT_NEAR(moved.x(), drag.x(), 1e-2f);
  EXPECT_NEAR(moved.y(), drag.y(), 1e-2f);
}

}  // namespace
}  // namespace mimic::viewer
