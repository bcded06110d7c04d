#include "mimic/speech/psola.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "mimic/speech/intensity.h"
#include "support/speech_signals.h"

namespace mimic::speech {
namespace {

using testing::AbsCentsErrors;
using testing::Quantile;

struct Analysed {
  Audio audio;
  PitchTrack track;
  std::vector<double> marks;
  PsolaSource source() const { return {&audio, &track, &marks}; }
};

Analysed Analyse(Audio audio) {
  Analysed a;
  a.audio = std::move(audio);
  Result<PitchTrack> track = TrackPitch(a.audio);
  EXPECT_TRUE(track.ok()) << track.status().ToString();
  a.track = *track;
  a.marks = FindPitchMarks(a.audio, a.track);
  return a;
}

Manipulation Global(double duration_s, double pitch, double stretch) {
  Manipulation m;
  m.time_map = TimeMap::Uniform(duration_s, stretch);
  m.pitch_level = pitch;
  return m;
}

// A vowel whose f0 moves (intonation), so a constant-period shortcut cannot pass.
double Glide(double t) { return 110.0 + 30.0 * std::sin(2.0 * std::numbers::pi * 0.8 * t); }

TEST(Psola, HitsThePitchAndDurationAsked) {
  const Analysed in = Analyse(testing::SyntheticVowel(1.5, Glide));
  const Result<Audio> out = Resynthesize(in.source(), Global(1.5, 1.2, 1.3));
  ASSERT_TRUE(out.ok()) << out.status().ToString();
  EXPECT_EQ(out->samples.size(), static_cast<size_t>(std::ceil(1.5 * 1.3 * 16000)));
  const Result<PitchTrack> measured = TrackPitch(*out);
  ASSERT_TRUE(measured.ok());
  const std::vector<double> errors =
      AbsCentsErrors(*measured, [&](double t) { return 1.2 * in.track.F0At(t / 1.3); });
  ASSERT_GT(errors.size(), 100u);
  EXPECT_LT(Quantile(errors, 0.5), 6.0);
  EXPECT_LT(Quantile(errors, 0.9), 20.0);
}

TEST(Psola, KeepsFormantsWhereResamplingWouldMoveThem) {
  const Analysed in = Analyse(testing::SyntheticVowel(1.0, [](double) { return 120.0; }));
  const Result<Audio> out = Resynthesize(in.source(), Global(1.0, 1.2, 1.0));
  ASSERT_TRUE(out.ok());
  const std::vector<double> before = testing::LpcFormants(in.audio, 0.3, 0.7);
  const std::vector<double> after = testing::LpcFormants(*out, 0.3, 0.7);
  ASSERT_GE(before.size(), 2u);
  ASSERT_GE(after.size(), 2u);
  EXPECT_NEAR(before[0], 700.0, 50.0);  // the measure finds the vowel's own formants
  EXPECT_NEAR(before[1], 1220.0, 60.0);
  EXPECT_NEAR(after[0] / before[0], 1.0, 0.05);
  EXPECT_NEAR(after[1] / before[1], 1.0, 0.05);
  // Played 1.2 times faster, the same vowel's formants move by 20 %: the measure would see it.
  const Analysed fast =
      Analyse(testing::SyntheticVowel(1.0, [](double) { return 144.0; }, {840, 1464, 3120}));
  EXPECT_NEAR(testing::LpcFormants(fast.audio, 0.3, 0.7)[0] / before[0], 1.2, 0.06);
}

TEST(Psola, UnchangedSettingsKeepPitchLevelAndLength) {
  const Analysed in = Analyse(testing::SyntheticVowel(1.0, Glide));
  const Result<Audio> out = Resynthesize(in.source(), Global(1.0, 1.0, 1.0));
  ASSERT_TRUE(out.ok());
  ASSERT_EQ(out->samples.size(), in.audio.samples.size());
  const Result<PitchTrack> measured = TrackPitch(*out);
  ASSERT_TRUE(measured.ok());
  const std::vector<double> errors = AbsCentsErrors(*measured, [&](double t) { return in.track.F0At(t); });
  EXPECT_LT(Quantile(errors, 0.5), 1.0);
  EXPECT_LT(Quantile(errors, 0.9), 3.0);
  EXPECT_NEAR(MeanIntensityDb(*out, 0.1, 0.9), MeanIntensityDb(in.audio, 0.1, 0.9), 0.2);
}

TEST(Psola, LoweredPitchKeepsItsLoudness) {
  const Analysed in = Analyse(testing::SyntheticVowel(1.0, [](double) { return 140.0; }));
  const double before = MeanIntensityDb(in.audio, 0.1, 0.9);
  PsolaOptions plain;
  plain.keep_loudness = false;
  const Result<Audio> lost = Resynthesize(in.source(), Global(1.0, 0.7, 1.0), plain);
  const Result<Audio> kept = Resynthesize(in.source(), Global(1.0, 0.7, 1.0));
  ASSERT_TRUE(lost.ok() && kept.ok());
  EXPECT_LT(MeanIntensityDb(*lost, 0.1, 0.9), before - 1.0);  // what overlap-add alone does
  EXPECT_NEAR(MeanIntensityDb(*kept, 0.1, 0.9), before, 0.5);
}

TEST(Psola, GainTierSetsTheLevel) {
  const Analysed in = Analyse(testing::SyntheticVowel(1.0, Glide));
  Manipulation m = Global(1.0, 1.0, 1.0);
  m.gain_db.Add(0.0, -6.0);
  const Result<Audio> out = Resynthesize(in.source(), m);
  ASSERT_TRUE(out.ok());
  EXPECT_NEAR(MeanIntensityDb(*out, 0.1, 0.9), MeanIntensityDb(in.audio, 0.1, 0.9) - 6.0, 0.3);
}

TEST(Psola, StretchedNoiseKeepsItsLevel) {
  Audio noise;
  noise.sample_rate = 16000;
  std::mt19937 random(3);
  std::normal_distribution<float> gaussian(0.0f, 0.1f);
  for (int i = 0; i < 16000; ++i) noise.samples.push_back(gaussian(random));
  const Analysed in = Analyse(noise);
  EXPECT_TRUE(in.marks.empty());
  const Result<Audio> out = Resynthesize(in.source(), Global(1.0, 1.0, 2.0));
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(out->samples.size(), 32000u);
  EXPECT_NEAR(MeanIntensityDb(*out, 0.1, 1.9), MeanIntensityDb(noise, 0.1, 0.9), 1.0);
}

TEST(Psola, PlaysARepeatedStretchTwiceAndSilenceAsSilence) {
  const Analysed in = Analyse(testing::SyntheticVowel(1.0, Glide));
  Manipulation m;
  m.time_map.Append(0.2, 0.4, 0.2);
  m.time_map.AppendSilence(0.1);
  m.time_map.Append(0.2, 0.4, 0.2);
  const Result<Audio> out = Resynthesize(in.source(), m);
  ASSERT_TRUE(out.ok());
  ASSERT_EQ(out->samples.size(), 8000u);
  // The silence, away from the grains that fade into it, is silent.
  double quiet = 0.0;
  for (size_t i = 3400; i < 4600; ++i) quiet = std::max(quiet, double{std::abs(out->samples[i])});
  EXPECT_LT(quiet, 1e-6);
  // Both plays hold the same sound at the same level.
  EXPECT_NEAR(MeanIntensityDb(*out, 0.03, 0.17), MeanIntensityDb(*out, 0.33, 0.47), 0.5);
  EXPECT_NEAR(MeanIntensityDb(*out, 0.03, 0.17), MeanIntensityDb(in.audio, 0.23, 0.37), 0.5);
}

TEST(Psola, RefusesWhatItCannotDo) {
  const Analysed in = Analyse(testing::SyntheticVowel(0.5, Glide));
  EXPECT_FALSE(Resynthesize(in.source(), Manipulation{}).ok());  // no time map
  EXPECT_FALSE(Resynthesize(PsolaSource{}, Global(0.5, 1.0, 1.0)).ok());
  Manipulation negative = Global(0.5, -1.0, 1.0);
  EXPECT_FALSE(Resynthesize(in.source(), negative).ok());
  PsolaOptions bad;
  bad.min_noise_spacing_s = 0.02;
  bad.max_noise_spacing_s = 0.01;
  EXPECT_FALSE(Resynthesize(in.source(), Global(0.5, 1.0, 1.0), bad).ok());
}

}  // namespace
}  // namespace mimic::speech
