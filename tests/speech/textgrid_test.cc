#include "mimic/speech/textgrid.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "mimic/core/text_file.h"
#include "support/speech_signals.h"
#include "support/temp_dir.h"
#include "support/test_data.h"

namespace mimic::speech {
namespace {

using mimic::testing::IntervalTier;
using ::testing::AllOf;
using ::testing::HasSubstr;

// Awkward on purpose: a quote and non-ASCII in labels, times that need 16 and 17 digits, a time
// Praat writes in exponent form, and a point tier.
TextGrid SampleGrid() {
  TextGrid grid;
  grid.xmin = 0;
  grid.xmax = 2.5;
  const double awkward = 0.1 + 0.2;  // 0.30000000000000004
  grid.tiers.push_back(IntervalTier(
      "words",
      {{0, awkward, ""}, {awkward, 1.0 / 3, "say \"hi\""}, {1.0 / 3, 1.3, "naïve"}, {1.3, 2.5, ""}}));
  grid.tiers.push_back(IntervalTier("phones",
                                    {{0, awkward, ""},
                                     {awkward, 0.31, "s"},
                                     {0.31, 1.0 / 3, "ˈeɪ"},
                                     {1.0 / 3, 0.5, "n"},
                                     {0.5, 0.75, "ɑː"},
                                     {0.75, 1.3, "ɪ"},
                                     {1.3, 2.5, ""}}));
  TextGridTier tones;
  tones.kind = TextGridTier::Kind::kPoint;
  tones.name = "tones";
  tones.xmin = 0;
  tones.xmax = 2.5;
  tones.points = {{1e-05, "H*"}, {0.75, "L-L%"}, {2, ""}};
  grid.tiers.push_back(tones);
  return grid;
}

void ExpectSameGrid(const TextGrid& got, const TextGrid& want) {
  EXPECT_EQ(got.xmin, want.xmin);
  EXPECT_EQ(got.xmax, want.xmax);
  ASSERT_EQ(got.tiers.size(), want.tiers.size());
  for (size_t t = 0; t < want.tiers.size(); ++t) {
    const TextGridTier& a = got.tiers[t];
    const TextGridTier& b = want.tiers[t];
    EXPECT_EQ(a.kind, b.kind) << t;
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.xmin, b.xmin);
    EXPECT_EQ(a.xmax, b.xmax);
    ASSERT_EQ(a.intervals.size(), b.intervals.size()) << b.name;
    for (size_t i = 0; i < b.intervals.size(); ++i) {
      EXPECT_EQ(a.intervals[i].xmin, b.intervals[i].xmin) << b.name << " " << i;
      EXPECT_EQ(a.intervals[i].xmax, b.intervals[i].xmax) << b.name << " " << i;
      EXPECT_EQ(a.intervals[i].text, b.intervals[i].text) << b.name << " " << i;
    }
    ASSERT_EQ(a.points.size(), b.points.size()) << b.name;
    for (size_t i = 0; i < b.points.size(); ++i) {
      EXPECT_EQ(a.points[i].time, b.points[i].time);
      EXPECT_EQ(a.points[i].mark, b.points[i].mark);
    }
  }
}

std::string Utf16(std::string_view utf8, bool big_endian) {
  std::string out = big_endian ? "\xFE\xFF" : "\xFF\xFE";
  const auto put = [&](uint32_t unit) {
    const char hi = char(unit >> 8), lo = char(unit & 0xFF);
    out += big_endian ? hi : lo;
    out += big_endian ? lo : hi;
  };
  for (size_t i = 0; i < utf8.size();) {
    const auto lead = uint8_t(utf8[i]);
    const size_t length = lead < 0x80 ? 1 : lead < 0xE0 ? 2 : lead < 0xF0 ? 3 : 4;
    uint32_t code_point = length == 1 ? lead : lead & (0x7F >> length);
    for (size_t k = 1; k < length; ++k) code_point = code_point << 6 | (uint8_t(utf8[i + k]) & 0x3F);
    if (code_point >= 0x10000) {
      put(0xD800 + ((code_point - 0x10000) >> 10));
      put(0xDC00 + ((code_point - 0x10000) & 0x3FF));
    } else {
      put(code_point);
    }
    i += length;
  }
  return out;
}

std::string Replace(std::string text, std::string_view from, std::string_view to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string ErrorOf(std::string_view text) {
  auto grid = ParseTextGrid(text, "bad.TextGrid");
  EXPECT_FALSE(grid.ok());
  return grid.ok() ? std::string() : grid.status().message();
}

std::string ReadFixture(const std::string& name) {
  auto text = ReadTextFile(mimic::testing::TestDataDir() / "speech" / name);
  EXPECT_TRUE(text.ok()) << text.status().ToString();
  return text.ok() ? *text : std::string();
}

constexpr std::string_view kLongText =
    "File type = \"ooTextFile\"\n"
    "Object class = \"TextGrid\"\n"
    "\n"
    "xmin = 0 \n"
    "xmax = 1.5 \n"
    "tiers? <exists> \n"
    "size = 2 \n"
    "item []: \n"
    "    item [1]:\n"
    "        class = \"IntervalTier\" \n"
    "        name = \"words\" \n"
    "        xmin = 0 \n"
    "        xmax = 1.5 \n"
    "        intervals: size = 2 \n"
    "        intervals [1]:\n"
    "            xmin = 0 \n"
    "            xmax = 0.75 \n"
    "            text = \"Do\" \n"
    "        intervals [2]:\n"
    "            xmin = 0.75 \n"
    "            xmax = 1.5 \n"
    "            text = \"\" \n"
    "    item [2]:\n"
    "        class = \"TextTier\" \n"
    "        name = \"tones\" \n"
    "        xmin = 0 \n"
    "        xmax = 1.5 \n"
    "        points: size = 1 \n"
    "        points [1]:\n"
    "            number = 0.5 \n"
    "            mark = \"H*\" \n";

constexpr std::string_view kShortText =
    "File type = \"ooTextFile\"\n"
    "Object class = \"TextGrid\"\n"
    "\n"
    "0\n1.5\n<exists>\n2\n"
    "\"IntervalTier\"\n\"words\"\n0\n1.5\n2\n0\n0.75\n\"Do\"\n0.75\n1.5\n\"\"\n"
    "\"TextTier\"\n\"tones\"\n0\n1.5\n1\n0.5\n\"H*\"\n";

void ExpectSmallGrid(const Result<TextGrid>& grid) {
  ASSERT_TRUE(grid.ok()) << grid.status().ToString();
  EXPECT_EQ(grid->xmin, 0);
  EXPECT_EQ(grid->xmax, 1.5);
  ASSERT_EQ(grid->tiers.size(), 2u);
  const TextGridTier* words = grid->FindTier("words");
  ASSERT_NE(words, nullptr);
  EXPECT_EQ(words->kind, TextGridTier::Kind::kInterval);
  ASSERT_EQ(words->intervals.size(), 2u);
  EXPECT_EQ(words->intervals[0].text, "Do");
  EXPECT_EQ(words->intervals[0].xmax, 0.75);
  EXPECT_EQ(words->intervals[1].text, "");
  EXPECT_EQ(words->intervals[1].xmax, 1.5);
  const TextGridTier* tones = grid->FindTier("tones");
  ASSERT_NE(tones, nullptr);
  EXPECT_EQ(tones->kind, TextGridTier::Kind::kPoint);
  ASSERT_EQ(tones->points.size(), 1u);
  EXPECT_EQ(tones->points[0].time, 0.5);
  EXPECT_EQ(tones->points[0].mark, "H*");
  EXPECT_EQ(grid->FindTier("Words"), nullptr);  // exact names only
}

TEST(TextGrid, ParsesLongFormat) { ExpectSmallGrid(ParseTextGrid(kLongText, "long.TextGrid")); }

TEST(TextGrid, ParsesShortFormat) { ExpectSmallGrid(ParseTextGrid(kShortText, "short.TextGrid")); }

TEST(TextGrid, ParsesPraatsOlderShortHeaderAndComments) {
  std::string text = Replace(std::string(kShortText), "\"ooTextFile\"", "\"ooTextFile short\"");
  text = Replace(text, "0.75\n\"Do\"", "0.75 ! the end of \"Do\", 3 4 5\n\"Do\"");
  ExpectSmallGrid(ParseTextGrid(text, "short.TextGrid"));
}

TEST(TextGrid, ParsesUtf16LittleAndBigEndian) {
  const std::string utf8 = FormatTextGrid(SampleGrid());
  for (const bool big_endian : {false, true}) {
    auto grid = ParseTextGrid(Utf16(utf8, big_endian), "utf16.TextGrid");
    ASSERT_TRUE(grid.ok()) << grid.status().ToString();
    ExpectSameGrid(*grid, SampleGrid());
  }
  // A code point beyond the Basic Multilingual Plane goes through a surrogate pair.
  TextGrid emoji = SampleGrid();
  emoji.tiers[0].intervals[0].text = "\xF0\x9F\x98\x80";  // U+1F600
  auto grid = ParseTextGrid(Utf16(FormatTextGrid(emoji), true), "utf16.TextGrid");
  ASSERT_TRUE(grid.ok()) << grid.status().ToString();
  EXPECT_EQ(grid->tiers[0].intervals[0].text, "\xF0\x9F\x98\x80");
}

TEST(TextGrid, ParsesUtf8ByteOrderMarkAndAnyLineEnding) {
  const std::string lf(kLongText);
  std::string crlf, cr;
  for (char c : lf) {
    crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
    cr += c == '\n' ? '\r' : c;
  }
  ExpectSmallGrid(ParseTextGrid("\xEF\xBB\xBF" + lf, "bom.TextGrid"));
  ExpectSmallGrid(ParseTextGrid(crlf, "crlf.TextGrid"));
  ExpectSmallGrid(ParseTextGrid(cr, "cr.TextGrid"));
  // Lines still count in errors with CR LF endings.
  EXPECT_THAT(ErrorOf(Replace(crlf, "xmax = 0.75 ", "xmax = 0.75x ")), HasSubstr("line 17:"));
}

TEST(TextGrid, QuoteInLabelIsDoubledAndReadBack) {
  const std::string text = FormatTextGrid(SampleGrid());
  EXPECT_THAT(text, HasSubstr("text = \"say \"\"hi\"\"\" \n"));
  auto grid = ParseTextGrid(text, "quote.TextGrid");
  ASSERT_TRUE(grid.ok()) << grid.status().ToString();
  EXPECT_EQ(grid->tiers[0].intervals[1].text, "say \"hi\"");
}

TEST(TextGrid, RoundTripsBothFormats) {
  for (const TextGridFormat format : {TextGridFormat::kLong, TextGridFormat::kShort}) {
    auto grid = ParseTextGrid(FormatTextGrid(SampleGrid(), format), "round.TextGrid");
    ASSERT_TRUE(grid.ok()) << grid.status().ToString();
    ExpectSameGrid(*grid, SampleGrid());
  }
}

TEST(TextGrid, FormatsNumbersAsPraatDoes) {
  const std::string text = FormatTextGrid(SampleGrid(), TextGridFormat::kShort);
  EXPECT_THAT(text, HasSubstr("\n0.30000000000000004\n"));  // 17 digits needed
  EXPECT_THAT(text, HasSubstr("\n0.3333333333333333\n"));   // 16 suffice
  EXPECT_THAT(text, HasSubstr("\n1.3\n"));
  EXPECT_THAT(text, HasSubstr("\n1e-05\n"));
  EXPECT_THAT(text, HasSubstr("\n2.5\n"));
}

TEST(TextGrid, GridWithoutTiers) {
  TextGrid empty;
  empty.xmax = 1;
  const std::string text = FormatTextGrid(empty);
  EXPECT_THAT(text, HasSubstr("tiers? <absent> \n"));
  auto grid = ParseTextGrid(text, "empty.TextGrid");
  ASSERT_TRUE(grid.ok()) << grid.status().ToString();
  EXPECT_TRUE(grid->tiers.empty());
  EXPECT_EQ(grid->xmax, 1);
}

// mimic_long.TextGrid and mimic_short.TextGrid are what FormatTextGrid writes for SampleGrid();
// scripts/speech-fixtures has Praat read them. MIMIC_UPDATE_GOLDEN=1 writes them anew.
TEST(TextGridGolden, FormatMatchesCommittedFiles) {
  const std::filesystem::path dir = mimic::testing::TestDataDir() / "speech";
  const char* update = std::getenv("MIMIC_UPDATE_GOLDEN");
  for (const auto& [name, format] : {std::pair{"mimic_long.TextGrid", TextGridFormat::kLong},
                                     std::pair{"mimic_short.TextGrid", TextGridFormat::kShort}}) {
    if (update != nullptr && std::string(update) == "1") {
      ASSERT_TRUE(WriteTextGrid(dir / name, SampleGrid(), format).ok());
    }
    EXPECT_EQ(ReadFixture(name), FormatTextGrid(SampleGrid(), format)) << name;
  }
}

// Files Praat 6.3 wrote after reading mimic's: Praat reads what mimic writes, mimic reads what Praat
// writes, and mimic's layout is Praat's to the byte.
TEST(TextGridPraat, ReadsPraatsRewritesOfMimicsFiles) {
  for (const char* name : {"praat_long.TextGrid",
                           "praat_short.TextGrid",
                           "praat_long_utf16.TextGrid",
                           "praat_short_utf16.TextGrid"}) {
    auto grid = ParseTextGrid(ReadFixture(name), name);
    ASSERT_TRUE(grid.ok()) << grid.status().ToString();
    ExpectSameGrid(*grid, SampleGrid());
  }
  EXPECT_TRUE(
      ReadFixture("praat_long_utf16.TextGrid").starts_with("\xFE\xFF"));  // Praat's UTF-16 is big-endian
  EXPECT_EQ(FormatTextGrid(SampleGrid(), TextGridFormat::kLong), ReadFixture("praat_long.TextGrid"));
  EXPECT_EQ(FormatTextGrid(SampleGrid(), TextGridFormat::kShort), ReadFixture("praat_short.TextGrid"));
}

TEST(TextGrid, WritesThroughPartialAndReadsBack) {
  mimic::testing::TempDir dir;
  ASSERT_TRUE(WriteTextGrid(dir / "out.TextGrid", SampleGrid(), TextGridFormat::kShort).ok());
  EXPECT_FALSE(std::filesystem::exists(dir / "out.TextGrid.partial"));
  auto grid = ReadTextGrid(dir / "out.TextGrid");
  ASSERT_TRUE(grid.ok()) << grid.status().ToString();
  ExpectSameGrid(*grid, SampleGrid());

  const Status failed = WriteTextGrid(dir / "missing-dir" / "out.TextGrid", SampleGrid());
  EXPECT_FALSE(failed.ok());
  EXPECT_THAT(failed.message(), HasSubstr("missing-dir"));
  EXPECT_FALSE(std::filesystem::exists(dir / "missing-dir"));
  auto missing = ReadTextGrid(dir / "nothing.TextGrid");
  ASSERT_FALSE(missing.ok());
  EXPECT_THAT(missing.status().message(), HasSubstr("nothing.TextGrid"));
}

// Tier 1 "phones" of four intervals at quarter seconds, tier 2 "words"; the error tests break it.
TextGrid QuarterGrid() {
  TextGrid grid;
  grid.xmax = 1;
  grid.tiers.push_back(
      IntervalTier("phones", {{0, 0.25, "d"}, {0.25, 0.5, "uw1"}, {0.5, 0.75, "n"}, {0.75, 1, "aa1"}}));
  grid.tiers.push_back(IntervalTier("words", {{0, 0.5, "do"}, {0.5, 1, "not"}}));
  return grid;
}

std::string QuarterText(std::vector<TextGridInterval> phones) {
  TextGrid grid = QuarterGrid();
  grid.tiers[0].intervals = std::move(phones);
  return FormatTextGrid(grid);
}

TEST(TextGridErrors, Truncated) {
  const std::string text = FormatTextGrid(QuarterGrid());
  const std::string cut = text.substr(0, text.find("intervals [3]:") + 30);
  EXPECT_THAT(ErrorOf(cut),
              AllOf(HasSubstr("bad.TextGrid: line "),
                    HasSubstr("tier 1 \"phones\": interval 3 of 4"),
                    HasSubstr("found the end of the file")));
  EXPECT_THAT(ErrorOf(text.substr(0, text.find("\"aa1\"") + 3)),
              AllOf(HasSubstr("bad.TextGrid: line "), HasSubstr("never ends")));
  EXPECT_THAT(ErrorOf(text.substr(0, text.find("item [2]:"))),
              AllOf(HasSubstr("bad.TextGrid"), HasSubstr("ends after 1 of 2 tiers")));
  EXPECT_THAT(ErrorOf(""), HasSubstr("bad.TextGrid: line 1: expected File type = \"ooTextFile\""));
}

TEST(TextGridErrors, BadNumber) {
  const std::string text = Replace(FormatTextGrid(QuarterGrid()), "xmax = 0.75 ", "xmax = 0.75e ");
  EXPECT_THAT(ErrorOf(text),
              AllOf(HasSubstr("bad.TextGrid: line 25: tier 1 \"phones\": interval 3 of 4"),
                    HasSubstr("expected the end time (xmax), found '0.75e', which is not a number")));
  EXPECT_THAT(ErrorOf(Replace(FormatTextGrid(QuarterGrid()), "intervals: size = 4", "intervals: size = 2.5")),
              AllOf(HasSubstr("tier 1 \"phones\""), HasSubstr("the number of intervals, a whole number")));
}

TEST(TextGridErrors, Unsorted) {
  EXPECT_THAT(ErrorOf(QuarterText({{0, 0.5, "d"}, {0.5, 0.75, "uw1"}, {0.25, 0.5, "n"}, {0.75, 1, "aa1"}})),
              AllOf(HasSubstr("bad.TextGrid: tier 1 \"phones\": interval 3 (0.25 s to 0.5 s)"),
                    HasSubstr("starts before interval 2 (0.5 s to 0.75 s); not sorted")));
}

TEST(TextGridErrors, Overlapping) {
  EXPECT_THAT(ErrorOf(QuarterText({{0, 0.25, "d"}, {0.2, 0.5, "uw1"}, {0.5, 0.75, "n"}, {0.75, 1, "aa1"}})),
              AllOf(HasSubstr("bad.TextGrid: tier 1 \"phones\": interval 2 (0.2 s to 0.5 s)"),
                    HasSubstr("overlaps interval 1 (0 s to 0.25 s)")));
}

TEST(TextGridErrors, Gap) {
  EXPECT_THAT(ErrorOf(QuarterText({{0, 0.25, "d"}, {0.25, 0.5, "uw1"}, {0.5, 0.7, "n"}, {0.75, 1, "aa1"}})),
              AllOf(HasSubstr("bad.TextGrid: tier 1 \"phones\": interval 4 (0.75 s to 1 s)"),
                    HasSubstr("leaves a gap of "),
                    HasSubstr("after interval 3 (0.5 s to 0.7 s)")));
  // Within 1e-6 s is contiguous.
  EXPECT_TRUE(
      ParseTextGrid(
          QuarterText({{0, 0.25, "d"}, {0.2500005, 0.5, "uw1"}, {0.5, 0.75, "n"}, {0.75, 1, "aa1"}}), "x")
          .ok());
}

TEST(TextGridErrors, ZeroLength) {
  EXPECT_THAT(
      ErrorOf(QuarterText({{0, 0.25, "d"}, {0.25, 0.25, "uw1"}, {0.25, 0.75, "n"}, {0.75, 1, "aa1"}})),
      HasSubstr("bad.TextGrid: tier 1 \"phones\": interval 2 (0.25 s to 0.25 s): has zero length"));
  EXPECT_THAT(ErrorOf(QuarterText({{0, 0.25, "d"}, {0.25, 0.2, "uw1"}, {0.2, 0.75, "n"}, {0.75, 1, "aa1"}})),
              HasSubstr("tier 1 \"phones\": interval 2 (0.25 s to 0.2 s): ends before it starts"));
}

TEST(TextGridErrors, OutsideItsTier) {
  TextGrid grid = QuarterGrid();
  grid.tiers[1].intervals.back().xmax = 1.5;
  EXPECT_THAT(
      ErrorOf(FormatTextGrid(grid)),
      HasSubstr("bad.TextGrid: tier 2 \"words\": interval 2 (0.5 s to 1.5 s): lies outside its tier"));
  grid = QuarterGrid();
  grid.tiers[1].xmax = 2;
  EXPECT_THAT(ErrorOf(FormatTextGrid(grid)),
              HasSubstr("tier 2 \"words\": its time range (0 s to 2 s) lies outside"));
}

TEST(TextGridErrors, WrongCount) {
  const std::string text = FormatTextGrid(QuarterGrid());
  EXPECT_THAT(
      ErrorOf(Replace(text, "intervals: size = 4", "intervals: size = 5")),
      AllOf(HasSubstr("bad.TextGrid: line "),
            HasSubstr("tier 1 \"phones\": interval 5 of 5: expected the start time (xmin), found text "
                      "\"IntervalTier\"")));
  EXPECT_THAT(
      ErrorOf(Replace(text, "intervals: size = 4", "intervals: size = 3")),
      AllOf(HasSubstr("bad.TextGrid: line "),
            HasSubstr("tier 1 \"phones\" has more intervals than its count of 3: found number 0.75 where "
                      "tier 2's class should be")));
  EXPECT_THAT(ErrorOf(Replace(text, "size = 2 \nitem", "size = 3 \nitem")),
              AllOf(HasSubstr("bad.TextGrid"), HasSubstr("ends after 2 of 3 tiers")));
  EXPECT_THAT(ErrorOf(Replace(text, "size = 2 \nitem", "size = 1 \nitem")),
              AllOf(HasSubstr("bad.TextGrid: line "), HasSubstr("after the last tier")));
  EXPECT_THAT(ErrorOf(Replace(text, "        intervals: size = 2 ", "        intervals: size = 1 ")),
              AllOf(HasSubstr("tier 2 \"words\" has more intervals than its count of 1"),
                    HasSubstr("after the last tier")));
}

TEST(TextGridErrors, PointsMustIncrease) {
  TextGrid grid = SampleGrid();
  grid.tiers[2].points[1].time = 1e-05;
  EXPECT_THAT(ErrorOf(FormatTextGrid(grid)),
              HasSubstr("bad.TextGrid: tier 3 \"tones\": point 2 (1e-05 s): is not after point 1 (1e-05 s)"));
}

TEST(TextGridErrors, NotATextGrid) {
  EXPECT_THAT(ErrorOf("File type = \"ooTextFile\"\nObject class = \"Pitch 1\"\n"),
              HasSubstr("bad.TextGrid: a Praat \"Pitch 1\" file, not a TextGrid"));
  EXPECT_THAT(ErrorOf("ooBinaryFile\x08TextGrid"), HasSubstr("bad.TextGrid: a binary Praat file"));
  EXPECT_THAT(ErrorOf("\"Praat chronological TextGrid text file\"\n0 1\n"), HasSubstr("chronological"));
  EXPECT_THAT(ErrorOf("WEBVTT\n\n00:00.000 --> 00:01.000\nhello\n"),
              HasSubstr("bad.TextGrid: line 3: expected File type = \"ooTextFile\""));
  EXPECT_THAT(ErrorOf(Replace(std::string(kLongText), "\"Do\"", "\"D\xC3\x28\"")),
              HasSubstr("bad.TextGrid: byte 339: not valid UTF-8"));
  EXPECT_THAT(ErrorOf(Utf16(kLongText, true) + "x"),
              HasSubstr("bad.TextGrid: UTF-16 text with an odd number"));
  EXPECT_THAT(ErrorOf(Utf16(kLongText, false) + std::string("\x00\xD8", 2)),
              HasSubstr("bad.TextGrid: byte "));
}

}  // namespace
}  // namespace mimic::speech
