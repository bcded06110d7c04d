// A synthetic camera rig: known 3D markers and a known textured plane (a calibration board) seen
// through known cameras with lens distortion, blur, sensor noise and static reflections, behind the
// same CameraFrameSource interface as the real cameras. It is the oracle of the camera tests: every
// set comes with the exact pixel of every marker in every camera.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "mimic/calib/camera_model.h"
#include "mimic/capture/camera_source.h"
#include "mimic/core/status.h"

namespace mimic::capture {

// A bright spot in every frame of one camera (a shiny screw, a lamp), drawn as a marker is.
struct StaticReflection {
  Eigen::Vector2d pixel{0.0, 0.0};  // centre, px (the top-left pixel's centre is (0, 0))
  double radius_px = 2.0;           // of the sharp disc, before blur
  double brightness_dn = 200.0;     // of the sharp disc, before blur
};

// A grey image printed on a flat rectangle. Plane frame (mm): x along texel columns, y along rows,
// z into the plane; the origin is the outer corner of texel (0, 0), so the print spans
// [0, width_mm] x [0, height_mm]. Only its front is drawn: seen with z pointing away from the
// viewer (as a camera's z does), where the image reads as it lies in memory.
struct PlaneTexture {
  int width = 0, height = 0;    // texels
  std::vector<uint8_t> texels;  // row-major; the DN the lit plane shows
  double width_mm = 0.0;        // physical size of the whole print
  double height_mm = 0.0;

  Status Validate() const;
};

// How images look, for the rig and for single stills.
struct SyntheticImageOptions {
  double background_dn = 12.0;
  // Markers are retro-reflective spheres: discs whose radius follows distance and lens.
  double marker_diameter_mm = 10.0;
  double marker_peak_dn = 220.0;  // of the sharp disc, before blur: small markers peak lower
  double blur_sigma_px = 0.6;     // Gaussian optical blur (the pixel's own area is added to it)
  double noise_sigma_dn = 0.0;    // Gaussian sensor noise
  int plane_supersampling = 3;    // samples per pixel along each axis when drawing the plane

  Status Validate() const;
};

// The markers (world, mm) at an instant, appended to an empty vector; called at every camera's own
// exposure instant (once per instant when cameras share it).
using MarkerScene = std::function<void(int64_t time_ns, std::vector<Eigen::Vector3d>* markers_mm)>;
// The plane's pose at an instant; false: no plane in the scene then.
using PlanePoseAt = std::function<bool(int64_t time_ns, Eigen::Isometry3d* world_from_plane)>;

struct SyntheticRigOptions {
  std::vector<calib::CameraModel> cameras;  // distinct ids
  double frames_per_second = 120.0;
  // Per camera, added to the set's instant (ns, |offset| < one frame period): unsynced cameras.
  // Empty: all exposures at the set's instant.
  std::vector<int64_t> exposure_offset_ns;
  int64_t start_ns = 0;  // instant of set 0; with real_time, the steady clock at the first Next
  int64_t sets = 0;      // sets delivered before the end; 0: endless
  // Next waits until each set's last exposure is due on the steady clock (a live synthetic run);
  // otherwise sets come as fast as they are asked for.
  bool real_time = false;
  SyntheticImageOptions image;
  std::vector<std::vector<StaticReflection>> reflections;  // per camera; empty: none
  double drop_probability = 0.0;              // per camera and set: the image is lost, its sequence skipped
  double occlusion_probability = 0.0;         // per camera, set and marker: the marker is not drawn
  uint64_t seed = 1;                          // same seed and options: same images and truth
  MarkerScene markers;                        // empty: no markers
  std::shared_ptr<const PlaneTexture> plane;  // optional, with plane_pose
  PlanePoseAt plane_pose;
  // A marker hidden behind the plane is still drawn.

  Status Validate() const;
};

// Where one marker is in one camera's image.
struct SyntheticMarkerTruth {
  Eigen::Vector3d world_mm{0.0, 0.0, 0.0};  // at this camera's exposure instant
  // CameraModel::Project of world_mm; NaN when the marker is behind the camera or beyond the
  // lens's field (where the distortion polynomial would fold it back into the image).
  Eigen::Vector2d pixel{0.0, 0.0};
  double radius_px = 0.0;  // of the sharp disc
  bool in_view = false;    // in front and the centre inside the image
  bool occluded = false;   // hidden at random (occlusion_probability)
  bool drawn = false;      // in view, not occluded, and the camera's image not dropped
};

struct SyntheticSetTruth {
  struct Camera {
    int64_t exposure_ns = 0;
    bool dropped = false;
    bool plane_drawn = false;  // the plane was in the scene and seen from its front
    Eigen::Isometry3d world_from_plane = Eigen::Isometry3d::Identity();
    std::vector<SyntheticMarkerTruth> markers;  // in the order the scene gave them
  };
  int64_t number = 0;
  std::vector<Camera> cameras;  // in the order of cameras()
};

// Renders one set per Next: background and noise everywhere, then the plane, the reflections and
// the markers in the pixels near them only, so a 640x480 image with 106 markers costs well under
// the 120 Hz frame time. Exposures are instantaneous (no motion blur). Not thread-safe: one thread
// calls Next, Health and truth().
class SyntheticCameraRig final : public CameraFrameSource {
 public:
  static Result<std::unique_ptr<SyntheticCameraRig>> Create(SyntheticRigOptions options);
  ~SyntheticCameraRig() override;

  const std::vector<CameraInfo>& cameras() const override;
  Result<bool> Next(CameraFrameSet* out, int timeout_ms) override;
  CameraSourceHealth Health() const override;

  // The truth behind the last set Next delivered.
  const SyntheticSetTruth& truth() const;

 private:
  struct Impl;
  explicit SyntheticCameraRig(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Cameras on a ring around and above a 1 m cube centred at the world origin (z up), all looking at
// its centre, so every camera sees the whole cube.
struct CameraRingOptions {
  double radius_mm = 2000.0;         // horizontal distance from the vertical axis through the centre
  double height_mm = 1000.0;         // mean height above the centre
  double height_step_mm = 200.0;     // odd cameras this much above even ones: not all in one plane
  double horizontal_fov_deg = 60.0;  // of the pinhole, before distortion

  Status Validate() const;
};

// `cameras` cameras "synthetic-0", "synthetic-1", ... with mild, distinct lenses (k1 -0.12 to -0.18,
// small k2, tiny tangential terms, principal points a few pixels off centre).
Result<std::vector<calib::CameraModel>> StandardCameraRing(int cameras,
                                                           int width,
                                                           int height,
                                                           const CameraRingOptions& options = {});

// One still image of a plane from one camera (board-detection tests), drawn as the rig draws it.
Result<CameraImage> RenderPlaneStill(const calib::CameraModel& camera,
                                     const PlaneTexture& plane,
                                     const Eigen::Isometry3d& world_from_plane,
                                     const SyntheticImageOptions& image = {},
                                     uint64_t seed = 1);

}  // namespace mimic::capture
