// The marker set: which point of the face model's skin each captured marker corresponds to (the
// report's virtual markers C_source). On disk `markerset.json` (docs/retarget.md): per label a
// triangle of the mesh, barycentric coordinates in it and the marker's height over the skin.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/face_mesh.h"

namespace mimic::retarget {

struct VirtualMarker {
  std::string label;
  uint32_t triangle = 0;                                            // into FaceMesh::triangles
  Eigen::Vector3f barycentric = Eigen::Vector3f(1.0f, 0.0f, 0.0f);  // non-negative, sums to 1
  // The marker's centre along the skin normal (a 3 mm hemisphere's centre stands 1.5 mm off).
  float offset_mm = 0.0f;
};

struct MarkerSet {
  std::string mesh;                    // the mesh file it was made on, as the rig names it
  uint32_t mesh_vertex_count = 0;      // that mesh's vertex count, checked against the rig's
  std::vector<VirtualMarker> markers;  // unique labels

  const VirtualMarker* Find(std::string_view label) const;
};

// Errors name the source and the field (`markers[3].barycentric`). Triangles must lie below
// `triangle_count`; barycentric coordinates are finite, each within [-0.001, 1.001], summing to 1
// within 0.001 (they are renormalised).
Result<MarkerSet> ParseMarkerSetJson(std::string_view text, std::string_view source, size_t triangle_count);
Result<MarkerSet> ReadMarkerSetJson(const std::filesystem::path& path, const face::FaceMesh& mesh);
Status WriteMarkerSetJson(const std::filesystem::path& path, const MarkerSet& marker_set);

// Where the virtual markers stand on a deformed copy of the mesh: the barycentric point plus the
// offset along the interpolated, area-weighted vertex normal. Only the rings of the markers'
// triangles are visited, so a frame costs microseconds, not a pass over the head.
class VirtualMarkerEvaluator {
 public:
  VirtualMarkerEvaluator(const face::FaceMesh& mesh, std::span<const VirtualMarker> markers);

  size_t size() const { return markers_.size(); }
  // `positions` in the mesh's vertex order; `out` gets one point per marker.
  void Evaluate(std::span<const Eigen::Vector3f> positions, std::span<Eigen::Vector3f> out) const;
  // The mesh vertices and weights whose positions make marker `m`'s skin point.
  const std::array<uint32_t, 3>& corners(size_t m) const { return corners_[m]; }
  const Eigen::Vector3f& barycentric(size_t m) const { return markers_[m].barycentric; }

 private:
  std::vector<VirtualMarker> markers_;
  std::vector<std::array<uint32_t, 3>> corners_;  // per marker, its triangle's vertices
  // Per marker corner (3 m + k), the triangles around that vertex, for its normal.
  std::vector<std::vector<std::array<uint32_t, 3>>> corner_rings_;
};

}  // namespace mimic::retarget
