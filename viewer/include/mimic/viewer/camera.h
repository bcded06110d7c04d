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

  const Eigen::Matrix4f& view_from_face() const { return view_from_face_; }
  const Eigen::Matrix4f& clip_from_view() const { return clip_from_view_; }
  const Eigen::Vector3f& eye_mm() const { return eye_mm_; }

  // Where a face-frame point lands in a width x height image: pixels, x right, y down from the top
  // row's top edge, so pixel (i, j) covers [i, i + 1) x [j, j + 1). Points behind the camera give
  // non-finite values.
  Eigen::Vector2f ProjectToPixel(const Eigen::Vector3f& point_mm, int width, int height) const;

 private:
  Eigen::Matrix4f view_from_face_ = Eigen::Matrix4f::Identity();
  Eigen::Matrix4f clip_from_view_ = Eigen::Matrix4f::Identity();
  Eigen::Vector3f eye_mm_ = Eigen::Vector3f::Zero();
};

}  // namespace mimic::viewer
