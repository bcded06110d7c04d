#include "mimic/calib/floor_frame.h"

#include <cmath>
#include <string>

#include "mimic/calib/triangulation.h"

namespace mimic::calib {
namespace {

// The frame with `origin` and the orthonormal axes, as floor_from_world.
Eigen::Isometry3d FrameFromAxes(const Eigen::Vector3d& origin,
                                const Eigen::Vector3d& x,
                                const Eigen::Vector3d& y,
                                const Eigen::Vector3d& z) {
  Eigen::Isometry3d world_from_floor = Eigen::Isometry3d::Identity();
  world_from_floor.linear().col(0) = x;
  world_from_floor.linear().col(1) = y;
  world_from_floor.linear().col(2) = z;
  world_from_floor.translation() = origin;
  return world_from_floor.inverse();
}

// How many cameras lie above and below the plane through `point` with normal `up`.
std::pair<int, int> CamerasAboveBelow(std::span<const CameraModel> cameras,
                                      const Eigen::Vector3d& point,
                                      const Eigen::Vector3d& up) {
  int above = 0, below = 0;
  for (const CameraModel& camera : cameras) {
    const double height = up.dot(camera.Center() - point);
    if (height > 0.0) ++above;
    if (height < 0.0) ++below;
  }
  return {above, below};
}

Result<Eigen::Vector3d> Triangulate(const std::vector<MarkerSighting>& sightings,
                                    std::span<const CameraModel> cameras,
                                    const char* name) {
  std::vector<PixelObservation> observations;
  for (const MarkerSighting& s : sightings) {
    if (s.camera < 0 || size_t(s.camera) >= cameras.size()) {
      return InvalidArgument(std::string("floor: the ") + name + " marker's sighting names camera " +
                             std::to_string(s.camera) + " outside the " + std::to_string(cameras.size()) +
                             " cameras");
    }
    if (!s.pixel.allFinite())
      return InvalidArgument(std::string("floor: the ") + name + " marker's pixel is not finite");
    observations.emplace_back(s.camera, s.pixel);
  }
  if (observations.size() < 2) {
    return InvalidArgument(std::string("floor: the ") + name +
                           " marker needs sightings from two cameras, has " +
                           std::to_string(observations.size()));
  }
  const auto point = TriangulatePixels(cameras, observations);
  if (!point) return FailedPrecondition(std::string("floor: the ") + name + " marker does not triangulate");
  return *point;
}

}  // namespace

Result<Eigen::Isometry3d> FloorFromTarget(const Eigen::Isometry3d& target_to_world,
                                          std::span<const CameraModel> cameras,
                                          double thickness_mm) {
  if (!std::isfinite(thickness_mm)) return InvalidArgument("floor: the target thickness is not finite");
  if (cameras.empty()) return InvalidArgument("floor: no cameras");
  const Eigen::Vector3d origin = target_to_world.translation();
  const Eigen::Vector3d x = target_to_world.linear().col(0).normalized();
  Eigen::Vector3d z = target_to_world.linear().col(2).normalized();
  const auto [above, below] = CamerasAboveBelow(cameras, origin, z);
  if (above > 0 && below > 0) {
    return FailedPrecondition("floor: the target's plane has " + std::to_string(above) +
                              " cameras on one side and " + std::to_string(below) +
                              " on the other; it is not lying on the floor");
  }
  if (below > 0) z = -z;
  const Eigen::Vector3d y = z.cross(x);
  return FrameFromAxes(origin - thickness_mm * z, x, y, z);
}

Status FloorMarkerOptions::Validate() const {
  if (!std::isfinite(marker_height_mm)) return InvalidArgument("floor: marker_height_mm is not finite");
  if (!(min_separation_mm > 0.0)) return InvalidArgument("floor: min_separation_mm must be > 0");
  return Status::Ok();
}

Result<Eigen::Isometry3d> FloorFromMarkers(const FloorMarkers& markers,
                                           std::span<const CameraModel> cameras,
                                           const FloorMarkerOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (cameras.empty()) return InvalidArgument("floor: no cameras");
  if (!markers.origin.allFinite() || !markers.x_axis.allFinite() || !markers.xy_plane.allFinite()) {
    return InvalidArgument("floor: a marker position is not finite");
  }
  const Eigen::Vector3d along = markers.x_axis - markers.origin;
  if (along.norm() < options.min_separation_mm) {
    return InvalidArgument("floor: the +x marker is " + std::to_string(along.norm()) +
                           " mm from the origin marker; it needs " +
                           std::to_string(options.min_separation_mm));
  }
  const Eigen::Vector3d x = along.normalized();
  const Eigen::Vector3d in_plane = markers.xy_plane - markers.origin;
  const Eigen::Vector3d across = in_plane - in_plane.dot(x) * x;
  if (across.norm() < options.min_separation_mm) {
    return InvalidArgument("floor: the xy-plane marker is " + std::to_string(across.norm()) +
                           " mm from the x axis; it needs " + std::to_string(options.min_separation_mm));
  }
  const Eigen::Vector3d y = across.normalized();
  const Eigen::Vector3d z = x.cross(y);
  const auto [above, below] = CamerasAboveBelow(cameras, markers.origin, z);
  if (below > 0) {
    return FailedPrecondition(
        "floor: the markers put " + std::to_string(below) + " of " + std::to_string(above + below) +
        " cameras below the floor; is the xy-plane marker on the +y side of the x axis?");
  }
  return FrameFromAxes(markers.origin - options.marker_height_mm * z, x, y, z);
}

Result<Eigen::Isometry3d> FloorFromMarkerSightings(const FloorMarkerSightings& sightings,
                                                   std::span<const CameraModel> cameras,
                                                   const FloorMarkerOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  auto origin = Triangulate(sightings.origin, cameras, "origin");
  if (!origin.ok()) return origin.status();
  auto x_axis = Triangulate(sightings.x_axis, cameras, "+x");
  if (!x_axis.ok()) return x_axis.status();
  auto xy_plane = Triangulate(sightings.xy_plane, cameras, "xy-plane");
  if (!xy_plane.ok()) return xy_plane.status();
  return FloorFromMarkers({*origin, *x_axis, *xy_plane}, cameras, options);
}

void ApplyWorldFrame(const Eigen::Isometry3d& new_from_old, std::span<CameraModel> cameras) {
  const Eigen::Isometry3d old_from_new = new_from_old.inverse();
  for (CameraModel& camera : cameras) camera.world_to_camera = camera.world_to_camera * old_from_new;
}

}  // namespace mimic::calib
