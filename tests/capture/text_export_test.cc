#include "mimic/capture/text_export.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support/temp_dir.h"

namespace mimic::capture {
namespace {

using mimic::testing::TempDir;

Session TwoMarkers() {
  Session s;
  s.point_rate_hz = 100.0;
  s.first_frame_number = 11;
  s.labels = {"LBRO", "chin,low"};
  s.ResizeFrames(3);
  s.At(0, 0) = MarkerPoint::Measured({1.5, -2.25, 1000.125});
  s.At(0, 1) = MarkerPoint::Measured({0.1, 0.2, 0.3});
  s.At(1, 0) = MarkerPoint::Measured({1.0, 2.0, 3.0});
  s.At(2, 1) = MarkerPoint::Measured({4.0, 5.0, 6.0});
  return s;
}

std::vector<std::string> Lines(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(s);
  while (std::getline(in, field, sep)) out.push_back(field);
  if (!s.empty() && s.back() == sep) out.emplace_back();
  return out;
}

TEST(WriteTrc, WritesOpenSimHeaderAndBlankMissingValues) {
  TempDir dir;
  ASSERT_TRUE(WriteTrc(dir / "take.trc", TwoMarkers()).ok());
  const auto lines = Lines(dir / "take.trc");
  ASSERT_EQ(lines.size(), 6u + 3u);
  EXPECT_EQ(lines[0], "PathFileType\t4\t(X/Y/Z)\ttake.trc");
  EXPECT_EQ(Split(lines[2], '\t'),
            (std::vector<std::string>{"100", "100", "3", "2", "mm", "100", "11", "3"}));
  EXPECT_EQ(lines[3], "Frame#\tTime\tLBRO\t\t\tchin,low\t\t");
  EXPECT_EQ(lines[4], "\t\tX1\tY1\tZ1\tX2\tY2\tZ2");
  EXPECT_EQ(lines[5], "");
  // Frame 11 is 0.1 s after frame number 1.
  EXPECT_EQ(Split(lines[6], '\t'),
            (std::vector<std::string>{"11", "0.1", "1.5", "-2.25", "1000.125", "0.1", "0.2", "0.3"}));
  EXPECT_EQ(Split(lines[7], '\t'), (std::vector<std::string>{"12", "0.11", "1", "2", "3", "", "", ""}));
}

TEST(WriteCsv, OneRowAFrameWithQuotedLabels) {
  TempDir dir;
  ASSERT_TRUE(WriteCsv(dir / "take.csv", TwoMarkers()).ok());
  const auto lines = Lines(dir / "take.csv");
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0], "frame,time_s,LBRO_x,LBRO_y,LBRO_z,\"chin,low_x\",\"chin,low_y\",\"chin,low_z\"");
  EXPECT_EQ(lines[3], "13,0.12,,,,4,5,6");
}

TEST(WriteCsv, ReportsAnUnwritablePath) {
  const Status s = WriteCsv("/nonexistent-folder/take.csv", TwoMarkers());
  EXPECT_EQ(s.code(), StatusCode::kIoError);
  EXPECT_NE(s.message().find("/nonexistent-folder/take.csv"), std::string::npos);
}

}  // namespace
}  // namespace mimic::capture
