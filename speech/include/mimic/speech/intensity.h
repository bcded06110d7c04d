// Intensity (loudness) of speech in dB, as Praat's "Sound: To Intensity...": samples are taken as
// pressure in pascals and levels are dB re (2e-5 Pa)^2, so figures compare directly with Praat's.
// Times are in seconds with sample i of the audio at i / sample_rate.
#pragma once

#include <vector>

#include "mimic/core/status.h"
#include "mimic/speech/audio.h"

namespace mimic::speech {

// Level reported for digital silence and where there is nothing to measure (Praat's value).
inline constexpr double kSilenceDb = -300;

struct IntensityOptions {
  double min_pitch_hz = 100;  // lowest f0 to smooth over: the window is 3.2 of its periods
  double time_step_s = 0;     // 0: 0.8 / min_pitch_hz, as Praat
  bool subtract_mean = true;  // remove the local mean (DC) in each window first
  Status Validate() const;
};

struct IntensityContour {
  double time_step_s = 0;
  std::vector<double> times_s, db;  // dB re 2e-5 (Praat's SPL convention, samples as Pa)
  // Linear in dB between frames; the first or last frame's value outside; kSilenceDb if empty.
  double At(double t_s) const;
  // Energy mean, as Praat's "Get mean... energy": the dB of the mean power; kSilenceDb if empty.
  double MeanDb() const;
};

// Squared signal weighted by a Kaiser-Bessel window of effective length 3.2 / min_pitch_hz (6.4
// periods wide in all), frames placed as Praat places them. Empty when the options are invalid, the
// sample rate is not positive or the audio is shorter than the window.
IntensityContour ComputeIntensity(const Audio& audio, const IntensityOptions& options = {});

// Mean intensity in dB of samples [begin,end) s (energy average, the segment's mean removed), for
// loudness per segment; the range is clipped to the audio; kSilenceDb if it holds no samples.
double MeanIntensityDb(const Audio& audio, double begin_s, double end_s);

}  // namespace mimic::speech
