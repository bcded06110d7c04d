#include "mimic/face/face_mesh.h"

#include <Eigen/Geometry>
#include <charconv>
#include <cstdio>
#include <string>

#include "mimic/core/text_file.h"
#include "mimic/face/obj_mesh.h"

namespace mimic::face {

const MeshPart* FaceMesh::FindPart(std::string_view name) const {
  for (const auto& p : parts) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

const std::vector<MeshPart>& IctFaceParts() {
  // Vertex ranges from ICT-FaceKit's documentation, confirmed on the mesh by connectivity and
  // material groups.
  static const std::vector<MeshPart> kParts = {
      {"face", 0, 9409},
      {"head_neck", 9409, 1839},
      {"mouth_socket", 11248, 2046},
      {"eye_socket_l", 13294, 384},
      {"eye_socket_r", 13678, 384},
      {"gums_tongue", 14062, 2977},
      {"upper_teeth", 17039, 2208},
      {"lower_teeth", 19247, 2204},
      {"eyeball_l", 21451, 1570},
      {"eyeball_r", 23021, 1570},
      {"lacrimal_fluid_l", 24591, 204},
      {"lacrimal_fluid_r", 24795, 204},
      {"eye_blend_l", 24999, 24},
      {"eye_blend_r", 25023, 24},
      {"eye_occlusion_l", 25047, 152},
      {"eye_occlusion_r", 25199, 152},
      {"eyelashes_l", 25351, 684},
      {"eyelashes_r", 26035, 684},
  };
  return kParts;
}

Result<FaceMesh> LoadFaceMesh(const std::filesystem::path& obj,
                              const std::vector<MeshPart>& parts,
                              float unit_to_mm) {
  if (!(unit_to_mm > 0.0f)) return InvalidArgument(obj.string() + ": unit_to_mm must be positive");
  uint32_t expected = 0;
  for (const auto& p : parts) {
    if (p.first_vertex != expected || p.vertex_count == 0) {
      return InvalidArgument(obj.string() + ": part '" + p.name +
                             "' does not continue the previous part at vertex " + std::to_string(expected) +
                             " or is empty");
    }
    expected += p.vertex_count;
  }
  auto mesh = ReadObj(obj);
  if (!mesh.ok()) return mesh.status();
  if (mesh->positions.size() != expected) {
    return DataLoss(obj.string() + ": has " + std::to_string(mesh->positions.size()) +
                    " vertices, its parts need " + std::to_string(expected) +
                    (parts.empty() ? ""
                                   : " (part '" + parts.back().name + "' ends at vertex " +
                                         std::to_string(expected - 1) + ")"));
  }
  FaceMesh face;
  face.rest_positions_mm.reserve(mesh->positions.size());
  for (const auto& p : mesh->positions) face.rest_positions_mm.push_back(p * unit_to_mm);
  face.uvs = std::move(mesh->uvs);
  face.triangles = std::move(mesh->triangles);
  face.triangle_uvs = std::move(mesh->triangle_uvs);
  face.triangle_materials = std::move(mesh->triangle_materials);
  face.materials = std::move(mesh->materials);
  face.parts = parts;
  return face;
}

Status WriteFaceObj(const std::filesystem::path& path,
                    const FaceMesh& mesh,
                    std::span<const Eigen::Vector3f> positions_mm) {
  if (positions_mm.size() != mesh.rest_positions_mm.size()) {
    return InvalidArgument(path.string() + ": " + std::to_string(positions_mm.size()) +
                           " positions for a mesh of " + std::to_string(mesh.rest_positions_mm.size()) +
                           " vertices");
  }
  std::string text;
  text.reserve(positions_mm.size() * 40 + mesh.uvs.size() * 24 + mesh.triangles.size() * 40);
  char buffer[32];
  auto number = [&](float x) {
    const auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), x, std::chars_format::fixed, 4);
    text.append(buffer, ec == std::errc() ? end : buffer);
  };
  auto index = [&](uint32_t i) {
    const auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), i + 1);
    text.append(buffer, ec == std::errc() ? end : buffer);
  };
  text += "# mimic: one frame of the head, millimetres\n";
  for (const Eigen::Vector3f& p : positions_mm) {
    text += "v ";
    number(p.x());
    text += ' ';
    number(p.y());
    text += ' ';
    number(p.z());
    text += '\n';
  }
  for (const Eigen::Vector2f& uv : mesh.uvs) {
    text += "vt ";
    number(uv.x());
    text += ' ';
    number(uv.y());
    text += '\n';
  }
  const bool with_uvs = mesh.triangle_uvs.size() == mesh.triangles.size() && !mesh.uvs.empty();
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    text += 'f';
    for (int k = 0; k < 3; ++k) {
      text += ' ';
      index(mesh.triangles[t][size_t(k)]);
      if (with_uvs) {
        text += '/';
        index(mesh.triangle_uvs[t][size_t(k)]);
      }
    }
    text += '\n';
  }
  return WriteTextFile(path, text);
}

void ComputeVertexNormals(std::span<const Eigen::Vector3f> positions,
                          std::span<const std::array<uint32_t, 3>> triangles,
                          std::vector<Eigen::Vector3f>* normals) {
  normals->assign(positions.size(), Eigen::Vector3f::Zero());
  for (const auto& t : triangles) {
    // The cross product's length is twice the area: larger triangles weigh more.
    const Eigen::Vector3f n = (positions[t[1]] - positions[t[0]]).cross(positions[t[2]] - positions[t[0]]);
    for (uint32_t v : t) (*normals)[v] += n;
  }
  for (auto& n : *normals) {
    const float length = n.norm();
    if (length > 0.0f) n /= length;
  }
}

}  // namespace mimic::face
