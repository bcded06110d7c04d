// Wand-wave refinement of a calibrated rig: a rigid wand of three collinear markers at known,
// unequal spacings is waved through the volume; every camera's pose (and optionally its intrinsics)
// is refined from the wand's blobs, starting from a board-based calibration. Each wand frame is one
// rigid unknown (a centre and a unit direction) with the spacings inside the residual, so the wand's
// length is exact by construction and the Schur complement stays camera-sized.
#pragma once

#include <Eigen/Core>
#include <array>
#include <span>
#include <vector>

#include "mimic/calib/bundle_adjustment.h"
#include "mimic/calib/camera_model.h"
#include "mimic/core/status.h"

namespace mimic::calib {

struct WandOptions {
  // The markers' positions along the wand from one end (mm), increasing; the two gaps must differ
  // so the ends can be told apart in an image.
  std::array<double, 3> marker_mm = {0.0, 100.0, 250.0};
  // The middle blob may lie this far from the line through the end blobs, after undistortion (px).
  double collinearity_px = 2.0;
  // How far the image's gap ratio may stray from the wand's, as |log(ratio / expected)|;
  // perspective moves it by up to about 0.2 in a 1 m volume seen from 2 m. Below |log(expected)|,
  // so an image never matches both ends.
  double ratio_tolerance = 0.25;
  double min_span_px = 15.0;  // shorter images of the wand (seen end-on) are skipped (px)
  int min_cameras = 2;        // a frame needs the wand identified in this many cameras (>= 2)
  IntrinsicsRefinement intrinsics = IntrinsicsRefinement::None();
  RobustSchedule schedule;

  Status Validate() const;
};

// What a camera saw of the wand in one frame: its candidate blobs, in no particular order (px).
struct WandSighting {
  int frame = 0;
  int camera = 0;
  std::vector<Eigen::Vector2d> blobs;
};

enum class WandShape {
  kOk,
  kNotThreeBlobs,  // other than three candidates: another marker or a reflection is in view
  kNotCollinear,
  kTooShort,       // the wand points nearly at the camera
  kAmbiguousEnds,  // the gap ratio matches neither end well enough
};
const char* WandShapeName(WandShape shape);

// Orders a sighting's blobs as the wand's markers (marker_mm order) from collinearity and the gap
// ratio, in the camera's undistorted image. `ordered` is set only for kOk.
WandShape OrderWandBlobs(const CameraIntrinsics& intrinsics,
                         std::span<const Eigen::Vector2d> blobs,
                         const WandOptions& options,
                         std::array<Eigen::Vector2d, 3>* ordered);

struct WandCameraReport {
  int sightings_used = 0;      // identified and in a frame with enough cameras
  int skipped_blob_count = 0;  // other than three blobs
  int skipped_shape = 0;       // three blobs that did not look like the wand
};

struct WandReport {
  SolveReport solve;                      // per camera RMS and observations (one per marker)
  std::vector<WandCameraReport> cameras;  // same order as the cameras
  int frames_used = 0;
  int frames_skipped = 0;  // too few cameras identified the wand, or it did not triangulate
  // The end markers triangulated freely (no length constraint) in every used frame, with the
  // calibration before and after refinement: mean and standard deviation of their distance (mm).
  double length_mean_mm = 0.0;
  double length_sd_mm = 0.0;
  double length_sd_before_mm = 0.0;
  int length_samples = 0;
};

struct WandRefinementResult {
  std::vector<CameraModel> cameras;  // refined; camera 0's pose is held, so the world frame stays
  WandReport report;
};

// Refines a calibrated rig from wand sightings. Errors name the camera or frame: a sighting for a
// camera outside `cameras`, a camera/frame given twice, a camera with no usable sighting.
Result<WandRefinementResult> RefineWithWand(std::span<const CameraModel> cameras,
                                            std::span<const WandSighting> sightings,
                                            const WandOptions& options);

}  // namespace mimic::calib
