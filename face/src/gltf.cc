#include "mimic/face/gltf.h"

#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <span>
#include <string_view>
#include <unordered_map>

#include "mimic/core/text_file.h"

namespace mimic::face {
namespace {

using nlohmann::json;

// The binary chunk holds the floats and indices as they lie in memory.
static_assert(std::endian::native == std::endian::little, "GLB is little-endian");

constexpr float kMetresPerMm = 0.001f;
constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kGlbVersion = 2;
constexpr uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;   // "BIN\0"
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
constexpr int kComponentFloat = 5126;
constexpr int kComponentUnsignedInt = 5125;
constexpr int kModeTriangles = 4;

struct Look {
  const char* name;
  std::array<float, 3> srgb;
  float alpha;  // below 1: blended
  float roughness;
  bool double_sided;  // thin sheets and surfaces seen from inside
};

// The viewer's colours, as plain PBR materials.
constexpr std::array<Look, 8> kLooks = {{
    {"skin", {0.90f, 0.68f, 0.56f}, 1.0f, 0.6f, false},
    {"eye_socket", {0.80f, 0.50f, 0.46f}, 1.0f, 0.5f, true},
    {"mouth_socket", {0.36f, 0.09f, 0.09f}, 1.0f, 0.7f, true},
    {"gums_tongue", {0.80f, 0.40f, 0.40f}, 1.0f, 0.5f, true},
    {"teeth", {0.93f, 0.91f, 0.84f}, 1.0f, 0.35f, false},
    {"eyeball", {0.92f, 0.90f, 0.87f}, 1.0f, 0.2f, false},
    {"eyelashes", {0.07f, 0.05f, 0.04f}, 0.35f, 0.8f, true},
    // The ICT films over the eyes (tear line, blend and occlusion) are shading helpers, not surfaces.
    {"eye_film", {1.0f, 1.0f, 1.0f}, 0.0f, 0.1f, true},
}};

size_t LookOfPart(std::string_view name) {
  if (name.starts_with("lacrimal_fluid") || name.starts_with("eye_blend") ||
      name.starts_with("eye_occlusion")) {
    return 7;
  }
  if (name.starts_with("eye_socket")) return 1;
  if (name == "mouth_socket") return 2;
  if (name == "gums_tongue") return 3;
  if (name.ends_with("_teeth")) return 4;
  if (name.starts_with("eyeball")) return 5;
  if (name.starts_with("eyelashes")) return 6;
  return 0;
}

json MaterialJson(const Look& look) {
  json material = {{"name", look.name},
                   {"pbrMetallicRoughness",
                    {{"baseColorFactor",
                      {std::pow(look.srgb[0], 2.2f),
                       std::pow(look.srgb[1], 2.2f),
                       std::pow(look.srgb[2], 2.2f),
                       look.alpha}},
                     {"metallicFactor", 0.0f},
                     {"roughnessFactor", look.roughness}}}};
  if (look.alpha < 1.0f) material["alphaMode"] = "BLEND";
  if (look.double_sided) material["doubleSided"] = true;
  return material;
}

const char* TypeName(int components) {
  switch (components) {
    case 1: return "SCALAR";
    case 2: return "VEC2";
    case 3: return "VEC3";
    default: return "VEC4";
  }
}

// The binary chunk and the bufferViews and accessors into it.
class BinaryBuilder {
 public:
  // A bufferView of `bytes` at a 4-byte boundary (every component here is 4 bytes, so accessors
  // are aligned too); `target` 0 for none.
  int AddView(const void* data, size_t bytes, int target) {
    bin_.resize((bin_.size() + 3) / 4 * 4, 0);
    json view = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes}};
    if (target != 0) view["target"] = target;
    const auto* begin = static_cast<const uint8_t*>(data);
    bin_.insert(bin_.end(), begin, begin + bytes);
    views_.push_back(std::move(view));
    return int(views_.size() - 1);
  }

  // Floats, `components` per element; with their bounds when `bounds` (positions and animation
  // inputs must have them).
  int AddFloats(std::span<const float> values, int components, int target, bool bounds) {
    json accessor = FloatAccessor(values, components, bounds);
    accessor["bufferView"] = AddView(values.data(), values.size_bytes(), target);
    return AddAccessor(std::move(accessor));
  }

  // VEC3 floats mostly zero: only the others stored, at ascending element indices.
  int AddSparseVec3(std::span<const float> values,
                    std::span<const uint32_t> nonzero,
                    std::span<const float> stored) {
    json accessor = FloatAccessor(values, 3, true);
    accessor["sparse"] = {{"count", nonzero.size()},
                          {"indices",
                           {{"bufferView", AddView(nonzero.data(), nonzero.size_bytes(), 0)},
                            {"componentType", kComponentUnsignedInt}}},
                          {"values", {{"bufferView", AddView(stored.data(), stored.size_bytes(), 0)}}}};
    return AddAccessor(std::move(accessor));
  }

  // Floats all zero, with no data: an accessor without a bufferView reads as zeros.
  int AddZeros(size_t count, int components) {
    const std::vector<float> zero(size_t(components), 0.0f);
    return AddAccessor({{"componentType", kComponentFloat},
                        {"count", count},
                        {"type", TypeName(components)},
                        {"min", zero},
                        {"max", zero}});
  }

  int AddIndices(std::span<const uint32_t> indices) {
    json accessor = {{"componentType", kComponentUnsignedInt}, {"count", indices.size()}, {"type", "SCALAR"}};
    accessor["bufferView"] = AddView(indices.data(), indices.size_bytes(), kElementArrayBuffer);
    return AddAccessor(std::move(accessor));
  }

  std::vector<uint8_t>& bin() { return bin_; }
  json& views() { return views_; }
  json& accessors() { return accessors_; }

 private:
  static json FloatAccessor(std::span<const float> values, int components, bool bounds) {
    const size_t count = values.size() / size_t(components);
    json accessor = {{"componentType", kComponentFloat}, {"count", count}, {"type", TypeName(components)}};
    if (bounds) {
      std::vector<float> lo(size_t(components), std::numeric_limits<float>::infinity());
      std::vector<float> hi(size_t(components), -std::numeric_limits<float>::infinity());
      for (size_t i = 0; i < values.size(); ++i) {
        lo[i % size_t(components)] = std::min(lo[i % size_t(components)], values[i]);
        hi[i % size_t(components)] = std::max(hi[i % size_t(components)], values[i]);
      }
      accessor["min"] = lo;
      accessor["max"] = hi;
    }
    return accessor;
  }

  int AddAccessor(json accessor) {
    accessors_.push_back(std::move(accessor));
    return int(accessors_.size() - 1);
  }

  std::vector<uint8_t> bin_;
  json views_ = json::array();
  json accessors_ = json::array();
};

bool AllFinite(std::span<const Eigen::Vector3f> values) {
  for (const auto& v : values) {
    if (!v.allFinite()) return false;
  }
  return true;
}

Status Check(const FaceMesh& mesh, const GltfAnimation& a) {
  const size_t n = mesh.rest_positions_mm.size();
  if (mesh.triangles.empty()) return InvalidArgument("glTF: the mesh has no triangles");
  if (!AllFinite(mesh.rest_positions_mm)) return InvalidArgument("glTF: the mesh has a non-finite vertex");
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (uint32_t v : mesh.triangles[t]) {
      if (v >= n) {
        return InvalidArgument("glTF: triangle " + std::to_string(t) + " uses vertex " + std::to_string(v) +
                               " of a mesh of " + std::to_string(n));
      }
    }
  }
  if (!mesh.triangle_uvs.empty()) {
    if (mesh.triangle_uvs.size() != mesh.triangles.size()) {
      return InvalidArgument("glTF: the mesh has " + std::to_string(mesh.triangle_uvs.size()) +
                             " texture triangles for " + std::to_string(mesh.triangles.size()) +
                             " triangles");
    }
    for (size_t t = 0; t < mesh.triangle_uvs.size(); ++t) {
      for (uint32_t uv : mesh.triangle_uvs[t]) {
        if (uv >= mesh.uvs.size()) {
          return InvalidArgument("glTF: triangle " + std::to_string(t) + " uses texture coordinate " +
                                 std::to_string(uv) + " of " + std::to_string(mesh.uvs.size()));
        }
      }
    }
  }
  const size_t keys = a.times_s.size();
  const size_t targets = a.targets_mm.size();
  if (keys == 0) return InvalidArgument("glTF: no frames to animate (times_s is empty)");
  for (size_t i = 0; i < keys; ++i) {
    if (!std::isfinite(a.times_s[i]) || (i > 0 && !(a.times_s[i] > a.times_s[i - 1]))) {
      return InvalidArgument("glTF: times_s[" + std::to_string(i) + "] = " + std::to_string(a.times_s[i]) +
                             " is not finite or does not follow the key before");
    }
  }
  if (!a.target_names.empty() && a.target_names.size() != targets) {
    return InvalidArgument("glTF: " + std::to_string(a.target_names.size()) + " target names for " +
                           std::to_string(targets) + " targets");
  }
  for (size_t k = 0; k < targets; ++k) {
    if (a.targets_mm[k].size() != n) {
      return InvalidArgument("glTF: target " + std::to_string(k) + " has " +
                             std::to_string(a.targets_mm[k].size()) + " deltas for a mesh of " +
                             std::to_string(n) + " vertices");
    }
    if (!AllFinite(a.targets_mm[k]))
      return InvalidArgument("glTF: target " + std::to_string(k) + " has a non-finite delta");
  }
  if (a.weights.size() != keys * targets) {
    return InvalidArgument("glTF: " + std::to_string(a.weights.size()) + " weights for " +
                           std::to_string(keys) + " keys of " + std::to_string(targets) + " targets");
  }
  for (size_t i = 0; i < a.weights.size(); ++i) {
    if (!std::isfinite(a.weights[i]))
      return InvalidArgument("glTF: weights[" + std::to_string(i) + "] is not finite");
  }
  if (!a.translations_mm.empty() && a.translations_mm.size() != keys) {
    return InvalidArgument("glTF: " + std::to_string(a.translations_mm.size()) + " translations for " +
                           std::to_string(keys) + " keys");
  }
  if (!AllFinite(a.translations_mm)) return InvalidArgument("glTF: a translation is not finite");
  if (!a.rotations.empty() && a.rotations.size() != keys) {
    return InvalidArgument("glTF: " + std::to_string(a.rotations.size()) + " rotations for " +
                           std::to_string(keys) + " keys");
  }
  for (size_t i = 0; i < a.rotations.size(); ++i) {
    const float norm = a.rotations[i].norm();
    if (!std::isfinite(norm) || !(norm > 0.0f))
      return InvalidArgument("glTF: rotations[" + std::to_string(i) + "] is not a rotation");
  }
  return Status::Ok();
}

}  // namespace

Result<std::vector<uint8_t>> EncodeGlb(const FaceMesh& mesh, const GltfAnimation& a) {
  MIMIC_RETURN_IF_ERROR(Check(mesh, a));
  const size_t n = mesh.rest_positions_mm.size();
  const size_t targets = a.targets_mm.size();
  const size_t keys = a.times_s.size();
  const bool with_uvs = !mesh.triangle_uvs.empty();

  // One primitive a part, each with its own vertices, so engines keep the parts apart: a triangle
  // belongs to its first corner's part, and vertices in no part to a last primitive.
  const size_t other = mesh.parts.size();
  std::vector<size_t> part_of(n, other);
  for (size_t p = 0; p < mesh.parts.size(); ++p) {
    const MeshPart& part = mesh.parts[p];
    for (uint32_t v = part.first_vertex; v < n && part.Contains(v); ++v) part_of[v] = p;
  }
  std::vector<std::vector<uint32_t>> part_triangles(mesh.parts.size() + 1);
  for (size_t t = 0; t < mesh.triangles.size(); ++t)
    part_triangles[part_of[mesh.triangles[t][0]]].push_back(uint32_t(t));

  std::vector<Eigen::Vector3f> normals;
  ComputeVertexNormals(mesh.rest_positions_mm, mesh.triangles, &normals);
  BinaryBuilder builder;
  json primitives = json::array(), materials = json::array();
  std::array<int, kLooks.size()> material_of_look;
  material_of_look.fill(-1);
  std::unordered_map<uint64_t, uint32_t> vertex_of;
  std::vector<uint32_t> source, source_uv, indices, nonzero;
  std::vector<float> positions, normal_values, uvs, deltas, stored;
  for (size_t p = 0; p < part_triangles.size(); ++p) {
    if (part_triangles[p].empty()) continue;
    // glTF has one texture coordinate a vertex: one vertex per (mesh vertex, uv) pair the corners use.
    vertex_of.clear();
    source.clear();
    source_uv.clear();
    indices.clear();
    for (uint32_t t : part_triangles[p]) {
      for (size_t c = 0; c < 3; ++c) {
        const uint32_t v = mesh.triangles[t][c];
        const uint32_t uv = with_uvs ? mesh.triangle_uvs[t][c] : 0;
        const auto [it, added] = vertex_of.try_emplace(uint64_t(v) << 32 | uv, uint32_t(source.size()));
        if (added) {
          source.push_back(v);
          source_uv.push_back(uv);
        }
        indices.push_back(it->second);
      }
    }
    const size_t count = source.size();
    positions.resize(3 * count);
    normal_values.resize(3 * count);
    uvs.resize(with_uvs ? 2 * count : 0);
    for (size_t i = 0; i < count; ++i) {
      const Eigen::Vector3f position = mesh.rest_positions_mm[source[i]] * kMetresPerMm;
      // A vertex whose triangles all collapsed still needs a unit normal.
      const Eigen::Vector3f normal =
          normals[source[i]].squaredNorm() > 0.0f ? normals[source[i]] : Eigen::Vector3f::UnitZ();
      for (int c = 0; c < 3; ++c) {
        positions[3 * i + size_t(c)] = position[c];
        normal_values[3 * i + size_t(c)] = normal[c];
      }
      if (with_uvs) {
        uvs[2 * i] = mesh.uvs[source_uv[i]].x();
        uvs[2 * i + 1] = 1.0f - mesh.uvs[source_uv[i]].y();
      }
    }
    json attributes = {{"POSITION", builder.AddFloats(positions, 3, kArrayBuffer, true)},
                       {"NORMAL", builder.AddFloats(normal_values, 3, kArrayBuffer, false)}};
    if (with_uvs) attributes["TEXCOORD_0"] = builder.AddFloats(uvs, 2, kArrayBuffer, false);

    json part_targets = json::array();
    deltas.resize(3 * count);
    for (size_t k = 0; k < targets; ++k) {
      nonzero.clear();
      stored.clear();
      for (size_t i = 0; i < count; ++i) {
        const Eigen::Vector3f d = a.targets_mm[k][source[i]] * kMetresPerMm;
        for (int c = 0; c < 3; ++c) deltas[3 * i + size_t(c)] = d[c];
        if (d != Eigen::Vector3f::Zero()) {
          nonzero.push_back(uint32_t(i));
          stored.insert(stored.end(), {d.x(), d.y(), d.z()});
        }
      }
      // A target that leaves the part still needs no data there; sparse stores 16 bytes a moving
      // vertex against dense's 12 for every vertex.
      int accessor = 0;
      if (nonzero.empty()) {
        accessor = builder.AddZeros(count, 3);
      } else if (16 * nonzero.size() < 12 * count) {
        accessor = builder.AddSparseVec3(deltas, nonzero, stored);
      } else {
        accessor = builder.AddFloats(deltas, 3, kArrayBuffer, true);
      }
      part_targets.push_back({{"POSITION", accessor}});
    }

    const size_t look = p == other ? 0 : LookOfPart(mesh.parts[p].name);
    if (material_of_look[look] < 0) {
      material_of_look[look] = int(materials.size());
      materials.push_back(MaterialJson(kLooks[look]));
    }
    json primitive = {{"attributes", std::move(attributes)},
                      {"indices", builder.AddIndices(indices)},
                      {"material", material_of_look[look]},
                      {"mode", kModeTriangles},
                      {"extras", {{"part", p == other ? std::string("other") : mesh.parts[p].name}}}};
    if (targets > 0) primitive["targets"] = std::move(part_targets);
    primitives.push_back(std::move(primitive));
  }
  json gltf_mesh = {{"name", "head"}, {"primitives", std::move(primitives)}};
  if (targets > 0) {
    std::vector<std::string> names = a.target_names;
    for (size_t k = names.size(); k < targets; ++k) names.push_back("target_" + std::to_string(k));
    gltf_mesh["weights"] = std::vector<float>(targets, 0.0f);
    // Not in the core spec, but what three.js, Blender and Babylon name the targets from.
    gltf_mesh["extras"] = {{"targetNames", names}};
  }

  json samplers = json::array(), channels = json::array();
  const bool animated = targets > 0 || !a.translations_mm.empty() || !a.rotations.empty();
  const int input = animated ? builder.AddFloats(a.times_s, 1, 0, true) : -1;
  auto channel = [&](int output, const char* path) {
    channels.push_back({{"sampler", samplers.size()}, {"target", {{"node", 0}, {"path", path}}}});
    samplers.push_back({{"input", input}, {"output", output}, {"interpolation", "LINEAR"}});
  };
  if (targets > 0) channel(builder.AddFloats(a.weights, 1, 0, false), "weights");
  if (!a.translations_mm.empty()) {
    std::vector<float> values;
    values.reserve(3 * keys);
    for (const auto& t : a.translations_mm)
      values.insert(values.end(), {t.x() * kMetresPerMm, t.y() * kMetresPerMm, t.z() * kMetresPerMm});
    channel(builder.AddFloats(values, 3, 0, false), "translation");
  }
  if (!a.rotations.empty()) {
    // Unit quaternions, each on the previous one's side so LINEAR (slerp) takes the short way.
    std::vector<float> values;
    values.reserve(4 * keys);
    Eigen::Quaternionf previous = Eigen::Quaternionf::Identity();
    for (const auto& r : a.rotations) {
      Eigen::Quaternionf q = r.normalized();
      if (q.dot(previous) < 0.0f) q.coeffs() = -q.coeffs();
      previous = q;
      values.insert(values.end(), {q.x(), q.y(), q.z(), q.w()});
    }
    channel(builder.AddFloats(values, 4, 0, false), "rotation");
  }

  json gltf = {{"asset", {{"version", "2.0"}, {"generator", "mimic"}}},
               {"scene", 0},
               {"scenes", {{{"nodes", {0}}}}},
               {"nodes", {{{"name", "head"}, {"mesh", 0}}}},
               {"meshes", {std::move(gltf_mesh)}},
               {"materials", std::move(materials)}};
  if (animated) {
    gltf["animations"] = {
        {{"name", "take"}, {"samplers", std::move(samplers)}, {"channels", std::move(channels)}}};
  }
  std::vector<uint8_t>& bin = builder.bin();
  bin.resize((bin.size() + 3) / 4 * 4, 0);
  gltf["buffers"] = {{{"byteLength", bin.size()}}};
  gltf["bufferViews"] = std::move(builder.views());
  gltf["accessors"] = std::move(builder.accessors());

  std::string text = gltf.dump();
  text.resize((text.size() + 3) / 4 * 4, ' ');  // the JSON chunk is padded with spaces
  const uint64_t total = 12 + 8 + text.size() + 8 + bin.size();
  if (total > std::numeric_limits<uint32_t>::max())
    return Unsupported("glTF: " + std::to_string(total) + " bytes, over GLB's 4 GiB");
  std::vector<uint8_t> glb;
  glb.reserve(size_t(total));
  auto word = [&glb](uint64_t value) {
    for (int shift = 0; shift < 32; shift += 8) glb.push_back(uint8_t(value >> shift));
  };
  word(kGlbMagic);
  word(kGlbVersion);
  word(total);
  word(text.size());
  word(kChunkJson);
  glb.insert(glb.end(), text.begin(), text.end());
  word(bin.size());
  word(kChunkBin);
  glb.insert(glb.end(), bin.begin(), bin.end());
  return glb;
}

Status WriteGlb(const std::filesystem::path& path, const FaceMesh& mesh, const GltfAnimation& animation) {
  auto glb = EncodeGlb(mesh, animation);
  if (!glb.ok()) return Status(glb.status().code(), path.string() + ": " + glb.status().message());
  return WriteTextFile(path, std::string_view(reinterpret_cast<const char*>(glb->data()), glb->size()));
}

}  // namespace mimic::face
