// The head mimic drives: a neutral mesh in mimic's face frame, split into the parts the rig treats
// differently (skin, mouth socket, teeth, eyeballs...). The face frame is millimetres, +Y up, +Z out
// of the face, +X the subject's left, origin where the mesh has it.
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

namespace mimic::face {

// A contiguous range of vertices, and the triangles whose corners all lie in it.
struct MeshPart {
  std::string name;
  uint32_t first_vertex = 0;
  uint32_t vertex_count = 0;

  bool Contains(uint32_t vertex) const {
    return vertex >= first_vertex && vertex - first_vertex < vertex_count;
  }
};

struct FaceMesh {
  std::vector<Eigen::Vector3f> rest_positions_mm;
  std::vector<Eigen::Vector2f> uvs;
  std::vector<std::array<uint32_t, 3>> triangles;
  std::vector<std::array<uint32_t, 3>> triangle_uvs;
  std::vector<uint16_t> triangle_materials;
  std::vector<std::string> materials;
  std::vector<MeshPart> parts;

  const MeshPart* FindPart(std::string_view name) const;
};

// The parts of the ICT Face Model Light (ICT-FaceKit), in vertex order.
const std::vector<MeshPart>& IctFaceParts();

// Loads an OBJ head and checks it has exactly the vertices `parts` describe. `unit_to_mm` scales
// the file's units (10 for the ICT model, which is in centimetres).
Result<FaceMesh> LoadFaceMesh(const std::filesystem::path& obj,
                              const std::vector<MeshPart>& parts,
                              float unit_to_mm);

// Writes the mesh as Wavefront OBJ with `positions_mm` (one per vertex, in its order) for its
// vertices, its texture coordinates and triangles: a frame of an animation for other tools.
Status WriteFaceObj(const std::filesystem::path& path,
                    const FaceMesh& mesh,
                    std::span<const Eigen::Vector3f> positions_mm);

// Area-weighted vertex normals, unit length (zero for vertices no triangle uses). `normals` is
// resized; reusing it across frames avoids allocation.
void ComputeVertexNormals(std::span<const Eigen::Vector3f> positions,
                          std::span<const std::array<uint32_t, 3>> triangles,
                          std::vector<Eigen::Vector3f>* normals);

}  // namespace mimic::face
