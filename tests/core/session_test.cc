#include "mimic/core/session.h"

#include <gtest/gtest.h>

namespace mimic {
namespace {

Session TwoMarkerSession() {
  Session s;
  s.point_rate_hz = 120.0;
  s.first_frame_number = 705;
  s.labels = {"LBRO", "RBRO"};
  s.ResizeFrames(3);
  s.At(1, 0) = MarkerPoint::Measured({1.0, 2.0, 3.0}, 0.5);
  return s;
}

TEST(Session, NewSamplesAreInvalid) {
  const Session s = TwoMarkerSession();
  EXPECT_EQ(s.frame_count(), 3);
  EXPECT_FALSE(s.At(0, 0).valid);
  EXPECT_FALSE(s.At(2, 1).valid);
  EXPECT_TRUE(s.At(1, 0).valid);
  EXPECT_TRUE(s.Validate().ok());
}

TEST(Session, CopyFrameCarriesNumberAndTime) {
  const Session s = TwoMarkerSession();
  const LabeledFrame f = s.CopyFrame(1);
  EXPECT_EQ(f.frame_number, 706);
  // Frame number 1 is time 0, so frame 706 is 705 periods later.
  EXPECT_EQ(f.capture_time_ns, std::llround(705.0 * 1e9 / 120.0));
  ASSERT_EQ(f.markers.size(), 2u);
  EXPECT_EQ(f.markers[0].position_mm, Eigen::Vector3d(1.0, 2.0, 3.0));
}

TEST(Session, ValidateNamesTheMismatch) {
  Session s = TwoMarkerSession();
  s.analog.channels.resize(2);
  s.analog.samples_per_frame = 4;
  s.analog.rate_hz = 480.0;
  const Status st = s.Validate();
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("analog"), std::string::npos);
  s.analog.raw.resize(3 * 4 * 2);
  EXPECT_TRUE(s.Validate().ok());
  s.point_rate_hz = 0.0;
  EXPECT_FALSE(s.Validate().ok());
}

TEST(AnalogData, ValueAppliesOffsetScaleAndGenScale) {
  AnalogData a;
  a.samples_per_frame = 2;
  a.gen_scale = 0.5;
  a.channels = {{"FX", "", "N", 2048.0, 0.25}, {"FY", "", "N", 0.0, 1.0}};
  a.raw = {2050.0f, 1.0f, 2048.0f, 2.0f, 2052.0f, 3.0f, 0.0f, 4.0f};
  EXPECT_DOUBLE_EQ(a.Value(0, 0, 0), (2050.0 - 2048.0) * 0.25 * 0.5);
  EXPECT_DOUBLE_EQ(a.Value(1, 0, 0), (2052.0 - 2048.0) * 0.25 * 0.5);
  EXPECT_DOUBLE_EQ(a.Value(1, 1, 1), 4.0 * 0.5);
}

}  // namespace
}  // namespace mimic

namespace mimic {
namespace {

TEST(SummarizeGaps, CountsRunsOfMissingFrames) {
  Session s;
  s.point_rate_hz = 100.0;
  s.labels = {"A", "B"};
  s.ResizeFrames(8);
  // A: missing at 0, 3-5 and 7; B: always present.
  for (int64_t f : {1, 2, 6}) s.At(f, 0) = MarkerPoint::Measured({0, 0, 0});
  for (int64_t f = 0; f < 8; ++f) s.At(f, 1) = MarkerPoint::Measured({0, 0, 0});
  const auto gaps = SummarizeGaps(s);
  ASSERT_EQ(gaps.size(), 2u);
  EXPECT_EQ(gaps[0].valid_frames, 3);
  EXPECT_EQ(gaps[0].gap_count, 3);
  EXPECT_EQ(gaps[0].missing_frames, 5);
  EXPECT_EQ(gaps[0].longest_gap, 3);
  EXPECT_EQ(gaps[1].gap_count, 0);
  EXPECT_EQ(gaps[1].valid_frames, 8);
}

}  // namespace
}  // namespace mimic
