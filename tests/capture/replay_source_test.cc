#include "mimic/capture/replay_source.h"

#include <gtest/gtest.h>

#include <chrono>

#include "support/test_data.h"

namespace mimic::capture {
namespace {

std::filesystem::path FacialTake() {
  return mimic::testing::TestDataDir() / "c3d" / "naturalpoint_Facial-Sing.c3d";
}

TEST(ReplaySource, DeliversEveryFrameAsStored) {
  auto take = ReadC3d(FacialTake());
  ASSERT_TRUE(take.ok());
  ReplayOptions options;
  options.speed = 0.0;
  auto source = ReplaySource::Open(FacialTake(), options);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  LabeledFrame frame;
  int64_t n = 0;
  while (true) {
    auto more = source->Next(&frame);
    ASSERT_TRUE(more.ok());
    if (!*more) break;
    ASSERT_EQ(frame.frame_number, take->session.first_frame_number + n);
    ASSERT_EQ(frame.capture_time_ns, take->session.CaptureTimeNs(n));
    ASSERT_EQ(frame.markers.size(), take->session.marker_count());
    for (size_t i = 0; i < frame.markers.size(); ++i) {
      const MarkerPoint& want = take->session.At(n, i);
      ASSERT_EQ(frame.markers[i].valid, want.valid);
      if (want.valid) {
        ASSERT_EQ(frame.markers[i].position_mm, want.position_mm);
      }
    }
    ++n;
  }
  EXPECT_EQ(n, take->session.frame_count());
}

TEST(ReplaySource, PacesAtTheTakeRate) {
  ReplayOptions options;
  options.speed = 4.0;  // 100 Hz take: 25 frames take 0.24 s
  auto source = ReplaySource::Open(FacialTake(), options);
  ASSERT_TRUE(source.ok());
  LabeledFrame frame;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 25; ++i) ASSERT_TRUE(*source->Next(&frame));
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // Only a lower bound: pacing never runs early, however loaded the machine.
  EXPECT_GE(elapsed, 24.0 / 400.0);
}

TEST(ReplaySource, LoopKeepsFrameNumbersIncreasing) {
  ReplayOptions options;
  options.speed = 0.0;
  options.loop = true;
  auto source = ReplaySource::Open(FacialTake(), options);
  ASSERT_TRUE(source.ok());
  const int64_t count = source->info().frame_count;
  LabeledFrame frame;
  int64_t last = -1;
  for (int64_t i = 0; i < count + 10; ++i) {
    ASSERT_TRUE(*source->Next(&frame));
    ASSERT_GT(frame.frame_number, last);
    last = frame.frame_number;
  }
  EXPECT_EQ(last, source->layout().first_frame_number + count + 9);
}

TEST(ReplaySource, RejectsNegativeSpeed) {
  ReplayOptions options;
  options.speed = -1.0;
  EXPECT_EQ(ReplaySource::Open(FacialTake(), options).status().code(), StatusCode::kInvalidArgument);
}

TEST(Unlabel, KeepsOnlyPresentPoints) {
  LabeledFrame labeled;
  labeled.frame_number = 7;
  labeled.markers.resize(3);
  labeled.markers[1] = MarkerPoint::Measured({1, 2, 3});
  MarkerFrame out;
  Unlabel(labeled, &out);
  EXPECT_EQ(out.frame_number, 7);
  ASSERT_EQ(out.points.size(), 1u);
  EXPECT_EQ(out.points[0].position_mm, Eigen::Vector3d(1, 2, 3));
}

}  // namespace
}  // namespace mimic::capture
