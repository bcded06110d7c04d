// The marker mesh (the report's T_source / T_target): a triangulation of the virtual markers made
// automatically, by Delaunay triangulation in the face's cylindrical coordinates (angle about the
// rig's vertical projection axis, height), with every triangle that would bridge the mouth or an
// eye opening taken out and the long slivers on the outline peeled off. The captured markers use
// the same connectivity.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/rig.h"

namespace mimic::retarget {

struct MarkerMeshOptions {
  // A triangle on the outline goes when an outline edge is longer than this many times the median
  // edge, or one of its angles is below `min_outline_angle_deg`.
  double max_outline_edge_factor = 2.2;
  double min_outline_angle_deg = 14.0;

  Status Validate() const;
};

struct MarkerMesh {
  std::vector<std::array<uint32_t, 3>> triangles;  // indices into the points it was built over
  int removed_at_lips = 0;                         // triangles that bridged the mouth opening
  int removed_at_eyes = 0;                         // ... or an eye opening
  int removed_at_outline = 0;
};

// The openings the marker mesh must not span, as polylines in the face frame: the lip line between
// the mouth corners, and across each eye between its lid margins (horizontally and vertically).
std::vector<std::vector<Eigen::Vector3f>> FaceOpenings(const face::FaceRig& rig);

// Triangulates the points whose `use` flag is set (`labels` name them in errors). Two used
// points at the same place, or fewer than three, are errors.
Result<MarkerMesh> TriangulateMarkers(std::span<const Eigen::Vector3f> points_mm,
                                      std::span<const uint8_t> use,
                                      std::span<const std::string> labels,
                                      const face::FaceRig& rig,
                                      const MarkerMeshOptions& options = {});

}  // namespace mimic::retarget
