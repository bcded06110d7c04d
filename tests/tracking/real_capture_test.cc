// A real facial capture (NaturalPoint ARENA, 38 markers at 100 Hz), relabeled from scratch from a
// template made at its first frame, with no roles: the cleaner must find the rigid head cluster
// itself and keep every trajectory continuous. The file's own labels are not ground truth: they
// jump 60-140 mm between frames three times (section3-1 at frame 843, section3-2 at 820,
// Unlabeled1 at 566), which no marker does at 100 Hz.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "mimic/capture/c3d_reader.h"
#include "mimic/tracking/cleaner.h"
#include "support/test_data.h"

namespace mimic::tracking {
namespace {

TEST(RealCapture, FacialSingIsRelabeledContinuouslyAndMostlyAsTheFileHasIt) {
  auto take = capture::ReadC3d(mimic::testing::TestDataDir() / "c3d" / "naturalpoint_Facial-Sing.c3d");
  ASSERT_TRUE(take.ok()) << take.status().ToString();
  const Session& raw = take->session;
  auto made = MakeTemplateFromFrame(raw, 0);
  ASSERT_TRUE(made.ok());
  EXPECT_EQ(made->missing_labels, std::vector<std::string>{"Unlabeled1"});
  auto result = CleanSession(raw, made->marker_template, {});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_THAT(result->summary.head_markers, ::testing::IsSupersetOf({"root-1", "root-2", "root-3"}));

  const Session& clean = result->cleaned;
  double largest_step = 0.0;
  int64_t agree = 0, compared = 0;
  for (size_t l = 0; l < clean.marker_count(); ++l) {
    const auto source = std::find(raw.labels.begin(), raw.labels.end(), clean.labels[l]) - raw.labels.begin();
    for (int64_t f = 0; f < clean.frame_count(); ++f) {
      const MarkerPoint& p = clean.At(f, l);
      if (f > 0 && p.valid && clean.At(f - 1, l).valid) {
        largest_step = std::max(largest_step, (p.position_mm - clean.At(f - 1, l).position_mm).norm());
      }
      const MarkerPoint& original = raw.At(f, size_t(source));
      if (!original.valid) continue;
      ++compared;
      agree += p.valid && (p.position_mm - original.position_mm).norm() < 4.0;
    }
  }
  // Faces move well under 1 m/s: 10 mm a frame at 100 Hz.
  EXPECT_LT(largest_step, 10.0);
  EXPECT_GT(double(agree) / double(compared), 0.9) << agree << " of " << compared;
}

}  // namespace
}  // namespace mimic::tracking
