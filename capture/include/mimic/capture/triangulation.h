// 3D markers from the blobs of several calibrated cameras. Correspondence is tracking-first, as
// commercial systems do it: last frame's points, moved on at their velocity, are projected into
// every camera and claim the nearest blob within a gate; only the blobs left over are paired
// along epipolar lines, and a pair becomes a marker only when a third camera sees a blob where
// the pair's point projects (a "ghost" - two rays that cross without a marker there - has no such
// witness). A marker that only two cameras see is born from a pair that has lasted a few frames
// and kept to its rays clearly better than any other lasting pair on its blobs: a ghost drifts
// off its rays as its two markers move. Each point is
// calib::TriangulateRays (DLT, then Gauss-Newton on the reprojection error), and a view that
// disagrees with the others is dropped.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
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
  // A marker seen by two cameras only is born once its pair has lasted this many consecutive
  // frames, moving as a marker can, and every other pair on either of its blobs kept to its rays
  // less than half as well (0: never).
  int two_view_birth_frames = 3;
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
  int tracked = 0;     // points carried on from the previous frame
  int new_points = 0;  // of which two_view_births were born from two views
  int two_view_births = 0;
  int two_view_waiting = 0;  // two-view markers not yet seen for two_view_birth_frames
  int rejected_pairs = 0;    // epipolar pairs no third view confirmed (ghost candidates)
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
  void Reset() {
    tracks_.clear();
    waiting_.clear();
  }

  static constexpr int kMaxCameras = 16;  // the camera mask's width

 private:
  struct View {
    int camera = 0;
    int blob = 0;
  };
  // A point's views, at most one per camera, in no particular order.
  struct ViewSet {
    std::array<View, kMaxCameras> views;
    int size = 0;
    void Add(View v) { views[size_t(size++)] = v; }
    void Remove(int k) { views[size_t(k)] = views[size_t(--size)]; }
    int BlobIn(int camera) const;  // -1: not seen by that camera
    std::span<const View> span() const { return {views.data(), size_t(size)}; }
  };
  struct Candidate {  // a new marker: an epipolar pair and its witnesses
    ViewSet views;
    Eigen::Vector3d point_mm;
    double residual_px;
    // The previous candidate holding the same blob of each of its views' cameras (-1: none), so
    // that a pair already inside a candidate is not solved again from another camera pair.
    std::array<int, kMaxCameras> previous_with_blob;
  };
  struct TwoViewSighting {
    ViewSet views;
    Eigen::Vector3d point_mm;
    double residual_px;
  };
  struct Claim {  // a tracked marker's prediction near a blob
    double distance2_px;
    int track, camera, blob;
  };
  struct Track {
    Eigen::Vector3d position_mm;
    Eigen::Vector3d velocity_mm_s = Eigen::Vector3d::Zero();
    int64_t time_ns = 0;
    // For two-view markers waiting to be born: consecutive frames seen, and the sum of their
    // reprojection errors.
    int frames = 1;
    double residual_sum_px = 0.0;
  };

  MultiViewTriangulator(std::vector<calib::CameraModel> cameras, const TriangulationOptions& options);
  // DLT then Gauss-Newton over `views`; drops the worst view while it exceeds the gate. False when
  // fewer than `min_views` survive or the rays carry no depth.
  bool Solve(ViewSet* views, int min_views, Eigen::Vector3d* point_mm, double* residual_px) const;
  double ResidualMm(const ViewSet& views, const Eigen::Vector3d& point_mm) const;
  void ClaimTracked(int64_t time_ns, MarkerFrame* out);
  void PairNew(int64_t time_ns, MarkerFrame* out);
  void BirthTwoViewMarkers(int64_t time_ns, MarkerFrame* out);
  // The epipolar line in `camera` of blob `blob` of camera `from`, over normalized coordinates,
  // scaled so that its dot product with a point is the point's distance in pixels.
  Eigen::Vector3d EpipolarLine(int from, int blob, int camera) const;
  bool InCandidate(int camera_a, int blob_a, int camera_b, int blob_b) const;
  // The speed from `track` to `point_mm` at `time_ns`, or nothing when faster than a marker moves.
  bool Velocity(const Track& track,
                const Eigen::Vector3d& point_mm,
                int64_t time_ns,
                Eigen::Vector3d* velocity) const;
  void Emit(const ViewSet& views, const Eigen::Vector3d& point_mm, double residual_px, MarkerFrame* out);

  std::vector<calib::CameraModel> cameras_;
  TriangulationOptions options_;
  std::vector<std::vector<Eigen::Matrix3d>> fundamentals_;  // normalized coordinates, [i][j]
  std::vector<double> focal_px_;                            // per camera, the mean of fx and fy
  std::vector<Track> tracks_;
  std::vector<Track> waiting_;  // two-view markers not yet born

  // Per frame, reused.
  std::vector<std::vector<Eigen::Vector2d>> normalized_;  // undistorted blob coordinates
  std::vector<std::vector<uint8_t>> used_;
  const std::vector<CameraBlobs>* blobs_ = nullptr;
  std::vector<Track> next_tracks_, next_waiting_;
  std::vector<Claim> claims_;
  std::vector<Eigen::Vector3d> predicted_;
  std::vector<ViewSet> track_views_;
  std::vector<Candidate> candidates_;
  std::vector<int> candidate_order_;
  std::vector<std::vector<int>> last_candidate_with_blob_;  // [camera][blob], -1: none
  std::vector<TwoViewSighting> two_view_;
  struct Hypothesis {  // a two-view sighting and the waiting marker it continues
    int sighting;
    Track track;
  };
  std::vector<Hypothesis> hypotheses_;
  std::vector<uint8_t> waiting_taken_;
  static constexpr double kNoResidual = 1e300;
  struct BlobClaim {  // the hypotheses holding a blob: the best one, by mean residual
    int hypothesis;
    double best_px, runner_up_px;
  };
  std::vector<std::vector<BlobClaim>> best_claim_;  // [camera][blob]
  std::vector<uint8_t> track_has_camera_;
  TriangulationStats stats_;
};

}  // namespace mimic::capture
