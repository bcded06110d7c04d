#include "mimic/viewer/camera.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace mimic::viewer {
namespace {

constexpr float kThreeQuarterYawDeg = 40.0f;

struct ViewEntry {
  View view;
  std::string_view name;
};
constexpr std::array<ViewEntry, 3> kViews = {{
    {View::kFront, "front"},
    {View::kSide, "side"},
    {View::kThreeQuarter, "three-quarter"},
}};

float Radians(float degrees) { return degrees * std::numbers::pi_v<float> / 180.0f; }

// Unit vector from the box's centre towards the camera.
Eigen::Vector3f TowardsCamera(View view) {
  switch (view) {
    case View::kFront: return Eigen::Vector3f::UnitZ();
    case View::kSide: return -Eigen::Vector3f::UnitX();
    case View::kThreeQuarter: {
      const float yaw = Radians(kThreeQuarterYawDeg);
      return {-std::sin(yaw), 0.0f, std::cos(yaw)};
    }
  }
  return Eigen::Vector3f::UnitZ();
}

Status ValidateFraming(const Eigen::AlignedBox3f& box_mm, float aspect, const CameraOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (box_mm.isEmpty()) return InvalidArgument("camera: the box to frame is empty");
  if (!(aspect > 0.0f) || !std::isfinite(aspect)) {
    return InvalidArgument("camera: aspect must be positive, not " + std::to_string(aspect));
  }
  return Status::Ok();
}

}  // namespace

Result<View> ParseView(std::string_view name) {
  std::string valid;
  for (const auto& entry : kViews) {
    if (entry.name == name) return entry.view;
    valid += (valid.empty() ? "" : ", ") + std::string(entry.name);
  }
  return InvalidArgument("unknown view '" + std::string(name) + "'; valid views: " + valid);
}

std::string_view ViewName(View view) {
  for (const auto& entry : kViews) {
    if (entry.view == view) return entry.name;
  }
  return "unknown";
}

Eigen::AlignedBox3f BoundsOf(std::span<const Eigen::Vector3f> points_mm) {
  Eigen::AlignedBox3f box;
  for (const auto& p : points_mm) box.extend(p);
  return box;
}

Status CameraOptions::Validate() const {
  if (!(vertical_fov_deg > 1.0f && vertical_fov_deg < 170.0f)) {
    return InvalidArgument("camera: vertical_fov_deg must be between 1 and 170, not " +
                           std::to_string(vertical_fov_deg));
  }
  if (!(margin >= 1.0f)) return InvalidArgument("camera: margin must be at least 1");
  return Status::Ok();
}

Result<Camera> Camera::Framing(const Eigen::AlignedBox3f& box_mm,
                               View view,
                               float aspect,
                               const CameraOptions& options) {
  MIMIC_RETURN_IF_ERROR(ValidateFraming(box_mm, aspect, options));
  const Eigen::Vector3f back = TowardsCamera(view);  // view space +Z
  const Eigen::Vector3f up = Eigen::Vector3f::UnitY();
  return Aimed(box_mm, back, up.cross(back), up, aspect, options, 1.0f, Eigen::Vector2f::Zero());
}

Result<Camera> Camera::Orbit(const Eigen::AlignedBox3f& box_mm,
                             const OrbitPose& pose,
                             float aspect,
                             const CameraOptions& options) {
  MIMIC_RETURN_IF_ERROR(ValidateFraming(box_mm, aspect, options));
  MIMIC_RETURN_IF_ERROR(pose.Validate());
  const float yaw = Radians(pose.yaw_deg);
  const float pitch = Radians(pose.pitch_deg);
  const Eigen::Vector3f back(
      -std::sin(yaw) * std::cos(pitch), std::sin(pitch), std::cos(yaw) * std::cos(pitch));
  const Eigen::Vector3f right(std::cos(yaw), 0.0f, std::sin(yaw));
  return Aimed(box_mm, back, right, back.cross(right), aspect, options, pose.zoom, pose.pan_mm);
}

Camera Camera::Aimed(const Eigen::AlignedBox3f& box_mm,
                     const Eigen::Vector3f& back,
                     const Eigen::Vector3f& right,
                     const Eigen::Vector3f& up,
                     float aspect,
                     const CameraOptions& options,
                     float zoom,
                     const Eigen::Vector2f& pan_mm) {
  const Eigen::Vector3f centre = box_mm.center();
  const float tan_y =
      std::tan(options.vertical_fov_deg * std::numbers::pi_v<float> / 360.0f) / options.margin;
  const float tan_x = tan_y * aspect;

  // The nearest distance at which each corner, offset from the centre, is inside the frustum.
  float distance = 0.0f;
  float radius = 0.0f;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3f c = box_mm.corner(Eigen::AlignedBox3f::CornerType(i)) - centre;
    const float depth_offset = c.dot(back);
    distance = std::max({distance,
                         depth_offset + std::abs(c.dot(right)) / tan_x,
                         depth_offset + std::abs(c.dot(up)) / tan_y});
    radius = std::max(radius, c.norm());
  }
  distance /= zoom;

  Camera camera;
  camera.eye_mm_ = centre + back * distance + right * pan_mm.x() + up * pan_mm.y();
  Eigen::Matrix3f view_from_face_rotation;
  view_from_face_rotation.row(0) = right;
  view_from_face_rotation.row(1) = up;
  view_from_face_rotation.row(2) = back;
  camera.view_from_face_.setIdentity();
  camera.view_from_face_.topLeftCorner<3, 3>() = view_from_face_rotation;
  camera.view_from_face_.topRightCorner<3, 1>() = -view_from_face_rotation * camera.eye_mm_;

  // Depth range: the box's bounding sphere, kept off the eye so depth precision stays useful.
  const float near = std::max(distance - radius * 1.1f, distance * 0.05f);
  const float far = distance + radius * 1.1f;
  const float f = 1.0f / std::tan(options.vertical_fov_deg * std::numbers::pi_v<float> / 360.0f);
  camera.clip_from_view_.setZero();
  camera.clip_from_view_(0, 0) = f / aspect;
  camera.clip_from_view_(1, 1) = f;
  camera.clip_from_view_(2, 2) = (far + near) / (near - far);
  camera.clip_from_view_(2, 3) = 2.0f * far * near / (near - far);
  camera.clip_from_view_(3, 2) = -1.0f;
  return camera;
}

Eigen::Vector2f Camera::ProjectToPixel(const Eigen::Vector3f& point_mm, int width, int height) const {
  const Eigen::Vector4f clip = clip_from_view_ * view_from_face_ * point_mm.homogeneous();
  if (!(clip.w() > 0.0f)) {
    return Eigen::Vector2f::Constant(std::numeric_limits<float>::quiet_NaN());
  }
  const float ndc_x = clip.x() / clip.w();
  const float ndc_y = clip.y() / clip.w();
  return {(ndc_x + 1.0f) * 0.5f * float(width), (1.0f - ndc_y) * 0.5f * float(height)};
}

float Camera::MmPerPixelAt(const Eigen::Vector3f& point_mm, int height) const {
  const float depth_mm = -(view_from_face_ * point_mm.homogeneous()).z();
  return 2.0f * depth_mm / (clip_from_view_(1, 1) * float(height));
}

OrbitPose OrbitPose::Of(View view) {
  switch (view) {
    case View::kFront: return {};
    case View::kSide: return {.yaw_deg = 90.0f};
    case View::kThreeQuarter: return {.yaw_deg = kThreeQuarterYawDeg};
  }
  return {};
}

Status OrbitPose::Validate() const {
  if (!std::isfinite(yaw_deg) || !pan_mm.allFinite()) {
    return InvalidArgument("camera: the orbit's yaw and pan must be finite");
  }
  if (!(std::abs(pitch_deg) < 90.0f)) {
    return InvalidArgument("camera: the orbit's pitch must be between -90 and 90 degrees, not " +
                           std::to_string(pitch_deg));
  }
  if (!(zoom > 0.0f) || !std::isfinite(zoom)) {
    return InvalidArgument("camera: the orbit's zoom must be positive, not " + std::to_string(zoom));
  }
  return Status::Ok();
}

void OrbitControl::Turn(const Eigen::Vector2f& drag_px) {
  pose.yaw_deg = std::remainder(pose.yaw_deg + drag_px.x() * kDegreesPerPixel, 360.0f);
  pose.pitch_deg = std::clamp(pose.pitch_deg + drag_px.y() * kDegreesPerPixel, -kMaxPitchDeg, kMaxPitchDeg);
}

void OrbitControl::Pan(const Eigen::Vector2f& drag_px, float mm_per_px) {
  // The camera moves against the drag; image y runs down, the pan's up.
  pose.pan_mm += Eigen::Vector2f(-drag_px.x(), drag_px.y()) * mm_per_px;
}

void OrbitControl::Zoom(float steps) {
  pose.zoom = std::clamp(pose.zoom * std::pow(kZoomPerStep, steps), kMinZoom, kMaxZoom);
}

}  // namespace mimic::viewer
