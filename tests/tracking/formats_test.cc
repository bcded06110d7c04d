#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "mimic/tracking/marker_template.h"
#include "mimic/tracking/rigid_transform.h"
#include "support/temp_dir.h"

namespace mimic::tracking {
namespace {

using ::testing::HasSubstr;

TEST(TemplateCsv, ParsesRolesAndEmptyRoles) {
  auto t = ParseTemplateCsv(
      "label,x,y,z,role\r\nHB1,1,2,3,head\nLip, -4.5 ,5e1,6,face\nCheek,7,8,9,\nNose,1,1,1\n", "t.csv");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  ASSERT_EQ(t->size(), 4u);
  EXPECT_EQ(t->markers[0].role, MarkerRole::kHead);
  EXPECT_EQ(t->markers[1].label, "Lip");
  EXPECT_DOUBLE_EQ(t->markers[1].position_mm.x(), -4.5);
  EXPECT_DOUBLE_EQ(t->markers[1].position_mm.y(), 50.0);
  EXPECT_EQ(t->markers[2].role, MarkerRole::kUnknown);
  EXPECT_EQ(t->markers[3].role, MarkerRole::kUnknown);
  EXPECT_EQ(t->IndicesWithRole(MarkerRole::kHead), std::vector<size_t>{0});
}

TEST(TemplateCsv, ErrorsNameTheLineAndColumn) {
  struct Case {
    const char* text;
    const char* message;
  } cases[] = {
      {"", "empty"},
      {"label,x,y\n", "line 1: the header must be label,x,y,z,role"},
      {"label,x,y,z,role\nA,1,2,zz,face\n", "line 2: column 4 (z): not a finite number: 'zz'"},
      {"label,x,y,z,role\nA,1,2,nan,face\n", "column 4 (z): not a finite number"},
      {"label,x,y,z,role\nA,1,2,3,nose\n", "line 2: column 5 (role): 'nose' is not head, face or empty"},
      {"label,x,y,z,role\nA,1,2,3,face\nA,1,2,3,face\n", "line 3: column 1 (label): 'A' appears twice"},
      {"label,x,y,z,role\n,1,2,3,face\n", "column 1 (label): empty"},
      {"label,x,y,z,role\nA,1,2,3,face,9\n", "line 2: expected 5 fields"},
      {"label,x,y,z,role\n\n", "no markers"},
  };
  for (const Case& c : cases) {
    auto t = ParseTemplateCsv(c.text, "t.csv");
    ASSERT_FALSE(t.ok()) << c.text;
    EXPECT_THAT(t.status().message(), HasSubstr("t.csv")) << c.text;
    EXPECT_THAT(t.status().message(), HasSubstr(c.message)) << c.text;
  }
}

TEST(TemplateCsv, WriteReadRoundTrip) {
  mimic::testing::TempDir dir;
  MarkerTemplate t;
  t.markers = {{"HB1", {1.25, -2.5, 1600.125}, MarkerRole::kHead},
               {"Lip", {0, 0, 0}, MarkerRole::kFace},
               {"X", {3, 4, 5}, MarkerRole::kUnknown}};
  ASSERT_TRUE(WriteTemplateCsv(dir.path() / "t.csv", t).ok());
  auto back = ReadTemplateCsv(dir.path() / "t.csv");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(back->markers[i].label, t.markers[i].label);
    EXPECT_EQ(back->markers[i].role, t.markers[i].role);
    EXPECT_LT((back->markers[i].position_mm - t.markers[i].position_mm).norm(), 1e-4);
  }
  EXPECT_THAT(ReadTemplateCsv(dir.path() / "absent.csv").status().message(), HasSubstr("absent.csv"));
}

TEST(TemplateCsv, FromALabeledFrameLeavesOutMissingMarkers) {
  Session s;
  s.point_rate_hz = 100;
  s.labels = {"a", "b", "c"};
  s.ResizeFrames(2);
  s.At(1, 0) = MarkerPoint::Measured({1, 2, 3});
  s.At(1, 2) = MarkerPoint::Measured({4, 5, 6});
  auto t = MakeTemplateFromFrame(s, 1);
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->marker_template.Labels(), (std::vector<std::string>{"a", "c"}));
  EXPECT_EQ(t->missing_labels, std::vector<std::string>{"b"});
  EXPECT_THAT(MakeTemplateFromFrame(s, 2).status().message(), HasSubstr("outside the take's 0..1"));
  EXPECT_THAT(MakeTemplateFromFrame(s, 0).status().message(), HasSubstr("no marker has data at frame 0"));
}

TEST(HeadCsv, WriteReadRoundTripWithInvalidFrames) {
  mimic::testing::TempDir dir;
  HeadTrack track;
  track.Resize(3);
  track.poses[0].translation = {1, 2, 3};
  track.poses[0].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  track.valid[0] = true;
  track.poses[2].rotation = Eigen::Quaterniond(-0.5, 0.5, 0.5, 0.5);  // written with qw >= 0
  track.valid[2] = true;
  ASSERT_TRUE(WriteHeadCsv(dir.path() / "h.csv", track).ok());
  auto back = ReadHeadCsv(dir.path() / "h.csv");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), 3u);
  EXPECT_TRUE(back->valid[0]);
  EXPECT_FALSE(back->valid[1]);
  EXPECT_LT(RotationAngleDeg(back->poses[0].rotation, track.poses[0].rotation), 1e-5);
  EXPECT_LT((back->poses[0].translation - track.poses[0].translation).norm(), 1e-4);
  EXPECT_LT(RotationAngleDeg(back->poses[2].rotation, track.poses[2].rotation), 1e-5);
  EXPECT_GE(back->poses[2].rotation.w(), 0.0);
}

TEST(HeadCsv, ErrorsNameTheLine) {
  const std::string header = "frame,tx,ty,tz,qw,qx,qy,qz\n";
  EXPECT_THAT(ParseHeadCsv(header + "1,0,0,0,1,0,0,0\n", "h.csv").status().message(),
              HasSubstr("h.csv: line 2: column 1 (frame): expected frame 0"));
  EXPECT_THAT(ParseHeadCsv(header + "0,0,0,0,0,0,0,0\n", "h.csv").status().message(),
              HasSubstr("line 2: column 5 (qw): the quaternion has zero or no finite length"));
  // Found by the fuzzer: a component of 7e170 made the length overflow and the rotation NaN.
  auto huge = ParseHeadCsv(header + "0,1.5,-2,3,.70e0171,0,0.7071,0\n", "h.csv");
  ASSERT_TRUE(huge.ok()) << huge.status().ToString();
  EXPECT_NEAR(huge->poses[0].rotation.norm(), 1.0, 1e-12);
  EXPECT_NEAR(huge->poses[0].rotation.w(), 1.0, 1e-12);
  EXPECT_THAT(ParseHeadCsv(header + "0,0,x,0,1,0,0,0\n", "h.csv").status().message(),
              HasSubstr("column 3 (ty): not a finite number"));
  EXPECT_THAT(ParseHeadCsv("frame,tx\n", "h.csv").status().message(), HasSubstr("the header must be"));
}

TEST(HeadTrack, InterpolatesGapsBySlerpAndHoldsTheEnds) {
  HeadTrack track;
  track.Resize(6);
  track.poses[1].translation = {0, 0, 0};
  track.poses[4].translation = {30, 0, 0};
  track.poses[4].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  track.valid[1] = track.valid[4] = true;
  EXPECT_EQ(InterpolateHeadGaps(&track), 4);
  EXPECT_NEAR(track.poses[2].translation.x(), 10.0, 1e-9);
  EXPECT_NEAR(
      RotationAngleDeg(track.poses[3].rotation, Eigen::Quaterniond::Identity()), 0.2 * 180 / M_PI, 1e-9);
  EXPECT_NEAR(track.poses[5].translation.x(), 30.0, 1e-9);
  EXPECT_NEAR(track.poses[0].translation.x(), 0.0, 1e-9);
  HeadTrack empty;
  empty.Resize(3);
  EXPECT_EQ(InterpolateHeadGaps(&empty), -1);
}

}  // namespace
}  // namespace mimic::tracking
