// glTF 2.0 binary (GLB) export of an animated head: the mesh with morph targets (position deltas),
// one node, and one animation of the morph weights and of the node's rigid motion, for engines and
// DCC tools. glTF's axes are the face frame's (+Y up, +Z out of the face, right-handed); only the
// unit changes, millimetres in, metres out.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/face_mesh.h"

namespace mimic::face {

// Morph targets over a mesh and their animation at key times. Sizes are checked when encoding.
struct GltfAnimation {
  std::vector<std::string> target_names;                 // one per target, or none (target_0, ...)
  std::vector<std::vector<Eigen::Vector3f>> targets_mm;  // per target, per mesh vertex: its delta at weight 1
  std::vector<float> times_s;                            // key times, strictly increasing; at least one
  std::vector<float> weights;                            // key-major: times x targets
  // The node's motion per key, face frame in mm (x_placed = R x + t); empty: the node stays put.
  std::vector<Eigen::Vector3f> translations_mm;
  std::vector<Eigen::Quaternionf> rotations;
};

// The GLB's bytes: one primitive per mesh part, each with its own vertices (split where a
// vertex's corners have different texture coordinates), at the rest positions, with normals,
// texture coordinates (flipped to glTF's top-left origin) and a plain material after the part's
// kind (skin, sockets, gums and tongue, teeth, eyeballs, lashes; the ICT eye films transparent).
// A target's deltas on a part are stored dense, sparse when mostly zero, or not at all when all
// zero. Every interpolation is LINEAR.
Result<std::vector<uint8_t>> EncodeGlb(const FaceMesh& mesh, const GltfAnimation& animation);

// EncodeGlb written to `path`; errors name it.
Status WriteGlb(const std::filesystem::path& path, const FaceMesh& mesh, const GltfAnimation& animation);

}  // namespace mimic::face
