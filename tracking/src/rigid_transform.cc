#include "mimic/tracking/rigid_transform.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "mimic/core/text_file.h"

namespace mimic::tracking {

RigidTransform RigidTransform::Inverse() const {
  RigidTransform inverse;
  inverse.rotation = rotation.conjugate();
  inverse.translation = -(inverse.rotation * translation);
  return inverse;
}

RigidTransform RigidTransform::operator*(const RigidTransform& other) const {
  RigidTransform product;
  product.rotation = (rotation * other.rotation).normalized();
  product.translation = rotation * other.translation + translation;
  return product;
}

double RotationAngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const double w = std::min(1.0, std::abs((a.conjugate() * b).normalized().w()));
  return 2.0 * std::acos(w) * 180.0 / M_PI;
}

void HeadTrack::Resize(size_t frames) {
  poses.resize(frames);
  valid.resize(frames, false);
}

int64_t InterpolateHeadGaps(HeadTrack* track) {
  const int64_t n = int64_t(track->size());
  int64_t previous = -1, filled = 0;
  for (int64_t f = 0; f <= n; ++f) {
    if (f < n && !track->valid[size_t(f)]) continue;
    // Frames previous+1 .. f-1 are invalid.
    for (int64_t g = previous + 1; g < f; ++g) {
      RigidTransform& pose = track->poses[size_t(g)];
      if (previous < 0 && f == n) return -1;
      if (previous < 0) {
        pose = track->poses[size_t(f)];
      } else if (f == n) {
        pose = track->poses[size_t(previous)];
      } else {
        const double t = double(g - previous) / double(f - previous);
        const RigidTransform& a = track->poses[size_t(previous)];
        const RigidTransform& b = track->poses[size_t(f)];
        pose.rotation = a.rotation.slerp(t, b.rotation);
        pose.translation = (1.0 - t) * a.translation + t * b.translation;
      }
      track->valid[size_t(g)] = true;
      ++filled;
    }
    previous = f;
  }
  return filled;
}

void SmoothHeadTrack(HeadTrack* track, int frames, const Eigen::Vector3d& centre_mm) {
  const int64_t half = frames / 2, n = int64_t(track->size());
  if (half < 1 || n < 3) return;
  const std::vector<RigidTransform> source = track->poses;
  for (int64_t f = 0; f < n; ++f) {
    const int64_t h = std::min({half, f, n - 1 - f});
    Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
    Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
    const Eigen::Vector4d centre = source[size_t(f)].rotation.coeffs();
    for (int64_t g = f - h; g <= f + h; ++g) {
      const Eigen::Vector4d q = source[size_t(g)].rotation.coeffs();
      q_sum += q.dot(centre) < 0.0 ? -q : q;
      t_sum += source[size_t(g)].Apply(centre_mm);
    }
    RigidTransform& pose = track->poses[size_t(f)];
    pose.rotation = Eigen::Quaterniond(q_sum.normalized());
    pose.translation = t_sum / double(2 * h + 1) - pose.rotation * centre_mm;
  }
}

Result<HeadTrack> ParseHeadCsv(std::string_view text, std::string_view source_name) {
  static constexpr std::string_view kColumns[] = {"frame", "tx", "ty", "tz", "qw", "qx", "qy", "qz"};
  CsvLines lines(text, source_name);
  std::vector<std::string_view> fields;
  if (!lines.Next(&fields))
    return DataLoss(std::string(source_name) + ": empty, expected the header frame,tx,ty,tz,qw,qx,qy,qz");
  bool header_ok = fields.size() == 8;
  for (size_t c = 0; header_ok && c < 8; ++c) header_ok = fields[c] == kColumns[c];
  if (!header_ok) return lines.Error("the header must be frame,tx,ty,tz,qw,qx,qy,qz");

  HeadTrack track;
  while (lines.Next(&fields)) {
    if (fields.size() != 8) return lines.Error("expected 8 fields, found " + std::to_string(fields.size()));
    double frame = 0.0;
    MIMIC_RETURN_IF_ERROR(lines.Number(fields[0], 0, "frame", &frame));
    if (frame != double(track.size())) {
      return lines.FieldError(
          0, "frame", "expected frame " + std::to_string(track.size()) + ", rows must count up from 0");
    }
    bool all_empty = true;
    for (size_t c = 1; c < 8; ++c) all_empty = all_empty && fields[c].empty();
    track.poses.emplace_back();
    track.valid.push_back(!all_empty);
    if (all_empty) continue;  // a frame where the head was not found
    double v[8];
    for (size_t c = 1; c < 8; ++c) MIMIC_RETURN_IF_ERROR(lines.Number(fields[c], c, kColumns[c], &v[c]));
    Eigen::Quaterniond q(v[4], v[5], v[6], v[7]);
    // stableNorm: components near the double range must not overflow into an infinite length.
    const double length = q.coeffs().stableNorm();
    if (!(length > 1e-6) || !std::isfinite(length)) {
      return lines.FieldError(4, "qw", "the quaternion has zero or no finite length");
    }
    q.coeffs() /= length;
    track.poses.back().rotation = q;
    track.poses.back().translation = Eigen::Vector3d(v[1], v[2], v[3]);
  }
  return track;
}

Result<HeadTrack> ReadHeadCsv(const std::filesystem::path& path) {
  return ParseTextFile(path, &ParseHeadCsv);
}

Status WriteHeadCsv(const std::filesystem::path& path, const HeadTrack& track) {
  std::string text = "frame,tx,ty,tz,qw,qx,qy,qz\n";
  char row[256];
  for (size_t f = 0; f < track.size(); ++f) {
    if (!track.valid[f]) {
      text += std::to_string(f) + ",,,,,,,\n";
      continue;
    }
    const RigidTransform& p = track.poses[f];
    // Keep qw >= 0 so the same rotation always reads the same.
    const double sign = p.rotation.w() < 0 ? -1.0 : 1.0;
    std::snprintf(row,
                  sizeof row,
                  "%zu,%.4f,%.4f,%.4f,%.8f,%.8f,%.8f,%.8f\n",
                  f,
                  p.translation.x(),
                  p.translation.y(),
                  p.translation.z(),
                  sign * p.rotation.w(),
                  sign * p.rotation.x(),
                  sign * p.rotation.y(),
                  sign * p.rotation.z());
    text += row;
  }
  return WriteTextFile(path, text);
}

}  // namespace mimic::tracking
