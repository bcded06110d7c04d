// Wavefront OBJ meshes as artists' tools write them: positions, texture coordinates, polygons
// (triangulated on load) and their materials. Errors name the file and line; nothing throws.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::face {

struct ObjMesh {
  std::vector<Eigen::Vector3f> positions;  // in the file's units
  std::vector<Eigen::Vector2f> uvs;
  std::vector<std::array<uint32_t, 3>> triangles;     // indices into positions
  std::vector<std::array<uint32_t, 3>> triangle_uvs;  // indices into uvs; empty when the file has none
  std::vector<uint16_t> triangle_materials;           // index into materials, per triangle
  std::vector<std::string> materials;                 // `usemtl` names in first-use order
  size_t polygon_count = 0;                           // faces before triangulation
};

Result<ObjMesh> ParseObj(std::string_view text, std::string_view source_name);
Result<ObjMesh> ReadObj(const std::filesystem::path& path);

}  // namespace mimic::face
