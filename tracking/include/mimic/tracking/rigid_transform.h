// Rigid head motion: x_frame = R x_reference + t (mm), and `head.csv`, one such pose per frame
// with the header `frame,tx,ty,tz,qw,qx,qy,qz`.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::tracking {

struct RigidTransform {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d Apply(const Eigen::Vector3d& x) const { return rotation * x + translation; }
  // R^T (x - t): from the frame back to reference coordinates.
  Eigen::Vector3d ApplyInverse(const Eigen::Vector3d& x) const {
    return rotation.conjugate() * (x - translation);
  }
  RigidTransform Inverse() const;
  // (this * other)(x) = this(other(x)).
  RigidTransform operator*(const RigidTransform& other) const;
};

// Angle of the rotation taking a to b, in degrees.
double RotationAngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// One head pose per frame; frames where the head could not be found are invalid.
struct HeadTrack {
  std::vector<RigidTransform> poses;
  std::vector<bool> valid;

  size_t size() const { return poses.size(); }
  void Resize(size_t frames);
};

// Fills invalid frames: slerp between the valid poses around them, the nearest valid pose at the
// ends. Returns how many frames were filled, or -1 when no frame is valid.
int64_t InterpolateHeadGaps(HeadTrack* track);

// Centred average over `frames` frames (the window shrunk symmetrically at the ends) of where the
// pose puts `centre_mm` (a point of the head in reference coordinates, so that a rotation about a
// far-away origin does not bend the averaged path) and of the rotations (quaternions on one
// hemisphere, averaged and normalized: the rotation mean for the small spread of a few frames).
// 0 or 1 does nothing; every frame must be valid.
void SmoothHeadTrack(HeadTrack* track, int frames, const Eigen::Vector3d& centre_mm);

// Rows must cover frames 0..N-1 in order; quaternions are normalized, and one of zero length is an
// error naming its line. Invalid frames are written as empty fields.
Result<HeadTrack> ParseHeadCsv(std::string_view text, std::string_view source_name);
Result<HeadTrack> ReadHeadCsv(const std::filesystem::path& path);
Status WriteHeadCsv(const std::filesystem::path& path, const HeadTrack& track);

}  // namespace mimic::tracking
