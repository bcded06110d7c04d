#include "mimic/capture/triangulation.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "mimic/calib/triangulation.h"

namespace mimic::capture {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

}  // namespace

Status TriangulationOptions::Validate() const {
  if (!(prediction_gate_px > 0.0) || !(epipolar_gate_px > 0.0) || !(confirm_gate_px > 0.0) ||
      !(max_view_error_px > 0.0)) {
    return InvalidArgument("triangulation: the gates must be positive pixel distances");
  }
  if (min_views_new < 2 || min_views_tracked < 2 || min_views_tracked > min_views_new)
    return InvalidArgument("triangulation: need 2 <= min_views_tracked <= min_views_new");
  if (two_view_birth_frames < 0)
    return InvalidArgument("triangulation: two_view_birth_frames must be 0 or more");
  if (!(max_speed_mm_s > 0.0)) return InvalidArgument("triangulation: max_speed_mm_s must be positive");
  if (!(min_ray_angle_deg >= 0.0 && min_ray_angle_deg < 90.0))
    return InvalidArgument("triangulation: min_ray_angle_deg must be 0 to 90");
  return Status::Ok();
}

Result<MultiViewTriangulator> MultiViewTriangulator::Create(std::vector<calib::CameraModel> cameras,
                                                            const TriangulationOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (cameras.size() < 2) return InvalidArgument("triangulation: needs at least 2 calibrated cameras");
  if (cameras.size() > size_t(kMaxCameras))
    return InvalidArgument("triangulation: at most 16 cameras (the camera mask's width)");
  if (int(cameras.size()) < options.min_views_new && options.two_view_birth_frames == 0) {
    return InvalidArgument(
        "triangulation: new markers need " + std::to_string(options.min_views_new) +
        " views but the rig has " + std::to_string(cameras.size()) +
        " cameras (allow two_view_birth_frames, or lower min_views_new and expect ghosts)");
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
  fundamentals_.assign(n, std::vector<Eigen::Matrix3d>(n, Eigen::Matrix3d::Zero()));
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j) {
      if (i == j) continue;
      // x_j' E x_i = 0 for normalized coordinates, E = [t]x R with camera i's frame to j's.
      const Eigen::Isometry3d i_to_j = cameras_[j].world_to_camera * cameras_[i].world_to_camera.inverse();
      fundamentals_[i][j] = Skew(i_to_j.translation()) * i_to_j.linear();
    }
  }
  for (const calib::CameraModel& c : cameras_) focal_px_.push_back(0.5 * (c.intrinsics.fx + c.intrinsics.fy));
  normalized_.resize(n);
  used_.resize(n);
  last_candidate_with_blob_.resize(n);
  best_claim_.resize(n);
}

int MultiViewTriangulator::ViewSet::BlobIn(int camera) const {
  for (int k = 0; k < size; ++k) {
    if (views[size_t(k)].camera == camera) return views[size_t(k)].blob;
  }
  return -1;
}

bool MultiViewTriangulator::Solve(ViewSet* views,
                                  int min_views,
                                  Eigen::Vector3d* point_mm,
                                  double* residual_px) const {
  std::array<calib::RayView, kMaxCameras> rays;
  std::array<double, kMaxCameras> errors;
  while (views->size >= min_views) {
    for (int k = 0; k < views->size; ++k) {
      const View& v = views->views[size_t(k)];
      rays[size_t(k)] = {v.camera, normalized_[size_t(v.camera)][size_t(v.blob)]};
    }
    const std::span<const calib::RayView> ray_span(rays.data(), size_t(views->size));
    const std::optional<Eigen::Vector3d> p = calib::TriangulateRays(cameras_, ray_span);
    if (!p) return false;
    int worst = 0;
    double sum = 0.0;
    for (int k = 0; k < views->size; ++k) {
      const calib::RayView& ray = rays[size_t(k)];
      errors[size_t(k)] = calib::ReprojectionErrorPx(cameras_[size_t(ray.camera)], *p, ray.normalized);
      sum += errors[size_t(k)] * errors[size_t(k)];
      if (errors[size_t(k)] > errors[size_t(worst)]) worst = k;
    }
    if (!(errors[size_t(worst)] <= options_.max_view_error_px)) {
      views->Remove(worst);
      continue;
    }
    if (calib::WidestRayAngleDeg(cameras_, ray_span, *p) < options_.min_ray_angle_deg) return false;
    *point_mm = *p;
    *residual_px = std::sqrt(sum / double(views->size));
    return true;
  }
  return false;
}

double MultiViewTriangulator::ResidualMm(const ViewSet& views, const Eigen::Vector3d& point_mm) const {
  double sum = 0.0;
  for (const View& v : views.span()) {
    const calib::CameraModel& cam = cameras_[size_t(v.camera)];
    const Eigen::Vector2d& x = normalized_[size_t(v.camera)][size_t(v.blob)];
    const Eigen::Vector3d direction =
        (cam.world_to_camera.linear().transpose() * Eigen::Vector3d(x.x(), x.y(), 1.0)).normalized();
    const Eigen::Vector3d offset = point_mm - cam.Center();
    sum += (offset - offset.dot(direction) * direction).norm();
  }
  return sum / double(views.size);
}

void MultiViewTriangulator::Emit(const ViewSet& views,
                                 const Eigen::Vector3d& point_mm,
                                 double residual_px,
                                 MarkerFrame* out) {
  MarkerPoint point = MarkerPoint::Measured(point_mm, ResidualMm(views, point_mm));
  for (const View& v : views.span()) {
    point.camera_mask = uint16_t(point.camera_mask | (1u << v.camera));
    used_[size_t(v.camera)][size_t(v.blob)] = 1;
  }
  out->points.push_back(point);
  stats_.mean_residual_px += residual_px;
}

bool MultiViewTriangulator::Velocity(const Track& track,
                                     const Eigen::Vector3d& point_mm,
                                     int64_t time_ns,
                                     Eigen::Vector3d* velocity) const {
  const double dt = double(time_ns - track.time_ns) * 1e-9;
  *velocity = dt > 0.0 ? Eigen::Vector3d((point_mm - track.position_mm) / dt) : track.velocity_mm_s;
  return velocity->norm() <= options_.max_speed_mm_s;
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
  std::vector<ViewSet>& views = track_views_;
  views.assign(tracks_.size(), ViewSet{});
  std::vector<uint8_t>& track_has_camera = track_has_camera_;
  track_has_camera.assign(tracks_.size() * cameras_.size(), 0);
  for (const Claim& claim : claims) {
    uint8_t& taken = track_has_camera[size_t(claim.track) * cameras_.size() + size_t(claim.camera)];
    if (taken || used_[size_t(claim.camera)][size_t(claim.blob)]) continue;
    taken = 1;
    used_[size_t(claim.camera)][size_t(claim.blob)] = 1;
    views[size_t(claim.track)].Add({claim.camera, claim.blob});
  }
  for (size_t t = 0; t < tracks_.size(); ++t) {
    ViewSet& v = views[t];
    for (const View& view : v.span())
      used_[size_t(view.camera)][size_t(view.blob)] = 0;  // Emit marks what is kept
    Eigen::Vector3d point, velocity;
    double residual_px = 0.0;
    if (!Solve(&v, options_.min_views_tracked, &point, &residual_px)) continue;
    if (!Velocity(tracks_[t], point, time_ns, &velocity)) continue;
    Emit(v, point, residual_px, out);
    next_tracks_.push_back({point, velocity, time_ns});
    ++stats_.tracked;
  }
}

Eigen::Vector3d MultiViewTriangulator::EpipolarLine(int from, int blob, int camera) const {
  const Eigen::Vector3d line =
      fundamentals_[size_t(from)][size_t(camera)] * normalized_[size_t(from)][size_t(blob)].homogeneous();
  const double line_norm = line.head<2>().norm();
  // Scaled so that the dot product with a point is its distance in the camera's pixels.
  return line_norm > 0.0 ? Eigen::Vector3d(line * focal_px_[size_t(camera)] / line_norm)
                         : Eigen::Vector3d(0.0, 0.0, std::numeric_limits<double>::infinity());
}

bool MultiViewTriangulator::InCandidate(int camera_a, int blob_a, int camera_b, int blob_b) const {
  for (int k = last_candidate_with_blob_[size_t(camera_a)][size_t(blob_a)]; k >= 0;
       k = candidates_[size_t(k)].previous_with_blob[size_t(camera_a)]) {
    if (candidates_[size_t(k)].views.BlobIn(camera_b) == blob_b) return true;
  }
  return false;
}

void MultiViewTriangulator::PairNew(int64_t time_ns, MarkerFrame* out) {
  candidates_.clear();
  two_view_.clear();
  const size_t n = cameras_.size();
  for (size_t c = 0; c < n; ++c) last_candidate_with_blob_[c].assign(normalized_[c].size(), -1);
  const double confirm_gate2 = options_.confirm_gate_px * options_.confirm_gate_px;
  for (size_t i = 0; i < n; ++i) {
    if (!(*blobs_)[i].valid) continue;
    for (size_t j = i + 1; j < n; ++j) {
      if (!(*blobs_)[j].valid) continue;
      for (size_t a = 0; a < normalized_[i].size(); ++a) {
        if (used_[i][a]) continue;
        const Eigen::Vector3d line = EpipolarLine(int(i), int(a), int(j));
        for (size_t b = 0; b < normalized_[j].size(); ++b) {
          if (used_[j][b] ||
              !(std::abs(line.dot(normalized_[j][b].homogeneous())) <= options_.epipolar_gate_px)) {
            continue;
          }
          // A pair inside a candidate found from another camera pair would only find it again.
          if (InCandidate(int(i), int(a), int(j), int(b))) continue;
          ViewSet views;
          views.Add({int(i), int(a)});
          views.Add({int(j), int(b)});
          Eigen::Vector3d point;
          double residual_px = 0.0;
          if (!Solve(&views, 2, &point, &residual_px)) continue;
          // Witnesses: the nearest free blob in each other camera, where the pair's point projects.
          for (size_t k = 0; k < n; ++k) {
            if (k == i || k == j || !(*blobs_)[k].valid) continue;
            Eigen::Vector2d pixel;
            if (!cameras_[k].Project(point, &pixel)) continue;
            int nearest = -1;
            double nearest_d2 = confirm_gate2;
            const std::vector<Blob>& blobs = (*blobs_)[k].blobs;
            for (size_t c = 0; c < blobs.size(); ++c) {
              const double d2 = (blobs[c].pixel - pixel).squaredNorm();
              if (!used_[k][c] && d2 < nearest_d2) {
                nearest_d2 = d2;
                nearest = int(c);
              }
            }
            if (nearest >= 0) views.Add({int(k), nearest});
          }
          if (views.size < options_.min_views_new) {
            if (views.size == 2) two_view_.push_back({views, point, residual_px});
            ++stats_.rejected_pairs;
            continue;
          }
          if (!Solve(&views, options_.min_views_new, &point, &residual_px)) {
            ++stats_.rejected_pairs;
            continue;
          }
          Candidate candidate{views, point, residual_px, {}};
          const int index = int(candidates_.size());
          for (const View& v : views.span()) {
            int& last = last_candidate_with_blob_[size_t(v.camera)][size_t(v.blob)];
            candidate.previous_with_blob[size_t(v.camera)] = last;
            last = index;
          }
          candidates_.push_back(candidate);
        }
      }
    }
  }
  // More witnesses, then smaller error, first; a blob joins one marker only.
  candidate_order_.resize(candidates_.size());
  for (size_t k = 0; k < candidates_.size(); ++k) candidate_order_[k] = int(k);
  std::sort(candidate_order_.begin(), candidate_order_.end(), [&](int x, int y) {
    const Candidate& a = candidates_[size_t(x)];
    const Candidate& b = candidates_[size_t(y)];
    return a.views.size != b.views.size ? a.views.size > b.views.size : a.residual_px < b.residual_px;
  });
  for (const int k : candidate_order_) {
    const Candidate& candidate = candidates_[size_t(k)];
    bool free = true;
    for (const View& v : candidate.views.span()) free = free && !used_[size_t(v.camera)][size_t(v.blob)];
    if (!free) continue;
    Emit(candidate.views, candidate.point_mm, candidate.residual_px, out);
    next_tracks_.push_back({candidate.point_mm, Eigen::Vector3d::Zero(), time_ns});
    ++stats_.new_points;
  }
}

void MultiViewTriangulator::BirthTwoViewMarkers(int64_t time_ns, MarkerFrame* out) {
  next_waiting_.clear();
  hypotheses_.clear();
  if (options_.two_view_birth_frames > 0) {
    // Every free pair no third view saw is a hypothesis, continuing the waiting one whose
    // prediction lands on both its blobs. Two views cannot tell a marker from a ghost in one
    // frame, but a ghost (two markers' rays crossing) does not go on crossing as they move.
    waiting_taken_.assign(waiting_.size(), 0);
    const double gate2 = options_.prediction_gate_px * options_.prediction_gate_px;
    for (size_t k = 0; k < two_view_.size(); ++k) {
      const TwoViewSighting& sighting = two_view_[k];
      const View& a = sighting.views.views[0];
      const View& b = sighting.views.views[1];
      if (used_[size_t(a.camera)][size_t(a.blob)] || used_[size_t(b.camera)][size_t(b.blob)]) continue;
      int match = -1;
      double match_d2 = std::numeric_limits<double>::infinity();
      for (size_t w = 0; w < waiting_.size(); ++w) {
        if (waiting_taken_[w]) continue;
        const Track& track = waiting_[w];
        const Eigen::Vector3d predicted =
            track.position_mm + track.velocity_mm_s * (double(time_ns - track.time_ns) * 1e-9);
        double d2 = 0.0;
        for (const View& v : sighting.views.span()) {
          Eigen::Vector2d pixel;
          const double e =
              cameras_[size_t(v.camera)].Project(predicted, &pixel)
                  ? (pixel - (*blobs_)[size_t(v.camera)].blobs[size_t(v.blob)].pixel).squaredNorm()
                  : std::numeric_limits<double>::infinity();
          d2 = e < gate2 ? d2 + e : std::numeric_limits<double>::infinity();
        }
        if (d2 < match_d2) {
          match_d2 = d2;
          match = int(w);
        }
      }
      Track track{sighting.point_mm, Eigen::Vector3d::Zero(), time_ns, 1, sighting.residual_px};
      Eigen::Vector3d velocity;
      if (match >= 0 && Velocity(waiting_[size_t(match)], sighting.point_mm, time_ns, &velocity)) {
        waiting_taken_[size_t(match)] = 1;
        track.velocity_mm_s = velocity;
        track.frames = waiting_[size_t(match)].frames + 1;
        track.residual_sum_px += waiting_[size_t(match)].residual_sum_px;
      }
      hypotheses_.push_back({int(k), track});
    }
    // A hypothesis that has lasted is born when it has kept to its rays clearly better than every
    // other hypothesis on its blobs, however young (a ghost drifts off its rays as its markers
    // move; a marker's own pair, even just started again, keeps to them); else it waits.
    for (size_t c = 0; c < cameras_.size(); ++c) {
      best_claim_[c].assign(normalized_[c].size(), {-1, kNoResidual, kNoResidual});
    }
    auto lasted = [&](const Hypothesis& h) { return h.track.frames >= options_.two_view_birth_frames; };
    for (size_t k = 0; k < hypotheses_.size(); ++k) {
      const Hypothesis& h = hypotheses_[k];
      const double mean = h.track.residual_sum_px / h.track.frames;
      for (const View& v : two_view_[size_t(h.sighting)].views.span()) {
        BlobClaim& claim = best_claim_[size_t(v.camera)][size_t(v.blob)];
        if (mean < claim.best_px) {
          claim.runner_up_px = claim.best_px;
          claim.best_px = mean;
          claim.hypothesis = int(k);
        } else {
          claim.runner_up_px = std::min(claim.runner_up_px, mean);
        }
      }
    }
    for (size_t k = 0; k < hypotheses_.size(); ++k) {
      const Hypothesis& h = hypotheses_[k];
      const TwoViewSighting& sighting = two_view_[size_t(h.sighting)];
      bool wins = lasted(h);
      for (const View& v : sighting.views.span()) {
        const BlobClaim& claim = best_claim_[size_t(v.camera)][size_t(v.blob)];
        wins = wins && claim.hypothesis == int(k) &&
               (claim.runner_up_px == kNoResidual || claim.best_px < 0.5 * claim.runner_up_px);
      }
      if (wins) {
        Emit(sighting.views, sighting.point_mm, sighting.residual_px, out);
        next_tracks_.push_back(h.track);
        ++stats_.new_points;
        ++stats_.two_view_births;
      } else {
        next_waiting_.push_back(h.track);
      }
    }
  }
  waiting_.swap(next_waiting_);
  stats_.two_view_waiting = int(waiting_.size());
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
  BirthTwoViewMarkers(time_ns, out);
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
