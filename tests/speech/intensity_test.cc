#include "mimic/speech/intensity.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <string>

#include "mimic/speech/audio.h"

namespace mimic::speech {
namespace {

constexpr double kRate = 16000;

Audio Sampled(double duration_s, const std::function<double(double)>& value) {
  Audio audio;
  audio.sample_rate = kRate;
  const long n = std::lround(duration_s * kRate);
  for (long i = 0; i < n; ++i)
    audio.samples.push_back(static_cast<float>(value(static_cast<double>(i) / kRate)));
  return audio;
}

double SineDb(double amplitude) { return 20.0 * std::log10(amplitude / std::sqrt(2.0) / 2e-5); }

Audio Sine(double amplitude, double duration_s = 1.0, double offset = 0.0) {
  return Sampled(duration_s,
                 [&](double t) { return offset + amplitude * std::sin(2 * std::numbers::pi * 200 * t); });
}

TEST(ComputeIntensity, SineLevelIsItsRmsInDbSpl) {
  for (double amplitude : {0.01, 0.1, 0.5}) {
    SCOPED_TRACE("amplitude " + std::to_string(amplitude));
    const IntensityContour contour = ComputeIntensity(Sine(amplitude));
    ASSERT_FALSE(contour.db.empty());
    for (double db : contour.db) EXPECT_NEAR(db, SineDb(amplitude), 0.1);
    EXPECT_NEAR(contour.MeanDb(), SineDb(amplitude), 0.1);
    EXPECT_NEAR(contour.At(0.5), SineDb(amplitude), 0.1);
  }
  // 0.5 full scale: 20 log10(0.5 / sqrt 2 / 2e-5) = 84.95 dB.
  EXPECT_NEAR(SineDb(0.5), 84.95, 0.01);
}

TEST(ComputeIntensity, PlacesFramesAsPraat) {
  // 1 s, 100 Hz minimum pitch: a 64 ms window every 8 ms, centred on 0.5 s. (1 - 0.064) / 0.008
  // falls just short of 117 in binary, so 117 frames, first at 0.036 s: Praat 6.3 says the same.
  const IntensityContour contour = ComputeIntensity(Sine(0.1));
  ASSERT_EQ(contour.db.size(), 117u);
  EXPECT_DOUBLE_EQ(contour.time_step_s, 0.008);
  EXPECT_NEAR(contour.times_s.front(), 0.036, 1e-12);
  EXPECT_NEAR(contour.times_s.back(), 0.964, 1e-12);

  IntensityOptions coarse;
  coarse.min_pitch_hz = 50;
  coarse.time_step_s = 0.05;
  const IntensityContour coarser = ComputeIntensity(Sine(0.1), coarse);
  EXPECT_EQ(coarser.db.size(), 18u);  // floor((1 - 0.128) / 0.05) + 1
  EXPECT_DOUBLE_EQ(coarser.time_step_s, 0.05);
}

TEST(ComputeIntensity, ShowsASixDecibelStep) {
  const Audio step =
      Sampled(1.0, [](double t) { return (t < 0.5 ? 0.1 : 0.2) * std::sin(2 * std::numbers::pi * 200 * t); });
  const IntensityContour contour = ComputeIntensity(step);
  EXPECT_NEAR(contour.At(0.2), SineDb(0.1), 0.1);
  EXPECT_NEAR(contour.At(0.8), SineDb(0.2), 0.1);
  EXPECT_NEAR(contour.At(0.8) - contour.At(0.2), 6.02, 0.1);
  // The window (3.2 periods of 100 Hz effective) blurs the step over a few tens of milliseconds.
  EXPECT_GT(contour.At(0.5), SineDb(0.1) + 1.0);
  EXPECT_LT(contour.At(0.5), SineDb(0.2) - 1.0);
  EXPECT_NEAR(MeanIntensityDb(step, 0.0, 0.5), SineDb(0.1), 0.05);
  EXPECT_NEAR(MeanIntensityDb(step, 0.5, 1.0), SineDb(0.2), 0.05);
}

TEST(ComputeIntensity, RemovesTheMeanUnlessAsked) {
  const Audio offset = Sine(0.1, 1.0, 0.2);
  const IntensityContour centred = ComputeIntensity(offset);
  EXPECT_NEAR(centred.MeanDb(), SineDb(0.1), 0.1);
  IntensityOptions raw;
  raw.subtract_mean = false;
  // Mean square 0.1^2 / 2 + 0.2^2.
  const double with_dc = 10.0 * std::log10((0.005 + 0.04) / 4e-10);
  EXPECT_NEAR(ComputeIntensity(offset, raw).MeanDb(), with_dc, 0.1);
  EXPECT_NEAR(MeanIntensityDb(offset, 0.0, 1.0), SineDb(0.1), 0.05);
}

TEST(ComputeIntensity, SilenceAndEdgeCases) {
  const IntensityContour silence = ComputeIntensity(Sampled(1.0, [](double) { return 0.0; }));
  ASSERT_FALSE(silence.db.empty());
  EXPECT_EQ(silence.db.front(), kSilenceDb);
  EXPECT_EQ(silence.MeanDb(), kSilenceDb);
  // Shorter than the 64 ms window: nothing to measure, as Praat refuses.
  EXPECT_TRUE(ComputeIntensity(Sine(0.1, 0.05)).db.empty());
  IntensityOptions bad;
  bad.min_pitch_hz = 0;
  EXPECT_TRUE(ComputeIntensity(Sine(0.1), bad).db.empty());
  Audio no_rate = Sine(0.1);
  no_rate.sample_rate = 0;
  EXPECT_TRUE(ComputeIntensity(no_rate).db.empty());
  EXPECT_EQ(IntensityContour{}.At(0.1), kSilenceDb);
  EXPECT_EQ(IntensityContour{}.MeanDb(), kSilenceDb);
}

TEST(IntensityContour, InterpolatesAndAveragesEnergy) {
  IntensityContour contour;
  contour.time_step_s = 0.1;
  contour.times_s = {0.1, 0.2};
  contour.db = {60.0, 70.0};
  EXPECT_DOUBLE_EQ(contour.At(0.15), 65.0);
  EXPECT_DOUBLE_EQ(contour.At(0.0), 60.0);
  EXPECT_DOUBLE_EQ(contour.At(0.3), 70.0);
  // Energy mean: 10 log10((10^6 + 10^7) / 2) = 67.40 dB, not the 65 dB of the dB values.
  EXPECT_NEAR(contour.MeanDb(), 67.404, 0.001);
}

TEST(MeanIntensityDb, ClipsToTheAudio) {
  const Audio tone = Sine(0.1);
  EXPECT_NEAR(MeanIntensityDb(tone, -1.0, 2.0), SineDb(0.1), 0.05);
  EXPECT_EQ(MeanIntensityDb(tone, 0.5, 0.5), kSilenceDb);
  EXPECT_EQ(MeanIntensityDb(tone, 0.6, 0.4), kSilenceDb);
  EXPECT_EQ(MeanIntensityDb(tone, 2.0, 3.0), kSilenceDb);
  EXPECT_EQ(MeanIntensityDb(tone, std::numeric_limits<double>::quiet_NaN(), 1.0), kSilenceDb);
  EXPECT_EQ(MeanIntensityDb(Audio{}, 0.0, 1.0), kSilenceDb);
}

TEST(IntensityOptions, ErrorsNameTheField) {
  EXPECT_TRUE(IntensityOptions{}.Validate().ok());
  IntensityOptions options;
  options.min_pitch_hz = -5;
  EXPECT_NE(options.Validate().message().find("min_pitch_hz"), std::string::npos);
  options = {};
  options.time_step_s = -0.01;
  EXPECT_NE(options.Validate().message().find("time_step_s"), std::string::npos);
}

}  // namespace
}  // namespace mimic::speech
