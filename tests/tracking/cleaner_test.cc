#include "mimic/tracking/cleaner.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "mimic/tracking/online_tracker.h"
#include "mimic/tracking/score.h"
#include "mimic/tracking/stabilized_take.h"
#include "support/synthetic_take.h"

namespace mimic::tracking {
namespace {

using ::testing::HasSubstr;
using testing::MakeSyntheticTake;
using testing::SyntheticOptions;

TEST(CleanSession, LabelsFillsAndFindsTheHeadOnASyntheticTake) {
  const auto take = MakeSyntheticTake({});
  ASSERT_GT(take.raw.marker_count(), 60u);  // broken trajectories
  auto result = CleanSession(take.raw, take.marker_template, {});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->cleaned.labels, take.marker_template.Labels());
  EXPECT_EQ(result->cleaned.frame_count(), take.raw.frame_count());
  auto score = ScoreTake(result->cleaned, take.truth, {}, &result->head, &take.head);
  ASSERT_TRUE(score.ok());
  EXPECT_EQ(score->observed_within, score->observed_samples) << score->ToText({});
  EXPECT_GT(score->gap_samples, 100);
  EXPECT_EQ(score->gap_within, score->gap_samples) << score->ToText({});
  EXPECT_LT(score->head_rotation_max_deg, 0.05);
  EXPECT_EQ(result->summary.head_from_markers, take.raw.frame_count());
  EXPECT_EQ(result->summary.swaps_repaired, 0);
  EXPECT_EQ(result->summary.filled_samples, score->gap_samples);
  EXPECT_EQ(result->summary.head_markers.size(), 5u);
  // Filled samples read as not measured.
  for (int64_t f = 0; f < take.truth.frame_count(); ++f) {
    for (size_t l = 0; l < take.truth.marker_count(); ++l) {
      const bool filled = result->kinds[size_t(f) * take.truth.marker_count() + l] == SampleKind::kFilled;
      EXPECT_EQ(result->cleaned.At(f, l).residual_mm == 0.0, filled);
    }
  }
}

TEST(CleanSession, StabilizedTakeIsInReferenceCoordinates) {
  const auto take = MakeSyntheticTake({});
  auto result = CleanSession(take.raw, take.marker_template, {});
  ASSERT_TRUE(result.ok());
  for (int64_t f = 0; f < take.truth.frame_count(); f += 37) {
    for (size_t l = 40; l < 45; ++l) {  // head markers sit still at their template place
      ASSERT_TRUE(result->stabilized.At(f, l).valid);
      // Up to what the 7-frame average of the head's curved motion shifts them.
      EXPECT_LT(
          (result->stabilized.At(f, l).position_mm - take.marker_template.markers[l].position_mm).norm(),
          0.05);
    }
  }
}

TEST(CleanSession, FindsTheHeadbandWithoutRoles) {
  SyntheticOptions options;
  options.roles = false;
  const auto take = MakeSyntheticTake(options);
  auto result = CleanSession(take.raw, take.marker_template, {});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_THAT(result->summary.head_markers, ::testing::IsSupersetOf({"H40", "H41", "H42", "H43", "H44"}));
  auto score = ScoreTake(result->cleaned, take.truth, {}, &result->head, &take.head);
  ASSERT_TRUE(score.ok());
  EXPECT_EQ(score->observed_within, score->observed_samples) << score->ToText({});
  EXPECT_LT(score->head_rotation_p99_deg, 0.5) << score->ToText({});
}

TEST(CleanSession, FallsBackToSkinMarkersWhenTheHeadbandIsHidden) {
  SyntheticOptions options;
  options.hide_head_band = true;
  options.deformation_mm = 1.0;
  const auto take = MakeSyntheticTake(options);
  auto result = CleanSession(take.raw, take.marker_template, {});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_GE(result->summary.head_from_skin, 100);
  auto score = ScoreTake(result->cleaned, take.truth, {}, &result->head, &take.head);
  ASSERT_TRUE(score.ok());
  EXPECT_EQ(score->observed_within, score->observed_samples) << score->ToText({});
  EXPECT_LT(score->head_rotation_max_deg, 1.0) << score->ToText({});
}

TEST(CleanSession, TracksBackwardsFromALaterReferenceFrame) {
  const auto take = MakeSyntheticTake({});
  // A template made at frame 300 from the truth, so frames before it are tracked backwards.
  MarkerTemplate later = take.marker_template;
  for (size_t l = 0; l < later.size(); ++l) later.markers[l].position_mm = take.truth.At(300, l).position_mm;
  CleanOptions options;
  options.reference_frame = 300;
  auto result = CleanSession(take.raw, later, options);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  auto score = ScoreTake(result->cleaned, take.truth);
  ASSERT_TRUE(score.ok());
  EXPECT_EQ(score->observed_within, score->observed_samples) << score->ToText({});
}

TEST(CleanSession, RefusesBadInputWithAClearError) {
  const auto take = MakeSyntheticTake({});
  CleanOptions options;
  options.reference_frame = 600;
  EXPECT_THAT(CleanSession(take.raw, take.marker_template, options).status().message(),
              HasSubstr("reference frame 600 is outside the take's 0..599"));
  Session empty = take.raw.WithoutFrames();
  EXPECT_THAT(CleanSession(empty, take.marker_template, {}).status().message(), HasSubstr("no points"));
  MarkerTemplate far = take.marker_template;
  for (auto& m : far.markers) m.position_mm *= 3.0;  // nothing like the take
  EXPECT_THAT(CleanSession(take.raw, far, {}).status().message(), HasSubstr("reference frame 0:"));
  options.reference_frame = 0;
  options.smooth_frames = -1;
  EXPECT_THAT(CleanSession(take.raw, take.marker_template, options).status().message(),
              HasSubstr("--smooth"));
}

TEST(CleanSession, CountsATemplateLabelThatNeverAppears) {
  auto take = MakeSyntheticTake({});
  MarkerTemplate extra = take.marker_template;
  extra.markers.push_back(
      {"Ghost", take.marker_template.markers[0].position_mm + Eigen::Vector3d(0, 0, 60), MarkerRole::kFace});
  auto result = CleanSession(take.raw, extra, {});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->summary.missing_at_reference, std::vector<std::string>{"Ghost"});
  EXPECT_EQ(result->summary.never_seen, std::vector<std::string>{"Ghost"});
  for (int64_t f = 0; f < result->cleaned.frame_count(); ++f)
    EXPECT_FALSE(result->cleaned.At(f, extra.size() - 1).valid);
}

TEST(StabilizedTake, RepairsAnInjectedSwapAndLeavesCleanDataAlone) {
  const auto take = MakeSyntheticTake({.face_markers = 99, .hide_probability = 0.0});
  StabilizedTake stabilized(take.marker_template, take.truth.frame_count());
  for (int64_t f = 0; f < take.truth.frame_count(); ++f) {
    for (size_t l = 0; l < take.truth.marker_count(); ++l) {
      stabilized.SetMeasured(
          f, l, take.head.poses[size_t(f)].ApplyInverse(take.truth.At(f, l).position_mm), 0.5f, 1);
    }
  }
  StabilizedTake swapped = stabilized;
  EXPECT_EQ(stabilized.RepairSwaps(25.0), 0);
  // Two neighbours exchange identities for frames 100..114.
  const size_t a = 10;
  size_t b = 0;
  double nearest = INFINITY;
  for (size_t l = 0; l < 99; ++l) {
    const double d =
        (take.marker_template.markers[l].position_mm - take.marker_template.markers[a].position_mm).norm();
    if (l != a && d < nearest) {
      nearest = d;
      b = l;
    }
  }
  ASSERT_LT(
      (take.marker_template.markers[a].position_mm - take.marker_template.markers[b].position_mm).norm(),
      25.0);
  for (int64_t f = 100; f < 115; ++f) {
    const Eigen::Vector3d pa = swapped.Position(f, a), pb = swapped.Position(f, b);
    swapped.SetMeasured(f, a, pb, 0.5f, 1);
    swapped.SetMeasured(f, b, pa, 0.5f, 1);
  }
  EXPECT_EQ(swapped.RepairSwaps(25.0), 1);
  for (int64_t f = 95; f < 120; ++f) {
    EXPECT_LT((swapped.Position(f, a) - stabilized.Position(f, a)).norm(), 1e-9) << f;
  }
}

TEST(StabilizedTake, FillsFromNeighboursBetterThanALine) {
  MarkerTemplate t;
  for (int i = 0; i < 5; ++i)
    t.markers.push_back({"m" + std::to_string(i), Eigen::Vector3d(10.0 * i, 0, 0), MarkerRole::kFace});
  StabilizedTake take(t, 60);
  // All markers share a curved motion; marker 2 is hidden for frames 20..39.
  for (int64_t f = 0; f < 60; ++f) {
    for (size_t l = 0; l < 5; ++l) {
      if (l == 2 && f >= 20 && f < 40) continue;
      take.SetMeasured(
          f, l, t.markers[l].position_mm + Eigen::Vector3d(0, 5.0 * std::sin(f * 0.15), 0), 0.5f, 1);
    }
  }
  const GapFillCounts counts = take.FillGaps(20);
  EXPECT_EQ(counts.gaps, 1);
  EXPECT_EQ(counts.samples, 20);
  for (int64_t f = 20; f < 40; ++f) {
    EXPECT_EQ(take.Kind(f, 2), SampleKind::kFilled);
    EXPECT_LT(
        (take.Position(f, 2) - (t.markers[2].position_mm + Eigen::Vector3d(0, 5.0 * std::sin(f * 0.15), 0)))
            .norm(),
        1e-9);
  }
  StabilizedTake short_limit(t, 60);
  for (int64_t f = 0; f < 60; ++f) {
    if (f < 20 || f >= 40) short_limit.SetMeasured(f, 2, t.markers[2].position_mm, 0.5f, 1);
  }
  EXPECT_EQ(short_limit.FillGaps(19).gaps, 0);
  EXPECT_EQ(short_limit.Kind(30, 2), SampleKind::kMissing);
}

TEST(StabilizedTake, SmoothingKeepsLinearMotionAndFlattensASpike) {
  MarkerTemplate t;
  t.markers.push_back({"m", Eigen::Vector3d::Zero(), MarkerRole::kFace});
  StabilizedTake take(t, 40);
  for (int64_t f = 0; f < 40; ++f)
    take.SetMeasured(f, 0, Eigen::Vector3d(double(f), f == 20 ? 3.5 : 0.0, 0), 0.5f, 1);
  take.Smooth(7);
  for (int64_t f = 0; f < 40; ++f) EXPECT_NEAR(take.Position(f, 0).x(), double(f), 1e-9);
  EXPECT_NEAR(take.Position(20, 0).y(), 0.5, 1e-9);
}

TEST(OnlineTracker, LabelsASyntheticTakeCausally) {
  const auto take = MakeSyntheticTake({});
  auto result = TrackSessionOnline(take.raw, take.marker_template, {});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  auto score = ScoreTake(result->cleaned, take.truth, {}, &result->head, &take.head);
  ASSERT_TRUE(score.ok());
  EXPECT_GE(score->ObservedFraction(), 0.995) << score->ToText({});
  EXPECT_EQ(score->observed_missing, 0) << score->ToText({});
  EXPECT_LT(score->head_rotation_p99_deg, 0.1) << score->ToText({});
}

TEST(OnlineTracker, AcquiresThePerformerInAnyStartingPose) {
  auto take = MakeSyntheticTake({.frames = 120, .hide_probability = 0.0});
  // The template as it was captured on another day, turned 120 degrees and 2 m away.
  RigidTransform elsewhere;
  elsewhere.rotation = Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, 1, 0.2).normalized());
  elsewhere.translation = {2000, 0, -500};
  MarkerTemplate moved = take.marker_template;
  for (auto& m : moved.markers) m.position_mm = elsewhere.Apply(m.position_mm);
  OnlineTracker tracker(moved, {});
  MarkerFrame frame;
  for (int64_t f = 0; f < take.raw.frame_count(); ++f) {
    frame.points.assign(take.raw.Frame(f).begin(), take.raw.Frame(f).end());
    const OnlineFrame& out = tracker.Process(frame);
    ASSERT_TRUE(out.acquired) << f;
    for (size_t l = 0; l < moved.size(); ++l) {
      ASSERT_TRUE(out.labeled.markers[l].valid);
      EXPECT_LT((out.labeled.markers[l].position_mm - take.truth.At(f, l).position_mm).norm(), 2.0)
          << f << " " << l;
    }
  }
  EXPECT_EQ(tracker.stats().acquisitions, 1);
}

}  // namespace
}  // namespace mimic::tracking
