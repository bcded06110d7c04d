// Pictures of retargeting, for a face driven from a short simulated take. Without a usable EGL the
// tests skip with its error, unless MIMIC_REQUIRE_GL is set.
#include "retarget_render.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include "support/ict_rig.h"
#include "support/retarget_fixtures.h"
#include "support/simulated_takes.h"

namespace mimic::app {
namespace {

bool IsMagenta(const uint8_t* p) { return p[0] > p[1] + 60 && p[2] > p[1] + 40; }
bool IsCyan(const uint8_t* p) { return p[2] > p[0] + 60 && p[1] > p[0] + 60; }
bool IsYellowish(const uint8_t* p) { return p[0] > 150 && p[1] > 110 && p[2] + 70 < p[1]; }
bool IsBackground(const uint8_t* p) {
  return std::abs(p[0] - p[1]) <= 2 && std::abs(p[1] - p[2]) <= 2 && p[0] < 70;
}

// Tests that set MIMIC_VIEWER_DUMP_DIR get their images there, to look at.
void Dump(const viewer::Image& image, const std::string& name) {
  if (const char* dir = std::getenv("MIMIC_VIEWER_DUMP_DIR")) {
    ASSERT_TRUE(viewer::WritePng(std::filesystem::path(dir) / (name + ".png"), image).ok());
  }
}

// Whether a pixel within `radius` of `centre` passes `test`.
bool AnyNear(const viewer::Image& image,
             const Eigen::Vector2f& centre,
             int radius,
             const std::function<bool(const uint8_t*)>& test) {
  for (int y = int(centre.y()) - radius; y <= int(centre.y()) + radius; ++y) {
    for (int x = int(centre.x()) - radius; x <= int(centre.x()) + radius; ++x) {
      if (x >= 0 && y >= 0 && x < image.width && y < image.height && test(image.Pixel(x, y))) return true;
    }
  }
  return false;
}

int Count(const viewer::Image& image, const std::function<bool(const uint8_t*)>& test) {
  int n = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) n += test(image.Pixel(x, y)) ? 1 : 0;
  }
  return n;
}

viewer::Image Crop(const viewer::Image& image, int left, int top, int width, int height) {
  viewer::Image out{width, height, std::vector<uint8_t>(size_t(width) * size_t(height) * 4)};
  for (int y = 0; y < height; ++y) {
    std::copy_n(image.Pixel(left, top + y), size_t(width) * 4, &out.rgba[size_t(y) * size_t(width) * 4]);
  }
  return out;
}

double MeanAbsoluteDifference(const viewer::Image& a, const viewer::Image& b) {
  double sum = 0.0;
  for (size_t i = 0; i < a.rgba.size(); ++i) sum += std::abs(int(a.rgba[i]) - int(b.rgba[i]));
  return sum / double(a.rgba.size());
}

// A 2 s take driven to its end; the tests look at its neutral first frame and at the frame whose
// face markers moved furthest from neutral.
class RetargetRenderTest : public ::testing::Test {
 protected:
  struct Driven {
    retarget::DrivenFrame frame;
    std::vector<Eigen::Vector3f> captured_model_mm;
  };

  static void SetUpTestSuite() {
    const SimulatedCapture take = mimic::testing::Simulate(2.0, 3, FaultLevel::kNone);
    auto retargeter = retarget::Retargeter::Create(mimic::testing::ShippedIctRig(),
                                                   mimic::testing::ShippedLayoutMarkerSet(),
                                                   take.marker_template,
                                                   retarget::RetargetOptions{});
    ASSERT_TRUE(retargeter.ok()) << retargeter.status().ToString();
    retargeter_ = retargeter->release();
    const auto& markers = retargeter_->marker_template().markers;
    std::vector<Eigen::Vector3d> points(markers.size());
    std::vector<uint8_t> valid(markers.size());
    Driven now, most_moved;
    double most_motion = -1.0;
    for (int64_t f = 0; f < take.truth.frame_count(); ++f) {
      for (size_t m = 0; m < markers.size(); ++m) {
        points[m] = take.truth.At(f, m).position_mm;
        valid[m] = take.truth.At(f, m).valid ? 1 : 0;
      }
      retargeter_->Drive(points, valid, &now.frame);
      CapturedToModel(*retargeter_, now.frame, points, valid, &now.captured_model_mm);
      double motion = 0.0;
      for (size_t m = 0; m < markers.size(); ++m) {
        if (markers[m].role == tracking::MarkerRole::kFace) {
          motion += (now.captured_model_mm[m] - retargeter_->neutral_markers_mm()[m]).norm();
        }
      }
      if (f == 0) neutral_ = new Driven(now);
      if (motion > most_motion) {
        most_motion = motion;
        most_moved = now;
      }
    }
    moved_ = new Driven(std::move(most_moved));
  }

  void SetUp() override {
    if (retargeter_ == nullptr) GTEST_FAIL() << "no retargeter";
  }

  static inline retarget::Retargeter* retargeter_ = nullptr;
  static inline Driven* neutral_ = nullptr;
  static inline Driven* moved_ = nullptr;
};

TEST_F(RetargetRenderTest, CapturedMarkersOfTheReferenceFrameAreTheNeutralMarkers) {
  ASSERT_EQ(neutral_->captured_model_mm.size(), retargeter_->neutral_markers_mm().size());
  for (size_t m = 0; m < neutral_->captured_model_mm.size(); ++m) {
    EXPECT_LT((neutral_->captured_model_mm[m] - retargeter_->neutral_markers_mm()[m]).norm(), 1.0f)
        << retargeter_->marker_template().markers[m].label;
  }
}

TEST_F(RetargetRenderTest, VideoFrameShowsBothViewsWithTheirMarkers) {
  constexpr int kWidth = 1280, kHeight = 480;
  EXPECT_FALSE(RetargetVideoRenderer::Create(*retargeter_, kWidth + 1, kHeight).ok()) << "odd width";
  auto renderer = RetargetVideoRenderer::Create(*retargeter_, kWidth, kHeight);
  if (!renderer.ok() && std::getenv("MIMIC_REQUIRE_GL") == nullptr) {
    GTEST_SKIP() << renderer.status().ToString();
  }
  ASSERT_TRUE(renderer.ok()) << renderer.status().ToString();
  RetargetVideoRenderer& r = **renderer;

  const viewer::Image neutral = r.Render(neutral_->frame, neutral_->captured_model_mm);
  const viewer::Image& moved = r.Render(moved_->frame, moved_->captured_model_mm);
  Dump(moved, "retarget-video");
  ASSERT_EQ(moved.width, kWidth);
  ASSERT_EQ(moved.height, kHeight);
  ASSERT_EQ(moved.rgba.size(), size_t(kWidth) * kHeight * 4);
  EXPECT_EQ(&r.Render(moved_->frame, moved_->captured_model_mm), &moved) << "one image, reused";
  EXPECT_GT(MeanAbsoluteDifference(neutral, moved), 0.05) << "the face moved";

  // Every face marker shows in front, magenta where captured (if only as the ring around a virtual
  // marker's dot) and cyan where virtual; in the side view, those on the camera's side of the face.
  const auto& markers = retargeter_->marker_template().markers;
  const int panel = kWidth / 2;
  int face = 0, captured_front = 0, virtual_front = 0, near_side = 0, captured_side = 0;
  for (size_t m = 0; m < markers.size(); ++m) {
    if (markers[m].role != tracking::MarkerRole::kFace) continue;
    ++face;
    const Eigen::Vector3f& captured = moved_->captured_model_mm[m];
    captured_front += AnyNear(moved, r.camera(0).ProjectToPixel(captured, panel, kHeight), 4, IsMagenta);
    const Eigen::Vector3f& virtual_mm = moved_->frame.virtual_markers_mm[m];
    if (virtual_mm.allFinite()) {
      virtual_front += AnyNear(moved, r.camera(0).ProjectToPixel(virtual_mm, panel, kHeight), 2, IsCyan);
    }
    if (captured.x() < -20.0f) {  // the subject's right, which the side view faces
      ++near_side;
      const Eigen::Vector2f px =
          r.camera(1).ProjectToPixel(captured, panel, kHeight) + Eigen::Vector2f(float(panel), 0.0f);
      captured_side += AnyNear(moved, px, 4, IsMagenta);
    }
  }
  ASSERT_GT(face, 50);
  EXPECT_GE(captured_front, face * 9 / 10) << "of " << face;
  EXPECT_GE(virtual_front, face * 9 / 10) << "of " << face;
  ASSERT_GT(near_side, 10);
  EXPECT_GE(captured_side, near_side * 8 / 10) << "of " << near_side;
}

TEST_F(RetargetRenderTest, FigureShowsTheStepsFromMarkersToSkin) {
  constexpr int kPanel = 240;
  auto figure = RenderRetargetFigure(*retargeter_, moved_->frame, moved_->captured_model_mm, kPanel);
  if (!figure.ok() && std::getenv("MIMIC_REQUIRE_GL") == nullptr) GTEST_SKIP() << figure.status().ToString();
  ASSERT_TRUE(figure.ok()) << figure.status().ToString();
  Dump(*figure, "retarget-figure");
  const int gap = (figure->width - 6 * kPanel) / 7;
  ASSERT_GT(gap, 0);
  ASSERT_EQ(figure->width, 6 * kPanel + 7 * gap);
  ASSERT_EQ(figure->height, kPanel + 2 * gap);
  std::vector<viewer::Image> panels;
  for (int i = 0; i < 6; ++i) panels.push_back(Crop(*figure, gap + i * (kPanel + gap), gap, kPanel, kPanel));
  const viewer::Image& markers = panels[0];
  const viewer::Image& mesh = panels[1];
  const viewer::Image& muscles = panels[2];
  const viewer::Image& seen_through = panels[3];
  const viewer::Image& skin = panels[4];
  const viewer::Image& skin_and_markers = panels[5];

  const int area = kPanel * kPanel;
  EXPECT_GT(Count(markers, IsMagenta), 200) << "(a) the captured markers";
  EXPECT_GT(Count(markers, IsBackground), area * 8 / 10) << "(a) on their own";
  EXPECT_GT(Count(mesh, IsYellowish), area / 10) << "(b) the marker mesh";
  EXPECT_GT(Count(mesh, IsMagenta), 200) << "(b) over the markers";
  EXPECT_GT(Count(muscles, IsYellowish), area / 10) << "(c) the muscles";
  EXPECT_EQ(Count(muscles, IsMagenta), 0) << "(c) without markers";
  EXPECT_LT(Count(skin, IsBackground), area / 2) << "(e) the skin fills the panel";
  EXPECT_EQ(Count(skin, IsMagenta), 0) << "(e) alone";
  EXPECT_GT(Count(skin_and_markers, IsMagenta), 200) << "(f) the markers over the skin";
  EXPECT_GT(MeanAbsoluteDifference(seen_through, skin), 1.0) << "(d) the muscles show through the skin";
  for (size_t i = 0; i < panels.size(); ++i) {
    for (size_t j = i + 1; j < panels.size(); ++j) {
      EXPECT_GT(MeanAbsoluteDifference(panels[i], panels[j]), 0.5) << "panels " << i << " and " << j;
    }
  }
}

}  // namespace
}  // namespace mimic::app
