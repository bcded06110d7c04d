#include "mimic/app/simulation.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <map>

#include "support/ict_rig.h"
#include "support/simulated_takes.h"

namespace mimic::app {
namespace {

using mimic::testing::DefaultTake;
using mimic::testing::HeavyTake;
using mimic::testing::ShippedIctRig;
using mimic::testing::ShippedLayout;
using mimic::testing::Simulate;
using tracking::MarkerRole;

// For each frame and layout marker, the raw slot holding it, or -1: the answer key, from the
// trajectories' pieces.
std::vector<std::vector<int>> Owners(const SimulatedCapture& c) {
  std::vector<std::vector<int>> owner(size_t(c.raw.frame_count()),
                                      std::vector<int>(c.truth.marker_count(), -1));
  for (size_t s = 0; s < c.trajectories.size(); ++s) {
    const RawTrajectory& t = c.trajectories[s];
    if (t.kind != TrajectoryKind::kMarker) continue;
    for (size_t p = 0; p < t.pieces.size(); ++p) {
      const int64_t end = p + 1 < t.pieces.size() ? t.pieces[p + 1].first - 1 : t.last_frame;
      for (int64_t f = t.pieces[p].first; f <= end; ++f) {
        EXPECT_EQ(owner[size_t(f)][t.pieces[p].second], -1) << "two slots hold one marker";
        owner[size_t(f)][t.pieces[p].second] = int(s);
      }
    }
  }
  return owner;
}

TEST(MarkerLayout, ShippedLayoutHasTheReportsMarkerSet) {
  const MarkerLayout& layout = ShippedLayout();
  int face = 0, head = 0;
  for (const LayoutMarker& m : layout.markers) (m.role == MarkerRole::kHead ? head : face)++;
  EXPECT_EQ(face, 99);
  EXPECT_EQ(head, 7);
}

TEST(MarkerLayout, ErrorsNameTheLine) {
  const std::string header = "label,vertex,offset_mm,role\n";
  auto parse = [](const std::string& text) { return ParseMarkerLayoutCsv(text, "m.csv", 100); };
  EXPECT_TRUE(parse(header + "A,1,1.5,face\nB,2,20,head\n").ok());
  EXPECT_THAT(parse("label,x\n").status().message(), ::testing::HasSubstr("m.csv:1:"));
  EXPECT_THAT(parse(header + "A,1,1.5,face\nA,2,1.5,face\n").status().message(),
              ::testing::HasSubstr("m.csv:3: label 'A' appears twice"));
  EXPECT_THAT(parse(header + "A,100,1.5,face\n").status().message(), ::testing::HasSubstr("m.csv:2: vertex"));
  EXPECT_THAT(parse(header + "A,1,x,face\n").status().message(), ::testing::HasSubstr("m.csv:2: offset_mm"));
  EXPECT_THAT(parse(header + "A,1,1.5,nose\n").status().message(), ::testing::HasSubstr("m.csv:2: role"));
  EXPECT_THAT(parse(header + "A,1,1.5\n").status().message(), ::testing::HasSubstr("m.csv:2: expected 4"));
  EXPECT_FALSE(parse("").ok());
  EXPECT_FALSE(parse(header).ok());
}

TEST(Simulation, OptionsAndFaultLevelsAreChecked) {
  EXPECT_EQ(ParseFaultLevel("heavy").value(), FaultLevel::kHeavy);
  EXPECT_THAT(ParseFaultLevel("lots").status().message(), ::testing::HasSubstr("'lots'"));
  SimulationOptions options;
  options.seconds = 0.0;
  EXPECT_FALSE(options.Validate().ok());
  options.seconds = -1.0;
  EXPECT_FALSE(SimulateCapture(ShippedIctRig(), ShippedLayout(), options).ok());
}

void ExpectSameSession(const Session& a, const Session& b) {
  ASSERT_EQ(a.labels, b.labels);
  ASSERT_EQ(a.frame_count(), b.frame_count());
  for (int64_t f = 0; f < a.frame_count(); ++f) {
    for (size_t m = 0; m < a.marker_count(); ++m) {
      const MarkerPoint &p = a.At(f, m), &q = b.At(f, m);
      ASSERT_EQ(p.valid, q.valid) << f << " " << m;
      if (!p.valid) continue;
      ASSERT_EQ(p.position_mm, q.position_mm) << f << " " << m;
      ASSERT_EQ(p.residual_mm, q.residual_mm);
      ASSERT_EQ(p.camera_mask, q.camera_mask);
    }
  }
}

TEST(Simulation, IsDeterministicPerSeed) {
  const SimulatedCapture a = Simulate(4.0, 7, FaultLevel::kDefault);
  const SimulatedCapture b = Simulate(4.0, 7, FaultLevel::kDefault);
  ExpectSameSession(a.raw, b.raw);
  ExpectSameSession(a.truth, b.truth);
  const SimulatedCapture c = Simulate(4.0, 8, FaultLevel::kDefault);
  EXPECT_NE(a.truth.At(400, 0).position_mm, c.truth.At(400, 0).position_mm);
}

TEST(Simulation, PerformanceDoesNotDependOnTheFaults) {
  const SimulatedCapture none = Simulate(3.0, 5, FaultLevel::kNone);
  const SimulatedCapture heavy = Simulate(3.0, 5, FaultLevel::kHeavy);
  for (int64_t f = 0; f < none.truth.frame_count(); ++f) {
    for (size_t m = 0; m < none.truth.marker_count(); ++m) {
      ASSERT_EQ(none.truth.At(f, m).position_mm, heavy.truth.At(f, m).position_mm);
    }
  }
}

TEST(Simulation, NoFaultsGivesTheTruthUnlabeled) {
  const SimulatedCapture c = Simulate(5.0, 3, FaultLevel::kNone);
  ASSERT_EQ(c.raw.marker_count(), c.truth.marker_count());
  EXPECT_EQ(c.counts.raw_trajectories, int64_t(c.truth.marker_count()));
  EXPECT_EQ(c.counts.duplicate_trajectories + c.counts.ghost_trajectories + c.counts.swaps +
                c.counts.occlusions + c.counts.jitter_spikes + c.counts.zero_gap_breaks,
            0);
  for (size_t s = 0; s < c.trajectories.size(); ++s) {
    const RawTrajectory& t = c.trajectories[s];
    ASSERT_EQ(t.pieces.size(), 1u);
    EXPECT_EQ(c.raw.labels[s], "*" + std::to_string(s));
    for (int64_t f = 0; f < c.raw.frame_count(); ++f) {
      const MarkerPoint &r = c.raw.At(f, s), &truth = c.truth.At(f, t.pieces[0].second);
      ASSERT_TRUE(r.valid);
      ASSERT_EQ(r.position_mm, truth.position_mm);
      ASSERT_EQ(r.residual_mm, truth.residual_mm);
      ASSERT_EQ(r.camera_mask, truth.camera_mask);
    }
  }
}

TEST(Simulation, DefaultFaultsHaveTheReportsRates) {
  const FaultCounts& c = DefaultTake().counts;
  // Chapter 3: 106 markers at 120 fps gave up to 910 trajectories and up to 200 overlap markers.
  EXPECT_GE(c.raw_trajectories, 800);
  EXPECT_LE(c.raw_trajectories, 1000);
  EXPECT_GE(c.duplicate_trajectories, 150);
  EXPECT_LE(c.duplicate_trajectories, 200);
  EXPECT_GE(c.ghost_trajectories, 20);
  EXPECT_GE(c.swaps, 10);
  EXPECT_LE(c.swaps, 20);
  EXPECT_GT(c.zero_gap_breaks, 0);
  // About 10 % of the markers (11) spike about every 30 frames.
  EXPECT_GT(c.jitter_spikes, 11 * 3600 / 30 / 2);
  EXPECT_LT(c.jitter_spikes, 11 * 3600 / 30 * 3 / 2);
  EXPECT_EQ(c.head_hidden_frames, 0);
  EXPECT_EQ(c.raw_trajectories, c.marker_trajectories + c.duplicate_trajectories + c.ghost_trajectories);
}

TEST(Simulation, HeavyFaultsAreHeavierAndHideTheHeadband) {
  const FaultCounts& d = DefaultTake().counts;
  const FaultCounts& h = HeavyTake().counts;
  EXPECT_GT(h.raw_trajectories, 2 * d.raw_trajectories);
  EXPECT_GT(h.duplicate_trajectories, 2 * d.duplicate_trajectories);
  EXPECT_GE(h.head_hidden_frames, 120);  // at least a second
}

TEST(Simulation, RawSlotsAreValidExactlyWhereTheirTrajectoryExists) {
  for (const SimulatedCapture* c : {&DefaultTake(), &HeavyTake()}) {
    ASSERT_EQ(c->trajectories.size(), c->raw.marker_count());
    for (size_t s = 0; s < c->trajectories.size(); ++s) {
      const RawTrajectory& t = c->trajectories[s];
      if (s > 0) {
        EXPECT_GE(t.first_frame, c->trajectories[s - 1].first_frame);  // slots by first frame
      }
      for (int64_t f = 0; f < c->raw.frame_count(); ++f) {
        ASSERT_EQ(c->raw.At(f, s).valid, f >= t.first_frame && f <= t.last_frame) << s << " " << f;
      }
    }
  }
}

TEST(Simulation, TruthResidualIsZeroExactlyWhereTheRawTakeLostTheMarker) {
  for (const SimulatedCapture* c : {&DefaultTake(), &HeavyTake()}) {
    const auto owner = Owners(*c);
    int64_t hidden = 0;
    for (int64_t f = 0; f < c->truth.frame_count(); ++f) {
      for (size_t m = 0; m < c->truth.marker_count(); ++m) {
        const MarkerPoint& t = c->truth.At(f, m);
        ASSERT_TRUE(t.valid);
        const int s = owner[size_t(f)][m];
        if (s < 0) {
          ++hidden;
          ASSERT_EQ(t.residual_mm, 0.0);
          ASSERT_EQ(t.camera_mask, 0);
        } else {
          const MarkerPoint& r = c->raw.At(f, size_t(s));
          ASSERT_GT(t.residual_mm, 0.0);
          ASSERT_EQ(t.residual_mm, r.residual_mm);
          ASSERT_NE(t.camera_mask, 0);
          ASSERT_EQ(t.camera_mask, r.camera_mask);
          ASSERT_LT((r.position_mm - t.position_mm).norm(), 6.0);  // noise and spikes, no more
        }
      }
    }
    EXPECT_EQ(hidden, c->counts.occluded_samples);
  }
}

TEST(Simulation, EveryMarkerIsSeenAloneAtTheReferenceFrame) {
  for (const SimulatedCapture* c : {&DefaultTake(), &HeavyTake()}) {
    const auto owner = Owners(*c);
    for (size_t m = 0; m < c->truth.marker_count(); ++m) EXPECT_GE(owner[0][m], 0);
    int valid = 0;
    for (size_t s = 0; s < c->raw.marker_count(); ++s) valid += c->raw.At(0, s).valid;
    EXPECT_EQ(valid, int(c->truth.marker_count()));
    for (size_t m = 0; m < c->truth.marker_count(); ++m) {
      EXPECT_EQ(c->marker_template.markers[m].position_mm, c->truth.At(0, m).position_mm);
    }
  }
}

TEST(Simulation, GapsAreMostlyShortAndBounded) {
  const SimulatedCapture& c = DefaultTake();
  std::vector<int64_t> gaps;
  for (size_t m = 0; m < c.truth.marker_count(); ++m) {
    int64_t run = 0;
    for (int64_t f = 0; f < c.truth.frame_count(); ++f) {
      if (c.truth.At(f, m).camera_mask == 0) {
        ++run;
      } else if (run > 0) {
        gaps.push_back(run);
        run = 0;
      }
    }
  }
  ASSERT_GT(gaps.size(), 300u);
  EXPECT_LE(*std::max_element(gaps.begin(), gaps.end()), 40);
  const auto short_gaps = std::count_if(gaps.begin(), gaps.end(), [](int64_t g) { return g <= 20; });
  EXPECT_GT(double(short_gaps) / double(gaps.size()), 0.8);
}

TEST(Simulation, DuplicatesStayWithinAMillimetreOfTheirMarker) {
  for (const SimulatedCapture* c : {&DefaultTake(), &HeavyTake()}) {
    const auto owner = Owners(*c);
    for (size_t s = 0; s < c->trajectories.size(); ++s) {
      const RawTrajectory& t = c->trajectories[s];
      if (t.kind != TrajectoryKind::kDuplicate) continue;
      EXPECT_GE(t.last_frame - t.first_frame + 1, 5);
      EXPECT_LE(t.last_frame - t.first_frame + 1, 200);
      for (int64_t f = t.first_frame; f <= t.last_frame; ++f) {
        const int marker_slot = owner[size_t(f)][t.pieces[0].second];
        ASSERT_GE(marker_slot, 0) << "a duplicate outlived its marker";
        const double d = (c->raw.At(f, s).position_mm - c->raw.At(f, size_t(marker_slot)).position_mm).norm();
        ASSERT_GE(d, 0.1 - 1e-9);
        ASSERT_LE(d, 0.9 + 1e-9);
      }
    }
  }
}

TEST(Simulation, GhostsStayClearOfEveryOtherPoint) {
  for (const SimulatedCapture* c : {&DefaultTake(), &HeavyTake()}) {
    int ghosts = 0;
    for (size_t s = 0; s < c->trajectories.size(); ++s) {
      const RawTrajectory& t = c->trajectories[s];
      if (t.kind != TrajectoryKind::kGhost) continue;
      ++ghosts;
      for (int64_t f = t.first_frame; f <= t.last_frame; ++f) {
        for (size_t o = 0; o < c->raw.marker_count(); ++o) {
          if (o == s || !c->raw.At(f, o).valid) continue;
          ASSERT_GT((c->raw.At(f, s).position_mm - c->raw.At(f, o).position_mm).norm(), 1.0);
        }
      }
    }
    EXPECT_EQ(ghosts, c->counts.ghost_trajectories);
  }
}

TEST(Simulation, SwapsExchangeNeighbours) {
  const SimulatedCapture& c = DefaultTake();
  int swapped_pieces = 0;
  for (const RawTrajectory& t : c.trajectories) {
    for (size_t p = 1; p < t.pieces.size(); ++p) {
      ++swapped_pieces;
      const int64_t f = t.pieces[p].first;
      EXPECT_LT(
          (c.truth.At(f, t.pieces[p].second).position_mm - c.truth.At(f, t.pieces[p - 1].second).position_mm)
              .norm(),
          15.0);
    }
  }
  EXPECT_EQ(swapped_pieces, 2 * c.counts.swaps);
}

TEST(Simulation, HeadMovesWithinTheLimitsAndHeadbandIsRigid) {
  const SimulatedCapture& c = DefaultTake();
  const auto band = c.marker_template.IndicesWithRole(MarkerRole::kHead);
  ASSERT_EQ(band.size(), 7u);
  Eigen::Vector3d centre0 = Eigen::Vector3d::Zero();
  for (size_t m : band) centre0 += c.marker_template.markers[m].position_mm / double(band.size());
  EXPECT_LT(tracking::RotationAngleDeg(c.head.poses[0].rotation, Eigen::Quaterniond::Identity()), 1e-6);
  EXPECT_LT(c.head.poses[0].translation.norm(), 1e-6);
  double max_angle = 0.0, max_travel = 0.0;
  for (int64_t f = 0; f < c.truth.frame_count(); ++f) {
    const tracking::RigidTransform& h = c.head.poses[size_t(f)];
    ASSERT_TRUE(c.head.valid[size_t(f)]);
    max_angle = std::max(max_angle, tracking::RotationAngleDeg(Eigen::Quaterniond::Identity(), h.rotation));
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (size_t m : band) {
      const Eigen::Vector3d expected = h.Apply(c.marker_template.markers[m].position_mm);
      ASSERT_LT((c.truth.At(f, m).position_mm - expected).norm(), 1e-6) << f << " " << m;
      centre += c.truth.At(f, m).position_mm / double(band.size());
    }
    max_travel = std::max(max_travel, (centre - centre0).norm());
  }
  EXPECT_GT(max_angle, 10.0);
  EXPECT_LE(max_angle, 30.0);
  EXPECT_GT(max_travel, 30.0);
  EXPECT_LE(max_travel, 100.0);
}

TEST(Simulation, WorldIsACaptureVolumes) {
  const SimulatedCapture& c = DefaultTake();
  const auto band = c.marker_template.IndicesWithRole(MarkerRole::kHead);
  double z = 0.0;
  for (size_t m : band) z += c.marker_template.markers[m].position_mm.z() / double(band.size());
  EXPECT_GT(z, 1500.0);  // Z up, the head at standing height
  EXPECT_LT(z, 1900.0);
}

TEST(Simulation, MarkersNeverTouch) {
  const SimulatedCapture& c = DefaultTake();
  const size_t n = c.truth.marker_count();
  double at_rest = 1e9, during = 1e9;
  std::string closest;
  for (int64_t f = 0; f < c.truth.frame_count(); ++f) {
    for (size_t a = 0; a < n; ++a) {
      for (size_t b = a + 1; b < n; ++b) {
        const double d = (c.truth.At(f, a).position_mm - c.truth.At(f, b).position_mm).norm();
        if (f == 0) at_rest = std::min(at_rest, d);
        if (d < during) {
          during = d;
          closest = c.truth.labels[a] + "-" + c.truth.labels[b] + " at frame " + std::to_string(f);
        }
      }
    }
  }
  EXPECT_GT(at_rest, 4.0);
  EXPECT_GT(during, 2.0) << closest;
  std::cout << "closest markers: " << during << " mm, " << closest << "\n";
}

}  // namespace
}  // namespace mimic::app
