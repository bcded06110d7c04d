#include "mimic/viewer/image.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "support/temp_dir.h"

namespace mimic::viewer {
namespace {

using ::testing::HasSubstr;

Image Gradient(int width, int height, uint8_t blue) {
  Image image;
  image.width = width;
  image.height = height;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      image.rgba.insert(image.rgba.end(), {uint8_t(x * 7), uint8_t(y * 11), blue, uint8_t(255 - x)});
    }
  }
  return image;
}

TEST(Png, RoundTripsEveryByte) {
  mimic::testing::TempDir dir;
  const Image image = Gradient(13, 7, 200);
  ASSERT_TRUE(WritePng(dir / "g.png", image).ok());
  auto read = ReadPng(dir / "g.png");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(read->width, 13);
  EXPECT_EQ(read->height, 7);
  EXPECT_EQ(read->rgba, image.rgba);
}

TEST(Png, MissingFileErrorNamesIt) {
  mimic::testing::TempDir dir;
  auto read = ReadPng(dir / "absent.png");
  ASSERT_FALSE(read.ok());
  EXPECT_EQ(read.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(read.status().message(), HasSubstr("absent.png"));
}

TEST(Png, GarbageFileErrorNamesIt) {
  mimic::testing::TempDir dir;
  std::ofstream(dir / "garbage.png") << "not a png at all";
  auto read = ReadPng(dir / "garbage.png");
  ASSERT_FALSE(read.ok());
  EXPECT_EQ(read.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(read.status().message(), HasSubstr("garbage.png"));
}

TEST(Png, TruncatedFileIsAnError) {
  mimic::testing::TempDir dir;
  ASSERT_TRUE(WritePng(dir / "full.png", Gradient(64, 64, 9)).ok());
  std::ifstream in(dir / "full.png", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(dir / "cut.png", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  auto read = ReadPng(dir / "cut.png");
  ASSERT_FALSE(read.ok());
  EXPECT_THAT(read.status().message(), HasSubstr("cut.png"));
}

TEST(Png, UnwritablePathErrorNamesIt) {
  mimic::testing::TempDir dir;
  const Status s = WritePng(dir / "no-such-folder" / "out.png", Gradient(2, 2, 0));
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("out.png"));
}

TEST(Png, RejectsAnImageWhoseBytesDoNotMatchItsSize) {
  mimic::testing::TempDir dir;
  Image image = Gradient(4, 4, 0);
  image.rgba.pop_back();
  EXPECT_EQ(WritePng(dir / "bad.png", image).code(), StatusCode::kInvalidArgument);
}

TEST(ContactSheet, LaysTilesOutInRowsWithGaps) {
  const std::vector<Image> tiles = {Gradient(4, 3, 10), Gradient(4, 3, 20), Gradient(4, 3, 30)};
  auto sheet = ContactSheet(tiles, 2, {.gap_px = 1, .background = {1, 2, 3, 255}});
  ASSERT_TRUE(sheet.ok()) << sheet.status().ToString();
  EXPECT_EQ(sheet->width, 2 * 4 + 3);
  EXPECT_EQ(sheet->height, 2 * 3 + 3);
  EXPECT_EQ(sheet->Pixel(0, 0)[0], 1);           // gap
  EXPECT_EQ(sheet->Pixel(1, 1)[2], 10);          // tile 0's first pixel
  EXPECT_EQ(sheet->Pixel(6, 1)[2], 20);          // tile 1, right of a gap
  EXPECT_EQ(sheet->Pixel(1 + 3, 5 + 2)[2], 30);  // tile 2's last pixel, second row
  EXPECT_EQ(sheet->Pixel(1 + 3, 5 + 2)[1], 2 * 11);
  EXPECT_EQ(sheet->Pixel(7, 6)[2], 3);  // the empty cell
}

TEST(ContactSheet, RejectsTilesOfDifferentSizes) {
  const std::vector<Image> tiles = {Gradient(4, 3, 0), Gradient(3, 3, 0)};
  auto sheet = ContactSheet(tiles, 2);
  ASSERT_FALSE(sheet.ok());
  EXPECT_THAT(sheet.status().message(), HasSubstr("tile 1"));
  EXPECT_FALSE(ContactSheet(tiles, 0).ok());
  EXPECT_FALSE(ContactSheet({}, 2).ok());
}

}  // namespace
}  // namespace mimic::viewer
