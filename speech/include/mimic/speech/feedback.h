// Altered auditory feedback for fluency practice: the speaker hears their own voice delayed (DAF)
// and shifted in frequency (FAF). One streaming processor serves files and live audio alike.
#pragma once

#include <vector>

#include "mimic/core/status.h"

namespace mimic::speech {

struct FeedbackOptions {
  double delay_ms = 50.0;        // 50 ms is the shortest delay with the full effect on stuttering
  double shift_semitones = 0.0;  // FAF: +-6 (half an octave) and +-12 are the studied settings
  // The shifter's crossfade window: longer is smoother, shorter answers faster.
  double shift_window_ms = 30.0;
  Status Validate() const;
};

class FeedbackProcessor {
 public:
  static Result<FeedbackProcessor> Create(double sample_rate, const FeedbackOptions& options);

  // `out` gets as many samples as `in`; call with blocks of any size, in order.
  void Process(const float* in, float* out, size_t count);
  // What the speaker hears arrives this much after they speak, not counting the audio device:
  // the delay, plus half the shifter's window when it shifts.
  double latency_ms() const;

 private:
  FeedbackProcessor() = default;
  double sample_rate_ = 0.0;
  double ratio_ = 1.0;          // frequency ratio of the shift
  size_t delay_ = 0;            // samples
  size_t window_ = 0;           // samples
  std::vector<float> history_;  // ring buffer of the input
  size_t write_ = 0;
  double phase_ = 0.0;  // 0..1 through the shifter's window
};

}  // namespace mimic::speech
