#include "mimic/speech/utterance.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "mimic/speech/audio.h"
#include "support/speech_signals.h"
#include "support/test_data.h"

namespace mimic::speech {
namespace {

using mimic::testing::IntervalTier;
using ::testing::AllOf;
using ::testing::HasSubstr;

struct Fixture {
  Audio audio;
  TextGrid grid;
};

Fixture LoadFestival(const std::string& name) {
  const std::filesystem::path dir = mimic::testing::TestDataDir() / "speech";
  Fixture fixture;
  auto audio = ReadAudio(dir / (name + ".wav"));
  EXPECT_TRUE(audio.ok()) << audio.status().ToString();
  if (audio.ok()) fixture.audio = *audio;
  auto grid = ReadTextGrid(dir / (name + ".TextGrid"));
  EXPECT_TRUE(grid.ok()) << grid.status().ToString();
  if (grid.ok()) fixture.grid = *grid;
  return fixture;
}

std::string Labels(const Utterance& u, size_t first, size_t end) {
  std::string labels;
  for (size_t p = first; p < end; ++p) labels += (labels.empty() ? "" : " ") + u.phones[p].label;
  return labels;
}

// "do not" with a leading pause, tiers named as MFA names a speaker's.
TextGrid DoNotGrid() {
  TextGrid grid;
  grid.xmax = 1;
  grid.tiers.push_back(IntervalTier("spk1 - words", {{0, 0.2, ""}, {0.2, 0.5, "do"}, {0.5, 1, "not"}}));
  grid.tiers.push_back(IntervalTier("spk1 - phones",
                                    {{0, 0.2, "sil"},
                                     {0.2, 0.3, "D"},
                                     {0.3, 0.5, "UW1"},
                                     {0.5, 0.6, "N"},
                                     {0.6, 0.8, "AA1"},
                                     {0.8, 1, "T"}}));
  return grid;
}

std::string ErrorOf(const TextGrid& grid, double duration = 1.0, const UtteranceTiers& tiers = {}) {
  auto utterance = BuildUtterance(grid, duration, "take.TextGrid", tiers);
  EXPECT_FALSE(utterance.ok());
  return utterance.ok() ? std::string() : utterance.status().message();
}

TEST(Utterance, FestivalReportSentence) {
  const Fixture f = LoadFestival("festival_rules");
  auto u = BuildUtterance(f.grid, f.audio.duration(), "festival_rules.TextGrid");
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  EXPECT_EQ(u->phone_set, PhoneSet::kArpabet);
  EXPECT_EQ(u->duration, f.audio.duration());
  ASSERT_EQ(u->phones.size(), 27u);  // 24 phones and three pauses
  ASSERT_EQ(u->words.size(), 8u);
  ASSERT_EQ(u->syllables.size(), 10u);
  // The phones tile the audio from 0 to its end.
  EXPECT_EQ(u->phones.front().start, 0);
  EXPECT_NEAR(u->phones.back().end, f.audio.duration(), 1e-9);
  const char* words[] = {"Do", "not", "impose", "so", "many", "rules", "on", "me"};
  for (size_t w = 0; w < 8; ++w) EXPECT_EQ(u->words[w].text, words[w]);

  const Word& impose = u->words[2];
  EXPECT_EQ(Labels(*u, impose.first_phone, impose.phone_end), "ax0 m p ow1 z");
  ASSERT_EQ(impose.syllable_end - impose.first_syllable, 2);
  const Syllable& im = u->syllables[size_t(impose.first_syllable)];
  const Syllable& pose = u->syllables[size_t(impose.first_syllable) + 1];
  EXPECT_EQ(im.stress, 0);
  EXPECT_EQ(pose.stress, 1);
  EXPECT_EQ(Labels(*u, pose.first_phone, pose.phone_end), "p ow1 z");
  EXPECT_EQ(pose.word, 2);
  EXPECT_EQ(pose.start, u->phones[pose.first_phone].start);
  EXPECT_EQ(pose.end, impose.end);

  const Phone& ow = u->phones[pose.first_phone + 1];
  EXPECT_EQ(ow.info.phone_class, PhoneClass::kVowel);
  EXPECT_EQ(ow.info.stress, 1);
  EXPECT_EQ(u->phones[im.first_phone].info.weak_vowel, true);  // ax
  EXPECT_EQ(u->phones[pose.first_phone].info.phone_class, PhoneClass::kStop);
  EXPECT_EQ(u->phones[pose.first_phone + 2].info.phone_class, PhoneClass::kContinuant);

  int pauses = 0;
  for (size_t p = 0; p < u->phones.size(); ++p) {
    const Phone& phone = u->phones[p];
    if (phone.info.phone_class == PhoneClass::kPause) {
      ++pauses;
      EXPECT_EQ(phone.word, -1);
      EXPECT_EQ(phone.syllable, -1);
      continue;
    }
    ASSERT_GE(phone.word, 0) << p;
    ASSERT_GE(phone.syllable, 0) << p;
    EXPECT_EQ(u->syllables[size_t(phone.syllable)].word, phone.word) << p;
    const Word& word = u->words[size_t(phone.word)];
    EXPECT_GE(p, word.first_phone);
    EXPECT_LT(p, word.phone_end);
    EXPECT_GE(phone.start, word.start - 1e-9);
    EXPECT_LE(phone.end, word.end + 1e-9);
  }
  EXPECT_EQ(pauses, 3);
}

TEST(Utterance, FestivalBilabialSentence) {
  const Fixture f = LoadFestival("festival_bobby");
  auto u = BuildUtterance(f.grid, f.audio.duration(), "festival_bobby.TextGrid");
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  ASSERT_EQ(u->words.size(), 8u);
  EXPECT_EQ(u->words[0].text, "Bobby");
  EXPECT_EQ(Labels(*u, u->words[0].first_phone, u->words[0].phone_end), "b aa1 b iy0");
  ASSERT_EQ(u->words[0].syllable_end - u->words[0].first_syllable, 2);
  EXPECT_EQ(u->syllables[0].stress, 1);
  EXPECT_EQ(u->syllables[1].stress, 0);
  EXPECT_EQ(u->words[4].text, "lambs");
  EXPECT_EQ(Labels(*u, u->words[4].first_phone, u->words[4].phone_end), "l ae1 m z");
}

TEST(Utterance, MfaTierNamesAndPauses) {
  auto u = BuildUtterance(DoNotGrid(), 1.0005, "take.TextGrid");  // 0.5 ms longer audio is fine
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  EXPECT_EQ(u->phones.size(), 6u);
  ASSERT_EQ(u->words.size(), 2u);
  EXPECT_EQ(u->words[0].text, "do");
  EXPECT_EQ(u->words[0].first_phone, 1u);
  EXPECT_EQ(u->words[0].phone_end, 3u);
  EXPECT_EQ(u->words[1].first_phone, 3u);
  EXPECT_EQ(u->words[1].phone_end, 6u);
  EXPECT_EQ(u->words[0].first_syllable, -1);  // no syllable tier
  EXPECT_TRUE(u->syllables.empty());
  EXPECT_EQ(u->phones[0].info.phone_class, PhoneClass::kPause);
  EXPECT_EQ(u->phones[0].word, -1);
  EXPECT_EQ(u->phones[2].word, 0);
  EXPECT_EQ(u->phones[2].info.stress, 1);
}

TEST(Utterance, TiersByExplicitNameAndXSampaSyllableStressFromLabels) {
  TextGrid grid;
  grid.xmax = 1;
  grid.tiers.push_back(
      IntervalTier("segs", {{0, 0.2, "m"}, {0.2, 0.5, "E"}, {0.5, 0.6, "n"}, {0.6, 1, "i"}}));
  grid.tiers.push_back(IntervalTier("syl", {{0, 0.5, "m-E1"}, {0.5, 1, "n-i0"}}));
  grid.tiers.push_back(IntervalTier("lex", {{0, 1, "many"}}));
  EXPECT_THAT(ErrorOf(grid),
              AllOf(HasSubstr("take.TextGrid: no phones tier"), HasSubstr("\"segs\", \"syl\", \"lex\"")));
  auto u = BuildUtterance(grid, 1.0, "take.TextGrid", {"segs", "syl", "lex"});
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  EXPECT_EQ(u->phone_set, PhoneSet::kXSampa);
  ASSERT_EQ(u->syllables.size(), 2u);
  EXPECT_EQ(u->syllables[0].stress, 1);
  EXPECT_EQ(u->syllables[1].stress, 0);
  EXPECT_EQ(u->syllables[1].first_phone, 2u);
  EXPECT_EQ(u->words[0].first_syllable, 0);
  EXPECT_EQ(u->words[0].syllable_end, 2);
  EXPECT_THAT(ErrorOf(grid, 1.0, {"phones", "", ""}), HasSubstr("take.TextGrid: no tier named \"phones\""));
}

TEST(Utterance, IpaPhones) {
  TextGrid grid;
  grid.xmax = 0.6;
  grid.tiers.push_back(
      IntervalTier("Phonemes", {{0, 0.1, "ɹ"}, {0.1, 0.4, "ˈuː"}, {0.4, 0.5, "l"}, {0.5, 0.6, "z"}}));
  auto u = BuildUtterance(grid, 0.6, "ipa.TextGrid");
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  EXPECT_EQ(u->phone_set, PhoneSet::kIpa);
  EXPECT_EQ(u->phones[1].info.stress, 1);
}

TEST(Utterance, TimesBeyondTheAudio) {
  EXPECT_THAT(
      ErrorOf(DoNotGrid(), 0.9),
      AllOf(HasSubstr("take.TextGrid: tier 1 \"spk1 - words\": interval 3 (0.5 s to 1 s) lies outside "
                      "the audio (0 s to 0.9 s)")));
  TextGrid grid = DoNotGrid();
  grid.xmax = 1.5;
  EXPECT_THAT(ErrorOf(grid),
              HasSubstr("take.TextGrid: the grid's time range (0 s to 1.5 s) lies outside the audio"));
}

TEST(Utterance, UnknownPhoneLabel) {
  TextGrid grid = DoNotGrid();
  grid.tiers[1].intervals[4].text = "ZZ";
  EXPECT_THAT(ErrorOf(grid),
              HasSubstr("take.TextGrid: tier 2 \"spk1 - phones\": interval 5 (0.6 s to 0.8 s): unknown phone "
                        "label 'ZZ'"));
  grid.tiers[1].intervals[4].text = "ɑː";
  EXPECT_THAT(ErrorOf(grid),
              AllOf(HasSubstr("take.TextGrid: tier 2 \"spk1 - phones\": the labels mix phone sets"),
                    HasSubstr("ARPAbet does not know label 5 'ɑː'")));
}

TEST(Utterance, WordBoundaryCuttingAPhone) {
  TextGrid grid = DoNotGrid();
  grid.tiers[0].intervals[1].xmax = grid.tiers[0].intervals[2].xmin = 0.45;
  EXPECT_THAT(
      ErrorOf(grid),
      HasSubstr("take.TextGrid: tier 1 \"spk1 - words\": interval 2 (0.2 s to 0.45 s) ends inside phone "
                "interval 3 (0.3 s to 0.5 s) 'UW1' of tier 2 \"spk1 - phones\""));
  grid.tiers[0].intervals[1].xmax = grid.tiers[0].intervals[2].xmin = 0.5009;  // within 1 ms
  auto u = BuildUtterance(grid, 1.0, "take.TextGrid");
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  EXPECT_EQ(u->words[1].first_phone, 3u);
}

TEST(Utterance, TierProblems) {
  TextGrid no_phones = DoNotGrid();
  no_phones.tiers.pop_back();
  EXPECT_THAT(ErrorOf(no_phones),
              AllOf(HasSubstr("take.TextGrid: no phones tier"), HasSubstr("tiers here: \"spk1 - words\"")));
  TextGrid two = DoNotGrid();
  two.tiers.push_back(two.tiers[1]);
  two.tiers[2].name = "phones";
  EXPECT_THAT(ErrorOf(two),
              HasSubstr("tier 2 \"spk1 - phones\" and tier 3 \"phones\" could both be the phones tier"));
  TextGrid point = DoNotGrid();
  point.tiers[1].kind = TextGridTier::Kind::kPoint;
  point.tiers[1].intervals.clear();
  EXPECT_THAT(ErrorOf(point), HasSubstr("tier 2 \"spk1 - phones\" is a point tier"));
  TextGrid overlapping = DoNotGrid();
  overlapping.tiers[1].intervals[2].xmin = 0.25;
  EXPECT_THAT(ErrorOf(overlapping),
              HasSubstr("tier 2 \"spk1 - phones\": interval 3 (0.25 s to 0.5 s): overlaps"));
  EXPECT_THAT(ErrorOf(DoNotGrid(), 0.0), HasSubstr("duration"));
}

}  // namespace
}  // namespace mimic::speech
