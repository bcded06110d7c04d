// How a point of the face (a muscle or skin vertex, a rig landmark) follows the marker mesh: the
// report's cylindrical projection onto a marker triangle (hit triangle and barycentric
// coordinates), or, where the projection misses, the closest marker triangle with a weight fading
// to zero over a distance so the unmapped parts keep their place without a seam.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "cylinder.h"
#include "mimic/retarget/marker_mesh.h"

namespace mimic::retarget {

struct SurfaceBinding {
  std::array<uint32_t, 3> markers{};                  // the marker triangle's corners
  Eigen::Vector3f weights = Eigen::Vector3f::Zero();  // barycentric x fade; all zero: does not follow

  template <typename Vec>
  Vec Displacement(std::span<const Vec> marker_displacement) const {
    return weights[0] * marker_displacement[markers[0]] + weights[1] * marker_displacement[markers[1]] +
           weights[2] * marker_displacement[markers[2]];
  }
};

struct Bindings {
  std::vector<SurfaceBinding> points;
  size_t projected = 0;  // hit by the cylindrical projection
  size_t faded = 0;      // nearest triangle, weight below one
  size_t fixed = 0;      // beyond the fade distance: does not follow
};

Bindings BindToMarkerMesh(std::span<const Eigen::Vector3f> points_mm,
                          std::span<const Eigen::Vector3f> marker_positions_mm,
                          const MarkerMesh& mesh,
                          const Cylinder& cylinder,
                          float fade_mm);

}  // namespace mimic::retarget
