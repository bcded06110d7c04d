// Time-domain pitch-synchronous overlap-add: new pitch and timing for recorded speech that keeps
// its formants, because each output period is a copy of a source period's waveform, moved, not
// resampled.
#pragma once

#include <cstdint>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/speech/audio.h"
#include "mimic/speech/manipulation.h"
#include "mimic/speech/pitch.h"

namespace mimic::speech {

struct PsolaOptions {
  // Consecutive pitch marks further apart than this bound a voiceless stretch (20 ms: f0 below
  // 50 Hz counts as voiceless, as in Praat).
  double max_period_s = 0.02;
  // Voiceless sound is copied in grains at a random spacing in this range, so that stretched
  // noise does not take on a buzz at the grain rate.
  double min_noise_spacing_s = 0.008;
  double max_noise_spacing_s = 0.012;
  uint32_t seed = 1;  // the same seed, the same output
  // Lowering the pitch leaves gaps between the copied periods and loses loudness (about 2 dB at
  // 0.7 times); restore the source's short-time level, times the gain tier.
  bool keep_loudness = true;
  Status Validate() const;
};

// The source with its analysis: f0 track and pitch marks from pitch.h.
struct PsolaSource {
  const Audio* audio = nullptr;
  const PitchTrack* track = nullptr;
  const std::vector<double>* marks = nullptr;  // seconds, increasing
};

Result<Audio> Resynthesize(const PsolaSource& source,
                           const Manipulation& manipulation,
                           const PsolaOptions& options = {});

}  // namespace mimic::speech
