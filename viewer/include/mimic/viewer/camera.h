// Where the renderer looks from: a perspective camera that frames a box of the head in the face
// frame (millimetres, +Y up, +Z out of the face, +X the subject's left) from one of a few fixed
// views.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>
#include <string_view>

#include "mimic/core/status.h"

namespace mimic::viewer {

// Every view keeps +Y up. kFront looks at the face along -Z, so the subject's left (+X) is on the
// image's right. kSide stands at the subject's right (-X) looking along +X, the nose pointing to the
// image's right. kThreeQuarter turns the front camera 40 degrees about +Y towards the subject's
// right, between the two.
enum class View { kFront, kSide, kThreeQuarter };

// "front", "side" or "three-quarter".
Result<View> ParseView(std::string_view name);
std::string_view ViewName(View view);

// The axis-aligned box around `points_mm`; empty (min > max) for no points.
Eigen::AlignedBox3f BoundsOf(std::span<const Eigen::Vector3f> points_mm);

struct CameraOptions {
  float vertical_fov_deg = 27.0f;  // full angle
  float margin = 1.08f;            // the box fills 1 / margin of the tighter image dimension

  Status Validate() const;
};

// Where an orbiting camera stands around the box it frames. The yaw turns it about +Y from the
// front towards the subject's right (90 is kSide), a positive pitch raises it to look down on the
// head, the zoom divides the distance Framing would choose, and pan_mm moves the image: the camera
// and the point it aims at shift along the image's right and up from the box's centre.
struct OrbitPose {
  float yaw_deg = 0.0f;
  float pitch_deg = 0.0f;
  float zoom = 1.0f;
  Eigen::Vector2f pan_mm = Eigen::Vector2f::Zero();

  // The pose that looks as Camera::Framing does from `view`.
  static OrbitPose Of(View view);
  // Pitch strictly between -90 and 90 degrees (+Y stays up), positive zoom, all finite.
  Status Validate() const;
};

// A pinhole camera with OpenGL conventions: view space has the camera at the origin looking down
// -Z with +Y up; clip space is OpenGL's (-1..1 depth). Matrices are column-major, as GL takes them.
class Camera {
 public:
  // Places the camera on the view's axis at the distance where every corner of `box_mm` fits an
  // image of `aspect` (width / height), aimed at the box's centre. Needs a non-empty box and a
  // positive aspect.
  static Result<Camera> Framing(const Eigen::AlignedBox3f& box_mm,
                                View view,
                                float aspect,
                                const CameraOptions& options = {});
  // Framing's camera for the pose's direction (fitted to the box from that direction, so the head
  // keeps filling the image as it turns), then zoomed and panned. OrbitPose::Of(view) gives
  // Framing(view), to rounding.
  static Result<Camera> Orbit(const Eigen::AlignedBox3f& box_mm,
                              const OrbitPose& pose,
                              float aspect,
                              const CameraOptions& options = {});

  const Eigen::Matrix4f& view_from_face() const { return view_from_face_; }
  const Eigen::Matrix4f& clip_from_view() const { return clip_from_view_; }
  const Eigen::Vector3f& eye_mm() const { return eye_mm_; }

  // Where a face-frame point lands in a width x height image: pixels, x right, y down from the top
  // row's top edge, so pixel (i, j) covers [i, i + 1) x [j, j + 1). Points behind the camera give
  // non-finite values.
  Eigen::Vector2f ProjectToPixel(const Eigen::Vector3f& point_mm, int width, int height) const;

  // How many millimetres one pixel of a `height`-pixel image covers at the depth of `point_mm`, in
  // front of the camera.
  float MmPerPixelAt(const Eigen::Vector3f& point_mm, int height) const;

 private:
  // The camera looking along -back with `right` and `up` as the image's axes, at the distance where
  // the box fits, divided by `zoom`, shifted by `pan_mm` along right and up.
  static Camera Aimed(const Eigen::AlignedBox3f& box_mm,
                      const Eigen::Vector3f& back,
                      const Eigen::Vector3f& right,
                      const Eigen::Vector3f& up,
                      float aspect,
                      const CameraOptions& options,
                      float zoom,
                      const Eigen::Vector2f& pan_mm);

  Eigen::Matrix4f view_from_face_ = Eigen::Matrix4f::Identity();
  Eigen::Matrix4f clip_from_view_ = Eigen::Matrix4f::Identity();
  Eigen::Vector3f eye_mm_ = Eigen::Vector3f::Zero();
};

// What the viewer's mouse does to an OrbitPose, kept apart from the window so it is tested without
// one. Drags are in pixels, x right and y down; the scene follows the pointer.
struct OrbitControl {
  static constexpr float kDegreesPerPixel = 0.4f;
  static constexpr float kZoomPerStep = 1.15f;  // one notch of a scroll wheel
  static constexpr float kMaxPitchDeg = 85.0f;
  static constexpr float kMinZoom = 0.25f;
  static constexpr float kMaxZoom = 20.0f;

  OrbitPose pose;

  // Left drag: dragging right turns the face towards the image's right (more yaw), dragging down
  // shows more of the top of the head (more pitch, held within kMaxPitchDeg).
  void Turn(const Eigen::Vector2f& drag_px);
  // Right or middle drag: the point under the pointer at the aimed-at depth stays under it, given
  // that depth's Camera::MmPerPixelAt.
  void Pan(const Eigen::Vector2f& drag_px, float mm_per_px);
  // Scroll wheel notches, positive away from the user: zooms in, within kMinZoom..kMaxZoom.
  void Zoom(float steps);
};

}  // namespace mimic::viewer
