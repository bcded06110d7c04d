#include "mimic/calib/intrinsics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

namespace mimic::calib {
namespace {

std::string Fixed(double v, int digits) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.*f", digits, v);
  return text;
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

struct Fit {
  cv::Mat camera_matrix, distortion;
  std::vector<cv::Mat> rvecs, tvecs;
  std::vector<double> view_rms;
  double rms = 0.0;
  cv::Mat std_intrinsics;
};

// The largest angle between the board's normal and the optical axis over the fitted views (deg).
double MaxTiltDeg(const std::vector<cv::Mat>& rvecs) {
  double tilt = 0.0;
  for (const cv::Mat& rvec : rvecs) {
    cv::Mat rotation;
    cv::Rodrigues(rvec, rotation);
    const double cos_tilt = std::min(1.0, std::abs(rotation.at<double>(2, 2)));
    tilt = std::max(tilt, std::acos(cos_tilt) * 180.0 / M_PI);
  }
  return tilt;
}

}  // namespace

Status IntrinsicsOptions::Validate() const {
  if (min_views < 3) return InvalidArgument("intrinsics: min_views must be at least 3");
  if (min_points_per_view < 4) return InvalidArgument("intrinsics: min_points_per_view must be at least 4");
  if (!(outlier_factor > 1.0) || !std::isfinite(outlier_factor)) {
    return InvalidArgument("intrinsics: outlier_factor must be above 1");
  }
  if (!(min_outlier_rms_px >= 0.0) || !std::isfinite(min_outlier_rms_px)) {
    return InvalidArgument("intrinsics: min_outlier_rms_px must be non-negative");
  }
  if (!(required_tilt_deg >= 0.0 && required_tilt_deg < 90.0)) {
    return InvalidArgument("intrinsics: required_tilt_deg must lie within [0, 90)");
  }
  if (!(max_focal_uncertainty > 0.0) || !std::isfinite(max_focal_uncertainty)) {
    return InvalidArgument("intrinsics: max_focal_uncertainty must be positive");
  }
  return Status::Ok();
}

Result<IntrinsicsResult> CalibrateIntrinsics(std::string_view camera_id,
                                             int width,
                                             int height,
                                             const BoardOptions& board,
                                             std::span<const BoardDetection> views,
                                             const IntrinsicsOptions& options) {
  const std::string name = "camera \"" + std::string(camera_id) + "\"";
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (Status valid = board.Validate(); !valid.ok()) return InvalidArgument(name + ": " + valid.message());
  if (width < 1 || height < 1 || width > 65535 || height > 65535) {
    return InvalidArgument(name + ": image size " + std::to_string(width) + " x " + std::to_string(height) +
                           " is out of range");
  }
  const std::vector<Eigen::Vector3d> board_points = BoardPoints(board);

  IntrinsicsResult result;
  result.views.resize(views.size());
  std::vector<std::vector<cv::Point3f>> object_points(views.size());
  std::vector<std::vector<cv::Point2f>> image_points(views.size());
  std::vector<size_t> active;
  for (size_t v = 0; v < views.size(); ++v) {
    const BoardDetection& d = views[v];
    const std::string where = name + ": view " + std::to_string(v);
    if (d.point_ids.size() != d.pixels.size()) {
      return InvalidArgument(where + ": " + std::to_string(d.point_ids.size()) + " point ids but " +
                             std::to_string(d.pixels.size()) + " pixels");
    }
    std::vector<bool> seen(board_points.size(), false);
    for (size_t k = 0; k < d.point_ids.size(); ++k) {
      const int id = d.point_ids[k];
      if (id < 0 || size_t(id) >= board_points.size()) {
        return InvalidArgument(where + ": point id " + std::to_string(id) + " is not on the board");
      }
      if (seen[size_t(id)])
        return InvalidArgument(where + ": point id " + std::to_string(id) + " appears twice");
      seen[size_t(id)] = true;
      const Eigen::Vector2d& p = d.pixels[k];
      if (!p.allFinite() || p.x() < -0.5 || p.y() < -0.5 || p.x() > width - 0.5 || p.y() > height - 0.5) {
        return InvalidArgument(where + ": point " + std::to_string(id) + " lies outside the " +
                               std::to_string(width) + " x " + std::to_string(height) + " image");
      }
      const Eigen::Vector3d& b = board_points[size_t(id)];
      object_points[v].emplace_back(float(b.x()), float(b.y()), float(b.z()));
      image_points[v].emplace_back(float(p.x()), float(p.y()));
    }
    if (int(d.point_ids.size()) < options.min_points_per_view) {
      result.views[v].why_not = std::to_string(d.point_ids.size()) + " board points, at least " +
                                std::to_string(options.min_points_per_view) + " needed";
    } else {
      active.push_back(v);
    }
  }

  int flags = 0;
  if (options.fix_k3) flags |= cv::CALIB_FIX_K3;
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 50, 1e-10);
  Fit fit;
  constexpr int kRounds = 5;
  for (int round = 0; round < kRounds; ++round) {
    if (int(active.size()) < options.min_views) {
      return FailedPrecondition(name + ": only " + std::to_string(active.size()) + " usable board views of " +
                                std::to_string(views.size()) + ", at least " +
                                std::to_string(options.min_views) +
                                " needed (show the whole board at several tilts and distances)");
    }
    std::vector<std::vector<cv::Point3f>> objects;
    std::vector<std::vector<cv::Point2f>> images;
    for (size_t v : active) {
      objects.push_back(object_points[v]);
      images.push_back(image_points[v]);
    }
    fit = Fit();
    try {
      cv::Mat std_extrinsics, per_view;
      fit.rms = cv::calibrateCamera(objects,
                                    images,
                                    cv::Size(width, height),
                                    fit.camera_matrix,
                                    fit.distortion,
                                    fit.rvecs,
                                    fit.tvecs,
                                    fit.std_intrinsics,
                                    std_extrinsics,
                                    per_view,
                                    flags,
                                    criteria);
      fit.view_rms.assign(per_view.begin<double>(), per_view.end<double>());
    } catch (const cv::Exception& e) {
      return FailedPrecondition(name + ": the board views do not determine the lens (OpenCV: " + e.err + ")");
    }
    if (!cv::checkRange(fit.camera_matrix) || !cv::checkRange(fit.distortion) ||
        fit.view_rms.size() != active.size() || !std::isfinite(fit.rms)) {
      return FailedPrecondition(name + ": the board views do not determine the lens (the fit diverged)");
    }
    // Before any outlier is dropped: views without tilt stay without it.
    if (const double tilt = MaxTiltDeg(fit.rvecs); tilt < options.required_tilt_deg) {
      return FailedPrecondition(name + ": the board is never tilted more than " + Fixed(tilt, 1) +
                                " degrees towards the camera (at least " +
                                Fixed(options.required_tilt_deg, 0) +
                                " needed in some views): fronto-parallel views cannot fix the focal length");
    }
    const double median = Median(fit.view_rms);
    const double limit = std::max(options.outlier_factor * median, options.min_outlier_rms_px);
    std::vector<size_t> kept;
    for (size_t a = 0; a < active.size(); ++a) {
      if (fit.view_rms[a] > limit && round + 1 < kRounds) {
        IntrinsicsView& view = result.views[active[a]];
        view.rms_px = fit.view_rms[a];
        view.why_not = "RMS " + Fixed(fit.view_rms[a], 2) + " px, over " + Fixed(options.outlier_factor, 1) +
                       " x the median " + Fixed(median, 2) + " px";
      } else {
        kept.push_back(active[a]);
      }
    }
    if (kept.size() == active.size()) break;
    active = std::move(kept);
  }

  CameraIntrinsics& k = result.intrinsics;
  k.width = width;
  k.height = height;
  k.fx = fit.camera_matrix.at<double>(0, 0);
  k.fy = fit.camera_matrix.at<double>(1, 1);
  k.cx = fit.camera_matrix.at<double>(0, 2);
  k.cy = fit.camera_matrix.at<double>(1, 2);
  for (int i = 0; i < 5; ++i) k.distortion[size_t(i)] = fit.distortion.at<double>(i);
  result.rms_px = fit.rms;
  for (size_t a = 0; a < active.size(); ++a) {
    IntrinsicsView& view = result.views[active[a]];
    view.used = true;
    view.rms_px = fit.view_rms[a];
    cv::Mat rotation;
    cv::Rodrigues(fit.rvecs[a], rotation);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) view.board_to_camera.linear()(r, c) = rotation.at<double>(r, c);
      view.board_to_camera.translation()[r] = fit.tvecs[a].at<double>(r);
    }
    result.observations += int(object_points[active[a]].size());
  }
  result.max_tilt_deg = MaxTiltDeg(fit.rvecs);
  // OpenCV scales the deviations by the residual; a nearly exact fit would hide a weak geometry.
  const double noise_scale = std::max(1.0, 0.1 / std::max(fit.rms, 1e-12));
  const double sfx = fit.std_intrinsics.rows >= 2 ? fit.std_intrinsics.at<double>(0) : -1.0;
  const double sfy = fit.std_intrinsics.rows >= 2 ? fit.std_intrinsics.at<double>(1) : -1.0;
  result.focal_uncertainty = noise_scale * std::max(sfx / k.fx, sfy / k.fy);
  if (!(k.fx > 0.0 && k.fy > 0.0 && sfx >= 0.0 && sfy >= 0.0) || !std::isfinite(result.focal_uncertainty) ||
      result.focal_uncertainty > options.max_focal_uncertainty) {
    return FailedPrecondition(
        name + ": the board views pin the focal length down only to " +
        Fixed(100.0 * result.focal_uncertainty, 2) + " % (at most " +
        Fixed(100.0 * options.max_focal_uncertainty, 2) +
        " % wanted): add views tilted about different axes and nearer the image corners");
  }
  return result;
}

}  // namespace mimic::calib
