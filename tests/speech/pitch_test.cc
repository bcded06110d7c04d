#include "mimic/speech/pitch.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "mimic/speech/audio.h"
#include "support/test_data.h"

namespace mimic::speech {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kRate = 16000;

// The signal of `value(t)` sampled at `rate` for `duration_s`.
Audio Sampled(double duration_s, const std::function<double(double)>& value, double rate = kRate) {
  Audio audio;
  audio.sample_rate = rate;
  const long n = std::lround(duration_s * rate);
  for (long i = 0; i < n; ++i)
    audio.samples.push_back(static_cast<float>(value(static_cast<double>(i) / rate)));
  return audio;
}

Audio Sine(double f0_hz, double duration_s = 1.0, double rate = kRate) {
  return Sampled(
      duration_s, [&](double t) { return 0.5 * std::sin(2 * kPi * f0_hz * t); }, rate);
}

// A vowel-like sound: Rosenberg glottal pulses whose frequency follows `f0(t)` (0 = silence),
// differentiated (lip radiation) and sent through two formant resonators.
Audio Vowel(double duration_s, const std::function<double(double)>& f0, double rate = kRate) {
  const long n = std::lround(duration_s * rate);
  std::vector<double> flow(n, 0.0);
  double phase = 0.0;  // in periods
  for (long i = 0; i < n; ++i) {
    const double f = f0(static_cast<double>(i) / rate);
    if (f <= 0.0) continue;
    const double p = phase - std::floor(phase);
    constexpr double kOpening = 0.4, kClosing = 0.16;
    if (p < kOpening) {
      flow[i] = 0.5 * (1.0 - std::cos(kPi * p / kOpening));
    } else if (p < kOpening + kClosing) {
      flow[i] = std::cos(0.5 * kPi * (p - kOpening) / kClosing);
    }
    phase += f / rate;
  }
  std::vector<double> signal(n, 0.0);
  for (long i = 1; i < n; ++i) signal[i] = flow[i] - flow[i - 1];
  for (auto [formant, bandwidth] : {std::pair{600.0, 80.0}, std::pair{1200.0, 100.0}}) {
    const double c = -std::exp(-2 * kPi * bandwidth / rate);
    const double b = 2 * std::exp(-kPi * bandwidth / rate) * std::cos(2 * kPi * formant / rate);
    const double a = 1 - b - c;
    double y1 = 0, y2 = 0;
    for (double& x : signal) {
      const double y = a * x + b * y1 + c * y2;
      y2 = y1;
      y1 = y;
      x = y;
    }
  }
  double peak = 0;
  for (double x : signal) peak = std::max(peak, std::abs(x));
  Audio audio;
  audio.sample_rate = rate;
  for (double x : signal) audio.samples.push_back(static_cast<float>(peak > 0 ? 0.5 * x / peak : 0.0));
  return audio;
}

PitchTrack Track(const Audio& audio, const PitchOptions& options = {}) {
  Result<PitchTrack> track = TrackPitch(audio, options);
  EXPECT_TRUE(track.ok()) << track.status().ToString();
  return track.ok() ? *track : PitchTrack{};
}

// Every frame between begin_s and end_s is voiced with f0 within `tolerance` (relative) of f0(t).
void ExpectF0(const PitchTrack& track,
              double begin_s,
              double end_s,
              const std::function<double(double)>& f0,
              double tolerance) {
  int checked = 0;
  for (const PitchFrame& frame : track.frames) {
    if (frame.time_s < begin_s || frame.time_s > end_s) continue;
    ++checked;
    const double expected = f0(frame.time_s);
    EXPECT_NEAR(frame.f0_hz / expected, 1.0, tolerance)
        << "at " << frame.time_s << " s, expected " << expected;
  }
  EXPECT_GT(checked, 10);
}

TEST(TrackPitch, PlacesFramesAsPraat) {
  // 1 s, floor 75 Hz: window 40 ms, step 10 ms, so 97 frames centred on 0.5 s (Praat: 97, first at
  // 0.02 s).
  const PitchTrack track = Track(Sine(100));
  ASSERT_EQ(track.frames.size(), 97u);
  EXPECT_DOUBLE_EQ(track.time_step_s, 0.01);
  EXPECT_NEAR(track.frames.front().time_s, 0.02, 1e-12);
  EXPECT_NEAR(track.frames.back().time_s, 0.98, 1e-12);
}

TEST(TrackPitch, PureTonesWithinATenthOfAPercent) {
  for (double rate : {16000.0, 44100.0}) {
    for (double f0 : {100.0, 150.0, 220.0}) {
      SCOPED_TRACE("f0 " + std::to_string(f0) + " Hz at " + std::to_string(rate) + " Hz");
      const PitchTrack track = Track(Sine(f0, 1.0, rate));
      ExpectF0(
          track, 0.0, 1.0, [&](double) { return f0; }, 0.001);
      EXPECT_NEAR(track.MedianF0(), f0, 0.001 * f0);
      EXPECT_DOUBLE_EQ(track.VoicedFraction(), 1.0);
      for (const PitchFrame& frame : track.frames) EXPECT_GT(frame.strength, 0.95);
    }
  }
}

TEST(TrackPitch, HarmonicRichVowelsWithinATenthOfAPercent) {
  for (double f0 : {100.0, 150.0, 220.0}) {
    SCOPED_TRACE("f0 " + std::to_string(f0) + " Hz");
    const PitchTrack track = Track(Vowel(1.0, [&](double) { return f0; }));
    ExpectF0(
        track, 0.05, 0.95, [&](double) { return f0; }, 0.001);
  }
}

TEST(TrackPitch, FollowsAGlideWithinOnePercent) {
  auto f0 = [](double t) { return 100.0 + 100.0 * t; };
  double phase = 0.0;
  const Audio glide = Sampled(1.0, [&](double t) {
    const double value = 0.5 * std::sin(phase);
    phase += 2 * kPi * f0(t) / kRate;
    return value;
  });
  ExpectF0(Track(glide), 0.0, 1.0, f0, 0.01);
  ExpectF0(Track(Vowel(1.0, f0)), 0.05, 0.95, f0, 0.01);
}

TEST(TrackPitch, StrongSecondHarmonicIsNoOctaveUp) {
  // The second harmonic carries 16 times the fundamental's power; the period is still 1/120 s.
  const Audio tone = Sampled(1.0, [](double t) {
    return 0.1 * std::sin(2 * kPi * 120 * t) + 0.4 * std::sin(2 * kPi * 240 * t + 0.7);
  });
  ExpectF0(
      Track(tone), 0.0, 1.0, [](double) { return 120.0; }, 0.001);
}

TEST(TrackPitch, SilenceAndNoiseAreUnvoiced) {
  const PitchTrack silence = Track(Sampled(1.0, [](double) { return 0.0; }));
  ASSERT_FALSE(silence.frames.empty());
  EXPECT_EQ(silence.VoicedFraction(), 0.0);
  EXPECT_EQ(silence.MedianF0(), 0.0);

  std::mt19937 random(7);
  std::normal_distribution<double> noise(0.0, 0.1);
  const PitchTrack noisy = Track(Sampled(2.0, [&](double) { return noise(random); }));
  EXPECT_LT(noisy.VoicedFraction(), 0.02);
}

TEST(TrackPitch, VoicingStartsAndStopsWithTheVowel) {
  const Audio audio = Vowel(1.1, [](double t) { return t >= 0.3 && t < 0.8 ? 150.0 : 0.0; });
  const PitchTrack track = Track(audio);
  double first = -1, last = -1;
  for (const PitchFrame& frame : track.frames) {
    if (frame.f0_hz <= 0) continue;
    if (first < 0) first = frame.time_s;
    last = frame.time_s;
    EXPECT_NEAR(frame.f0_hz, 150.0, 1.5) << "at " << frame.time_s;
  }
  // Within two frames (20 ms) of the true onset and offset, and voiced throughout.
  EXPECT_NEAR(first, 0.3, 0.02);
  EXPECT_NEAR(last, 0.8, 0.02);
  for (const PitchFrame& frame : track.frames) {
    if (frame.time_s > first && frame.time_s < last) {
      EXPECT_GT(frame.f0_hz, 0.0) << "at " << frame.time_s;
    }
  }
}

TEST(TrackPitch, ErrorsNameTheField) {
  auto message = [](const PitchOptions& options) { return options.Validate().message(); };
  PitchOptions options;
  EXPECT_TRUE(options.Validate().ok());
  options.floor_hz = -1;
  EXPECT_NE(message(options).find("floor_hz"), std::string::npos);
  options = {};
  options.ceiling_hz = 50;
  EXPECT_NE(message(options).find("ceiling_hz"), std::string::npos);
  options = {};
  options.time_step_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message(options).find("time_step_s"), std::string::npos);
  options = {};
  options.max_candidates = 1;
  EXPECT_NE(message(options).find("max_candidates"), std::string::npos);
  options = {};
  options.voicing_threshold = 1.5;
  EXPECT_NE(message(options).find("voicing_threshold"), std::string::npos);
  options = {};
  options.silence_threshold = -0.1;
  EXPECT_NE(message(options).find("silence_threshold"), std::string::npos);
  options = {};
  options.octave_jump_cost = -1;
  EXPECT_NE(message(options).find("octave_jump_cost"), std::string::npos);

  options = {};
  options.floor_hz = -1;
  EXPECT_EQ(TrackPitch(Sine(100), options).status().code(), StatusCode::kInvalidArgument);

  const Result<PitchTrack> short_audio = TrackPitch(Sine(100, 0.03));
  ASSERT_FALSE(short_audio.ok());
  EXPECT_NE(short_audio.status().message().find("shorter than one analysis window"), std::string::npos)
      << short_audio.status().message();

  Audio broken = Sine(100);
  broken.samples[1600] = std::numeric_limits<float>::quiet_NaN();
  const Result<PitchTrack> with_nan = TrackPitch(broken);
  ASSERT_FALSE(with_nan.ok());
  EXPECT_NE(with_nan.status().message().find("sample 1600 (0.1 s)"), std::string::npos)
      << with_nan.status().message();

  Audio no_rate = Sine(100);
  no_rate.sample_rate = 0;
  EXPECT_NE(TrackPitch(no_rate).status().message().find("sample rate"), std::string::npos);

  options = {};
  options.time_step_s = 1e-6;
  EXPECT_NE(TrackPitch(Sine(100), options).status().message().find("time_step_s"), std::string::npos);
}

TEST(PitchTrack, InterpolatesBetweenVoicedFramesOnly) {
  PitchTrack track;
  track.time_step_s = 0.01;
  for (double f0 : {100.0, 110.0, 0.0, 130.0}) {
    track.frames.push_back({0.02 + 0.01 * static_cast<double>(track.frames.size()), f0, 0.9});
  }
  EXPECT_DOUBLE_EQ(track.F0At(0.02), 100.0);
  EXPECT_DOUBLE_EQ(track.F0At(0.025), 105.0);
  EXPECT_DOUBLE_EQ(track.F0At(0.0325), 110.0);  // nearest voiced, neighbour unvoiced: held
  EXPECT_EQ(track.F0At(0.038), 0.0);            // nearest frame unvoiced
  EXPECT_DOUBLE_EQ(track.F0At(0.047), 130.0);
  EXPECT_DOUBLE_EQ(track.F0At(0.016), 100.0);  // within half a step of the first frame
  EXPECT_EQ(track.F0At(0.014), 0.0);           // beyond it
  EXPECT_EQ(track.F0At(0.056), 0.0);
  EXPECT_DOUBLE_EQ(track.MedianF0(), 110.0);
  EXPECT_DOUBLE_EQ(track.VoicedFraction(), 0.75);
  track.frames[2].f0_hz = 120;
  EXPECT_DOUBLE_EQ(track.MedianF0(), 115.0);
  EXPECT_EQ(PitchTrack{}.F0At(0.1), 0.0);
  EXPECT_EQ(PitchTrack{}.VoicedFraction(), 0.0);
}

// A pulse train with known pulse times: each pulse a narrow peak followed by a negative lobe, so
// the waveform is not symmetric and only one feature per period matches.
struct PulseTrain {
  Audio audio;
  std::vector<double> pulses_s;
};

PulseTrain MakePulseTrain(double begin_s, double end_s, double duration_s) {
  PulseTrain train;
  // 120 Hz with a 3 Hz vibrato of +-10 Hz.
  for (double t = begin_s; t < end_s;) {
    train.pulses_s.push_back(t);
    t += 1.0 / (120.0 + 10.0 * std::sin(2 * kPi * 3.0 * t));
  }
  train.audio = Sampled(duration_s, [&](double t) {
    double value = 0;
    for (double p : train.pulses_s) {
      const double d = t - p;
      if (std::abs(d) > 0.004) continue;
      value += 0.5 * std::exp(-0.5 * std::pow(d / 0.0002, 2)) -
               0.3 * std::exp(-0.5 * std::pow((d - 0.0008) / 0.0004, 2));
    }
    return value;
  });
  return train;
}

TEST(FindPitchMarks, FindsEveryPulseOfAPulseTrain) {
  const PulseTrain train = MakePulseTrain(0.2, 0.8, 1.0);
  const PitchTrack track = Track(train.audio);
  const std::vector<double> marks = FindPitchMarks(train.audio, track);
  ASSERT_EQ(marks.size(), train.pulses_s.size());
  double total_error = 0;
  for (size_t i = 0; i < marks.size(); ++i) {
    EXPECT_NEAR(marks[i], train.pulses_s[i], 0.0005) << "pulse " << i;
    total_error += std::abs(marks[i] - train.pulses_s[i]);
  }
  EXPECT_LT(total_error / static_cast<double>(marks.size()), 0.0001);
}

TEST(FindPitchMarks, SpacingIsThePeriodToAFractionOfASample) {
  // 120 Hz: a period of 133.33 samples, so marks cannot simply sit on whole samples.
  const Audio vowel = Vowel(1.0, [](double) { return 120.0; });
  const std::vector<double> marks = FindPitchMarks(vowel, Track(vowel));
  ASSERT_GT(marks.size(), 100u);
  for (size_t i = 1; i < marks.size(); ++i) {
    EXPECT_NEAR((marks[i] - marks[i - 1]) * kRate, kRate / 120.0, 0.1)
        << "between marks " << i - 1 << " and " << i;
  }
}

TEST(FindPitchMarks, SpacingFollowsAGlide) {
  auto f0 = [](double t) { return 100.0 + 100.0 * t; };
  const Audio vowel = Vowel(1.0, f0);
  const std::vector<double> marks = FindPitchMarks(vowel, Track(vowel));
  // About the integral of f0: 150 periods in the second.
  EXPECT_NEAR(static_cast<double>(marks.size()), 150.0, 3.0);
  for (size_t i = 1; i < marks.size(); ++i) {
    const double period = 1.0 / f0(0.5 * (marks[i] + marks[i - 1]));
    EXPECT_NEAR((marks[i] - marks[i - 1]) / period, 1.0, 0.01) << "at " << marks[i] << " s";
  }
}

TEST(FindPitchMarks, NoneWithoutVoicing) {
  const Audio silence = Sampled(1.0, [](double) { return 0.0; });
  EXPECT_TRUE(FindPitchMarks(silence, Track(silence)).empty());
  const Audio tone = Sine(120);
  PitchTrack unvoiced = Track(tone);
  for (PitchFrame& frame : unvoiced.frames) frame.f0_hz = 0;
  EXPECT_TRUE(FindPitchMarks(tone, unvoiced).empty());
  EXPECT_TRUE(FindPitchMarks(tone, PitchTrack{}).empty());
  EXPECT_TRUE(FindPitchMarks(Audio{}, Track(tone)).empty());
}

// The fixtures another part of the suite makes (Festival and espeak-ng speech): f0 in a voice's
// range with hardly an octave jump, and marks one period apart. Synthetic speech has the odd real
// jump at a diphone join (Praat finds the same), and the f0 of a 40 ms window is not every single
// period's, hence the allowances.
TEST(PitchOnSpeech, FixturesTrackCleanly) {
  const std::filesystem::path dir = testing::TestDataDir() / "speech";
  std::vector<std::filesystem::path> wavs;
  if (std::filesystem::is_directory(dir)) {
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (entry.path().extension() == ".wav") wavs.push_back(entry.path());
    }
  }
  if (wavs.empty()) GTEST_SKIP() << "no speech fixtures in " << dir;
  for (const std::filesystem::path& wav : wavs) {
    SCOPED_TRACE(wav.string());
    Result<Audio> audio = ReadAudio(wav);
    ASSERT_TRUE(audio.ok()) << audio.status().ToString();
    const PitchTrack track = Track(*audio);
    EXPECT_GT(track.VoicedFraction(), 0.2);
    EXPECT_GT(track.MedianF0(), 60.0);
    EXPECT_LT(track.MedianF0(), 400.0);
    int steps = 0, jumps = 0;
    for (size_t k = 1; k < track.frames.size(); ++k) {
      const double a = track.frames[k - 1].f0_hz, b = track.frames[k].f0_hz;
      if (a <= 0 || b <= 0) continue;
      ++steps;
      if (std::abs(std::log2(b / a)) > 0.5) ++jumps;
    }
    EXPECT_LE(jumps, steps / 100) << "of " << steps << " frame-to-frame steps";

    const std::vector<double> marks = FindPitchMarks(*audio, track);
    std::vector<double> errors;
    for (size_t i = 1; i < marks.size(); ++i) {
      ASSERT_GT(marks[i], marks[i - 1]);
      const double gap = marks[i] - marks[i - 1];
      const double f0 = track.F0At(0.5 * (marks[i] + marks[i - 1]));
      if (gap > 0.02 || f0 <= 0) continue;  // across an unvoiced stretch
      errors.push_back(std::abs(gap * f0 - 1.0));
    }
    ASSERT_GT(errors.size(), 50u);
    std::sort(errors.begin(), errors.end());
    EXPECT_LT(errors[errors.size() / 2], 0.01) << "median relative difference of gap and period";
    EXPECT_LT(errors[errors.size() * 9 / 10], 0.05) << "90th percentile";
  }
}

}  // namespace
}  // namespace mimic::speech
