// Retargeting simulated takes: the driven face against the markers it was driven from and against
// markers held out of driving it.
#include <gtest/gtest.h>

#include <iostream>

#include "mimic/retarget/evaluation.h"
#include "mimic/retarget/marker_set_fit.h"
#include "mimic/retarget/retargeter.h"
#include "support/ict_rig.h"
#include "support/simulated_takes.h"

namespace mimic::retarget {
namespace {

const MarkerSet& ShippedLayoutMarkerSet() {
  static const MarkerSet* set = new MarkerSet(app::MarkerSetFromLayout(
      testing::ShippedIctRig().mesh(), "generic_neutral_mesh.obj", testing::ShippedLayout()));
  return *set;
}

struct Drive {
  DisplacementErrors held_out, driving;
  int held = 0, filled = 0;
  RetargetSetup setup;
};

Drive DriveTake(const app::SimulatedCapture& take, const RetargetOptions& options, int64_t frames) {
  auto retargeter =
      Retargeter::Create(testing::ShippedIctRig(), ShippedLayoutMarkerSet(), take.marker_template, options);
  EXPECT_TRUE(retargeter.ok()) << retargeter.status().ToString();
  Drive result;
  if (!retargeter.ok()) return result;
  Retargeter& r = **retargeter;
  result.setup = r.setup();
  DisplacementScorer held_out(r, options.holdout), driving(r, r.setup().driving);
  const Session& truth = take.truth;
  std::vector<Eigen::Vector3d> points(truth.labels.size());
  std::vector<uint8_t> valid(truth.labels.size());
  DrivenFrame frame;
  for (int64_t f = 0; f < std::min(frames, truth.frame_count()); ++f) {
    for (size_t m = 0; m < points.size(); ++m) {
      points[m] = truth.At(f, m).position_mm;
      valid[m] = truth.At(f, m).valid ? 1 : 0;
    }
    r.Drive(points, valid, &frame);
    held_out.Add(points, valid, frame);
    driving.Add(points, valid, frame);
    result.held += frame.held;
    result.filled += frame.filled_markers;
  }
  result.held_out = held_out.Errors();
  result.driving = driving.Errors();
  return result;
}

void Print(const char* name, const DisplacementErrors& e) {
  std::cout << name << ": median " << e.median_mm << " p95 " << e.p95_mm << " max " << e.max_mm << " mean "
            << e.mean_mm << " captured " << e.mean_captured_mm << " ratio " << e.ratio << " n " << e.samples
            << "\n";
}

TEST(RetargetAccuracy, HeldOutMarkersFollowTheCapture) {
  const app::SimulatedCapture take = testing::Simulate(10.0, 1, app::FaultLevel::kNone);
  RetargetOptions options;
  options.holdout = SpreadHoldout(take.marker_template, ShippedLayoutMarkerSet(), 0.1);
  for (bool fit : {false, true}) {
    options.fit_skin_to_markers = fit;
    const Drive d = DriveTake(take, options, 1200);
    std::cout << d.setup.ToText();
    Print("held out", d.held_out);
    Print("driving", d.driving);
  }
}

}  // namespace
}  // namespace mimic::retarget

namespace mimic::retarget {
namespace {

TEST(MarkerSetFit, FindsTheLayoutFromTheNeutralMarkersAlone) {
  const app::SimulatedCapture take = testing::Simulate(0.1, 3, app::FaultLevel::kNone);
  MarkerSetFitOptions options;
  auto fit = FitMarkerSet(testing::ShippedIctRig().mesh(), take.marker_template, {}, options);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  const MarkerSet& truth = ShippedLayoutMarkerSet();
  VirtualMarkerEvaluator fitted(testing::ShippedIctRig().mesh(), fit->marker_set.markers);
  std::vector<Eigen::Vector3f> at(fit->marker_set.markers.size());
  fitted.Evaluate(testing::ShippedIctRig().mesh().rest_positions_mm, at);
  std::vector<VirtualMarker> expected;
  for (const auto& m : fit->marker_set.markers) expected.push_back(*truth.Find(m.label));
  VirtualMarkerEvaluator layout(testing::ShippedIctRig().mesh(), expected);
  std::vector<Eigen::Vector3f> want(expected.size());
  layout.Evaluate(testing::ShippedIctRig().mesh().rest_positions_mm, want);
  double worst = 0.0;
  for (size_t i = 0; i < at.size(); ++i) worst = std::max(worst, double((at[i] - want[i]).norm()));
  std::cout << "fit rms " << fit->rms_mm << " worst " << worst << " scale " << fit->capture_to_model.scale
            << " candidates " << fit->candidates_tried << "\n";
  EXPECT_LT(worst, 1.0);
}

}  // namespace
}  // namespace mimic::retarget
