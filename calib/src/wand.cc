#include "mimic/calib/wand.h"

#include <ceres/autodiff_cost_function.h>

#include <cmath>
#include <map>
#include <set>

#include "mimic/calib/triangulation.h"
#include "robust_solver.h"

namespace mimic::calib {
namespace {

// Rays 15 degrees apart: a depth error at most about four times the error across them.
constexpr double kLengthMinRayAngleDeg = 15.0;

using internal::CameraName;

// One wand marker, `offset_mm` along the wand from its centre, seen by one camera in one frame.
struct WandMarkerResidual {
  WandMarkerResidual(double offset_mm, const Eigen::Vector2d& pixel) : offset_mm_(offset_mm), pixel_(pixel) {}

  // wand: centre (3, mm) then unit direction (3).
  template <typename T>
  bool operator()(const T* wand, const T* world_to_camera, const T* intrinsics, T* residual) const {
    const T world[3] = {wand[0] + T(offset_mm_) * wand[3],
                        wand[1] + T(offset_mm_) * wand[4],
                        wand[2] + T(offset_mm_) * wand[5]};
    T camera[3], pixel[2];
    internal::TransformPoint(world_to_camera, world, camera);
    if (!internal::ProjectToPixel(intrinsics, camera, pixel)) return false;
    residual[0] = pixel[0] - T(pixel_.x());
    residual[1] = pixel[1] - T(pixel_.y());
    return true;
  }

  double offset_mm_;
  Eigen::Vector2d pixel_;
};

struct ObservationKey {
  size_t frame;  // index into the used frames
  int camera;
  int marker;
  Eigen::Vector2d pixel;
};

struct UsedFrame {
  int frame;
  std::vector<std::pair<int, std::array<Eigen::Vector2d, 3>>> sightings;  // camera, ordered blobs
};

Eigen::Vector2d IdealPixel(const CameraIntrinsics& in, const Eigen::Vector2d& pixel) {
  const Eigen::Vector2d n = in.Undistort(pixel);
  return {in.fx * n.x() + in.cx, in.fy * n.y() + in.cy};
}

// Mean and sample standard deviation.
std::pair<double, double> MeanAndSd(const std::vector<double>& values) {
  if (values.empty()) return {0.0, 0.0};
  double mean = 0.0;
  for (double v : values) mean += v;
  mean /= double(values.size());
  if (values.size() < 2) return {mean, 0.0};
  double squared = 0.0;
  for (double v : values) squared += (v - mean) * (v - mean);
  return {mean, std::sqrt(squared / double(values.size() - 1))};
}

}  // namespace

const char* WandShapeName(WandShape shape) {
  switch (shape) {
    case WandShape::kOk: return "ok";
    case WandShape::kNotThreeBlobs: return "not three blobs";
    case WandShape::kNotCollinear: return "not collinear";
    case WandShape::kTooShort: return "too short";
    case WandShape::kAmbiguousEnds: return "ambiguous ends";
  }
  return "unknown";
}

Status WandOptions::Validate() const {
  const double gap_a = marker_mm[1] - marker_mm[0], gap_b = marker_mm[2] - marker_mm[1];
  if (!(gap_a > 0.0) || !(gap_b > 0.0)) {
    return InvalidArgument("wand: marker_mm must increase along the wand");
  }
  const double expected = std::abs(std::log(gap_a / gap_b));
  if (!(ratio_tolerance > 0.0) || !(ratio_tolerance < expected)) {
    return InvalidArgument("wand: the gaps " + std::to_string(gap_a) + " and " + std::to_string(gap_b) +
                           " mm must differ, and ratio_tolerance must lie in (0, " +
                           std::to_string(expected) + ") so that the ends can be told apart");
  }
  if (!(collinearity_px > 0.0)) return InvalidArgument("wand: collinearity_px must be > 0");
  if (!(min_span_px >= 0.0)) return InvalidArgument("wand: min_span_px must be >= 0");
  if (min_cameras < 2) return InvalidArgument("wand: min_cameras must be >= 2");
  return schedule.Validate();
}

WandShape OrderWandBlobs(const CameraIntrinsics& intrinsics,
                         std::span<const Eigen::Vector2d> blobs,
                         const WandOptions& options,
                         std::array<Eigen::Vector2d, 3>* ordered) {
  if (blobs.size() != 3) return WandShape::kNotThreeBlobs;
  std::array<Eigen::Vector2d, 3> ideal;
  for (size_t i = 0; i < 3; ++i) {
    if (!blobs[i].allFinite()) return WandShape::kNotCollinear;
    ideal[i] = IdealPixel(intrinsics, blobs[i]);
  }
  // The ends are the farthest pair; the third blob is the middle marker.
  size_t a = 0, b = 1, m = 2;
  double span = (ideal[1] - ideal[0]).norm();
  if ((ideal[2] - ideal[0]).norm() > span) a = 0, b = 2, m = 1, span = (ideal[2] - ideal[0]).norm();
  if ((ideal[2] - ideal[1]).norm() > span) a = 1, b = 2, m = 0, span = (ideal[2] - ideal[1]).norm();
  if (!(span >= options.min_span_px) || !(span > 0.0)) return WandShape::kTooShort;
  const Eigen::Vector2d direction = (ideal[b] - ideal[a]) / span;
  const Eigen::Vector2d to_middle = ideal[m] - ideal[a];
  const double off_line = std::abs(direction.x() * to_middle.y() - direction.y() * to_middle.x());
  if (off_line > options.collinearity_px) return WandShape::kNotCollinear;
  const double gap_a = direction.dot(to_middle), gap_b = span - gap_a;
  if (!(gap_a > 0.0) || !(gap_b > 0.0)) return WandShape::kNotCollinear;
  const double observed = std::log(gap_a / gap_b);
  const double expected =
      std::log((options.marker_mm[1] - options.marker_mm[0]) / (options.marker_mm[2] - options.marker_mm[1]));
  if (std::abs(observed - expected) <= options.ratio_tolerance) {
    *ordered = {blobs[a], blobs[m], blobs[b]};
  } else if (std::abs(-observed - expected) <= options.ratio_tolerance) {
    *ordered = {blobs[b], blobs[m], blobs[a]};
  } else {
    return WandShape::kAmbiguousEnds;
  }
  return WandShape::kOk;
}

Result<WandRefinementResult> RefineWithWand(std::span<const CameraModel> cameras,
                                            std::span<const WandSighting> sightings,
                                            const WandOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  const int n = int(cameras.size());
  if (n < options.min_cameras) {
    return InvalidArgument("wand: " + std::to_string(n) + " cameras; a wand frame needs " +
                           std::to_string(options.min_cameras));
  }
  WandRefinementResult result;
  WandReport& report = result.report;
  report.cameras.assign(size_t(n), WandCameraReport{});

  std::map<int, std::vector<std::pair<int, std::array<Eigen::Vector2d, 3>>>> identified;
  std::set<std::pair<int, int>> seen;
  std::set<int> frames;
  for (const WandSighting& s : sightings) {
    if (s.camera < 0 || s.camera >= n) {
      return InvalidArgument("wand: frame " + std::to_string(s.frame) + ": camera index " +
                             std::to_string(s.camera) + " outside the " + std::to_string(n) + " cameras");
    }
    if (!seen.insert({s.frame, s.camera}).second) {
      return InvalidArgument("wand: frame " + std::to_string(s.frame) + " of " +
                             CameraName(cameras, s.camera) + " is given twice");
    }
    frames.insert(s.frame);
    std::array<Eigen::Vector2d, 3> ordered;
    const WandShape shape = OrderWandBlobs(cameras[size_t(s.camera)].intrinsics, s.blobs, options, &ordered);
    if (shape == WandShape::kOk) {
      identified[s.frame].emplace_back(s.camera, ordered);
    } else if (shape == WandShape::kNotThreeBlobs) {
      ++report.cameras[size_t(s.camera)].skipped_blob_count;
    } else {
      ++report.cameras[size_t(s.camera)].skipped_shape;
    }
  }

  // Offsets from the markers' centroid, which decorrelates the wand's centre from its direction.
  const double mean_offset = (options.marker_mm[0] + options.marker_mm[1] + options.marker_mm[2]) / 3.0;
  std::array<double, 3> offset;
  for (size_t i = 0; i < 3; ++i) offset[i] = options.marker_mm[i] - mean_offset;

  std::vector<UsedFrame> used;
  std::vector<std::array<double, 6>> wand_blocks;
  for (const auto& [frame, seen_by] : identified) {
    if (int(seen_by.size()) < options.min_cameras) continue;
    // The start: each marker triangulated with the input calibration, then the best-fitting rigid
    // wand through them.
    std::array<Eigen::Vector3d, 3> points;
    bool ok = true;
    for (size_t marker = 0; marker < 3 && ok; ++marker) {
      std::vector<PixelObservation> observations;
      for (const auto& [camera, blobs] : seen_by) observations.emplace_back(camera, blobs[marker]);
      const auto point = TriangulatePixels(cameras, observations);
      ok = point.has_value();
      if (ok) points[marker] = *point;
    }
    const Eigen::Vector3d direction = (points[2] - points[0]).normalized();
    if (!ok || !direction.allFinite()) continue;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < 3; ++i) centre += (points[i] - offset[i] * direction) / 3.0;
    used.push_back({frame, seen_by});
    wand_blocks.push_back({centre.x(), centre.y(), centre.z(), direction.x(), direction.y(), direction.z()});
    for (const auto& sighting : seen_by) ++report.cameras[size_t(sighting.first)].sightings_used;
  }
  report.frames_used = int(used.size());
  report.frames_skipped = int(frames.size()) - report.frames_used;
  for (int c = 0; c < n; ++c) {
    const WandCameraReport& r = report.cameras[size_t(c)];
    if (r.sightings_used > 0) continue;
    return FailedPrecondition("wand: " + CameraName(cameras, c) + " has no usable wand sighting (" +
                              std::to_string(r.skipped_blob_count) + " with other than three blobs, " +
                              std::to_string(r.skipped_shape) +
                              " that did not look like the wand, the rest in "
                              "frames fewer than " +
                              std::to_string(options.min_cameras) + " cameras identified)");
  }

  std::vector<internal::PoseBlock> camera_poses(cameras.size());
  std::vector<internal::IntrinsicsBlock> intrinsics(cameras.size());
  for (int c = 0; c < n; ++c) {
    camera_poses[size_t(c)] = internal::ToPoseBlock(cameras[size_t(c)].world_to_camera);
    intrinsics[size_t(c)] = internal::ToIntrinsicsBlock(cameras[size_t(c)].intrinsics);
  }
  internal::RobustSolver solver(n);
  ceres::Manifold* pose_manifold = solver.Own(
      std::make_unique<ceres::ProductManifold<ceres::QuaternionManifold, ceres::EuclideanManifold<3>>>());
  ceres::Manifold* wand_manifold = solver.Own(
      std::make_unique<ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::SphereManifold<3>>>());
  const std::vector<int> held = internal::HeldIntrinsics(options.intrinsics);
  ceres::Manifold* intrinsics_manifold = held.empty() || !options.intrinsics.any()
                                             ? nullptr
                                             : solver.Own(std::make_unique<ceres::SubsetManifold>(9, held));
  for (int c = 0; c < n; ++c) {
    // Camera 0 holds the gauge; the wand's spacings give the scale.
    solver.AddBlock(camera_poses[size_t(c)].data(), pose_manifold, c == 0, false);
    solver.AddBlock(intrinsics[size_t(c)].data(), intrinsics_manifold, !options.intrinsics.any(), false);
  }
  std::vector<ObservationKey> keys;
  for (size_t f = 0; f < used.size(); ++f) {
    solver.AddBlock(wand_blocks[f].data(), wand_manifold, false, true);
    for (const auto& [camera, blobs] : used[f].sightings) {
      for (int marker = 0; marker < 3; ++marker) {
        solver.AddObservation(
            camera,
            new ceres::AutoDiffCostFunction<WandMarkerResidual, 2, 6, 7, 9>(
                new WandMarkerResidual(offset[size_t(marker)], blobs[size_t(marker)])),
            {wand_blocks[f].data(), camera_poses[size_t(camera)].data(), intrinsics[size_t(camera)].data()});
        keys.push_back({f, camera, marker, blobs[size_t(marker)]});
      }
    }
  }

  // The wand's length from its end markers triangulated freely, over the observations the solve
  // kept (all of them before it). Ends whose rays span less than kLengthMinRayAngleDeg are left
  // out: two cameras facing each other across the volume measure depth many times worse than they
  // measure across, and one such frame would dominate the spread that judges the calibration.
  auto length_stats = [&](std::span<const CameraModel> rig) {
    std::vector<std::vector<PixelObservation>> ends(2 * used.size());
    for (int i = 0; i < solver.observation_count(); ++i) {
      const ObservationKey& k = keys[size_t(i)];
      if (k.marker == 1 || !solver.active(i)) continue;
      ends[2 * k.frame + (k.marker == 2 ? 1 : 0)].emplace_back(k.camera, k.pixel);
    }
    std::vector<double> lengths;
    for (size_t f = 0; f < used.size(); ++f) {
      const auto a = TriangulatePixels(rig, ends[2 * f], kLengthMinRayAngleDeg);
      const auto b = TriangulatePixels(rig, ends[2 * f + 1], kLengthMinRayAngleDeg);
      if (a && b) lengths.push_back((*b - *a).norm());
    }
    return std::make_pair(MeanAndSd(lengths), int(lengths.size()));
  };
  report.length_sd_before_mm = length_stats(cameras).first.second;

  MIMIC_RETURN_IF_ERROR(solver.Solve(options.schedule, "wand refinement", &report.solve));
  for (int c = 0; c < n; ++c) {
    if (report.solve.cameras[size_t(c)].observations == 0) {
      return FailedPrecondition("wand refinement: every wand marker of " + CameraName(cameras, c) +
                                " was rejected as an outlier");
    }
  }
  result.cameras.assign(cameras.begin(), cameras.end());
  for (int c = 0; c < n; ++c) {
    result.cameras[size_t(c)].world_to_camera = internal::FromPoseBlock(camera_poses[size_t(c)]);
    internal::FromIntrinsicsBlock(intrinsics[size_t(c)], &result.cameras[size_t(c)].intrinsics);
  }
  const auto [after, samples] = length_stats(result.cameras);
  report.length_mean_mm = after.first;
  report.length_sd_mm = after.second;
  report.length_samples = samples;
  return result;
}

}  // namespace mimic::calib
