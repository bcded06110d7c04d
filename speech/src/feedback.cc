#include "mimic/speech/feedback.h"

#include <cmath>
#include <numbers>

namespace mimic::speech {

Status FeedbackOptions::Validate() const {
  if (!(delay_ms >= 0.0 && delay_ms <= 2000.0))
    return InvalidArgument("feedback: the delay must be 0..2000 ms");
  if (!(std::abs(shift_semitones) <= 24.0))
    return InvalidArgument("feedback: the shift must be within +-24 semitones");
  if (!(shift_window_ms >= 5.0 && shift_window_ms <= 200.0)) {
    return InvalidArgument("feedback: the shift window must be 5..200 ms");
  }
  return Status::Ok();
}

Result<FeedbackProcessor> FeedbackProcessor::Create(double sample_rate, const FeedbackOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (!(sample_rate > 0.0)) return InvalidArgument("feedback: no sample rate");
  FeedbackProcessor processor;
  processor.sample_rate_ = sample_rate;
  processor.ratio_ = std::exp2(options.shift_semitones / 12.0);
  processor.delay_ = static_cast<size_t>(std::lround(options.delay_ms * 1e-3 * sample_rate));
  processor.window_ = static_cast<size_t>(std::lround(options.shift_window_ms * 1e-3 * sample_rate));
  if (processor.window_ < 4)
    return InvalidArgument("feedback: the shift window is under four samples at this rate");
  processor.history_.assign(processor.delay_ + processor.window_ + 4, 0.0f);
  return processor;
}

double FeedbackProcessor::latency_ms() const {
  const double shifter = ratio_ != 1.0 ? 0.5 * static_cast<double>(window_) : 0.0;
  return (static_cast<double>(delay_) + shifter) / sample_rate_ * 1e3;
}

void FeedbackProcessor::Process(const float* in, float* out, size_t count) {
  const size_t size = history_.size();
  // The input `delay` samples back, with linear interpolation between samples.
  auto at = [&](double delay) {
    const double position = static_cast<double>(write_ + size) - delay;
    const double whole = std::floor(position);
    const double u = position - whole;
    const size_t i = static_cast<size_t>(whole) % size;
    return static_cast<float>((1.0 - u) * history_[i] + u * history_[(i + 1) % size]);
  };
  const double window = static_cast<double>(window_), delay = static_cast<double>(delay_);
  const double step = std::abs(ratio_ - 1.0) / window;
  for (size_t n = 0; n < count; ++n) {
    history_[write_] = in[n];
    if (ratio_ == 1.0) {
      out[n] = at(delay);
    } else {
      // Two read taps half a window apart slide through the history at the shifted rate; each
      // fades out before it jumps back, and their sin^2 and cos^2 weights sum to one.
      float sum = 0.0f;
      for (double offset : {0.0, 0.5}) {
        double phase = phase_ + offset;
        phase -= std::floor(phase);
        const double tap = ratio_ > 1.0 ? delay + window * (1.0 - phase) : delay + window * phase;
        const double weight = std::sin(std::numbers::pi * phase);
        sum += static_cast<float>(weight * weight) * at(tap);
      }
      out[n] = sum;
      phase_ += step;
      phase_ -= std::floor(phase_);
    }
    write_ = (write_ + 1) % size;
  }
}

}  // namespace mimic::speech
