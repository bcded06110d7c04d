// 3D markers from the blobs of several calibrated cameras. Correspondence is tracking-first, as
// commercial systems do it: last frame's points, moved on at their velocity, are projected into
// every camera and claim the nearest blob within a gate; only the blobs left over are paired
// along epipolar lines, and a pair becomes a marker only when a third camera sees a blob where
// the pair's point projects (a "ghost" - two rays that cross without a marker there - has no such
// witness). Each point is a DLT on undistorted coordinates refined by Gauss-Newton on the
// reprojection error, and a view that disagrees with the others is dropped.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "mimic/calib/camera_model.h"
#include "mimic/capture/blob_detector.h"
#include "mimic/core/marker_frame.h"
#include "mimic/core/status.h"

namespace mimic::capture {

struct TriangulationOptions {
  double prediction_gate_px = 4.0;  // a predicted marker claims a blob this close to its projection
  double epipolar_gate_px = 2.0;    // a blob pairs with blobs this close to its epipolar line
  double confirm_gate_px = 2.0;     // a third view confirms a pair's point within this distance
  double max_view_error_px = 1.0;   // a view reprojecting worse than this is dropped from the point
  // New markers need this many views (the pair and its witnesses); 2 accepts unconfirmed pairs,
  // which with close face markers makes ghosts. Tracked markers keep going on 2 views.
  int min_views_new = 3;
  int min_views_tracked = 2;
  double max_speed_mm_s = 4000.0;  // faster "motion" is a mismatch: the track restarts
  // Rays closer to parallel than this carry no depth (degrees between them).
  double min_ray_angle_deg = 2.0;

  Status Validate() const;
};

// One camera's blobs for a frame, in pixels as detected.
struct CameraBlobs {
  std::vector<Blob> blobs;
  bool valid = false;  // false: the camera delivered nothing this frame
};

struct TriangulationStats {
  int points = 0;
  int tracked = 0;  // points carried on from the previous frame
  int new_points = 0;
  int rejected_pairs = 0;  // epipolar pairs no third view confirmed (ghost candidates)
  int unused_blobs = 0;
  double mean_residual_px = 0.0;
};

class MultiViewTriangulator {
 public:
  static Result<MultiViewTriangulator> Create(std::vector<calib::CameraModel> cameras,
                                              const TriangulationOptions& options = {});

  // The frame's 3D points into `out` (positions mm, residual = mean distance of the rays from the
  // point in mm, camera_mask bit k = camera k). `blobs` has one entry per camera. `time_ns` is the
  // frame's exposure instant, for the velocity of tracked markers.
  Status Triangulate(const std::vector<CameraBlobs>& blobs, int64_t time_ns, MarkerFrame* out);

  const TriangulationStats& last_stats() const { return stats_; }
  const std::vector<calib::CameraModel>& cameras() const { return cameras_; }
  // Forget the tracked markers (a new take, or after a long gap).
  void Reset() { tracks_.clear(); }

 private:
  struct View {
    int camera = 0;
    int blob = 0;
  };
  struct Claim {  // a tracked marker's prediction near a blob
    double distance2_px;
    int track, camera, blob;
  };
  struct Track {
    Eigen::Vector3d position_mm;
    Eigen::Vector3d velocity_mm_s = Eigen::Vector3d::Zero();
    int64_t time_ns = 0;
  };

  MultiViewTriangulator(std::vector<calib::CameraModel> cameras, const TriangulationOptions& options);
  // DLT then Gauss-Newton over `views`; drops the worst view while it exceeds the gate. False when
  // fewer than `min_views` survive or the rays carry no depth.
  bool Solve(std::vector<View>* views, int min_views, Eigen::Vector3d* point_mm, double* residual_px) const;
  double ResidualMm(const std::vector<View>& views, const Eigen::Vector3d& point_mm) const;
  void ClaimTracked(int64_t time_ns, MarkerFrame* out);
  void PairNew(int64_t time_ns, MarkerFrame* out);
  void Emit(const std::vector<View>& views,
            const Eigen::Vector3d& point_mm,
            double residual_px,
            MarkerFrame* out);

  std::vector<calib::CameraModel> cameras_;
  TriangulationOptions options_;
  std::vector<Eigen::Matrix<double, 3, 4>> projections_;    // normalized, per camera
  std::vector<std::vector<Eigen::Matrix3d>> fundamentals_;  // normalized coordinates, [i][j]
  std::vector<Track> tracks_;

  // Per frame, reused.
  std::vector<std::vector<Eigen::Vector2d>> normalized_;  // undistorted blob coordinates
  std::vector<std::vector<uint8_t>> used_;
  const std::vector<CameraBlobs>* blobs_ = nullptr;
  std::vector<Track> next_tracks_;
  std::vector<Claim> claims_;
  std::vector<Eigen::Vector3d> predicted_;
  std::vector<std::vector<View>> track_views_;
  std::vector<uint8_t> track_has_camera_;
  TriangulationStats stats_;
};

}  // namespace mimic::capture
