// The tracking accuracy the issue asks for, on simulated takes with ground truth: offline cleaning
// and the online tracker at none, default and heavy faults.
#include <gtest/gtest.h>

#include "mimic/tracking/cleaner.h"
#include "mimic/tracking/online_tracker.h"
#include "mimic/tracking/score.h"
#include "support/simulated_takes.h"

namespace mimic::tracking {
namespace {

using mimic::testing::DefaultTake;
using mimic::testing::HeavyTake;
using mimic::testing::Simulate;

TrackingScore Score(const CleanResult& result, const app::SimulatedCapture& take) {
  auto score = ScoreTake(result.cleaned, take.truth, {}, &result.head, &take.head);
  EXPECT_TRUE(score.ok()) << score.status().ToString();
  return score.ok() ? *score : TrackingScore{};
}

TEST(TrackingAccuracy, OfflineAtDefaultFaults) {
  const auto& take = DefaultTake();
  auto result = CleanSession(take.raw, take.marker_template, {});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const TrackingScore score = Score(*result, take);
  EXPECT_GE(score.ObservedFraction(), 0.999) << score.ToText({});
  EXPECT_GE(score.GapFraction(), 0.95) << score.ToText({});
  EXPECT_LE(score.head_rotation_p99_deg, 0.5) << score.ToText({});
  EXPECT_EQ(result->summary.head_markers.size(), 7u);
}

TEST(TrackingAccuracy, OnlineAtDefaultFaults) {
  const auto& take = DefaultTake();
  auto result = TrackSessionOnline(take.raw, take.marker_template, {});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const TrackingScore score = Score(*result, take);
  EXPECT_GE(score.ObservedFraction(), 0.995) << score.ToText({});
  EXPECT_LE(score.head_rotation_p99_deg, 0.5) << score.ToText({});
}

TEST(TrackingAccuracy, WithoutFaultsEverySampleIsExact) {
  const auto take = Simulate(10.0, 3, app::FaultLevel::kNone);
  CleanOptions options;
  options.smooth_frames = 0;  // nothing to smooth: the output must be the truth itself
  auto result = CleanSession(take.raw, take.marker_template, options);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  auto score =
      ScoreTake(result->cleaned, take.truth, {.labeled_tolerance_mm = 1e-3}, &result->head, &take.head);
  ASSERT_TRUE(score.ok());
  EXPECT_EQ(score->observed_within, score->observed_samples) << score->ToText({});
  EXPECT_LT(score->head_rotation_max_deg, 1e-3);
  EXPECT_EQ(result->summary.filled_samples, 0);
  EXPECT_EQ(result->summary.swaps_repaired, 0);
}

TEST(TrackingAccuracy, HeavyFaultsDegradeGracefully) {
  const auto& take = HeavyTake();
  auto offline = CleanSession(take.raw, take.marker_template, {});
  ASSERT_TRUE(offline.ok()) << offline.status().ToString();
  const TrackingScore score = Score(*offline, take);
  // The headband is mostly hidden for a while: the skin markers carry the head then.
  EXPECT_GT(offline->summary.head_from_skin, 0);
  // Measured on this take: 98.9 % offline, 98.6 % online (docs/tracking.md has the table).
  EXPECT_GE(score.ObservedFraction(), 0.98) << score.ToText({});
  EXPECT_LE(score.head_rotation_p99_deg, 0.5) << score.ToText({});
  auto online = TrackSessionOnline(take.raw, take.marker_template, {});
  ASSERT_TRUE(online.ok());
  const TrackingScore online_score = Score(*online, take);
  EXPECT_GE(online_score.ObservedFraction(), 0.975) << online_score.ToText({});
}

}  // namespace
}  // namespace mimic::tracking
