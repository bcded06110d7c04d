#include "mimic/speech/intensity.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace mimic::speech {
namespace {

constexpr double kReferencePressureSquared = 2e-5 * 2e-5;  // (20 micropascal)^2
// Periods of the lowest pitch in the window's effective length; the window spans twice that.
constexpr double kEffectivePeriods = 3.2;
constexpr double kFramesPerWindow = 4.0;  // default time step: a quarter of the effective length

std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", value);
  return text;
}

double PowerToDb(double power_pa2) {
  const double relative = power_pa2 / kReferencePressureSquared;
  return relative < 1e-30 ? kSilenceDb : 10.0 * std::log10(relative);
}

// Modified Bessel function of the first kind, order 0, by its power series (converges for all x;
// the window needs x up to about 20).
double BesselI0(double x) {
  const double quarter_x2 = 0.25 * x * x;
  double term = 1.0, sum = 1.0;
  for (int k = 1; k < 500 && term > 1e-17 * sum; ++k) {
    term *= quarter_x2 / (static_cast<double>(k) * static_cast<double>(k));
    sum += term;
  }
  return sum;
}

}  // namespace

Status IntensityOptions::Validate() const {
  if (!(std::isfinite(min_pitch_hz) && min_pitch_hz > 0.0)) {
    return InvalidArgument("IntensityOptions.min_pitch_hz: must be positive, got " + Number(min_pitch_hz));
  }
  if (!(std::isfinite(time_step_s) && time_step_s >= 0.0)) {
    return InvalidArgument("IntensityOptions.time_step_s: must be 0 (automatic) or positive, got " +
                           Number(time_step_s));
  }
  return Status::Ok();
}

double IntensityContour::At(double t_s) const {
  if (db.empty() || times_s.size() != db.size()) return kSilenceDb;
  if (!(t_s > times_s.front())) return db.front();
  if (!(t_s < times_s.back())) return db.back();
  const size_t right =
      static_cast<size_t>(std::upper_bound(times_s.begin(), times_s.end(), t_s) - times_s.begin());
  const size_t left = right - 1;
  const double u = (t_s - times_s[left]) / (times_s[right] - times_s[left]);
  return db[left] + u * (db[right] - db[left]);
}

double IntensityContour::MeanDb() const {
  if (db.empty()) return kSilenceDb;
  double power = 0.0;
  for (double level : db) power += std::pow(10.0, level / 10.0);
  return PowerToDb(power / static_cast<double>(db.size()) * kReferencePressureSquared);
}

IntensityContour ComputeIntensity(const Audio& audio, const IntensityOptions& options) {
  IntensityContour contour;
  const double fs = audio.sample_rate;
  if (!options.Validate().ok() || !(std::isfinite(fs) && fs > 0.0)) return contour;
  const double effective_s = kEffectivePeriods / options.min_pitch_hz;
  const double time_step = options.time_step_s > 0.0 ? options.time_step_s : effective_s / kFramesPerWindow;
  const double window_s = 2.0 * effective_s;
  const double duration = static_cast<double>(audio.samples.size()) / fs;
  if (duration < window_s || time_step < 1.0 / fs) return contour;

  const long half = static_cast<long>(std::floor(0.5 * window_s * fs));
  // Kaiser-Bessel, beta = 2 pi^2 + 0.5: side lobes far below anything speech needs.
  std::vector<double> window(2 * half + 1);
  for (long i = -half; i <= half; ++i) {
    const double x = static_cast<double>(i) / (0.5 * window_s * fs);
    window[i + half] =
        BesselI0((2.0 * std::numbers::pi * std::numbers::pi + 0.5) * std::sqrt(std::max(0.0, 1.0 - x * x)));
  }

  // As many whole windows as fit, spread symmetrically over the audio.
  const long frame_count = static_cast<long>(std::floor((duration - window_s) / time_step)) + 1;
  const double first_time = 0.5 * duration - 0.5 * static_cast<double>(frame_count - 1) * time_step;
  contour.time_step_s = time_step;
  contour.times_s.resize(frame_count);
  contour.db.resize(frame_count);
  const long n = static_cast<long>(audio.samples.size());
  for (long k = 0; k < frame_count; ++k) {
    const double t = first_time + static_cast<double>(k) * time_step;
    const long centre = std::lround(t * fs);
    const long first = std::max(0L, centre - half), last = std::min(n - 1, centre + half);
    double mean = 0.0;
    if (options.subtract_mean) {
      for (long i = first; i <= last; ++i) mean += audio.samples[i];
      mean /= static_cast<double>(last - first + 1);
    }
    double weighted = 0.0, weights = 0.0;
    for (long i = first; i <= last; ++i) {
      const double value = audio.samples[i] - mean;
      const double w = window[i - centre + half];
      weighted += value * value * w;
      weights += w;
    }
    contour.times_s[k] = t;
    contour.db[k] = PowerToDb(weights > 0.0 ? weighted / weights : 0.0);
  }
  return contour;
}

double MeanIntensityDb(const Audio& audio, double begin_s, double end_s) {
  const double fs = audio.sample_rate;
  if (!(std::isfinite(fs) && fs > 0.0) || !(begin_s < end_s)) return kSilenceDb;
  const double n = static_cast<double>(audio.samples.size());
  // Samples i with begin <= i / fs < end.
  const double first = std::clamp(std::ceil(begin_s * fs), 0.0, n);
  const double end = std::clamp(std::ceil(end_s * fs), 0.0, n);
  if (!(end > first)) return kSilenceDb;
  const size_t a = static_cast<size_t>(first), b = static_cast<size_t>(end);
  double mean = 0.0;
  for (size_t i = a; i < b; ++i) mean += audio.samples[i];
  mean /= static_cast<double>(b - a);
  double power = 0.0;
  for (size_t i = a; i < b; ++i) {
    const double value = audio.samples[i] - mean;
    power += value * value;
  }
  return PowerToDb(power / static_cast<double>(b - a));
}

}  // namespace mimic::speech
