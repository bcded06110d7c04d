#include "mimic/calib/tag_detector.h"

#include <gtest/gtest.h>

#include <random>

#include "calib/board_views.h"

namespace mimic::calib {
namespace {

using board_views::BoardPose;
using board_views::SyntheticView;
using board_views::ViewSetup;
using board_views::WarpBoard;

// The 6 x 6 board of 30 mm tags, rendered about three times finer than it appears at 500 mm.
const BoardImage& Rendered() {
  static const BoardImage image = [] {
    auto rendered = RenderBoard(BoardOptions(), 3.6);
    EXPECT_TRUE(rendered.ok());
    return *rendered;
  }();
  return image;
}

struct Errors {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  double rms = 0.0, max = 0.0;
};

Errors Compare(const BoardDetection& d, const SyntheticView& view) {
  Errors e;
  for (size_t i = 0; i < d.point_ids.size(); ++i) {
    const Eigen::Vector2d diff = d.pixels[i] - view.truth[size_t(d.point_ids[i])];
    e.mean += diff;
    e.rms += diff.squaredNorm();
    e.max = std::max(e.max, diff.norm());
  }
  const double n = double(std::max<size_t>(1, d.point_ids.size()));
  e.mean /= n;
  e.rms = std::sqrt(e.rms / n);
  return e;
}

TagDetector MakeDetector(const BoardOptions& board = {}, const TagDetectorOptions& options = {}) {
  auto detector = TagDetector::Create(board, options);
  EXPECT_TRUE(detector.ok()) << detector.status().ToString();
  return std::move(*detector);
}

// libapriltag's corners sit half a pixel off OpenCV's convention; the detector removes that, and
// this locks it on libapriltag's own corners (the edge refinement, starting half a pixel off,
// would hide a missing correction): without it the mean error would be +0.5 px on both axes.
TEST(TagDetector, CornersUseOpenCvPixelCentres) {
  TagDetectorOptions raw;
  raw.refine_edges = false;
  ViewSetup setup;
  setup.noise_sigma = 0.0;
  const SyntheticView view = WarpBoard(Rendered(), BoardPose(BoardOptions(), 500.0, 0.0, 0.0, 0.0), setup);
  for (bool refine : {false, true}) {
    raw.refine_edges = refine;
    TagDetector detector = MakeDetector(BoardOptions(), raw);
    auto d = detector.Detect(view.view(), "fronto.png");
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    EXPECT_EQ(d->tag_ids.size(), 36u);
    const Errors e = Compare(*d, view);
    EXPECT_NEAR(e.mean.x(), 0.0, 0.06) << refine;
    EXPECT_NEAR(e.mean.y(), 0.0, 0.06) << refine;
    EXPECT_LT(e.rms, refine ? 0.05 : 0.2);
  }
}

// Tilted, rolled (the corner order must follow the tag, not the image), shifted, blurred, noisy.
TEST(TagDetector, FindsEveryCornerAtSeveralPoses) {
  TagDetector detector = MakeDetector();
  struct Pose {
    double distance, tilt_x, tilt_y, roll, dx, dy;
  };
  const Pose poses[] = {
      {520, 35, 0, 0, 0, 0},
      {520, 0, -40, 0, 10, 0},
      {550, 25, 25, 90, 0, 10},
      {500, -20, 30, 180, -15, 0},
      {560, 30, -20, -120, 0, -10},
      {450, 10, 15, 45, 0, 0},
  };
  int seed = 0;
  for (const Pose& p : poses) {
    ViewSetup setup;
    setup.seed = unsigned(++seed);
    const SyntheticView view = WarpBoard(
        Rendered(), BoardPose(BoardOptions(), p.distance, p.tilt_x, p.tilt_y, p.roll, p.dx, p.dy), setup);
    auto d = detector.Detect(view.view(), "pose");
    ASSERT_TRUE(d.ok()) << "pose " << seed << ": " << d.status().ToString();
    EXPECT_EQ(d->tag_ids.size(), 36u) << "pose " << seed;
    EXPECT_EQ(d->point_ids.size(), 4 * d->tag_ids.size());
    EXPECT_TRUE(std::is_sorted(d->point_ids.begin(), d->point_ids.end()));
    const Errors e = Compare(*d, view);
    EXPECT_LT(e.rms, 0.08) << "pose " << seed;
    EXPECT_LT(e.max, 0.3) << "pose " << seed;
    EXPECT_LT(e.mean.norm(), 0.03) << "pose " << seed;
  }
}

// The edge refinement against libapriltag's corners alone, on sharp to soft views of 25 to 50 px
// tags: at least twice as close to the truth, and within a tenth of a pixel (0.01 to 0.03 px
// but for the smaller, softer tags).
TEST(TagDetector, EdgeRefinementBeatsLibapriltagsCorners) {
  TagDetectorOptions raw_options;
  raw_options.refine_edges = false;
  TagDetector raw = MakeDetector(BoardOptions(), raw_options);
  TagDetector refined = MakeDetector();
  int seed = 100;
  for (double blur : {0.6, 1.0}) {
    for (double distance : {360.0, 700.0}) {
      ViewSetup setup;
      setup.blur_sigma_px = blur;
      setup.seed = unsigned(++seed);
      const SyntheticView view =
          WarpBoard(Rendered(), BoardPose(BoardOptions(), distance, 35.0, 10.0, 20.0), setup);
      auto a = raw.Detect(view.view(), "raw");
      auto b = refined.Detect(view.view(), "refined");
      ASSERT_TRUE(a.ok() && b.ok());
      ASSERT_EQ(a->point_ids, b->point_ids);
      const double raw_rms = Compare(*a, view).rms, refined_rms = Compare(*b, view).rms;
      EXPECT_LT(refined_rms, 0.5 * raw_rms) << "blur " << blur << ", distance " << distance;
      EXPECT_LT(refined_rms, 0.1) << "blur " << blur << ", distance " << distance << ", raw " << raw_rms;
    }
  }
}

TEST(TagDetector, ImageWithoutTagsIsAnErrorNamingIt) {
  TagDetector detector = MakeDetector();
  cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(128));
  cv::rectangle(grey, cv::Rect(100, 100, 200, 150), cv::Scalar(20), cv::FILLED);  // a black box, not a tag
  auto d = detector.Detect({grey.data, grey.cols, grey.rows, int(grey.step)}, "cam0/view07.png");
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(d.status().message(), "cam0/view07.png: no tags of the board (tag36h11 0..35) found");
}

TEST(TagDetector, TagsOfAnotherBoardAreNotUsed) {
  BoardOptions other;
  other.first_id = 100;
  TagDetector detector = MakeDetector(other);
  const SyntheticView view =
      WarpBoard(Rendered(), BoardPose(BoardOptions(), 500.0, 10.0, 0.0, 0.0), ViewSetup());
  auto d = detector.Detect(view.view(), "view.png");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find(
                "no tags of the board (tag36h11 100..135) found (dropped: 36 not on the board)"),
            std::string::npos)
      << d.status().message();
}

TEST(TagDetector, TooFewTagsRejectTheView) {
  // Only the left column of tags in the image: 6 tags; asking for 8 rejects the view.
  const SyntheticView view =
      WarpBoard(Rendered(), BoardPose(BoardOptions(), 500.0, 0.0, 0.0, 0.0), ViewSetup());
  const int cut = int(view.truth[size_t(BoardOptions().PointId(1, 0))].x()) - 8;
  cv::Mat left = view.image.clone();
  left(cv::Rect(cut, 0, left.cols - cut, left.rows)).setTo(cv::Scalar(255));
  TagDetectorOptions options;
  options.min_tags = 8;
  TagDetector detector = MakeDetector(BoardOptions(), options);
  auto d = detector.Detect({left.data, left.cols, left.rows, int(left.step)}, "left.png");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("left.png: only 6 usable tags of the board"), std::string::npos)
      << d.status().message();
  TagDetector four = MakeDetector();
  auto ok = four.Detect({left.data, left.cols, left.rows, int(left.step)}, "left.png");
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok->tag_ids, (std::vector<int>{0, 6, 12, 18, 24, 30}));
}

// Two prints of the same tags in one image: neither copy can be trusted.
TEST(TagDetector, DuplicateIdsAreDropped) {
  BoardOptions small;
  small.columns = 2;
  small.rows = 2;
  auto rendered = RenderBoard(small, 2.0);
  ASSERT_TRUE(rendered.ok());
  const cv::Mat one(rendered->height, rendered->width, CV_8UC1, rendered->pixels.data());
  cv::Mat both(one.rows + 40, 2 * one.cols + 60, CV_8UC1, cv::Scalar(100));
  one.copyTo(both(cv::Rect(20, 20, one.cols, one.rows)));
  one.copyTo(both(cv::Rect(40 + one.cols, 20, one.cols, one.rows)));
  TagDetector detector = MakeDetector(small);
  auto d = detector.Detect({both.data, both.cols, both.rows, int(both.step)}, "two-boards.png");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("8 seen twice"), std::string::npos) << d.status().message();
  auto single = detector.Detect({one.data, one.cols, one.rows, int(one.step)}, "one-board.png");
  ASSERT_TRUE(single.ok()) << single.status().ToString();
  EXPECT_EQ(single->tag_ids.size(), 4u);
}

TEST(TagDetector, TagsAtTheImageBorderAreDropped) {
  const SyntheticView view =
      WarpBoard(Rendered(), BoardPose(BoardOptions(), 500.0, 0.0, 0.0, 0.0), ViewSetup());
  // Crop so the left column's corners sit 10 px from the left edge, inside a 20 px border.
  const int left = int(std::lround(view.truth[0].x())) - 10;
  const cv::Mat cropped = view.image(cv::Rect(left, 0, view.image.cols - left, view.image.rows)).clone();
  TagDetectorOptions options;
  options.border_px = 20.0;
  TagDetector detector = MakeDetector(BoardOptions(), options);
  auto d = detector.Detect({cropped.data, cropped.cols, cropped.rows, int(cropped.step)}, "cropped.png");
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(d->rejected_near_border, 6);
  EXPECT_EQ(d->tag_ids.size(), 30u);
  for (int id : d->tag_ids) EXPECT_NE(id % 6, 0) << id;
}

TEST(TagDetector, LowDecisionMarginsAreDropped) {
  const SyntheticView view =
      WarpBoard(Rendered(), BoardPose(BoardOptions(), 500.0, 20.0, 0.0, 0.0), ViewSetup());
  TagDetectorOptions options;
  options.min_decision_margin = 1000.0;  // above anything libapriltag reports for 8-bit images
  TagDetector detector = MakeDetector(BoardOptions(), options);
  auto d = detector.Detect(view.view(), "view.png");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("36 with a low decision margin"), std::string::npos)
      << d.status().message();
}

// Noise, stripes, tiny and odd-strided images: errors, never a crash or an abort inside libapriltag.
TEST(TagDetector, GarbageImagesFailCleanly) {
  TagDetector detector = MakeDetector();
  std::mt19937 rng(7);
  for (int trial = 0; trial < 6; ++trial) {
    cv::Mat noise(480, 640, CV_8UC1);
    cv::randu(noise, 0, 256);
    if (trial % 2) cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.0 + trial);
    if (trial == 4) {
      for (int x = 0; x < noise.cols; x += 16) noise.colRange(x, x + 8).setTo(cv::Scalar(0));
    }
    auto d = detector.Detect({noise.data, noise.cols, noise.rows, int(noise.step)}, "noise");
    EXPECT_FALSE(d.ok());
  }
  // libapriltag 3.3 crashes on images under 3 rows; nothing under 16 px can show a tag.
  const std::vector<uint8_t> pixels(64 * 64, 0);
  for (const auto& [w, h] : {std::pair{1, 1}, {64, 1}, {64, 2}, {2, 64}, {15, 64}, {64, 15}}) {
    EXPECT_EQ(detector.Detect({pixels.data(), w, h, 64}, "tiny").status().code(),
              StatusCode::kInvalidArgument)
        << w << " x " << h;
  }
  EXPECT_EQ(detector.Detect({pixels.data(), 16, 16, 64}, "small").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(detector.Detect({pixels.data(), 64, 64, 32}, "strided").status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(detector.Detect({nullptr, 64, 64, 64}, "null").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(detector.Detect({pixels.data(), 40000, 16, 40000}, "wide").status().code(),
            StatusCode::kUnsupported);
}

TEST(TagDetector, OptionsAreValidated) {
  TagDetectorOptions options;
  options.max_hamming = 3;
  EXPECT_FALSE(TagDetector::Create(BoardOptions(), options).ok());
  options = TagDetectorOptions();
  options.min_tags = 0;
  EXPECT_FALSE(TagDetector::Create(BoardOptions(), options).ok());
  BoardOptions board;
  board.columns = 0;
  EXPECT_FALSE(TagDetector::Create(board).ok());
}

}  // namespace
}  // namespace mimic::calib
