// libFuzzer target for the OBJ parser: any text must parse or fail with a message naming the
// source, and a parsed mesh's indices must stay in range.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "mimic/face/face_mesh.h"
#include "mimic/face/obj_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto mesh = mimic::face::ParseObj(text, "fuzz.obj");
  if (!mesh.ok()) {
    if (mesh.status().message().find("fuzz.obj") == std::string_view::npos) std::abort();
    return 0;
  }
  for (const auto& t : mesh->triangles) {
    for (uint32_t v : t) {
      if (v >= mesh->positions.size()) std::abort();
    }
  }
  for (const auto& t : mesh->triangle_uvs) {
    for (uint32_t v : t) {
      if (v >= mesh->uvs.size()) std::abort();
    }
  }
  if (mesh->triangle_materials.size() != mesh->triangles.size()) std::abort();
  for (uint16_t m : mesh->triangle_materials) {
    if (m >= mesh->materials.size()) std::abort();
  }
  std::vector<Eigen::Vector3f> normals;
  mimic::face::ComputeVertexNormals(mesh->positions, mesh->triangles, &normals);
  return 0;
}
