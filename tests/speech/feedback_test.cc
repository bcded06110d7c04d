#include "mimic/speech/feedback.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

namespace mimic::speech {
namespace {

// Frequency of a steady tone from its upward zero crossings.
double ToneHz(const std::vector<float>& x, size_t begin, double sample_rate) {
  double first = -1.0, last = -1.0;
  int crossings = 0;
  for (size_t i = begin + 1; i < x.size(); ++i) {
    if (x[i - 1] < 0.0f && x[i] >= 0.0f) {
      const double t = static_cast<double>(i - 1) + x[i - 1] / (x[i - 1] - x[i]);
      if (first < 0.0)
        first = t;
      else
        ++crossings;
      last = t;
    }
  }
  return crossings > 0 ? crossings * sample_rate / (last - first) : 0.0;
}

TEST(Feedback, DelaysByTheDelayInAnyBlockSize) {
  FeedbackOptions options;
  options.delay_ms = 50.0;
  Result<FeedbackProcessor> processor = FeedbackProcessor::Create(16000, options);
  ASSERT_TRUE(processor.ok());
  EXPECT_DOUBLE_EQ(processor->latency_ms(), 50.0);
  std::vector<float> in(4000, 0.0f), out(4000, 1.0f);
  in[100] = 1.0f;
  // Blocks of 1, 7 and the rest, as an audio device hands them over.
  processor->Process(in.data(), out.data(), 1);
  processor->Process(in.data() + 1, out.data() + 1, 7);
  processor->Process(in.data() + 8, out.data() + 8, in.size() - 8);
  for (size_t i = 0; i < out.size(); ++i) EXPECT_FLOAT_EQ(out[i], i == 100 + 800 ? 1.0f : 0.0f) << i;
}

TEST(Feedback, ShiftsATwelveSemitonesUpAndSixDown) {
  const double fs = 16000;
  std::vector<float> tone(32000);
  for (size_t i = 0; i < tone.size(); ++i)
    tone[i] = static_cast<float>(0.5 * std::sin(2 * std::numbers::pi * 200 * i / fs));
  for (const auto& [semitones, want] : {std::pair{12.0, 400.0}, std::pair{-6.0, 200.0 / std::sqrt(2.0)}}) {
    FeedbackOptions options;
    options.delay_ms = 0.0;
    options.shift_semitones = semitones;
    Result<FeedbackProcessor> processor = FeedbackProcessor::Create(fs, options);
    ASSERT_TRUE(processor.ok());
    EXPECT_DOUBLE_EQ(processor->latency_ms(), 15.0);  // half the 30 ms window
    std::vector<float> out(tone.size());
    processor->Process(tone.data(), out.data(), tone.size());
    EXPECT_NEAR(ToneHz(out, 1600, fs) / want, 1.0, 0.01) << semitones;
  }
}

TEST(Feedback, RefusesSettingsOutsideItsRange) {
  FeedbackOptions long_delay;
  long_delay.delay_ms = 5000;
  EXPECT_FALSE(FeedbackProcessor::Create(16000, long_delay).ok());
  FeedbackOptions big_shift;
  big_shift.shift_semitones = 40;
  EXPECT_FALSE(FeedbackProcessor::Create(16000, big_shift).ok());
  EXPECT_FALSE(FeedbackProcessor::Create(0, FeedbackOptions{}).ok());
}

}  // namespace
}  // namespace mimic::speech
