#include "mimic/capture/triangulation.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace mimic::capture {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// The rays of a DLT in millimetres are badly scaled (rotations near 1, translations near 1000):
// solving for the point in metres keeps the 4x4 normal matrix well conditioned.
constexpr double kDltScale = 1000.0;

}  // namespace

Status TriangulationOptions::Validate() const {
  if (!(prediction_gate_px > 0.0) || !(epipolar_gate_px > 0.0) || !(confirm_gate_px > 0.0) ||
      !(max_view_error_px > 0.0)) {
    return InvalidArgument("triangulation: the gates must be positive pixel distances");
  }
  if (min_views_new < 2 || min_views_tracked < 2 || min_views_tracked > min_views_new)
    return InvalidArgument("triangulation: need 2 <= min_views_tracked <= min_views_new");
  if (!(max_speed_mm_s > 0.0)) return InvalidArgument("triangulation: max_speed_mm_s must be positive");
  if (!(min_ray_angle_deg >= 0.0 && min_ray_angle_deg < 90.0))
    return InvalidArgument("triangulation: min_ray_angle_deg must be 0 to 90");
  return Status::Ok();
}

Result<MultiViewTriangulator> MultiViewTriangulator::Create(std::vector<calib::CameraModel> cameras,
                                                            const TriangulationOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (cameras.size() < 2) return InvalidArgument("triangulation: needs at least 2 calibrated cameras");
  if (cameras.size() > 16)
    return InvalidArgument("triangulation: at most 16 cameras (the camera mask's width)");
  if (int(cameras.size()) < options.min_views_new) {
    return InvalidArgument("triangulation: new markers need " + std::to_string(options.min_views_new) +
                           " views but the rig has " + std::to_string(cameras.size()) +
                           " cameras (lower min_views_new, and expect ghosts)");
  }
  for (const calib::CameraModel& c : cameras) {
    const calib::CameraIntrinsics& k = c.intrinsics;
    if (!(k.fx > 0.0) || !(k.fy > 0.0) || k.width <= 0 || k.height <= 0)
      return InvalidArgument("triangulation: camera " + c.id + " has no valid intrinsics");
  }
  return MultiViewTriangulator(std::move(cameras), options);
}

MultiViewTriangulator::MultiViewTriangulator(std::vector<calib::CameraModel> cameras,
                                             const TriangulationOptions& options)
    : cameras_(std::move(cameras)), options_(options) {
  const size_t n = cameras_.size();
  projections_.resize(n);
  for (size_t i = 0; i < n; ++i) projections_[i] = cameras_[i].NormalizedProjection();
  fundamentals_.assign(n, std::vector<Eigen::Matrix3d>(n, Eigen::Matrix3d::Zero()));
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j) {
      if (i == j) continue;
      // x_j' E x_i = 0 for normalized coordinates, E = [t]x R with camera i's frame to j's.
      const Eigen::Isometry3d i_to_j = cameras_[j].world_to_camera * cameras_[i].world_to_camera.inverse();
      fundamentals_[i][j] = Skew(i_to_j.translation()) * i_to_j.linear();
    }
  }
  normalized_.resize(n);
  used_.resize(n);
}

bool MultiViewTriangulator::Solve(std::vector<View>* views,
                                  int min_views,
                                  Eigen::Vector3d* point_mm,
                                  double* residual_px) const {
  while (int(views->size()) >= min_views) {
    Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
    for (const View& v : *views) {
      const Eigen::Vector2d& x = normalized_[v.camera][v.blob];
      Eigen::Matrix<double, 2, 4> rows;
      rows.row(0) = x.x() * projections_[v.camera].row(2) - projections_[v.camera].row(0);
      rows.row(1) = x.y() * projections_[v.camera].row(2) - projections_[v.camera].row(1);
      rows.leftCols<3>() *= kDltScale;
      for (int r = 0; r < 2; ++r) rows.row(r).normalize();
      normal += rows.transpose() * rows;
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eigen(normal);
    const Eigen::Vector4d h = eigen.eigenvectors().col(0);
    if (!(std::abs(h(3)) > 1e-12)) return false;
    Eigen::Vector3d p = kDltScale * h.head<3>() / h(3);

    // Gauss-Newton on the reprojection error, each camera's normalized error scaled to pixels.
    std::vector<double> errors(views->size());
    for (int iteration = 0; iteration < 3; ++iteration) {
      Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
      Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
      for (const View& v : *views) {
        const calib::CameraModel& cam = cameras_[v.camera];
        const Eigen::Vector3d c = cam.world_to_camera * p;
        if (!(c.z() > 1e-6)) return false;
        const double f = 0.5 * (cam.intrinsics.fx + cam.intrinsics.fy);
        const Eigen::Vector2d r = f * (c.head<2>() / c.z() - normalized_[v.camera][v.blob]);
        Eigen::Matrix<double, 2, 3> dc;
        dc << 1.0 / c.z(), 0.0, -c.x() / (c.z() * c.z()), 0.0, 1.0 / c.z(), -c.y() / (c.z() * c.z());
        const Eigen::Matrix<double, 2, 3> j = f * dc * cam.world_to_camera.linear();
        jtj += j.transpose() * j;
        jtr += j.transpose() * r;
      }
      const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
      if (!step.allFinite()) return false;
      p += step;
      if (step.squaredNorm() < 1e-8) break;
    }
    size_t worst = 0;
    double sum = 0.0;
    for (size_t k = 0; k < views->size(); ++k) {
      const View& v = (*views)[k];
      const calib::CameraModel& cam = cameras_[v.camera];
      const Eigen::Vector3d c = cam.world_to_camera * p;
      if (!(c.z() > 1e-6)) return false;
      const double f = 0.5 * (cam.intrinsics.fx + cam.intrinsics.fy);
      errors[k] = f * (c.head<2>() / c.z() - normalized_[v.camera][v.blob]).norm();
      sum += errors[k] * errors[k];
      if (errors[k] > errors[worst]) worst = k;
    }
    if (errors[worst] > options_.max_view_error_px) {
      views->erase(views->begin() + long(worst));
      continue;
    }
    // Depth needs rays that are not parallel: the widest pair decides.
    double best_cos = 1.0;
    for (size_t a = 0; a < views->size(); ++a) {
      const Eigen::Vector3d ra = (p - cameras_[(*views)[a].camera].Center()).normalized();
      for (size_t b = a + 1; b < views->size(); ++b) {
        const Eigen::Vector3d rb = (p - cameras_[(*views)[b].camera].Center()).normalized();
        best_cos = std::min(best_cos, ra.dot(rb));
      }
    }
    if (best_cos > std::cos(options_.min_ray_angle_deg * std::numbers::pi / 180.0)) return false;
    *point_mm = p;
    *residual_px = std::sqrt(sum / double(views->size()));
    return true;
  }
  return false;
}

double MultiViewTriangulator::ResidualMm(const std::vector<View>& views,
                                         const Eigen::Vector3d& point_mm) const {
  double sum = 0.0;
  for (const View& v : views) {
    const calib::CameraModel& cam = cameras_[v.camera];
    const Eigen::Vector2d& x = normalized_[v.camera][v.blob];
    const Eigen::Vector3d direction =
        (cam.world_to_camera.linear().transpose() * Eigen::Vector3d(x.x(), x.y(), 1.0)).normalized();
    const Eigen::Vector3d offset = point_mm - cam.Center();
    sum += (offset - offset.dot(direction) * direction).norm();
  }
  return sum / double(views.size());
}

void MultiViewTriangulator::Emit(const std::vector<View>& views,
                                 const Eigen::Vector3d& point_mm,
                                 double residual_px,
                                 MarkerFrame* out) {
  MarkerPoint point = MarkerPoint::Measured(point_mm, ResidualMm(views, point_mm));
  for (const View& v : views) {
    point.camera_mask = uint16_t(point.camera_mask | (1u << v.camera));
    used_[v.camera][v.blob] = 1;
  }
  out->points.push_back(point);
  stats_.mean_residual_px += residual_px;
}

void MultiViewTriangulator::ClaimTracked(int64_t time_ns, MarkerFrame* out) {
  std::vector<Claim>& claims = claims_;
  std::vector<Eigen::Vector3d>& predicted = predicted_;
  claims.clear();
  predicted.resize(tracks_.size());
  for (size_t t = 0; t < tracks_.size(); ++t) {
    const double dt = double(time_ns - tracks_[t].time_ns) * 1e-9;
    predicted[t] = tracks_[t].position_mm + tracks_[t].velocity_mm_s * dt;
  }
  const double gate2 = options_.prediction_gate_px * options_.prediction_gate_px;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    const CameraBlobs& camera = (*blobs_)[c];
    if (!camera.valid) continue;
    for (size_t t = 0; t < tracks_.size(); ++t) {
      Eigen::Vector2d pixel;
      if (!cameras_[c].Project(predicted[t], &pixel) || !cameras_[c].intrinsics.Contains(pixel)) continue;
      for (size_t b = 0; b < camera.blobs.size(); ++b) {
        const double d2 = (camera.blobs[b].pixel - pixel).squaredNorm();
        if (d2 < gate2) claims.push_back({d2, int(t), int(c), int(b)});
      }
    }
  }
  // Closest claims first; each blob and each track-camera pair is taken once.
  std::sort(claims.begin(), claims.end(), [](const Claim& a, const Claim& b) {
    return a.distance2_px < b.distance2_px;
  });
  std::vector<std::vector<View>>& views = track_views_;
  if (views.size() < tracks_.size()) views.resize(tracks_.size());
  for (size_t t = 0; t < tracks_.size(); ++t) views[t].clear();
  std::vector<uint8_t>& track_has_camera = track_has_camera_;
  track_has_camera.assign(tracks_.size() * cameras_.size(), 0);
  for (const Claim& claim : claims) {
    uint8_t& taken = track_has_camera[size_t(claim.track) * cameras_.size() + size_t(claim.camera)];
    if (taken || used_[claim.camera][claim.blob]) continue;
    taken = 1;
    used_[claim.camera][claim.blob] = 1;
    views[size_t(claim.track)].push_back({claim.camera, claim.blob});
  }
  for (size_t t = 0; t < tracks_.size(); ++t) {
    std::vector<View>& v = views[t];
    for (const View& view : v) used_[view.camera][view.blob] = 0;  // Emit marks what is kept
    Eigen::Vector3d point;
    double residual_px = 0.0;
    if (!Solve(&v, options_.min_views_tracked, &point, &residual_px)) continue;
    const double dt = double(time_ns - tracks_[t].time_ns) * 1e-9;
    const Eigen::Vector3d velocity = dt > 0.0 ? Eigen::Vector3d((point - tracks_[t].position_mm) / dt)
                                              : Eigen::Vector3d(tracks_[t].velocity_mm_s);
    if (velocity.norm() > options_.max_speed_mm_s) continue;
    Emit(v, point, residual_px, out);
    next_tracks_.push_back({point, velocity, time_ns});
    ++stats_.tracked;
  }
}

void MultiViewTriangulator::PairNew(int64_t time_ns, MarkerFrame* out) {
  struct Candidate {
    std::vector<View> views;
    Eigen::Vector3d point_mm;
    double residual_px;
  };
  std::vector<Candidate> candidates;
  const size_t n = cameras_.size();
  for (size_t i = 0; i < n; ++i) {
    if (!(*blobs_)[i].valid) continue;
    for (size_t j = i + 1; j < n; ++j) {
      if (!(*blobs_)[j].valid) continue;
      const Eigen::Matrix3d& e = fundamentals_[i][j];
      const double fj = 0.5 * (cameras_[j].intrinsics.fx + cameras_[j].intrinsics.fy);
      for (size_t a = 0; a < normalized_[i].size(); ++a) {
        if (used_[i][a]) continue;
        const Eigen::Vector3d line = e * normalized_[i][a].homogeneous();
        const double line_norm = line.head<2>().norm();
        if (!(line_norm > 0.0)) continue;
        for (size_t b = 0; b < normalized_[j].size(); ++b) {
          if (used_[j][b]) continue;
          const double distance_px = fj * std::abs(line.dot(normalized_[j][b].homogeneous())) / line_norm;
          if (distance_px > options_.epipolar_gate_px) continue;
          std::vector<View> views{{int(i), int(a)}, {int(j), int(b)}};
          Eigen::Vector3d point;
          double residual_px = 0.0;
          if (!Solve(&views, 2, &point, &residual_px) || views.size() < 2) continue;
          // Witnesses: the nearest free blob in each other camera, where the pair's point projects.
          for (size_t k = 0; k < n; ++k) {
            if (k == i || k == j || !(*blobs_)[k].valid) continue;
            Eigen::Vector2d pixel;
            if (!cameras_[k].Project(point, &pixel)) continue;
            int nearest = -1;
            double nearest_d2 = options_.confirm_gate_px * options_.confirm_gate_px;
            const std::vector<Blob>& blobs = (*blobs_)[k].blobs;
            for (size_t c = 0; c < blobs.size(); ++c) {
              const double d2 = (blobs[c].pixel - pixel).squaredNorm();
              if (!used_[k][c] && d2 < nearest_d2) {
                nearest_d2 = d2;
                nearest = int(c);
              }
            }
            if (nearest >= 0) views.push_back({int(k), nearest});
          }
          if (int(views.size()) < options_.min_views_new) {
            ++stats_.rejected_pairs;
            continue;
          }
          if (!Solve(&views, options_.min_views_new, &point, &residual_px)) {
            ++stats_.rejected_pairs;
            continue;
          }
          candidates.push_back({std::move(views), point, residual_px});
        }
      }
    }
  }
  // More witnesses, then smaller error, first; a blob joins one marker only.
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.views.size() != b.views.size() ? a.views.size() > b.views.size() : a.residual_px < b.residual_px;
  });
  for (const Candidate& candidate : candidates) {
    bool free = true;
    for (const View& v : candidate.views) free = free && !used_[v.camera][v.blob];
    if (!free) continue;
    Emit(candidate.views, candidate.point_mm, candidate.residual_px, out);
    next_tracks_.push_back({candidate.point_mm, Eigen::Vector3d::Zero(), time_ns});
    ++stats_.new_points;
  }
}

Status MultiViewTriangulator::Triangulate(const std::vector<CameraBlobs>& blobs,
                                          int64_t time_ns,
                                          MarkerFrame* out) {
  if (blobs.size() != cameras_.size()) {
    return InvalidArgument("triangulation: blobs for " + std::to_string(blobs.size()) +
                           " cameras, the rig has " + std::to_string(cameras_.size()));
  }
  out->points.clear();
  out->capture_time_ns = time_ns;
  stats_ = {};
  blobs_ = &blobs;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    normalized_[c].resize(blobs[c].valid ? blobs[c].blobs.size() : 0);
    used_[c].assign(normalized_[c].size(), 0);
    for (size_t b = 0; b < normalized_[c].size(); ++b) {
      normalized_[c][b] = cameras_[c].intrinsics.Undistort(blobs[c].blobs[b].pixel);
    }
  }
  next_tracks_.clear();
  ClaimTracked(time_ns, out);
  PairNew(time_ns, out);
  tracks_.swap(next_tracks_);
  stats_.points = int(out->points.size());
  if (stats_.points > 0) stats_.mean_residual_px /= stats_.points;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    stats_.unused_blobs += int(std::count(used_[c].begin(), used_[c].end(), uint8_t{0}));
  }
  blobs_ = nullptr;
  return Status::Ok();
}

}  // namespace mimic::capture
