// Speech-like test signals with known pitch and formants, the measures the speech tests hold
// output to (aligned pitch error in cents, formants from an LPC envelope), and TextGrid tiers made
// in code.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include "mimic/speech/audio.h"
#include "mimic/speech/pitch.h"
#include "mimic/speech/textgrid.h"

namespace mimic::testing {

// A vowel: band-limited glottal pulses at f0(t) through formant resonators (F1, F2, F3 in Hz), a
// gentle spectral tilt, normalised to `peak`.
inline speech::Audio SyntheticVowel(double seconds,
                                    const std::function<double(double)>& f0_hz,
                                    std::vector<double> formants_hz = {700, 1220, 2600},
                                    double sample_rate = 16000,
                                    double peak = 0.5) {
  const size_t n = static_cast<size_t>(seconds * sample_rate);
  std::vector<double> x(n, 0.0);
  // Pulses at fractional times, each a Hann-windowed sinc so the period is exact between samples.
  for (double t = 0.01; t < seconds - 0.01; t += 1.0 / f0_hz(t)) {
    const double center = t * sample_rate;
    for (long k = static_cast<long>(center) - 8; k <= static_cast<long>(center) + 8; ++k) {
      if (k < 0 || k >= static_cast<long>(n)) continue;
      const double d = static_cast<double>(k) - center;
      const double sinc = std::abs(d) < 1e-12 ? 1.0 : std::sin(std::numbers::pi * d) / (std::numbers::pi * d);
      x[static_cast<size_t>(k)] += sinc * (0.5 + 0.5 * std::cos(std::numbers::pi * d / 9.0));
    }
  }
  double lowpass = 0.0;  // the glottal source's falling spectrum
  for (double& v : x) v = lowpass = 0.9 * lowpass + v;
  for (double f : formants_hz) {
    const double bandwidth = 60.0 + 0.05 * f;
    const double r = std::exp(-std::numbers::pi * bandwidth / sample_rate);
    const double a1 = 2.0 * r * std::cos(2.0 * std::numbers::pi * f / sample_rate), a2 = -r * r;
    double y1 = 0.0, y2 = 0.0;
    for (double& v : x) {
      const double y = (1.0 - r) * v + a1 * y1 + a2 * y2;
      y2 = y1;
      y1 = y;
      v = y;
    }
  }
  double max = 0.0;
  for (double v : x) max = std::max(max, std::abs(v));
  speech::Audio audio;
  audio.sample_rate = sample_rate;
  audio.samples.resize(n);
  for (size_t i = 0; i < n; ++i) audio.samples[i] = static_cast<float>(peak * x[i] / max);
  return audio;
}

// Formant frequencies of [begin, end) s: peaks of an order-`order` LPC envelope, ascending.
inline std::vector<double> LpcFormants(const speech::Audio& audio,
                                       double begin_s,
                                       double end_s,
                                       int order = 10) {
  const size_t a = static_cast<size_t>(begin_s * audio.sample_rate);
  const size_t b = std::min(audio.samples.size(), static_cast<size_t>(end_s * audio.sample_rate));
  std::vector<double> x;
  for (size_t i = a; i < b; ++i) {
    const double w =
        0.54 - 0.46 * std::cos(2.0 * std::numbers::pi * static_cast<double>(i - a) / (b - a - 1));
    const double pre = audio.samples[i] - (i > 0 ? 0.97 * audio.samples[i - 1] : 0.0);  // pre-emphasis
    x.push_back(w * pre);
  }
  std::vector<double> r(static_cast<size_t>(order) + 1, 0.0);
  for (size_t lag = 0; lag < r.size(); ++lag) {
    for (size_t i = lag; i < x.size(); ++i) r[lag] += x[i] * x[i - lag];
  }
  // Levinson-Durbin.
  std::vector<double> lpc(r.size(), 0.0), previous;
  lpc[0] = 1.0;
  double error = r[0];
  for (int i = 1; i <= order; ++i) {
    double k = -r[static_cast<size_t>(i)];
    for (int j = 1; j < i; ++j) k -= lpc[static_cast<size_t>(j)] * r[static_cast<size_t>(i - j)];
    k /= error;
    previous = lpc;
    for (int j = 1; j < i; ++j) lpc[static_cast<size_t>(j)] += k * previous[static_cast<size_t>(i - j)];
    lpc[static_cast<size_t>(i)] = k;
    error *= 1.0 - k * k;
  }
  std::vector<double> envelope;
  const double step_hz = 5.0;
  for (double f = 0.0; f < audio.sample_rate / 2.0; f += step_hz) {
    double re = 0.0, im = 0.0;
    for (size_t j = 0; j < lpc.size(); ++j) {
      const double phase = 2.0 * std::numbers::pi * f / audio.sample_rate * static_cast<double>(j);
      re += lpc[j] * std::cos(phase);
      im -= lpc[j] * std::sin(phase);
    }
    envelope.push_back(1.0 / (re * re + im * im));
  }
  std::vector<double> peaks;
  for (size_t i = 1; i + 1 < envelope.size(); ++i) {
    if (envelope[i] > envelope[i - 1] && envelope[i] >= envelope[i + 1] && i * step_hz > 150.0) {
      peaks.push_back(static_cast<double>(i) * step_hz);
    }
  }
  return peaks;
}

// Pitch error of `out` against what was asked: at every output frame both tracks call voiced,
// 1200 log2(f_out / target(t_out)) in cents, sorted by magnitude.
inline std::vector<double> AbsCentsErrors(const speech::PitchTrack& out,
                                          const std::function<double(double)>& target) {
  std::vector<double> errors;
  for (const speech::PitchFrame& frame : out.frames) {
    const double want = target(frame.time_s);
    if (frame.f0_hz > 0.0 && want > 0.0) errors.push_back(std::abs(1200.0 * std::log2(frame.f0_hz / want)));
  }
  std::sort(errors.begin(), errors.end());
  return errors;
}

// An interval tier spanning its intervals.
inline speech::TextGridTier IntervalTier(std::string name, std::vector<speech::TextGridInterval> intervals) {
  speech::TextGridTier tier;
  tier.name = std::move(name);
  tier.xmin = intervals.front().xmin;
  tier.xmax = intervals.back().xmax;
  tier.intervals = std::move(intervals);
  return tier;
}

inline double Quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  return sorted[std::min(sorted.size() - 1, static_cast<size_t>(q * static_cast<double>(sorted.size())))];
}

}  // namespace mimic::testing
