// Retargeting whole takes (simulated, of the model and of another actor, and a real capture): the
// driven face against the markers it was driven from and against markers held out of driving it.
#include <gtest/gtest.h>

#include <iostream>

#include "mimic/capture/c3d_reader.h"
#include "mimic/retarget/evaluation.h"
#include "mimic/retarget/marker_set_fit.h"
#include "mimic/retarget/retarget_take.h"
#include "mimic/retarget/retargeter.h"
#include "mimic/tracking/cleaner.h"
#include "support/ict_rig.h"
#include "support/retarget_fixtures.h"
#include "support/simulated_takes.h"

namespace mimic::retarget {
namespace {

using testing::ShippedLayoutMarkerSet;

struct Drive {
  DisplacementErrors held_out, driving;
  int held = 0, filled = 0;
  RetargetSetup setup;
};

// Drives `take` through a retargeter made from `marker_set`, `marker_template` and `options`.
Drive DriveTake(const Session& take,
                const MarkerSet& marker_set,
                const tracking::MarkerTemplate& marker_template,
                const RetargetOptions& options) {
  auto retargeter = Retargeter::Create(testing::ShippedIctRig(), marker_set, marker_template, options);
  EXPECT_TRUE(retargeter.ok()) << retargeter.status().ToString();
  Drive result;
  if (!retargeter.ok()) return result;
  Retargeter& r = **retargeter;
  result.setup = r.setup();
  DisplacementScorer held_out(r, options.holdout), driving(r, r.setup().driving);
  auto counts = RetargetTake(take,
                             r,
                             [&](int64_t,
                                 std::span<const Eigen::Vector3d> captured,
                                 std::span<const uint8_t> valid,
                                 const DrivenFrame& frame) {
                               held_out.Add(captured, valid, frame);
                               driving.Add(captured, valid, frame);
                               return Status::Ok();
                             });
  EXPECT_TRUE(counts.ok()) << counts.status().ToString();
  if (counts.ok()) {
    result.held = int(counts->held_frames);
    result.filled = int(counts->filled_samples);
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

// The model's own face performing, captured with the report's faults and cleaned by mimic clean.
TEST(RetargetAccuracy, HeldOutMarkersOfACleanedTakeFollowTheCapture) {
  const app::SimulatedCapture take = testing::Simulate(20.0, 1, app::FaultLevel::kDefault);
  auto cleaned = tracking::CleanSession(take.raw, take.marker_template, {});
  ASSERT_TRUE(cleaned.ok()) << cleaned.status().ToString();
  RetargetOptions options;
  options.holdout = SpreadHoldout(take.marker_template, ShippedLayoutMarkerSet(), 0.1);
  ASSERT_EQ(options.holdout.size(), 10u);
  const Drive fitted = DriveTake(cleaned->cleaned, ShippedLayoutMarkerSet(), take.marker_template, options);
  options.fit_skin_to_markers = false;
  const Drive projected =
      DriveTake(cleaned->cleaned, ShippedLayoutMarkerSet(), take.marker_template, options);
  Print("cleaned take, held out", fitted.held_out);
  Print("cleaned take, driving", fitted.driving);
  Print("cleaned take, projection only, held out", projected.held_out);
  Print("cleaned take, projection only, driving", projected.driving);
  EXPECT_LE(fitted.held_out.median_mm, 1.0);
  EXPECT_LE(fitted.held_out.p95_mm, 3.0);
  EXPECT_LE(fitted.held_out.ratio, 0.2);
  EXPECT_LE(fitted.driving.median_mm, 0.5);
  // The skin fit is what makes the skin follow the markers; the projection alone falls short.
  EXPECT_LT(fitted.held_out.mean_mm, projected.held_out.mean_mm);
  EXPECT_LT(fitted.driving.p95_mm, 0.5 * projected.driving.p95_mm);
  EXPECT_EQ(fitted.held, 0);
}

TEST(RetargetAccuracy, AnotherActorsHeldOutMarkersFollowTheCapture) {
  const app::SimulatedCapture take = testing::SimulateActor(20.0, 5);
  RetargetOptions options;
  options.holdout = SpreadHoldout(take.marker_template, ShippedLayoutMarkerSet(), 0.1);
  const Drive d = DriveTake(take.truth, ShippedLayoutMarkerSet(), take.marker_template, options);
  Print("actor held out", d.held_out);
  Print("actor driving", d.driving);
  EXPECT_LE(d.held_out.median_mm, 1.0);
  EXPECT_LE(d.held_out.p95_mm, 3.0);
  EXPECT_LE(d.held_out.ratio, 0.2);
  EXPECT_LE(d.driving.p95_mm, 0.5);
}

// A real facial capture (NaturalPoint, 31 face markers of another layout, 100 Hz): a marker set
// fitted without hints, the face driven with a tenth of the markers held out. root-1..4 are the
// rigid head set; root-5 and root-6 move against them by 1-2 mm (rms) and are taken as face markers.
TEST(RetargetRealCapture, FacialSingHeldOutMarkersFollowTheCapture) {
  auto take = capture::ReadC3d(std::filesystem::path(MIMIC_ASSET_DIR) / "takes" / "facial-sing.c3d");
  ASSERT_TRUE(take.ok()) << take.status().ToString();
  auto made = tracking::MakeTemplateFromFrame(take->session, 0);
  ASSERT_TRUE(made.ok()) << made.status().ToString();
  tracking::MarkerTemplate marker_template = made->marker_template;
  for (auto& m : marker_template.markers) {
    const bool head =
        m.label == "root-1" || m.label == "root-2" || m.label == "root-3" || m.label == "root-4";
    m.role = head ? tracking::MarkerRole::kHead : tracking::MarkerRole::kFace;
  }
  auto fit = FitMarkerSet(testing::ShippedIctRig().mesh(), marker_template, {}, {});
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  std::cout << "Facial-Sing marker set: " << fit->marker_set.markers.size() << " markers, rms " << fit->rms_mm
            << " mm off the skin, scale " << fit->capture_to_model.scale << "\n";
  EXPECT_LT(fit->rms_mm, 5.0);
  RetargetOptions options;
  options.holdout = SpreadHoldout(marker_template, fit->marker_set, 0.1);
  const Drive fitted = DriveTake(take->session, fit->marker_set, marker_template, options);
  options.fit_skin_to_markers = false;
  const Drive projected = DriveTake(take->session, fit->marker_set, marker_template, options);
  EXPECT_EQ(fitted.held, 0);
  EXPECT_LT(fitted.setup.morph_rms_mm, 1.0);
  Print("Facial-Sing held out", fitted.held_out);
  Print("Facial-Sing driving", fitted.driving);
  Print("Facial-Sing projection only, held out", projected.held_out);
  Print("Facial-Sing projection only, driving", projected.driving);
  EXPECT_EQ(options.holdout.size(), 3u);
  EXPECT_LT(fitted.held_out.median_mm, 2.0);
  EXPECT_LT(fitted.held_out.p95_mm, 6.0);
  EXPECT_LT(fitted.held_out.mean_mm, projected.held_out.mean_mm);
  EXPECT_LT(fitted.driving.median_mm, 0.5);
}

}  // namespace
}  // namespace mimic::retarget
