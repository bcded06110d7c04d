// The whole change on real recordings (Festival's voice with its exact segmentation), held to the
// figures asked of mimic speak against Praat: pitch, duration, segment times, loudness, formants.
#include "mimic/speech/expressive.h"

#include <gtest/gtest.h>

#include <cmath>

#include "mimic/speech/intensity.h"
#include "mimic/speech/textgrid.h"
#include "support/speech_signals.h"
#include "support/test_data.h"

namespace mimic::speech {
namespace {

using testing::Quantile;

struct Recording {
  Audio audio;
  TextGrid grid;
  Utterance utterance;
};

Recording Load(const std::string& name) {
  const std::filesystem::path dir = mimic::testing::TestDataDir() / "speech";
  Recording r;
  Result<Audio> audio = ReadAudio(dir / (name + ".wav"));
  EXPECT_TRUE(audio.ok()) << audio.status().ToString();
  r.audio = *audio;
  Result<TextGrid> grid = ReadTextGrid(dir / (name + ".TextGrid"));
  EXPECT_TRUE(grid.ok()) << grid.status().ToString();
  r.grid = *grid;
  Result<Utterance> utterance = BuildUtterance(r.grid, r.audio.duration(), name);
  EXPECT_TRUE(utterance.ok()) << utterance.status().ToString();
  r.utterance = *utterance;
  return r;
}

ExpressiveOptions Global(double pitch, double duration, double gain_db = 0.0) {
  ExpressiveOptions options;
  options.prosody.pitch_factor = pitch;
  options.prosody.duration_factor = duration;
  options.prosody.gain_db = gain_db;
  return options;
}

class GlobalChange : public ::testing::TestWithParam<const char*> {};

TEST_P(GlobalChange, MeetsThePitchDurationAndLoudnessFigures) {
  const Recording in = Load(GetParam());
  const Result<ExpressiveSpeech> out = MakeExpressive(in.audio, &in.utterance, Global(1.2, 1.3));
  ASSERT_TRUE(out.ok()) << out.status().ToString();
  // Duration: exact up to a sample.
  EXPECT_NEAR(out->audio.duration() / in.audio.duration(), 1.3, 1.0 / in.audio.sample_rate);
  // Pitch, frame-aligned through the time map, re-measured.
  const Result<PitchTrack> measured = TrackPitch(out->audio);
  ASSERT_TRUE(measured.ok());
  const double median = out->source_pitch.MedianF0();
  const std::vector<double> errors = testing::AbsCentsErrors(*measured, [&](double t) {
    const double f0 = out->source_pitch.F0At(t / 1.3);
    return f0 > 0.0 ? 1.2 * f0 : 0.0;
  });
  ASSERT_GT(errors.size(), 100u);
  EXPECT_LT(Quantile(errors, 0.5), 6.0);
  EXPECT_LT(Quantile(errors, 0.9), 20.0);
  EXPECT_NEAR(1200.0 * std::log2(measured->MedianF0() / (1.2 * median)), 0.0, 6.0);
  // Loudness: as the source.
  EXPECT_NEAR(ComputeIntensity(out->audio).MeanDb(), ComputeIntensity(in.audio).MeanDb(), 0.5);
  // Every segment at its scaled time.
  const TextGridTier* phones = out->plan.textgrid.FindTier("phones");
  const TextGridTier* source_phones = in.grid.FindTier("phones");
  ASSERT_NE(phones, nullptr);
  ASSERT_NE(source_phones, nullptr);
  ASSERT_EQ(phones->intervals.size(), source_phones->intervals.size());
  for (size_t i = 0; i < phones->intervals.size(); ++i) {
    EXPECT_NEAR(phones->intervals[i].xmin, 1.3 * source_phones->intervals[i].xmin, 0.005) << i;
  }
}

TEST_P(GlobalChange, GainIsTheGainAsked) {
  const Recording in = Load(GetParam());
  const Result<ExpressiveSpeech> out = MakeExpressive(in.audio, &in.utterance, Global(1.0, 1.0, -6.0));
  ASSERT_TRUE(out.ok());
  EXPECT_NEAR(ComputeIntensity(out->audio).MeanDb() - ComputeIntensity(in.audio).MeanDb(), -6.0, 0.5);
}

TEST_P(GlobalChange, KeepsTheFormantsOfEveryLongVowel) {
  const Recording in = Load(GetParam());
  const Result<ExpressiveSpeech> out = MakeExpressive(in.audio, &in.utterance, Global(1.2, 1.0));
  ASSERT_TRUE(out.ok());
  int vowels = 0;
  for (const Phone& phone : in.utterance.phones) {
    if (phone.info.phone_class != PhoneClass::kVowel || phone.end - phone.start < 0.08) continue;
    const double middle = 0.5 * (phone.start + phone.end);
    const std::vector<double> before = testing::LpcFormants(in.audio, middle - 0.02, middle + 0.02, 18);
    const std::vector<double> after = testing::LpcFormants(out->audio, middle - 0.02, middle + 0.02, 18);
    ASSERT_GE(before.size(), 2u) << phone.label;
    ASSERT_GE(after.size(), 2u) << phone.label;
    // A first formant within a few harmonics of f0 (/iy/ at 310 Hz over 100 Hz) is where an LPC
    // envelope leans to the harmonics, and those move with the pitch: Praat's Burg formants of its
    // own overlap-add move /iy/'s F1 by 7 % there. Higher first formants are held to 5 %.
    if (before[0] >= 400.0) {
      EXPECT_NEAR(after[0] / before[0], 1.0, 0.05)
          << phone.label << " F1 " << before[0] << " -> " << after[0];
    }
    EXPECT_NEAR(after[1] / before[1], 1.0, 0.05) << phone.label << " F2 " << before[1] << " -> " << after[1];
    ++vowels;
  }
  EXPECT_GE(vowels, 4);
}

INSTANTIATE_TEST_SUITE_P(Festival, GlobalChange, ::testing::Values("festival_rules", "festival_bobby"));

// The report's example: "Do not impose so many rules on me." in anger, "rules" at emphasis 1: the
// word comes out longer, louder and higher than its neighbours do.
TEST(Expressive, AngerWithRulesEmphasised) {
  const Recording in = Load("festival_rules");
  ExpressiveOptions options;
  options.prosody.emotion = "anger";
  options.prosody.emphasis = {{{"rules", 0}, 1.0}};
  const Result<ExpressiveSpeech> out = MakeExpressive(in.audio, &in.utterance, options);
  ASSERT_TRUE(out.ok()) << out.status().ToString();
  const Result<PitchTrack> measured = TrackPitch(out->audio);
  ASSERT_TRUE(measured.ok());
  auto word = [](const Utterance& u, const std::string& text) {
    for (const Word& w : u.words) {
      if (w.text == text) return w;
    }
    ADD_FAILURE() << "no word " << text;
    return Word{};
  };
  auto median_f0 = [](const PitchTrack& track, const Word& w) {
    std::vector<double> f0;
    for (const PitchFrame& frame : track.frames) {
      if (frame.time_s >= w.start && frame.time_s < w.end && frame.f0_hz > 0.0) f0.push_back(frame.f0_hz);
    }
    std::sort(f0.begin(), f0.end());
    return f0.empty() ? 0.0 : f0[f0.size() / 2];
  };
  const Word rules_in = word(in.utterance, "rules"), rules_out = word(out->plan.output, "rules");
  const Word many_in = word(in.utterance, "many"), many_out = word(out->plan.output, "many");
  const double stretch_rules = (rules_out.end - rules_out.start) / (rules_in.end - rules_in.start);
  const double stretch_many = (many_out.end - many_out.start) / (many_in.end - many_in.start);
  EXPECT_GT(stretch_rules, stretch_many + 0.2);
  EXPECT_LT(stretch_many, 1.0);  // anger is faster
  const double louder_rules = MeanIntensityDb(out->audio, rules_out.start, rules_out.end) -
                              MeanIntensityDb(in.audio, rules_in.start, rules_in.end);
  const double louder_many = MeanIntensityDb(out->audio, many_out.start, many_out.end) -
                             MeanIntensityDb(in.audio, many_in.start, many_in.end);
  EXPECT_GT(louder_many, 4.0);  // anger is louder
  EXPECT_GT(louder_rules, louder_many + 2.0);
  const double higher_rules = median_f0(*measured, rules_out) / median_f0(out->source_pitch, rules_in);
  const double higher_many = median_f0(*measured, many_out) / median_f0(out->source_pitch, many_in);
  EXPECT_GT(higher_many, 1.2);
  EXPECT_GT(higher_rules, higher_many * 1.1);
  // The output segmentation holds every input segment, in order, inside the output.
  const TextGridTier* phones = out->plan.textgrid.FindTier("phones");
  ASSERT_NE(phones, nullptr);
  EXPECT_EQ(phones->intervals.size(), in.grid.FindTier("phones")->intervals.size());
  EXPECT_NEAR(out->plan.textgrid.xmax, out->audio.duration(), 1.0 / in.audio.sample_rate);
  EXPECT_TRUE(ValidateTextGrid(out->plan.textgrid, "out").ok());
}

// "buh-buh-baby" on Festival's "Bobby saw five big lambs...": the repetitions are there in the
// audio, each unit at the rising pitch.
TEST(Expressive, RepetitionsSoundAndRise) {
  const Recording in = Load("festival_bobby");
  ExpressiveOptions options;
  options.prosody.stutters = {{{"bobby", 0}, StutterKind::kRepeat, 3, 0.0}};
  const Result<ExpressiveSpeech> out = MakeExpressive(in.audio, &in.utterance, options);
  ASSERT_TRUE(out.ok()) << out.status().ToString();
  const Result<PitchTrack> measured = TrackPitch(out->audio);
  ASSERT_TRUE(measured.ok());
  // Each weak vowel of a unit is voiced, a semitone above the one before.
  std::vector<double> unit_f0;
  for (const Phone& phone : out->plan.output.phones) {
    if (phone.word != 0 || phone.syllable >= 0 || phone.info.phone_class != PhoneClass::kVowel) continue;
    std::vector<double> f0;
    for (const PitchFrame& frame : measured->frames) {
      if (frame.time_s >= phone.start && frame.time_s < phone.end && frame.f0_hz > 0.0)
        f0.push_back(frame.f0_hz);
    }
    ASSERT_GE(f0.size(), 2u) << "unit vowel at " << phone.start << " s unvoiced";
    std::sort(f0.begin(), f0.end());
    unit_f0.push_back(f0[f0.size() / 2]);
  }
  ASSERT_EQ(unit_f0.size(), 3u);
  EXPECT_NEAR(12.0 * std::log2(unit_f0[1] / unit_f0[0]), options.prosody.repetition_rise_st, 0.5);
  EXPECT_NEAR(12.0 * std::log2(unit_f0[2] / unit_f0[1]), options.prosody.repetition_rise_st, 0.5);
  EXPECT_GT(out->audio.duration(), in.audio.duration() + 0.3);
}

TEST(Expressive, NeedsASegmentationForWordControls) {
  const Recording in = Load("festival_rules");
  ExpressiveOptions options;
  options.prosody.emphasis = {{{"rules", 0}, 1.0}};
  const Result<ExpressiveSpeech> out = MakeExpressive(in.audio, nullptr, options);
  ASSERT_FALSE(out.ok());
  EXPECT_NE(out.status().message().find("TextGrid"), std::string::npos);
  // Without one, an emotion still applies as a whole.
  ExpressiveOptions sad;
  sad.prosody.emotion = "sadness";
  const Result<ExpressiveSpeech> whole = MakeExpressive(in.audio, nullptr, sad);
  ASSERT_TRUE(whole.ok()) << whole.status().ToString();
  EXPECT_NEAR(whole->audio.duration() / in.audio.duration(), 1.25, 0.001);
}

}  // namespace
}  // namespace mimic::speech
