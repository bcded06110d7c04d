#include "mimic/speech/prosody.h"

#include <gtest/gtest.h>

#include <cmath>

#include "mimic/speech/emotion.h"

namespace mimic::speech {
namespace {

// "(pause) baby saw (pause)": words of stops, vowels and a continuant, with syllables.
Utterance BabySaw() {
  Utterance u;
  struct Row {
    const char* label;
    double start, end;
    PhoneClass phone_class;
    int stress, syllable, word;
    bool weak;
  };
  const Row rows[] = {
      {"", 0.00, 0.20, PhoneClass::kPause, -1, -1, -1, false},
      {"b", 0.20, 0.26, PhoneClass::kStop, -1, 0, 0, false},
      {"ey1", 0.26, 0.40, PhoneClass::kVowel, 1, 0, 0, false},
      {"b", 0.40, 0.46, PhoneClass::kStop, -1, 1, 0, false},
      {"iy0", 0.46, 0.56, PhoneClass::kVowel, 0, 1, 0, false},
      {"s", 0.56, 0.68, PhoneClass::kContinuant, -1, 2, 1, false},
      {"ao1", 0.68, 0.86, PhoneClass::kVowel, 1, 2, 1, false},
      {"ax0", 0.86, 0.94, PhoneClass::kVowel, 0, 2, 1, true},
      {"", 0.94, 1.10, PhoneClass::kPause, -1, -1, -1, false},
  };
  for (const Row& r : rows) {
    Phone p;
    p.label = r.label;
    p.start = r.start;
    p.end = r.end;
    p.info.phone_class = r.phone_class;
    p.info.stress = r.stress;
    p.info.weak_vowel = r.weak;
    p.syllable = r.syllable;
    p.word = r.word;
    u.phones.push_back(p);
  }
  u.syllables = {{0.20, 0.40, 0, 1, 1, 3, "b-ey1"},
                 {0.40, 0.56, 0, 0, 3, 5, "b-iy0"},
                 {0.56, 0.94, 1, 1, 5, 8, "s-ao1-ax0"}};
  u.words = {{0.20, 0.56, "baby", 1, 5, 0, 2}, {0.56, 0.94, "saw", 5, 8, 2, 3}};
  u.duration = 1.10;
  return u;
}

double Length(const Phone& p) { return p.end - p.start; }

TEST(Prosody, GlobalDurationScalesEverySegment) {
  ProsodyOptions options;
  options.duration_factor = 1.3;
  const Result<ProsodyPlan> plan = PlanProsody(BabySaw(), 1.2, options);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_NEAR(plan->manipulation.time_map.duration_s(), 1.2 * 1.3, 1e-9);
  const Utterance in = BabySaw();
  ASSERT_EQ(plan->output.phones.size(), in.phones.size());
  for (size_t i = 0; i < in.phones.size(); ++i) {
    EXPECT_NEAR(plan->output.phones[i].start, in.phones[i].start * 1.3, 1e-9) << i;
    // The recording runs on 0.1 s past the segmentation: the last pause takes it in.
    const double end = i + 1 < in.phones.size() ? in.phones[i].end : 1.2;
    EXPECT_NEAR(plan->output.phones[i].end, end * 1.3, 1e-9) << i;
  }
  // The output grid: the same tiers, ending where the output ends, words at their new times.
  ASSERT_EQ(plan->textgrid.tiers.size(), 3u);
  EXPECT_NEAR(plan->textgrid.xmax, 1.2 * 1.3, 1e-9);
  const TextGridTier* words = plan->textgrid.FindTier("words");
  ASSERT_NE(words, nullptr);
  ASSERT_EQ(words->intervals.size(), 4u);
  EXPECT_EQ(words->intervals[1].text, "baby");
  EXPECT_NEAR(words->intervals[1].xmin, 0.26, 1e-9);
  EXPECT_NEAR(words->intervals[2].xmax, 0.94 * 1.3, 1e-9);
}

TEST(Prosody, AFasterEmotionCompressesVowelsMoreThanConsonants) {
  ProsodyOptions options;
  options.emotion = "anger";
  const Result<ProsodyPlan> plan = PlanProsody(BabySaw(), 1.1, options);
  ASSERT_TRUE(plan.ok());
  const Utterance in = BabySaw();
  const auto& out = plan->output.phones;
  const double vowel = Length(out[2]) / Length(in.phones[2]);
  const double stop = Length(out[1]) / Length(in.phones[1]);
  const double continuant = Length(out[5]) / Length(in.phones[5]);
  EXPECT_LT(vowel, continuant);
  EXPECT_LT(continuant, stop);
  EXPECT_LT(stop, 1.0);
  // The speech as a whole runs at the preset's rate.
  double speech_in = 0.0, speech_out = 0.0;
  for (size_t i = 1; i + 1 < in.phones.size(); ++i)
    speech_in += Length(in.phones[i]), speech_out += Length(out[i]);
  EXPECT_NEAR(speech_out / speech_in, (*FindEmotion("anger"))->duration, 1e-9);
  EXPECT_NEAR(Length(out[0]) / Length(in.phones[0]), (*FindEmotion("anger"))->pause_factor, 1e-9);
  EXPECT_GT(plan->manipulation.pitch_level, 1.2);
  EXPECT_GT(plan->manipulation.gain_db.At(0.5), 3.0);
}

TEST(Prosody, EmphasisZeroChangesNothingAndOneStretchesAndRaisesTheWord) {
  ProsodyOptions plain;
  plain.emotion = "anger";
  ProsodyOptions zero = plain, full = plain;
  zero.emphasis = {{{"baby", 0}, 0.0}};
  full.emphasis = {{{"Baby", 0}, 1.0}};
  const Result<ProsodyPlan> a = PlanProsody(BabySaw(), 1.1, plain);
  const Result<ProsodyPlan> b = PlanProsody(BabySaw(), 1.1, zero);
  const Result<ProsodyPlan> c = PlanProsody(BabySaw(), 1.1, full);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  ASSERT_EQ(a->output.phones.size(), b->output.phones.size());
  for (size_t i = 0; i < a->output.phones.size(); ++i)
    EXPECT_EQ(a->output.phones[i].end, b->output.phones[i].end);
  EXPECT_EQ(a->manipulation.pitch_shift_st.points(), b->manipulation.pitch_shift_st.points());

  const EmotionPreset& anger = **FindEmotion("anger");
  // The stressed vowel: stretched by the accent, and raised by the accent plus the emphasised
  // word's level (the middle of the vowel, past the transition).
  const Phone& vowel_a = a->output.phones[2];
  const Phone& vowel_c = c->output.phones[2];
  EXPECT_NEAR(Length(vowel_c) / Length(vowel_a), 1.0 + anger.accent_stretch, 1e-9);
  const double middle_a = 0.5 * (vowel_a.start + vowel_a.end), middle_c = 0.5 * (vowel_c.start + vowel_c.end);
  const double raised =
      c->manipulation.pitch_shift_st.At(middle_c) - a->manipulation.pitch_shift_st.At(middle_a);
  EXPECT_NEAR(
      raised, anger.accent_st + 12.0 * std::log2(anger.pitch_level.extreme / anger.pitch_level.value), 0.05);
  // The stop is not stretched; the other word is untouched.
  EXPECT_NEAR(Length(c->output.phones[1]), Length(a->output.phones[1]), 1e-12);
  EXPECT_NEAR(Length(c->output.phones[6]), Length(a->output.phones[6]), 1e-12);
  ASSERT_EQ(c->changes.size(), 1u);
  EXPECT_EQ(c->changes[0].word, 0u);
}

TEST(Prosody, RepetitionsUseAWeakVowelAndRiseInPitch) {
  ProsodyOptions options;
  options.stutters = {{{"baby", 0}, StutterKind::kRepeat, 3, 0.0}};
  const Result<ProsodyPlan> plan = PlanProsody(BabySaw(), 1.1, options);
  ASSERT_TRUE(plan.ok());
  const auto& out = plan->output.phones;
  // pause, then three units "b ax0 (gap)", then the word itself.
  ASSERT_EQ(out.size(), BabySaw().phones.size() + 9);
  for (int unit = 0; unit < 3; ++unit) {
    const size_t at = 1 + 3 * static_cast<size_t>(unit);
    EXPECT_EQ(out[at].label, "b");
    EXPECT_EQ(out[at + 1].label, "ax0");  // the recording's schwa, not the word's vowel
    EXPECT_EQ(out[at + 2].info.phone_class, PhoneClass::kPause);
    EXPECT_NEAR(Length(out[at + 2]), options.repetition_gap_s, 1e-9);
    EXPECT_EQ(out[at].word, 0);
    const double middle = 0.5 * (out[at + 1].start + out[at + 1].end);
    EXPECT_NEAR(plan->manipulation.pitch_shift_st.At(middle), options.repetition_rise_st * unit, 0.05);
  }
  EXPECT_EQ(out[10].label, "b");
  EXPECT_EQ(out[11].label, "ey1");
  // The word's interval on the output grid spans its repetitions.
  const TextGridTier* words = plan->textgrid.FindTier("words");
  ASSERT_NE(words, nullptr);
  EXPECT_NEAR(words->intervals[1].xmin, out[1].start, 1e-9);
  EXPECT_EQ(plan->changes.at(0).stutter, "repeat x3");
}

TEST(Prosody, ProlongationHoldsTheFirstSoundAndBlocksAreSilent) {
  ProsodyOptions options;
  options.stutters = {{{"saw", 0}, StutterKind::kProlong, 0, 0.8},
                      {{"baby", 0}, StutterKind::kBlock, 0, 0.4}};
  const Result<ProsodyPlan> plan = PlanProsody(BabySaw(), 1.1, options);
  ASSERT_TRUE(plan.ok());
  const auto& out = plan->output.phones;
  // The block joins the leading pause: one pause interval, 0.4 s longer.
  EXPECT_NEAR(Length(out[0]), 0.2 + 0.4, 1e-9);
  EXPECT_EQ(out[5].label, "s");
  EXPECT_NEAR(Length(out[5]), 0.8, 1e-9);  // one interval, however many pieces hold it
  // The held sound rises as it goes on, by a repetition unit's rise.
  const Tier& pitch = plan->manipulation.pitch_shift_st;
  EXPECT_NEAR(pitch.At(out[5].end - 0.05) - pitch.At(out[5].start + 0.05), options.repetition_rise_st, 0.05);
  EXPECT_GT(plan->manipulation.gain_db.At(out[5].end - 0.05),
            plan->manipulation.gain_db.At(out[5].start + 0.05));
  EXPECT_NEAR(plan->manipulation.time_map.duration_s(), 1.1 + 0.4 + (0.8 - 0.12), 1e-9);
}

TEST(Prosody, TheDurationFactorScalesStuttersAndPausesToo) {
  ProsodyOptions once;
  once.emotion = "sadness";
  once.stutters = {{{"baby", 0}, StutterKind::kRepeat, 2, 0.0}, {{"saw", 0}, StutterKind::kProlong, 0, 0.5}};
  ProsodyOptions twice = once;
  twice.duration_factor = 2.0;
  const Result<ProsodyPlan> a = PlanProsody(BabySaw(), 1.1, once);
  const Result<ProsodyPlan> b = PlanProsody(BabySaw(), 1.1, twice);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NEAR(b->manipulation.time_map.duration_s(), 2.0 * a->manipulation.time_map.duration_s(), 1e-9);
  ASSERT_EQ(a->output.phones.size(), b->output.phones.size());
  for (size_t i = 0; i < a->output.phones.size(); ++i) {
    EXPECT_NEAR(b->output.phones[i].end, 2.0 * a->output.phones[i].end, 1e-9) << i;
  }
}

TEST(Prosody, FluencyStuttersOnItsOwnTheSameWayForASeed) {
  ProsodyOptions options;
  options.fluency = 0.0;
  const Result<ProsodyPlan> a = PlanProsody(BabySaw(), 1.1, options);
  const Result<ProsodyPlan> b = PlanProsody(BabySaw(), 1.1, options);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_FALSE(a->changes.empty());
  EXPECT_GT(a->manipulation.time_map.duration_s(), 1.1);
  EXPECT_EQ(a->manipulation.time_map.duration_s(), b->manipulation.time_map.duration_s());
  // Fluency 0 also hesitates between words, on some seeds.
  int hesitations = 0;
  for (uint32_t seed = 1; seed <= 20; ++seed) {
    options.seed = seed;
    const Result<ProsodyPlan> plan = PlanProsody(BabySaw(), 1.1, options);
    ASSERT_TRUE(plan.ok());
    for (const WordChange& change : plan->changes)
      hesitations += change.stutter.starts_with("hesitation") ? 1 : 0;
  }
  EXPECT_GT(hesitations, 0);
  EXPECT_LT(hesitations, 20);
  ProsodyOptions fluent;
  const Result<ProsodyPlan> c = PlanProsody(BabySaw(), 1.1, fluent);
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(c->changes.empty());
  EXPECT_NEAR(c->manipulation.time_map.duration_s(), 1.1, 1e-12);
}

TEST(Prosody, NamesWhatItCannotDo) {
  ProsodyOptions unknown_emotion;
  unknown_emotion.emotion = "boredom";
  const Result<ProsodyPlan> a = PlanProsody(BabySaw(), 1.1, unknown_emotion);
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("boredom"), std::string::npos);
  EXPECT_NE(a.status().message().find("anger"), std::string::npos);  // lists the known ones

  ProsodyOptions missing;
  missing.emphasis = {{{"rules", 0}, 1.0}};
  const Result<ProsodyPlan> b = PlanProsody(BabySaw(), 1.1, missing);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("\"rules\""), std::string::npos);

  ProsodyOptions second;
  second.stutters = {{{"baby", 2}, StutterKind::kRepeat, 2, 0.0}};
  const Result<ProsodyPlan> c = PlanProsody(BabySaw(), 1.1, second);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("#2"), std::string::npos);

  ProsodyOptions too_much;
  too_much.emphasis = {{{"baby", 0}, 1.5}};
  EXPECT_FALSE(PlanProsody(BabySaw(), 1.1, too_much).ok());
  ProsodyOptions phone;
  phone.phone_overrides = {{42, 2.0, 0.0, 0.0}};
  EXPECT_FALSE(PlanProsody(BabySaw(), 1.1, phone).ok());
  // Settings no voice survives are refused, not attempted (a huge range would stall PSOLA).
  for (auto bad :
       {&ProsodyOptions::pitch_factor, &ProsodyOptions::range_factor, &ProsodyOptions::duration_factor}) {
    ProsodyOptions extreme;
    extreme.*bad = 100.0;
    EXPECT_FALSE(PlanProsody(BabySaw(), 1.1, extreme).ok());
    extreme.*bad = std::nan("");
    EXPECT_FALSE(PlanProsody(BabySaw(), 1.1, extreme).ok());
  }
  // An utterance made in code that does not hold together.
  Utterance broken = BabySaw();
  broken.words[1].phone_end = 99;
  const Result<ProsodyPlan> d = PlanProsody(broken, 1.1, ProsodyOptions{});
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("word 1"), std::string::npos);
}

TEST(Emotion, EveryPresetIsThereAndFoundByName) {
  for (const char* name : {"neutral", "happiness", "sadness", "anger", "fear", "disgust", "surprise"}) {
    const Result<const EmotionPreset*> preset = FindEmotion(name);
    ASSERT_TRUE(preset.ok()) << name;
    EXPECT_EQ((*preset)->name, name);
  }
  EXPECT_TRUE(FindEmotion("Anger").ok());
  // Murray & Arnott's directions.
  EXPECT_LT((**FindEmotion("sadness")).duration, (**FindEmotion("disgust")).duration + 1e-9);
  EXPECT_LT((**FindEmotion("sadness")).pitch_range.value, 1.0);
  EXPECT_GT((**FindEmotion("anger")).gain_db.value, (**FindEmotion("happiness")).gain_db.value);
  EXPECT_GT((**FindEmotion("surprise")).final_st, 0.0);
  EXPECT_LT((**FindEmotion("disgust")).pitch_level.value, 1.0);
}

}  // namespace
}  // namespace mimic::speech
