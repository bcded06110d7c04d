#include "mimic/speech/psola.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

namespace mimic::speech {
namespace {

// The source at a fractional sample position: cubic Lagrange through the four nearest samples,
// zero outside the recording.
double SampleAt(const std::vector<float>& source, double position) {
  const double whole = std::floor(position);
  const double u = position - whole;
  const long i = static_cast<long>(whole);
  const long size = static_cast<long>(source.size());
  auto at = [&](long k) { return k >= 0 && k < size ? double{source[static_cast<size_t>(k)]} : 0.0; };
  if (u == 0.0) return at(i);
  const double um = u + 1.0, u1 = u - 1.0, u2 = u - 2.0;
  return -u * u1 * u2 / 6.0 * at(i - 1) + um * u1 * u2 / 2.0 * at(i) - um * u * u2 / 2.0 * at(i + 1) +
         um * u * u1 / 6.0 * at(i + 2);
}

// Adds the source around `source_center` into `out` around `output_center` (both in fractional
// samples, so periods keep their exact length), weighted by a raised-cosine window rising over
// `left` samples and falling over `right`: two neighbouring grains whose facing halves have the
// same width sum to one.
void AddGrain(const std::vector<float>& source,
              double source_center,
              std::vector<float>* out,
              double output_center,
              double left,
              double right,
              double gain) {
  const long first = std::max(0L, static_cast<long>(std::ceil(output_center - left)));
  const long last =
      std::min(static_cast<long>(out->size()) - 1, static_cast<long>(std::floor(output_center + right)));
  const double offset = source_center - output_center;
  for (long o = first; o <= last; ++o) {
    const double d = static_cast<double>(o) - output_center;
    const double half = d < 0.0 ? left : right;
    if (half <= 0.0) continue;
    const double w = 0.5 + 0.5 * std::cos(std::numbers::pi * d / half);
    (*out)[static_cast<size_t>(o)] +=
        static_cast<float>(gain * w * SampleAt(source, static_cast<double>(o) + offset));
  }
}

// Short-time power on a grid of `hop` samples, each the mean square over a window of `width`
// samples centred on it.
std::vector<double> PowerEnvelope(const std::vector<float>& x, long hop, long width) {
  std::vector<double> prefix(x.size() + 1, 0.0);
  for (size_t i = 0; i < x.size(); ++i) prefix[i + 1] = prefix[i] + double{x[i]} * x[i];
  const long n = static_cast<long>(x.size());
  std::vector<double> power((n + hop - 1) / hop + 1);
  for (size_t k = 0; k < power.size(); ++k) {
    const long center = static_cast<long>(k) * hop;
    const long a = std::clamp(center - width / 2, 0L, n), b = std::clamp(center + width / 2, 0L, n);
    power[k] = b > a ? (prefix[b] - prefix[a]) / static_cast<double>(b - a) : 0.0;
  }
  return power;
}

double Interpolate(const std::vector<double>& grid, double position) {
  if (grid.empty()) return 0.0;
  const double p = std::clamp(position, 0.0, static_cast<double>(grid.size() - 1));
  const size_t i = std::min(static_cast<size_t>(p), grid.size() - 1);
  if (i + 1 >= grid.size()) return grid[i];
  const double u = p - static_cast<double>(i);
  return grid[i] + u * (grid[i + 1] - grid[i]);
}

// Brings the output's short-time level back to the source's at the mapped time, times the gain
// tier: overlap-add itself loses level where grains no longer overlap (lowered pitch).
void RestoreLoudness(const Audio& source, const Manipulation& manipulation, Audio* out) {
  const double fs = source.sample_rate;
  const long hop = std::max(1L, std::lround(0.005 * fs));
  const long width = std::max(2L, std::lround(0.03 * fs));
  const std::vector<double> source_power = PowerEnvelope(source.samples, hop, width);
  const std::vector<double> output_power = PowerEnvelope(out->samples, hop, width);
  // What the output's window would hold: the source power at each mapped instant, with the gain.
  std::vector<double> correction(output_power.size(), 1.0);
  const TimeMap& map = manipulation.time_map;
  const long step = std::max(1L, hop / 5);
  double peak_power = 0.0;
  for (double p : source_power) peak_power = std::max(peak_power, p);
  for (size_t k = 0; k < output_power.size(); ++k) {
    const long center = static_cast<long>(k) * hop;
    double expected = 0.0;
    int count = 0;
    for (long i = center - width / 2; i <= center + width / 2; i += step) {
      const double t = static_cast<double>(i) / fs;
      if (t < 0.0 || t >= map.duration_s()) continue;
      ++count;
      const TimeSpan& span = map.SpanAt(t);
      if (span.silent) continue;
      const double s = TimeMap::SourceTime(span, t);
      const double gain = std::pow(10.0, manipulation.gain_db.At(t) / 10.0);
      expected += gain * Interpolate(source_power, s * fs / static_cast<double>(hop));
    }
    if (count == 0) continue;
    expected /= count;
    // Silence and near-silence keep their level: a ratio of two tiny powers is noise.
    if (expected < 1e-6 * peak_power || output_power[k] <= 0.0) continue;
    correction[k] = std::clamp(std::sqrt(expected / output_power[k]), 0.5, 2.0);
  }
  for (size_t i = 0; i < out->samples.size(); ++i) {
    out->samples[i] *= static_cast<float>(Interpolate(correction, static_cast<double>(i) / hop));
  }
}

}  // namespace

Status PsolaOptions::Validate() const {
  if (!(max_period_s > 0.0)) return InvalidArgument("PSOLA: max_period_s must be positive");
  if (!(min_noise_spacing_s > 0.0) || !(max_noise_spacing_s >= min_noise_spacing_s)) {
    return InvalidArgument("PSOLA: noise grain spacing needs 0 < min <= max");
  }
  return Status::Ok();
}

Result<Audio> Resynthesize(const PsolaSource& source,
                           const Manipulation& manipulation,
                           const PsolaOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (source.audio == nullptr || source.track == nullptr || source.marks == nullptr) {
    return InvalidArgument("PSOLA: the source needs its audio, pitch track and pitch marks");
  }
  const Audio& audio = *source.audio;
  const std::vector<double>& marks = *source.marks;
  if (!(audio.sample_rate > 0.0)) return InvalidArgument("PSOLA: the source has no sample rate");
  const TimeMap& map = manipulation.time_map;
  if (map.spans().empty()) return InvalidArgument("PSOLA: the time map is empty");
  if (!(manipulation.pitch_level > 0.0) || !(manipulation.pitch_range >= 0.0)) {
    return InvalidArgument("PSOLA: pitch level must be positive and range not negative");
  }

  const double fs = audio.sample_rate;
  const double median =
      manipulation.pitch_median_hz > 0.0 ? manipulation.pitch_median_hz : source.track->MedianF0();
  const double duration = map.duration_s();
  if (!std::isfinite(duration) || duration > 3600.0) {
    return InvalidArgument("PSOLA: an output of " + std::to_string(duration) + " s is more than an hour");
  }
  Audio out;
  out.sample_rate = fs;
  out.samples.assign(static_cast<size_t>(std::ceil(duration * fs)), 0.0f);

  std::mt19937 random(options.seed);
  std::uniform_real_distribution<double> noise_spacing(options.min_noise_spacing_s,
                                                       options.max_noise_spacing_s);
  auto range_scale = [&](double at) {
    return manipulation.range_scale.empty() ? 1.0 : manipulation.range_scale.At(at);
  };
  auto period_between = [&](size_t a, size_t b) {
    const double gap = marks[b] - marks[a];
    return gap <= options.max_period_s ? gap : 0.0;
  };

  // The f0 asked for at output time u: the source's where u plays from (from the track, not the
  // marks' spacing, so that a single irregular period - a diphone join, a creak - does not repeat
  // through a stretch; the marks' where the track has none), moved by level, range and shift.
  auto target_f0 = [&](double u, double marks_f0) {
    const TimeSpan& at = map.SpanAt(u);
    double f0 = at.silent ? 0.0 : source.track->F0At(TimeMap::SourceTime(at, u));
    if (!(f0 > 0.0)) f0 = marks_f0;
    const double base = median > 0.0 ? median : f0;
    const double target = manipulation.pitch_level * base *
                          std::pow(f0 / base, manipulation.pitch_range * range_scale(u)) *
                          std::exp2(manipulation.pitch_shift_st.At(u) / 12.0);
    // Whatever the tiers ask, a period stays between 0.5 ms (or four samples) and 50 ms.
    return std::isfinite(target) ? std::clamp(target, 20.0, std::min(2000.0, fs / 4.0)) : f0;
  };

  double t = 0.0;                                      // output time of the grain being placed
  double previous_step = options.max_noise_spacing_s;  // back to the grain before it
  bool in_voiced = false;
  while (t < duration) {
    const TimeSpan& span = map.SpanAt(t);
    if (span.silent) {
      previous_step = options.min_noise_spacing_s;
      t += options.min_noise_spacing_s;
      in_voiced = false;
      continue;
    }
    double s = TimeMap::SourceTime(span, t);
    size_t after = static_cast<size_t>(std::upper_bound(marks.begin(), marks.end(), s) - marks.begin());
    const bool voiced = after > 0 && after < marks.size() && period_between(after - 1, after) > 0.0;
    if (voiced && !in_voiced) {
      // Entering a voiced stretch: start on the next source mark's output time, so that the first
      // grain is a whole period from its start.
      const double rate =
          (span.output_end_s - span.output_begin_s) / (span.source_end_s - span.source_begin_s);
      const double shift = (marks[after] - s) * rate;
      if (rate > 0.0 && t + shift < span.output_end_s) {
        t += shift;
        previous_step += shift;
        s = marks[after];
        ++after;
        if (after >= marks.size() || period_between(after - 1, after) == 0.0) --after;
      }
    }
    in_voiced = voiced;
    double step, center, left, right;
    if (voiced) {
      const size_t mark = (s - marks[after - 1] <= marks[after] - s) ? after - 1 : after;
      double period_left = mark > 0 ? period_between(mark - 1, mark) : 0.0;
      double period_right = mark + 1 < marks.size() ? period_between(mark, mark + 1) : 0.0;
      if (period_left == 0.0) period_left = period_right;
      if (period_right == 0.0) period_right = period_left;
      // The period that follows is the one at its middle, not at its start, or a rising pitch
      // would come out late.
      const double marks_f0 = 1.0 / (s < marks[mark] ? period_left : period_right);
      step = 1.0 / target_f0(t + 0.5 / target_f0(t, marks_f0), marks_f0);
      center = marks[mark];
      left = std::min(previous_step, period_left);
      right = std::min(step, period_right);
    } else {
      step = noise_spacing(random);
      center = s;
      left = previous_step;
      right = step;
    }
    const double gain = std::pow(10.0, manipulation.gain_db.At(t) / 20.0);
    AddGrain(audio.samples, center * fs, &out.samples, t * fs, left * fs, right * fs, gain);
    previous_step = step;
    t += step;
  }
  if (options.keep_loudness) RestoreLoudness(audio, manipulation, &out);
  return out;
}

}  // namespace mimic::speech
