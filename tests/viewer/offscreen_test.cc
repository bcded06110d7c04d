// Renders through EGL surfaceless. Without a usable EGL the tests skip with its error, unless
// MIMIC_REQUIRE_GL is set (CI machines that have Mesa), where that is a failure.
#include "mimic/viewer/offscreen.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "mimic/face/face_mesh.h"
#include "support/ict_head.h"

namespace mimic::viewer {
namespace {

bool IsBackground(const uint8_t* p) {
  return std::abs(p[0] - p[1]) <= 2 && std::abs(p[1] - p[2]) <= 2 && p[0] < 70;
}

bool IsYellowish(const uint8_t* p) { return p[0] > 150 && p[1] > 110 && p[2] + 70 < p[1]; }

bool IsCyan(const uint8_t* p) { return p[2] > p[0] + 60 && p[1] > p[0] + 60; }

// Skin is never bluer than green: magenta is the captured dots'.
bool IsMagenta(const uint8_t* p) { return p[0] > p[1] + 60 && p[2] > p[1] + 40; }

// Pale green, even where a line covers only part of a pixel.
bool IsLineGreen(const uint8_t* p) { return p[1] > p[0] + 30 && p[1] > p[2] + 30; }

// A line one pixel wide may cover the pixels either side of where its centre projects.
bool LineNear(const Image& image, const Eigen::Vector2f& px) {
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      if (IsLineGreen(image.Pixel(int(px.x()) + dx, int(px.y()) + dy))) return true;
    }
  }
  return false;
}

std::string Rgb(const uint8_t* p) {
  return "(" + std::to_string(p[0]) + ", " + std::to_string(p[1]) + ", " + std::to_string(p[2]) + ")";
}

// Tests that set MIMIC_VIEWER_DUMP_DIR get their images there, to look at.
void Dump(const Image& image, const std::string& name) {
  if (const char* dir = std::getenv("MIMIC_VIEWER_DUMP_DIR")) {
    ASSERT_TRUE(WritePng(std::filesystem::path(dir) / (name + ".png"), image).ok());
  }
}

class OffscreenTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto context = OffscreenContext::Create(kWidth, kHeight);
    if (!context.ok()) {
      if (std::getenv("MIMIC_REQUIRE_GL") != nullptr) FAIL() << context.status().ToString();
      GTEST_SKIP() << context.status().ToString();
    }
    context_ = std::move(*context);
  }

  static constexpr int kWidth = 320;
  static constexpr int kHeight = 240;
  std::unique_ptr<OffscreenContext> context_;
};

// Quads facing +Z at z = `z`, each its own part.
face::FaceMesh Quads(const std::vector<std::pair<std::string, float>>& parts, float half_mm) {
  face::FaceMesh mesh;
  for (const auto& [name, z] : parts) {
    const auto first = uint32_t(mesh.rest_positions_mm.size());
    for (const auto& [x, y] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
      mesh.rest_positions_mm.emplace_back(x * half_mm, y * half_mm, z);
    }
    mesh.triangles.push_back({first, first + 1, first + 2});
    mesh.triangles.push_back({first, first + 2, first + 3});
    mesh.parts.push_back({name, first, 4});
  }
  return mesh;
}

Image Render(OffscreenContext& context, const face::FaceMesh& mesh, const FaceFrame& frame, View view) {
  auto renderer = FaceRenderer::Create(mesh);
  EXPECT_TRUE(renderer.ok()) << renderer.status().ToString();
  if (!renderer.ok()) return {};
  auto camera =
      Camera::Framing(BoundsOf(frame.positions_mm), view, float(context.width()) / float(context.height()));
  EXPECT_TRUE(camera.ok());
  (*renderer)->Draw(frame, *camera, context.width(), context.height());
  return context.ReadPixels();
}

TEST_F(OffscreenTest, ContextIsMultisampledGl33Core) {
  EXPECT_EQ(context_->width(), kWidth);
  EXPECT_EQ(context_->height(), kHeight);
  EXPECT_EQ(context_->samples(), 4) << "llvmpipe offers 4x MSAA";
}

TEST_F(OffscreenTest, QuadInFrontOfTheCameraIsLitSkinOnTheBackground) {
  const face::FaceMesh mesh = Quads({{"face", 0.0f}}, 50.0f);
  const std::vector<Eigen::Vector3f> normals(4, Eigen::Vector3f::UnitZ());
  const FaceFrame frame{.positions_mm = mesh.rest_positions_mm, .normals = normals};
  const Image image = Render(*context_, mesh, frame, View::kFront);
  ASSERT_EQ(image.rgba.size(), size_t(kWidth * kHeight * 4));
  Dump(image, "quad");
  const uint8_t* centre = image.Pixel(kWidth / 2, kHeight / 2);
  EXPECT_GT(centre[0], 150) << Rgb(centre);
  EXPECT_GT(centre[0], centre[1] + 15) << "warm: " << Rgb(centre);
  EXPECT_GT(centre[1], centre[2]) << Rgb(centre);
  EXPECT_EQ(centre[3], 255);
  for (const auto& [x, y] : {std::pair{0, 0}, {kWidth - 1, 0}, {0, kHeight - 1}, {kWidth - 1, kHeight - 1}}) {
    EXPECT_TRUE(IsBackground(image.Pixel(x, y))) << x << "," << y << " " << Rgb(image.Pixel(x, y));
  }
  // The gradient runs darker towards the bottom, with the top row first.
  EXPECT_GT(image.Pixel(0, 0)[0], image.Pixel(0, kHeight - 1)[0]);
}

TEST_F(OffscreenTest, PartsAreShadedByNameAndRenderHelpersAreSkipped) {
  // Nearest first along +Z: a helper that must not show, then teeth, then an unknown part as skin.
  const face::FaceMesh mesh =
      Quads({{"lacrimal_fluid_l", 20.0f}, {"upper_teeth", 10.0f}, {"brow", 0.0f}}, 50.0f);
  const std::vector<Eigen::Vector3f> normals(12, Eigen::Vector3f::UnitZ());
  const FaceFrame frame{.positions_mm = mesh.rest_positions_mm, .normals = normals};
  const uint8_t* p = nullptr;
  const Image teeth = Render(*context_, mesh, frame, View::kFront);
  p = teeth.Pixel(kWidth / 2, kHeight / 2);
  EXPECT_GT(p[2], 170) << "off-white teeth, not the helper or skin: " << Rgb(p);
  EXPECT_LT(std::abs(p[0] - p[2]), 40) << Rgb(p);

  const face::FaceMesh unknown = Quads({{"brow", 0.0f}}, 50.0f);
  const Image skin =
      Render(*context_,
             unknown,
             {.positions_mm = unknown.rest_positions_mm, .normals = std::span(normals).first(4)},
             View::kFront);
  p = skin.Pixel(kWidth / 2, kHeight / 2);
  EXPECT_GT(p[0], p[2] + 40) << "an unknown part is skin: " << Rgb(p);
}

TEST_F(OffscreenTest, RejectsATrianglePastTheVertices) {
  face::FaceMesh mesh = Quads({{"face", 0.0f}}, 10.0f);
  mesh.triangles.push_back({0, 1, 4});
  auto renderer = FaceRenderer::Create(mesh);
  ASSERT_FALSE(renderer.ok());
  EXPECT_THAT(renderer.status().message(), ::testing::HasSubstr("triangle 2"));
}

TEST(Offscreen, RejectsABadSize) { EXPECT_FALSE(OffscreenContext::Create(0, 10).ok()); }

TEST(Offscreen, RendererNeedsACurrentContext) {
  auto renderer = FaceRenderer::Create(Quads({{"face", 0.0f}}, 10.0f));
  ASSERT_FALSE(renderer.ok());
  EXPECT_EQ(renderer.status().code(), StatusCode::kFailedPrecondition);
}

class IctHeadRenderTest : public OffscreenTest {
 protected:
  void SetUp() override {
    OffscreenTest::SetUp();
    if (IsSkipped() || HasFatalFailure()) return;
    face::ComputeVertexNormals(mesh_.rest_positions_mm, mesh_.triangles, &normals_);
    auto renderer = FaceRenderer::Create(mesh_);
    ASSERT_TRUE(renderer.ok()) << renderer.status().ToString();
    renderer_ = std::move(*renderer);
  }

  Image Draw(const FaceFrame& frame, View view) {
    auto camera = Camera::Framing(BoundsOf(mesh_.rest_positions_mm), view, float(kWidth) / float(kHeight));
    EXPECT_TRUE(camera.ok());
    camera_ = *camera;
    renderer_->Draw(frame, camera_, kWidth, kHeight);
    return context_->ReadPixels();
  }

  FaceFrame RestFrame() const { return {.positions_mm = mesh_.rest_positions_mm, .normals = normals_}; }

  // Marker-like points on the face that front view sees: the nose tip, then a cheek vertex on
  // the subject's right and one on the left.
  std::vector<Eigen::Vector3f> FrontMarkers() const {
    const face::MeshPart& face_part = *mesh_.FindPart("face");
    uint32_t nose = face_part.first_vertex;
    for (uint32_t v = face_part.first_vertex; v < face_part.first_vertex + face_part.vertex_count; ++v) {
      if (mesh_.rest_positions_mm[v].z() > mesh_.rest_positions_mm[nose].z()) nose = v;
    }
    const Eigen::Vector3f tip = mesh_.rest_positions_mm[nose];
    std::vector<Eigen::Vector3f> markers = {tip};
    for (const float side : {-1.0f, 1.0f}) {
      // The face vertex nearest a point 45 mm out from the nose, towards each cheek.
      const Eigen::Vector3f target = tip + Eigen::Vector3f(side * 45.0f, 0.0f, -30.0f);
      uint32_t best = face_part.first_vertex;
      for (uint32_t v = face_part.first_vertex; v < face_part.first_vertex + face_part.vertex_count; ++v) {
        if ((mesh_.rest_positions_mm[v] - target).squaredNorm() <
            (mesh_.rest_positions_mm[best] - target).squaredNorm()) {
          best = v;
        }
      }
      markers.push_back(mesh_.rest_positions_mm[best]);
    }
    return markers;
  }

  const uint8_t* PixelAt(const Image& image, const Eigen::Vector3f& point_mm) const {
    const Eigen::Vector2f px = camera_.ProjectToPixel(point_mm, kWidth, kHeight);
    return image.Pixel(int(px.x()), int(px.y()));
  }

  const face::FaceMesh& mesh_ = mimic::testing::ShippedIctHead();
  std::vector<Eigen::Vector3f> normals_;
  std::unique_ptr<FaceRenderer> renderer_;
  Camera camera_;
};

TEST_F(IctHeadRenderTest, FrontViewCoversTheCentreAndIsSymmetric) {
  const Image image = Draw(RestFrame(), View::kFront);
  Dump(image, "ict-front");
  EXPECT_FALSE(IsBackground(image.Pixel(kWidth / 2, kHeight / 2)));
  int left = 0;
  int right = 0;
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      if (!IsBackground(image.Pixel(x, y))) ++(x < kWidth / 2 ? left : right);
    }
  }
  EXPECT_GT(left + right, kWidth * kHeight / 5) << "the head fills a good part of the frame";
  EXPECT_NEAR(double(left) / double(right), 1.0, 0.05);
}

TEST_F(IctHeadRenderTest, MarkersShowWhereTheyProject) {
  const std::vector<Eigen::Vector3f> markers = FrontMarkers();
  FaceFrame frame = RestFrame();
  frame.markers_mm = markers;
  const Image image = Draw(frame, View::kFront);
  Dump(image, "ict-markers");
  for (const auto& m : markers) {
    const uint8_t* p = PixelAt(image, m);
    EXPECT_TRUE(IsCyan(p)) << "cyan dot at " << m.transpose() << ": " << Rgb(p);
  }
}

TEST_F(IctHeadRenderTest, CapturedMarkersAreMagentaAndUnderTheMarkers) {
  const std::vector<Eigen::Vector3f> captured = FrontMarkers();
  FaceFrame frame = RestFrame();
  frame.captured_markers_mm = captured;
  frame.markers_mm = std::span(captured).first(1);  // a marker right on the nose tip's captured one
  const Image image = Draw(frame, View::kFront);
  Dump(image, "ict-captured-markers");
  EXPECT_TRUE(IsCyan(PixelAt(image, captured[0]))) << Rgb(PixelAt(image, captured[0]));
  for (const auto& m : std::span(captured).subspan(1)) {
    const uint8_t* p = PixelAt(image, m);
    EXPECT_TRUE(IsMagenta(p)) << "magenta dot at " << m.transpose() << ": " << Rgb(p);
  }
}

TEST_F(IctHeadRenderTest, WithoutPositionsOnlyTheDotsAreDrawn) {
  const std::vector<Eigen::Vector3f> captured = FrontMarkers();
  const FaceFrame frame{.captured_markers_mm = std::span(captured).first(1)};
  const Image image = Draw(frame, View::kFront);
  EXPECT_TRUE(IsMagenta(PixelAt(image, captured[0]))) << Rgb(PixelAt(image, captured[0]));
  for (const auto& m : std::span(captured).subspan(1)) {
    EXPECT_TRUE(IsBackground(PixelAt(image, m))) << "no cheek: " << Rgb(PixelAt(image, m));
  }
}

TEST_F(IctHeadRenderTest, HighlightedMuscleTurnsTheSkinAboveItYellow) {
  // A stand-in muscle: the cheek's triangles pushed 4 mm under the skin.
  const face::MeshPart& face_part = *mesh_.FindPart("face");
  std::vector<Eigen::Vector3f> sunk(mesh_.rest_positions_mm.size());
  for (size_t v = 0; v < sunk.size(); ++v) sunk[v] = mesh_.rest_positions_mm[v] - normals_[v] * 4.0f;
  const Eigen::Vector3f cheek(-45.0f, 0.0f, 0.0f);
  std::vector<std::array<uint32_t, 3>> patch;
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();
  for (const auto& t : mesh_.triangles) {
    const Eigen::Vector3f& p = mesh_.rest_positions_mm[t[0]];
    if (face_part.Contains(t[0]) && normals_[t[0]].z() > 0.5f &&
        (p.head<2>() - cheek.head<2>()).norm() < 15.0f) {
      patch.push_back(t);
      centre += p;
    }
  }
  ASSERT_GT(patch.size(), 20u);
  centre /= float(patch.size());

  FaceFrame frame = RestFrame();
  frame.muscles.push_back({.positions_mm = sunk, .triangles = patch, .highlighted = true});
  const Image highlighted = Draw(frame, View::kFront);
  Dump(highlighted, "ict-muscle");
  const Eigen::Vector2f px = camera_.ProjectToPixel(centre, kWidth, kHeight);
  const uint8_t* p = highlighted.Pixel(int(px.x()), int(px.y()));
  EXPECT_TRUE(IsYellowish(p)) << Rgb(p);

  frame.muscles.back().highlighted = false;
  const Image pale = Draw(frame, View::kFront);
  EXPECT_FALSE(IsYellowish(pale.Pixel(int(px.x()), int(px.y()))))
      << Rgb(pale.Pixel(int(px.x()), int(px.y())));
  const Image bare = Draw(RestFrame(), View::kFront);
  EXPECT_NE(Rgb(pale.Pixel(int(px.x()), int(px.y()))), Rgb(bare.Pixel(int(px.x()), int(px.y()))))
      << "a pale muscle still shows";
}

TEST_F(IctHeadRenderTest, OtherViewsShowTheHead) {
  for (View v : {View::kSide, View::kThreeQuarter}) {
    const Image image = Draw(RestFrame(), v);
    Dump(image, "ict-" + std::string(ViewName(v)));
    EXPECT_FALSE(IsBackground(image.Pixel(kWidth / 2, kHeight / 2))) << ViewName(v);
  }
}

TEST_F(IctHeadRenderTest, LinesWithoutAHeadShowWhereTheyProject) {
  const Eigen::Vector3f c = BoundsOf(mesh_.rest_positions_mm).center();
  const std::vector<std::array<Eigen::Vector3f, 2>> lines = {
      {c + Eigen::Vector3f(-60, 0, 0), c + Eigen::Vector3f(60, 0, 0)},
      {c + Eigen::Vector3f(-40, -40, 20), c + Eigen::Vector3f(40, 40, 20)}};
  const Image image = Draw({.lines_mm = lines}, View::kThreeQuarter);
  Dump(image, "lines");
  for (const auto& [a, b] : lines) {
    for (const float t : {0.2f, 0.5f, 0.8f}) {
      const Eigen::Vector3f p = a + (b - a) * t;
      EXPECT_TRUE(LineNear(image, camera_.ProjectToPixel(p, kWidth, kHeight))) << p.transpose();
    }
  }
  const uint8_t* off = PixelAt(image, c + Eigen::Vector3f(0, 40, 0));
  EXPECT_TRUE(IsBackground(off)) << Rgb(off);
}

TEST_F(IctHeadRenderTest, LinesOnTheSkinShowAndThoseBehindItShowFaintly) {
  const Eigen::Vector3f cheek = FrontMarkers()[1];
  const face::MeshPart& face_part = *mesh_.FindPart("face");
  Eigen::Vector3f above = cheek;
  for (uint32_t v = face_part.first_vertex; v < face_part.first_vertex + face_part.vertex_count; ++v) {
    const Eigen::Vector3f target = cheek + Eigen::Vector3f(0, 16, 0);
    if ((mesh_.rest_positions_mm[v] - target).squaredNorm() < (above - target).squaredNorm()) {
      above = mesh_.rest_positions_mm[v];
    }
  }
  const Eigen::AlignedBox3f box = BoundsOf(mesh_.rest_positions_mm);
  const Eigen::Vector3f back(box.center().x(), box.center().y(), box.min().z() + 10.0f);
  const std::vector<std::array<Eigen::Vector3f, 2>> lines = {
      {cheek, above}, {back - Eigen::Vector3f(30, 0, 0), back + Eigen::Vector3f(30, 0, 0)}};
  FaceFrame frame = RestFrame();
  frame.lines_mm = lines;
  const Image image = Draw(frame, View::kFront);
  Dump(image, "ict-lines");
  EXPECT_TRUE(LineNear(image, camera_.ProjectToPixel((cheek + above) / 2.0f, kWidth, kHeight)));

  const Image bare = Draw(RestFrame(), View::kFront);
  const uint8_t* hidden = PixelAt(image, back);
  const uint8_t* skin = PixelAt(bare, back);
  EXPECT_FALSE(IsLineGreen(hidden)) << Rgb(hidden);
  EXPECT_GT(hidden[1] - hidden[0], skin[1] - skin[0] + 5)
      << "greener than the bare skin: " << Rgb(hidden) << " against " << Rgb(skin);
}

TEST(RenderFace, RendersOneImageInAFreshContext) {
  const face::FaceMesh& mesh = mimic::testing::ShippedIctHead();
  std::vector<Eigen::Vector3f> normals;
  face::ComputeVertexNormals(mesh.rest_positions_mm, mesh.triangles, &normals);
  auto image = RenderFace(
      mesh, {.positions_mm = mesh.rest_positions_mm, .normals = normals}, View::kThreeQuarter, 160, 120);
  if (!image.ok() && std::getenv("MIMIC_REQUIRE_GL") == nullptr) GTEST_SKIP() << image.status().ToString();
  ASSERT_TRUE(image.ok()) << image.status().ToString();
  EXPECT_EQ(image->width, 160);
  EXPECT_FALSE(IsBackground(image->Pixel(80, 60)));
}

}  // namespace
}  // namespace mimic::viewer
