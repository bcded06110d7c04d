#include "mimic/calib/board.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>

#include "mimic/calib/tag_detector.h"
#include "mimic/core/text_file.h"
#include "support/test_data.h"

namespace mimic::calib {
namespace {

std::filesystem::path TempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         (std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "-" + name);
}

TEST(Board, PointsFollowTheGridAndCornerOrder) {
  BoardOptions board;
  board.columns = 4;
  board.rows = 3;
  board.tag_size_mm = 40.0;
  board.spacing = 0.25;
  board.first_id = 10;
  ASSERT_TRUE(board.Validate().ok());
  const std::vector<Eigen::Vector3d> points = BoardPoints(board);
  ASSERT_EQ(points.size(), 48u);
  EXPECT_DOUBLE_EQ(board.pitch_mm(), 50.0);
  EXPECT_DOUBLE_EQ(board.grid_width_mm(), 190.0);
  EXPECT_DOUBLE_EQ(board.grid_height_mm(), 140.0);
  EXPECT_DOUBLE_EQ(board.sheet_width_mm(), 210.0);
  // Tag 10 is the bottom-left one: its corners bottom-left, bottom-right, top-right, top-left.
  EXPECT_EQ(board.PointId(10, 0), 0);
  EXPECT_TRUE(points[0].isApprox(Eigen::Vector3d(0, 0, 0)));
  EXPECT_TRUE(points[1].isApprox(Eigen::Vector3d(40, 0, 0)));
  EXPECT_TRUE(points[2].isApprox(Eigen::Vector3d(40, 40, 0)));
  EXPECT_TRUE(points[3].isApprox(Eigen::Vector3d(0, 40, 0)));
  // Row-major from the bottom-left: tag 10 + 4 * 2 + 3 is the top-right one.
  const int top_right = board.PointId(21, 2);
  EXPECT_EQ(top_right, 4 * 11 + 2);
  EXPECT_TRUE(points[size_t(top_right)].isApprox(Eigen::Vector3d(190, 140, 0)));
  const int second_row = board.PointId(14, 0);
  EXPECT_TRUE(points[size_t(second_row)].isApprox(Eigen::Vector3d(0, 50, 0)));
  for (const Eigen::Vector3d& p : points) EXPECT_EQ(p.z(), 0.0);
  EXPECT_EQ(board.PointId(9, 0), -1);
  EXPECT_EQ(board.PointId(22, 0), -1);
  EXPECT_EQ(board.PointId(10, 4), -1);
}

TEST(Board, ValidateNamesTheBadField) {
  auto message = [](BoardOptions b) { return b.Validate().message(); };
  BoardOptions b;
  b.columns = 0;
  EXPECT_NE(message(b).find("columns"), std::string::npos);
  b = BoardOptions();
  b.tag_size_mm = -1.0;
  EXPECT_NE(message(b).find("tag_size_mm"), std::string::npos);
  b = BoardOptions();
  b.spacing = 0.2;  // under two bits: the tags' quiet zones would overlap
  EXPECT_NE(message(b).find("spacing"), std::string::npos);
  b = BoardOptions();
  b.margin_mm = 1.0;  // under one bit of a 30 mm tag
  EXPECT_NE(message(b).find("margin_mm"), std::string::npos);
  b = BoardOptions();
  b.first_id = 560;  // 560 + 36 > 587
  EXPECT_NE(message(b).find("first_id"), std::string::npos);
  b.first_id = 551;
  EXPECT_TRUE(b.Validate().ok());
}

TEST(Board, RenderingPutsTheBlackSquaresWherePixelOfSays) {
  BoardOptions board;
  board.columns = 3;
  board.rows = 2;
  board.tag_size_mm = 16.0;  // 2 mm bits
  board.spacing = 0.5;
  board.margin_mm = 4.0;
  auto image = RenderBoard(board, 5.0);  // 10 px a bit
  ASSERT_TRUE(image.ok()) << image.status().ToString();
  EXPECT_EQ(image->width, int(std::ceil(board.sheet_width_mm() * 5.0)));
  EXPECT_EQ(image->height, int(std::ceil(board.sheet_height_mm() * 5.0)));
  auto at = [&](const Eigen::Vector2d& p) {
    return int(image->pixels[size_t(std::lround(p.y())) * size_t(image->width) + size_t(std::lround(p.x()))]);
  };
  const std::vector<Eigen::Vector3d> points = BoardPoints(board);
  for (int tag = 0; tag < board.tag_count(); ++tag) {
    const Eigen::Vector3d bl = points[size_t(4 * tag)];
    // Inside the black ring (half a bit in from the corner) and outside it (half a bit out).
    EXPECT_EQ(at(image->PixelOf(bl + Eigen::Vector3d(1, 1, 0))), 0) << "tag " << tag;
    EXPECT_EQ(at(image->PixelOf(bl + Eigen::Vector3d(-1, -1, 0))), 255) << "tag " << tag;
    const Eigen::Vector3d tr = points[size_t(4 * tag + 2)];
    EXPECT_EQ(at(image->PixelOf(tr + Eigen::Vector3d(-1, -1, 0))), 0) << "tag " << tag;
    EXPECT_EQ(at(image->PixelOf(tr + Eigen::Vector3d(1, 1, 0))), 255) << "tag " << tag;
  }
  // The corner of the sheet is white margin.
  EXPECT_EQ(image->pixels[0], 255);
  // A black square's edge half-way through a pixel renders mid-grey (area coverage).
  auto half = RenderBoard(board, 5.05);
  ASSERT_TRUE(half.ok());
  const Eigen::Vector2d edge = half->PixelOf(points[0]);
  const double column = std::floor(edge.x() + 0.5);  // the pixel whose square the edge crosses
  const double covered = column + 0.5 - edge.x();    // of that pixel's width, right of the edge
  const int value = half->pixels[size_t(std::lround(edge.y() - 3)) * size_t(half->width) + size_t(column)];
  EXPECT_NEAR(value, 255.0 * (1.0 - covered), 1.0);
}

TEST(Board, RenderingRefusesBadScales) {
  EXPECT_FALSE(RenderBoard(BoardOptions(), 0.0).ok());
  EXPECT_FALSE(RenderBoard(BoardOptions(), std::nan("")).ok());
  EXPECT_FALSE(RenderBoard(BoardOptions(), 1000.0).ok());  // 265 x 265 mm at 1000 px/mm
  BoardOptions bad;
  bad.rows = -1;
  EXPECT_FALSE(RenderBoard(bad, 1.0).ok());
}

// The PNG carries one pHYs chunk at the requested resolution, and the pixels are the rendering.
TEST(Board, PngRecordsItsResolution) {
  BoardOptions board;
  board.columns = 2;
  board.rows = 2;
  const auto path = TempPath("board.png");
  ASSERT_TRUE(WriteBoardPng(path, board, 300.0).ok());
  auto bytes = ReadTextFile(path);
  ASSERT_TRUE(bytes.ok());
  const std::string& png = *bytes;
  ASSERT_GT(png.size(), 60u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  int phys = 0;
  size_t pos = 8;
  while (pos + 12 <= png.size()) {
    auto u32 = [&](size_t at) {
      return uint32_t(uint8_t(png[at])) << 24 | uint32_t(uint8_t(png[at + 1])) << 16 |
             uint32_t(uint8_t(png[at + 2])) << 8 | uint32_t(uint8_t(png[at + 3]));
    };
    const uint32_t length = u32(pos);
    const std::string type = png.substr(pos + 4, 4);
    if (type == "pHYs") {
      ++phys;
      ASSERT_EQ(length, 9u);
      EXPECT_EQ(u32(pos + 8), 11811u);  // 300 dpi in pixels per metre
      EXPECT_EQ(u32(pos + 12), 11811u);
      EXPECT_EQ(png[pos + 16], 1);
    }
    pos += 12 + length;
  }
  EXPECT_EQ(pos, png.size());  // the chunks tile the file
  EXPECT_EQ(phys, 1);
  const cv::Mat read = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  auto rendered = RenderBoard(board, 300.0 / 25.4);
  ASSERT_TRUE(rendered.ok());
  ASSERT_EQ(read.cols, rendered->width);
  ASSERT_EQ(read.rows, rendered->height);
  ASSERT_EQ(read.type(), CV_8UC1);
  EXPECT_EQ(std::memcmp(read.data, rendered->pixels.data(), rendered->pixels.size()), 0);
  std::filesystem::remove(path);
}

TEST(Board, PdfIsOnePageOfTheSheetsSize) {
  BoardOptions board;
  board.columns = 2;
  board.rows = 3;
  const auto path = TempPath("board.pdf");
  ASSERT_TRUE(WriteBoardPdf(path, board).ok());
  auto text = ReadTextFile(path);
  ASSERT_TRUE(text.ok());
  const std::string& pdf = *text;
  EXPECT_EQ(pdf.rfind("%PDF-1.4\n", 0), 0u);
  char media[96];
  std::snprintf(media,
                sizeof(media),
                "/MediaBox [0 0 %.4f %.4f]",
                board.sheet_width_mm() * 72.0 / 25.4,
                board.sheet_height_mm() * 72.0 / 25.4);
  EXPECT_NE(pdf.find(media), std::string::npos) << media;
  // The cross-reference table points at each object.
  const size_t startxref = pdf.rfind("startxref\n");
  ASSERT_NE(startxref, std::string::npos);
  const size_t xref = std::stoul(pdf.substr(startxref + 10));
  ASSERT_EQ(pdf.compare(xref, 5, "xref\n"), 0);
  std::istringstream table(pdf.substr(xref + 5));
  int first = -1, count = 0;
  table >> first >> count;
  EXPECT_EQ(count, 5);
  std::string offset, generation, kind;
  table >> offset >> generation >> kind;  // the free entry
  for (int object = 1; object < count; ++object) {
    table >> offset >> generation >> kind;
    EXPECT_EQ(kind, "n");
    const std::string header = std::to_string(object) + " 0 obj\n";
    EXPECT_EQ(pdf.compare(std::stoul(offset), header.size(), header), 0) << object;
  }
  // As many filled rectangles as the board has black runs, and the stream's length is right.
  size_t rects = 0;
  for (size_t at = pdf.find(" re\n"); at != std::string::npos; at = pdf.find(" re\n", at + 1)) ++rects;
  EXPECT_EQ(rects, BoardBlackRects(board).size());
  const size_t length_at = pdf.find("/Length ");
  const size_t stream = pdf.find("stream\n", length_at) + 7;
  const size_t end = pdf.find("endstream", stream);
  EXPECT_EQ(std::stoul(pdf.substr(length_at + 8)), end - stream);

  // Drawn as a printer would (rectangles filled at 2 px/pt, each pixel by the share of it they
  // cover, y up from the page's bottom) and seen slightly soft as a camera would, the page is the
  // board: every tag found, each corner where the board frame puts it.
  constexpr double kPxPerPt = 2.0, kPtPerMm = 72.0 / 25.4;
  const double page_w = board.sheet_width_mm() * kPtPerMm, page_h = board.sheet_height_mm() * kPtPerMm;
  GreyImage page;
  page.width = int(std::ceil(page_w * kPxPerPt));
  page.height = int(std::ceil(page_h * kPxPerPt));
  std::vector<double> black(size_t(page.width) * size_t(page.height), 0.0);
  std::istringstream content(pdf.substr(stream, end - stream));
  std::string line;
  while (std::getline(content, line)) {
    double x = 0, y = 0, w = 0, h = 0;
    if (std::sscanf(line.c_str(), "%lf %lf %lf %lf re", &x, &y, &w, &h) != 4) continue;
    // In pixel edge coordinates (pixel u spans [u, u + 1]), rows counted from the top.
    const double u0 = x * kPxPerPt, u1 = (x + w) * kPxPerPt;
    const double v0 = (page_h - y - h) * kPxPerPt, v1 = (page_h - y) * kPxPerPt;
    for (int v = int(v0); v < int(std::ceil(v1)); ++v) {
      for (int u = int(u0); u < int(std::ceil(u1)); ++u) {
        const double cover = (std::min(u1, u + 1.0) - std::max(u0, double(u))) *
                             (std::min(v1, v + 1.0) - std::max(v0, double(v)));
        black[size_t(v) * size_t(page.width) + size_t(u)] += cover;
      }
    }
  }
  for (double b : black) page.pixels.push_back(uint8_t(std::lround(255.0 * (1.0 - std::min(b, 1.0)))));
  cv::Mat soft(page.height, page.width, CV_8UC1, page.pixels.data());
  cv::GaussianBlur(soft, soft, cv::Size(0, 0), 0.7);
  auto detector = TagDetector::Create(board);
  ASSERT_TRUE(detector.ok());
  auto found = detector->Detect(page.view(), "page");
  ASSERT_TRUE(found.ok()) << found.status().ToString();
  EXPECT_EQ(found->tag_ids, (std::vector<int>{0, 1, 2, 3, 4, 5}));
  const std::vector<Eigen::Vector3d> points = BoardPoints(board);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < found->point_ids.size(); ++i) {
    const Eigen::Vector3d& p = points[size_t(found->point_ids[i])];
    const Eigen::Vector2d expected((p.x() + board.margin_mm) * kPtPerMm * kPxPerPt - 0.5,
                                   (page_h - (p.y() + board.margin_mm) * kPtPerMm) * kPxPerPt - 0.5);
    EXPECT_LT((found->pixels[i] - expected).norm(), 0.08) << "point " << found->point_ids[i];
    mean += (found->pixels[i] - expected) / double(found->point_ids.size());
  }
  EXPECT_LT(mean.norm(), 0.05);
  std::filesystem::remove(path);
}

TEST(Board, BlackRectsCoverTheRingsAndNoMoreThanTheSquares) {
  BoardOptions board;
  board.columns = 2;
  board.rows = 1;
  board.tag_size_mm = 8.0;  // 1 mm bits
  const auto rects = BoardBlackRects(board);
  double area = 0.0;
  for (const BoardRect& r : rects) {
    ASSERT_LT(r.x0, r.x1);
    ASSERT_LT(r.y0, r.y1);
    area += (r.x1 - r.x0) * (r.y1 - r.y0);
    // Every rectangle lies inside one tag's black square.
    const bool first = r.x1 <= 8.0 + 1e-9, second = r.x0 >= board.pitch_mm() - 1e-9;
    EXPECT_TRUE(first || second);
    EXPECT_GE(r.y0, -1e-9);
    EXPECT_LE(r.y1, 8.0 + 1e-9);
  }
  // Each tag: the 28-bit ring plus some of its 36 data bits (tag36h11 codes are balanced).
  EXPECT_GT(area, 2 * (28.0 + 8.0));
  EXPECT_LT(area, 2 * (28.0 + 28.0));
}

TEST(BoardJson, RoundTripsAndNamesBadFields) {
  BoardOptions board;
  board.columns = 7;
  board.rows = 5;
  board.tag_size_mm = 24.5;
  board.spacing = 0.375;
  board.first_id = 100;
  board.margin_mm = 12.0;
  const auto path = TempPath("BOARD.json");
  ASSERT_TRUE(WriteBoardJson(path, board).ok());
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".partial"));
  auto read = ReadBoardJson(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(read->columns, 7);
  EXPECT_EQ(read->rows, 5);
  EXPECT_EQ(read->tag_size_mm, 24.5);
  EXPECT_EQ(read->spacing, 0.375);
  EXPECT_EQ(read->first_id, 100);
  EXPECT_EQ(read->margin_mm, 12.0);
  std::filesystem::remove(path);

  auto error = [](const std::string& text) { return ParseBoardJson(text, "B.json").status().message(); };
  const std::string fields =
      R"("family": "tag36h11", "columns": 6, "rows": 6, "tag_size_mm": 30, "spacing": 0.3)";
  EXPECT_TRUE(
      ParseBoardJson(R"({"format": "mimic-board", "version": 1, )" + fields + R"(, "first_id": 0})", "B")
          .ok());
  EXPECT_EQ(error(R"({"format": "mimic-board", "version": 1, )" + fields + "}"), "B.json.first_id: missing");
  EXPECT_EQ(error(R"({"format": "mimic-calibration", "version": 1})"),
            "B.json.format: must be \"mimic-board\"");
  EXPECT_NE(error(R"({"format": "mimic-board", "version": 2})").find("B.json.version"), std::string::npos);
  EXPECT_NE(error(R"({"format": "mimic-board", "version": 1, )" + fields + R"(, "first_id": 1.5})")
                .find("B.json.first_id: must be an integer"),
            std::string::npos);
  EXPECT_NE(error(R"({"format": "mimic-board", "version": 1, )" + fields + R"(, "first_id": 580})")
                .find("first_id"),
            std::string::npos);
  EXPECT_NE(error(R"({"format": "mimic-board", "version": 1, "family": "tag25h9"})").find("B.json.family"),
            std::string::npos);
  EXPECT_NE(error("{\"format\": ").find("B.json: not valid JSON"), std::string::npos);
  EXPECT_EQ(error("[1]"), "B.json: must be a JSON object");
  EXPECT_NE(ReadBoardJson(TempPath("missing.json")).status().message().find("missing.json"),
            std::string::npos);
}

TEST(BoardJson, TheCommittedExampleIsTheDefaultBoard) {
  auto read = ReadBoardJson(mimic::testing::TestDataDir() / "calib" / "BOARD.json");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  const BoardOptions defaults;
  EXPECT_EQ(read->columns, defaults.columns);
  EXPECT_EQ(read->rows, defaults.rows);
  EXPECT_EQ(read->tag_size_mm, defaults.tag_size_mm);
  EXPECT_EQ(read->spacing, defaults.spacing);
  EXPECT_EQ(read->first_id, defaults.first_id);
  EXPECT_EQ(read->margin_mm, defaults.margin_mm);
}

}  // namespace
}  // namespace mimic::calib
