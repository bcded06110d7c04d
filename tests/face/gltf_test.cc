// The GLB writer, read back: the container, the mesh and its morph targets, the animation.
#include "mimic/face/gltf.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "support/ict_head.h"
#include "support/temp_dir.h"

namespace mimic::face {
namespace {

using nlohmann::json;

struct Glb {
  json gltf;
  std::vector<uint8_t> bin;
};

uint32_t Word(std::span<const uint8_t> bytes, size_t at) {
  return uint32_t(bytes[at]) | uint32_t(bytes[at + 1]) << 8 | uint32_t(bytes[at + 2]) << 16 |
         uint32_t(bytes[at + 3]) << 24;
}

// The two chunks of a GLB, after checking the container as the spec lays it out.
Result<Glb> ParseGlb(std::span<const uint8_t> bytes) {
  if (bytes.size() < 28) return DataLoss("shorter than a header and a chunk header");
  if (Word(bytes, 0) != 0x46546C67) return DataLoss("magic is not glTF");
  if (Word(bytes, 4) != 2) return DataLoss("version is not 2");
  if (Word(bytes, 8) != bytes.size()) return DataLoss("header length is not the file's");
  const uint32_t json_length = Word(bytes, 12);
  if (Word(bytes, 16) != 0x4E4F534A) return DataLoss("first chunk is not JSON");
  if (json_length % 4 != 0) return DataLoss("JSON chunk not padded to 4 bytes");
  const size_t bin_header = 20 + size_t(json_length);
  if (bin_header + 8 > bytes.size()) return DataLoss("no BIN chunk");
  const uint32_t bin_length = Word(bytes, bin_header);
  if (Word(bytes, bin_header + 4) != 0x004E4942) return DataLoss("second chunk is not BIN");
  if (bin_length % 4 != 0) return DataLoss("BIN chunk not padded to 4 bytes");
  if (bin_header + 8 + bin_length != bytes.size()) return DataLoss("BIN chunk does not end the file");
  Glb glb;
  glb.gltf = json::parse(bytes.begin() + 20, bytes.begin() + long(bin_header), nullptr, false);
  if (glb.gltf.is_discarded()) return DataLoss("JSON chunk does not parse");
  glb.bin.assign(bytes.begin() + long(bin_header + 8), bytes.end());
  return glb;
}

int Components(const std::string& type) {
  return type == "SCALAR" ? 1 : type == "VEC2" ? 2 : type == "VEC3" ? 3 : 4;
}

template <typename T>
std::vector<T> ReadView(const Glb& glb, int view_index, size_t count) {
  const json& view = glb.gltf["bufferViews"][size_t(view_index)];
  std::vector<T> values(count);
  std::memcpy(values.data(), glb.bin.data() + view["byteOffset"].get<size_t>(), count * sizeof(T));
  return values;
}

// An accessor's values, sparse ones with their substitutions applied.
std::vector<float> ReadFloats(const Glb& glb, int index) {
  const json& accessor = glb.gltf["accessors"][size_t(index)];
  EXPECT_EQ(accessor["componentType"], 5126);
  const size_t n = accessor["count"].get<size_t>() * size_t(Components(accessor["type"]));
  std::vector<float> values(n, 0.0f);
  if (accessor.contains("bufferView")) values = ReadView<float>(glb, accessor["bufferView"], n);
  if (accessor.contains("sparse")) {
    const json& sparse = accessor["sparse"];
    const size_t count = sparse["count"], width = size_t(Components(accessor["type"]));
    const auto at = ReadView<uint32_t>(glb, sparse["indices"]["bufferView"], count);
    const auto stored = ReadView<float>(glb, sparse["values"]["bufferView"], count * width);
    for (size_t i = 0; i < count; ++i) {
      for (size_t c = 0; c < width; ++c) values[at[i] * width + c] = stored[i * width + c];
    }
  }
  return values;
}

// The accessor's declared min and max are its values' own.
void ExpectBounds(const Glb& glb, int index) {
  const json& accessor = glb.gltf["accessors"][size_t(index)];
  ASSERT_TRUE(accessor.contains("min") && accessor.contains("max")) << index;
  const std::vector<float> values = ReadFloats(glb, index);
  const size_t width = size_t(Components(accessor["type"]));
  for (size_t c = 0; c < width; ++c) {
    float lo = INFINITY, hi = -INFINITY;
    for (size_t i = c; i < values.size(); i += width) {
      lo = std::min(lo, values[i]);
      hi = std::max(hi, values[i]);
    }
    EXPECT_EQ(accessor["min"][c].get<float>(), lo) << index << " " << c;
    EXPECT_EQ(accessor["max"][c].get<float>(), hi) << index << " " << c;
  }
}

// Two parts: a 3 x 3 grid of skin whose middle vertex has a second texture coordinate in one
// triangle (a seam), and a triangle of teeth.
FaceMesh TwoPartMesh() {
  FaceMesh mesh;
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 3; ++x) {
      mesh.rest_positions_mm.emplace_back(10.0f * float(x), 10.0f * float(y), 5.0f);
      mesh.uvs.emplace_back(0.5f * float(x), 0.5f * float(y));
    }
  }
  for (uint32_t y = 0; y < 2; ++y) {
    for (uint32_t x = 0; x < 2; ++x) {
      const uint32_t a = 3 * y + x;
      mesh.triangles.push_back({a, a + 1, a + 4});
      mesh.triangles.push_back({a, a + 4, a + 3});
    }
  }
  mesh.triangle_uvs = mesh.triangles;
  mesh.uvs.emplace_back(0.9f, 0.1f);  // uv 9: vertex 4 again, across the seam
  mesh.triangle_uvs[7][0] = 9;
  for (float x : {0.0f, 4.0f, 2.0f}) mesh.rest_positions_mm.emplace_back(x, -5.0f, 8.0f);
  mesh.uvs.emplace_back(0.0f, 0.0f);
  mesh.triangles.push_back({9, 10, 11});
  mesh.triangle_uvs.push_back({10, 10, 10});
  mesh.parts = {{"face", 0, 9}, {"upper_teeth", 9, 3}};
  return mesh;
}

// Two targets over the mesh: the first moves only the middle vertex (sparse), the second every
// vertex (dense); three keys with the head turning and moving.
GltfAnimation TwoTargets(const FaceMesh& mesh) {
  GltfAnimation a;
  a.target_names = {"brow", "jaw"};
  a.targets_mm.assign(2,
                      std::vector<Eigen::Vector3f>(mesh.rest_positions_mm.size(), Eigen::Vector3f::Zero()));
  a.targets_mm[0][4] = {0.0f, 2.0f, -1.0f};
  for (size_t v = 0; v < mesh.rest_positions_mm.size(); ++v) a.targets_mm[1][v] = {0.5f, -float(v), 1.0f};
  a.times_s = {0.0f, 0.5f, 1.0f};
  a.weights = {0.0f, 0.0f, 1.0f, 0.5f, -0.25f, 1.0f};
  a.translations_mm = {Eigen::Vector3f::Zero(), {10.0f, 0.0f, 0.0f}, {20.0f, -5.0f, 1.0f}};
  const Eigen::Quaternionf turn(Eigen::AngleAxisf(0.2f, Eigen::Vector3f::UnitY()));
  // The last key is the same turn written with the other sign.
  a.rotations = {Eigen::Quaternionf::Identity(), turn, Eigen::Quaternionf(-turn.coeffs())};
  return a;
}

Glb Encode(const FaceMesh& mesh, const GltfAnimation& a) {
  auto bytes = EncodeGlb(mesh, a);
  EXPECT_TRUE(bytes.ok()) << bytes.status().ToString();
  if (!bytes.ok()) return {};
  auto glb = ParseGlb(*bytes);
  EXPECT_TRUE(glb.ok()) << glb.status().ToString();
  return glb.ok() ? std::move(*glb) : Glb{};
}

TEST(Gltf, WritesAGlbContainerWithAlignedViews) {
  const FaceMesh mesh = TwoPartMesh();
  const Glb glb = Encode(mesh, TwoTargets(mesh));
  ASSERT_FALSE(glb.gltf.is_null());
  EXPECT_EQ(glb.gltf["asset"]["version"], "2.0");
  EXPECT_EQ(glb.gltf["asset"]["generator"], "mimic");
  ASSERT_EQ(glb.gltf["buffers"].size(), 1u);
  const size_t buffer_length = glb.gltf["buffers"][0]["byteLength"];
  EXPECT_EQ(buffer_length, glb.bin.size());
  for (const json& view : glb.gltf["bufferViews"]) {
    EXPECT_EQ(view["byteOffset"].get<size_t>() % 4, 0u) << view;
    EXPECT_LE(view["byteOffset"].get<size_t>() + view["byteLength"].get<size_t>(), buffer_length) << view;
  }
  // Each accessor fills its view exactly (tightly packed, 4-byte components).
  for (const json& accessor : glb.gltf["accessors"]) {
    if (!accessor.contains("bufferView")) continue;
    const json& view = glb.gltf["bufferViews"][accessor["bufferView"].get<size_t>()];
    EXPECT_EQ(view["byteLength"].get<size_t>(),
              accessor["count"].get<size_t>() * size_t(Components(accessor["type"])) * 4u)
        << accessor;
  }
  EXPECT_EQ(glb.gltf["scenes"][0]["nodes"], json::array({0}));
  EXPECT_EQ(glb.gltf["nodes"].size(), 1u);
  EXPECT_EQ(glb.gltf["nodes"][0]["mesh"], 0);
}

TEST(Gltf, TheMeshInMetresWithSplitSeamsPartsAndTargets) {
  const FaceMesh mesh = TwoPartMesh();
  const GltfAnimation a = TwoTargets(mesh);
  const Glb glb = Encode(mesh, a);
  const json& gmesh = glb.gltf["meshes"][0];
  ASSERT_EQ(gmesh["primitives"].size(), 2u);
  const json& skin = gmesh["primitives"][0];
  const json& teeth = gmesh["primitives"][1];
  EXPECT_EQ(skin["extras"]["part"], "face");
  EXPECT_EQ(glb.gltf["materials"][skin["material"].get<size_t>()]["name"], "skin");
  EXPECT_EQ(glb.gltf["materials"][teeth["material"].get<size_t>()]["name"], "teeth");
  // Each part its own vertices: the skin's 9, the middle one twice across its seam; the teeth's 3.
  const auto count = [&](const json& index) { return glb.gltf["accessors"][index.get<size_t>()]["count"]; };
  const json& attributes = skin["attributes"];
  for (const char* name : {"POSITION", "NORMAL", "TEXCOORD_0"}) {
    EXPECT_EQ(count(attributes[name]), 10) << name;
    EXPECT_EQ(count(teeth["attributes"][name]), 3) << name;
  }
  EXPECT_EQ(count(skin["indices"]), 24);
  EXPECT_EQ(count(teeth["indices"]), 3);
  EXPECT_EQ(glb.gltf["accessors"][skin["indices"].get<size_t>()]["componentType"], 5125);
  for (const json* primitive : {&skin, &teeth}) ExpectBounds(glb, (*primitive)["attributes"]["POSITION"]);
  const std::vector<float> p = ReadFloats(glb, attributes["POSITION"]);
  EXPECT_FLOAT_EQ(p[3 * 1], 0.01f);  // vertex 1 at x = 10 mm, in metres
  EXPECT_FLOAT_EQ(glb.gltf["accessors"][teeth["attributes"]["POSITION"].get<size_t>()]["max"][2].get<float>(),
                  0.008f);
  const std::vector<float> normals = ReadFloats(glb, attributes["NORMAL"]);
  for (size_t i = 0; i < 10; ++i)
    EXPECT_NEAR(Eigen::Vector3f(normals[3 * i], normals[3 * i + 1], normals[3 * i + 2]).norm(), 1.0f, 1e-6f);
  const std::vector<float> uv = ReadFloats(glb, attributes["TEXCOORD_0"]);
  EXPECT_FLOAT_EQ(uv[2 * 3 + 1], 1.0f - 0.5f);  // vertex 3 (uv 0, 0.5): v flipped to the top-left origin

  // Targets: on every primitive, named, at weight 0 by default, bounded. The one-vertex target is
  // sparse on the skin (both copies of the seam vertex) and has no data on the teeth it leaves.
  EXPECT_EQ(gmesh["extras"]["targetNames"], json::array({"brow", "jaw"}));
  EXPECT_EQ(gmesh["weights"], json::array({0.0, 0.0}));
  ASSERT_EQ(skin["targets"].size(), 2u);
  ASSERT_EQ(teeth["targets"].size(), 2u);
  const int brow = skin["targets"][0]["POSITION"], jaw = skin["targets"][1]["POSITION"];
  const int still = teeth["targets"][0]["POSITION"];
  EXPECT_EQ(glb.gltf["accessors"][size_t(brow)]["sparse"]["count"], 2);
  EXPECT_FALSE(glb.gltf["accessors"][size_t(jaw)].contains("sparse"));
  EXPECT_FALSE(glb.gltf["accessors"][size_t(still)].contains("bufferView"));
  EXPECT_FALSE(glb.gltf["accessors"][size_t(still)].contains("sparse"));
  for (int t : {brow, jaw, still, teeth["targets"][1]["POSITION"].get<int>()}) ExpectBounds(glb, t);
  EXPECT_EQ(count(json(still)), 3);
  const std::vector<float> deltas = ReadFloats(glb, brow);
  int moved = 0;
  for (size_t i = 0; i < 10; ++i) {
    const Eigen::Vector3f d(deltas[3 * i], deltas[3 * i + 1], deltas[3 * i + 2]);
    if (d.isZero()) continue;
    ++moved;
    EXPECT_TRUE(d.isApprox(Eigen::Vector3f(0.0f, 0.002f, -0.001f)));
    EXPECT_TRUE(Eigen::Vector3f(p[3 * i], p[3 * i + 1], p[3 * i + 2])
                    .isApprox(Eigen::Vector3f(0.01f, 0.01f, 0.005f)));
  }
  EXPECT_EQ(moved, 2);
  const std::vector<float> jaw_teeth = ReadFloats(glb, teeth["targets"][1]["POSITION"]);
  EXPECT_FLOAT_EQ(jaw_teeth[3 * 2 + 1], -0.011f);  // the third tooth vertex, mesh vertex 11
}

TEST(Gltf, AnimatesTheWeightsAndTheNodeAtTheKeys) {
  const FaceMesh mesh = TwoPartMesh();
  const GltfAnimation a = TwoTargets(mesh);
  const Glb glb = Encode(mesh, a);
  ASSERT_EQ(glb.gltf["animations"].size(), 1u);
  const json& animation = glb.gltf["animations"][0];
  ASSERT_EQ(animation["samplers"].size(), 3u);
  ASSERT_EQ(animation["channels"].size(), 3u);
  const std::pair<const char*, std::pair<int, const char*>> expected[] = {
      {"weights", {6, "SCALAR"}}, {"translation", {3, "VEC3"}}, {"rotation", {3, "VEC4"}}};
  for (size_t c = 0; c < 3; ++c) {
    const json& channel = animation["channels"][c];
    EXPECT_EQ(channel["target"]["node"], 0);
    EXPECT_EQ(channel["target"]["path"], expected[c].first);
    const json& sampler = animation["samplers"][channel["sampler"].get<size_t>()];
    EXPECT_EQ(sampler["interpolation"], "LINEAR");
    const json& input = glb.gltf["accessors"][sampler["input"].get<size_t>()];
    EXPECT_EQ(input["count"], 3);
    EXPECT_EQ(input["min"][0], 0.0);
    EXPECT_EQ(input["max"][0], 1.0);
    const json& output = glb.gltf["accessors"][sampler["output"].get<size_t>()];
    EXPECT_EQ(output["count"], expected[c].second.first) << expected[c].first;
    EXPECT_EQ(output["type"], expected[c].second.second) << expected[c].first;
  }
  const auto output = [&](size_t c) {
    return ReadFloats(glb, animation["samplers"][c]["output"].get<int>());
  };
  EXPECT_EQ(output(0), a.weights);
  EXPECT_FLOAT_EQ(output(1)[6], 0.02f);  // 20 mm
  EXPECT_FLOAT_EQ(output(1)[7], -0.005f);
  // The last key, written with the other sign, is kept on its neighbour's side.
  const std::vector<float> q = output(2);
  for (size_t i = 0; i < 4; ++i) EXPECT_FLOAT_EQ(q[8 + i], q[4 + i]);
  EXPECT_GT(q[4 + 1], 0.0f);
}

TEST(Gltf, WithoutTargetsOrMotionThereIsNoAnimation) {
  const FaceMesh mesh = TwoPartMesh();
  GltfAnimation still;
  still.times_s = {0.0f};
  const Glb glb = Encode(mesh, still);
  EXPECT_FALSE(glb.gltf.contains("animations"));
  // Per part: positions, normals, texture coordinates and indices; no key times.
  EXPECT_EQ(glb.gltf["accessors"].size(), 2u * 4u);
  EXPECT_FALSE(glb.gltf["meshes"][0]["primitives"][0].contains("targets"));
}

TEST(Gltf, TheShippedHeadWithEveryPart) {
  const FaceMesh& mesh = testing::ShippedIctHead();
  GltfAnimation a;
  a.targets_mm.assign(1,
                      std::vector<Eigen::Vector3f>(mesh.rest_positions_mm.size(), Eigen::Vector3f::Zero()));
  for (uint32_t v = 0; v < 2000; ++v) a.targets_mm[0][v] = {0.0f, 1.0f, 0.0f};
  a.times_s = {0.0f, 1.0f / 120.0f};
  a.weights = {0.0f, 1.0f};
  const Glb glb = Encode(mesh, a);
  const json& primitives = glb.gltf["meshes"][0]["primitives"];
  ASSERT_EQ(primitives.size(), mesh.parts.size());
  size_t corners = 0, vertices = 0;
  for (size_t p = 0; p < primitives.size(); ++p) {
    EXPECT_EQ(primitives[p]["extras"]["part"], mesh.parts[p].name);
    corners += glb.gltf["accessors"][primitives[p]["indices"].get<size_t>()]["count"].get<size_t>();
    vertices +=
        glb.gltf["accessors"][primitives[p]["attributes"]["POSITION"].get<size_t>()]["count"].get<size_t>();
  }
  EXPECT_EQ(corners, 3 * mesh.triangles.size());
  // Unused vertices dropped, seams split: about one vertex a texture coordinate, and again the
  // vertices of the triangles that cross between the skin's parts (one surface in four ranges).
  EXPECT_GE(vertices, mesh.rest_positions_mm.size() - 100);
  EXPECT_LE(vertices, mesh.uvs.size() + 600);
  // The target moves the first 2000 vertices, all on the face (part 0): sparse there, not stored on
  // the parts it leaves.
  const json& target = glb.gltf["accessors"][primitives[0]["targets"][0]["POSITION"].get<size_t>()];
  EXPECT_TRUE(target.contains("sparse"));
  EXPECT_EQ(target["max"][1], 0.001f);
  EXPECT_EQ(target["min"][1], 0.0);
  EXPECT_FALSE(
      glb.gltf["accessors"][primitives[5]["targets"][0]["POSITION"].get<size_t>()].contains("bufferView"));
  EXPECT_EQ(glb.gltf["meshes"][0]["extras"]["targetNames"], json::array({"target_0"}));
}

TEST(Gltf, ErrorsNameWhatIsWrong) {
  const FaceMesh mesh = TwoPartMesh();
  const GltfAnimation good = TwoTargets(mesh);
  auto error = [&](void (*change)(GltfAnimation*)) {
    GltfAnimation a = good;
    change(&a);
    return EncodeGlb(mesh, a).status().message();
  };
  EXPECT_NE(error([](GltfAnimation* a) { a->times_s.clear(); }).find("no frames"), std::string::npos);
  EXPECT_NE(error([](GltfAnimation* a) { a->weights.pop_back(); }).find("5 weights for 3 keys of 2 targets"),
            std::string::npos);
  EXPECT_NE(error([](GltfAnimation* a) {
              a->targets_mm[1].pop_back();
            }).find("target 1 has 11 deltas for a mesh of 12 vertices"),
            std::string::npos);
  EXPECT_NE(error([](GltfAnimation* a) { a->target_names.pop_back(); }).find("1 target names for 2 targets"),
            std::string::npos);
  EXPECT_NE(error([](GltfAnimation* a) { a->times_s[2] = 0.5f; }).find("times_s[2]"), std::string::npos);
  EXPECT_NE(error([](GltfAnimation* a) { a->rotations.pop_back(); }).find("2 rotations for 3 keys"),
            std::string::npos);
  EXPECT_NE(error([](GltfAnimation* a) { a->weights[3] = NAN; }).find("weights[3] is not finite"),
            std::string::npos);
  FaceMesh broken = mesh;
  broken.triangles[2][1] = 99;
  EXPECT_NE(EncodeGlb(broken, good).status().message().find("triangle 2 uses vertex 99"), std::string::npos);

  mimic::testing::TempDir dir;
  const auto path = dir / "head.glb";
  GltfAnimation empty = good;
  empty.times_s.clear();
  const Status written = WriteGlb(path, mesh, empty);
  EXPECT_EQ(written.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(written.message().find(path.string() + ": glTF: no frames"), std::string::npos)
      << written.message();
  EXPECT_FALSE(std::filesystem::exists(path));
  ASSERT_TRUE(WriteGlb(path, mesh, good).ok());
  EXPECT_EQ(std::filesystem::file_size(path), EncodeGlb(mesh, good)->size());
  EXPECT_EQ(WriteGlb(dir / "absent" / "head.glb", mesh, good).code(), StatusCode::kIoError);
}

}  // namespace
}  // namespace mimic::face
