#include "mimic/face/obj_mesh.h"

#include <gtest/gtest.h>

#include "support/test_data.h"

namespace mimic::face {
namespace {

TEST(ParseObj, TriangulatesPolygonsAndKeepsMaterials) {
  auto mesh = ReadObj(mimic::testing::TestDataDir() / "obj" / "quad_and_triangle.obj");
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_EQ(mesh->positions.size(), 5u);
  EXPECT_EQ(mesh->uvs.size(), 4u);
  EXPECT_EQ(mesh->polygon_count, 2u);
  ASSERT_EQ(mesh->triangles.size(), 3u);
  EXPECT_EQ(mesh->triangles[0], (std::array<uint32_t, 3>{0, 1, 2}));
  EXPECT_EQ(mesh->triangles[1], (std::array<uint32_t, 3>{0, 2, 3}));
  EXPECT_EQ(mesh->triangles[2], (std::array<uint32_t, 3>{0, 4, 1})) << "-1 is the last vertex so far";
  ASSERT_EQ(mesh->triangle_uvs.size(), 3u);
  EXPECT_EQ(mesh->triangle_uvs[1], (std::array<uint32_t, 3>{0, 2, 3}));
  EXPECT_EQ(mesh->materials, (std::vector<std::string>{"skin", "teeth"}));
  EXPECT_EQ(mesh->triangle_materials, (std::vector<uint16_t>{0, 0, 1}));
}

TEST(ParseObj, ErrorsNameTheSourceAndLine) {
  struct Case {
    const char* text;
    const char* expected;
  };
  const Case cases[] = {
      {"v 0 0 0\nv 1 0\n", "bad.obj:2: vertex needs three finite coordinates"},
      {"v 0 0 nan\n", "bad.obj:1: vertex"},
      {"v 0 0 1e999\n", "bad.obj:1: vertex"},
      {"v 0 0 0\nv 1 0 0\nf 1 2\n", "bad.obj:3: face has fewer than three corners"},
      {"v 0 0 0\nf 1 2 3\n", "bad.obj:2: face corner '2' names no vertex"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 0\n", "bad.obj:4: face corner '0'"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 -4\n", "bad.obj:4: face corner '-4'"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1/1 2/1 3/1\n",
       "bad.obj:4: face corner '1/1' names no texture coordinate"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 x\n", "bad.obj:4: face corner 'x'"},
      {"usemtl\n", "bad.obj:1: usemtl without a material name"},
  };
  for (const Case& c : cases) {
    auto mesh = ParseObj(c.text, "bad.obj");
    ASSERT_FALSE(mesh.ok()) << c.text;
    EXPECT_EQ(mesh.status().code(), StatusCode::kDataLoss);
    EXPECT_NE(mesh.status().message().find(c.expected), std::string::npos) << mesh.status().message();
  }
}

TEST(ParseObj, AcceptsWindowsLineEndsAndMissingMaterials) {
  auto mesh = ParseObj("v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n", "crlf.obj");
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_EQ(mesh->triangles.size(), 1u);
  EXPECT_EQ(mesh->materials, (std::vector<std::string>{"default"}));
  EXPECT_TRUE(mesh->triangle_uvs.empty());
}

TEST(ReadObj, MissingFileIsNotFound) {
  auto mesh = ReadObj("/nonexistent/head.obj");
  EXPECT_EQ(mesh.status().code(), StatusCode::kNotFound);
  EXPECT_NE(mesh.status().message().find("/nonexistent/head.obj"), std::string::npos);
}

}  // namespace
}  // namespace mimic::face
