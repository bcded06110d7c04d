// Glottal epochs by waveform matching, after Praat's "Sound & Pitch: To PointProcess (cc)".

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "mimic/speech/pitch.h"

namespace mimic::speech {
namespace {

// Each next mark is searched for between these many local periods away.
constexpr double kNearestPeriods = 0.8;
constexpr double kFarthestPeriods = 1.25;
// A mark inside a voiced stretch needs this much similarity to the previous period, and a peak
// above this fraction of the loudest sample (Praat's values).
constexpr double kMinCorrelation = 0.3;
constexpr double kMinRelativePeak = 0.01;
// One mark beyond the stretch's edge is kept only when the match is clear.
constexpr double kMinEdgeCorrelation = 0.7;
constexpr double kMinEdgeRelativePeak = 0.023333;

struct Stretch {
  double begin_s = 0;
  double end_s = 0;
};

// Runs of voiced frames, each frame counting as voiced over its whole step.
std::vector<Stretch> VoicedStretches(const PitchTrack& track, double duration_s) {
  std::vector<Stretch> stretches;
  const double half_step = 0.5 * track.time_step_s;
  for (size_t k = 0; k < track.frames.size();) {
    if (track.frames[k].f0_hz <= 0.0) {
      ++k;
      continue;
    }
    const size_t first = k;
    while (k < track.frames.size() && track.frames[k].f0_hz > 0.0) ++k;
    const double begin = std::max(0.0, track.frames[first].time_s - half_step);
    const double end = std::min(duration_s, track.frames[k - 1].time_s + half_step);
    if (end > begin) stretches.push_back({begin, end});
  }
  return stretches;
}

// Sub-sample offset of a parabola's vertex through three equally spaced values.
double ParabolaOffset(double before, double here, double after) {
  const double curvature = 2.0 * here - before - after;
  return curvature != 0.0 ? 0.5 * (after - before) / curvature : 0.0;
}

// The time of the largest |sample| within [begin_s, end_s], refined between samples.
std::optional<double> StrongestPeak(const Audio& audio, double begin_s, double end_s) {
  const std::vector<float>& x = audio.samples;
  const long n = static_cast<long>(x.size());
  const long first = std::max(0L, static_cast<long>(std::ceil(begin_s * audio.sample_rate)));
  const long last = std::min(n - 1, static_cast<long>(std::floor(end_s * audio.sample_rate)));
  if (last < first) return std::nullopt;
  long best = first;
  for (long i = first; i <= last; ++i) {
    if (std::abs(x[i]) > std::abs(x[best])) best = i;
  }
  double offset = 0.0;
  if (best > 0 && best < n - 1) offset = ParabolaOffset(x[best - 1], x[best], x[best + 1]);
  return (static_cast<double>(best) + std::clamp(offset, -0.5, 0.5)) / audio.sample_rate;
}

struct Match {
  double time_s = 0;
  double correlation = 0;
  double peak = 0;  // largest |sample| in the matched period
};

// Where the period of waveform centred on `mark_s` recurs best, for centres between earliest_s
// and latest_s: the largest local maximum of the normalised cross-correlation, refined by a
// parabola, so the new mark sits on the same waveform feature as the old one.
std::optional<Match> BestMatch(
    const Audio& audio, double mark_s, double period_s, double earliest_s, double latest_s) {
  const std::vector<float>& x = audio.samples;
  const double fs = audio.sample_rate;
  const long n = static_cast<long>(x.size());
  const double half = 0.5 * period_s;
  const long reference_first = std::lround((mark_s - half) * fs);
  const long length = std::lround((mark_s + half) * fs) - reference_first + 1;
  // One extra offset either side, so the extreme offsets have neighbours for the maximum test.
  const long offset_first = static_cast<long>(std::floor((earliest_s - half) * fs)) - reference_first - 1;
  const long offset_last = static_cast<long>(std::ceil((latest_s - half) * fs)) - reference_first + 1;
  if (length < 2 || offset_last - offset_first < 2) return std::nullopt;

  std::vector<double> correlation(offset_last - offset_first + 1, 0.0);
  std::vector<double> peaks(correlation.size(), 0.0);
  for (long offset = offset_first; offset <= offset_last; ++offset) {
    double norm_reference = 0.0, norm_candidate = 0.0, product = 0.0, peak = 0.0;
    for (long j = 0; j < length; ++j) {
      const long i1 = reference_first + j, i2 = i1 + offset;
      if (i1 < 0 || i1 >= n || i2 < 0 || i2 >= n) continue;
      const double a = x[i1], b = x[i2];
      norm_reference += a * a;
      norm_candidate += b * b;
      product += a * b;
      peak = std::max(peak, std::abs(b));
    }
    const size_t k = static_cast<size_t>(offset - offset_first);
    correlation[k] = product != 0.0 ? product / std::sqrt(norm_reference * norm_candidate) : 0.0;
    peaks[k] = peak;
  }

  std::optional<size_t> best;
  for (size_t k = 1; k + 1 < correlation.size(); ++k) {
    const double r = correlation[k];
    if (r > correlation[k - 1] && r >= correlation[k + 1] && (!best || r > correlation[*best])) best = k;
  }
  if (!best) return std::nullopt;
  const size_t k = *best;
  const double before = correlation[k - 1], here = correlation[k], after = correlation[k + 1];
  const double shift = ParabolaOffset(before, here, after);
  Match match;
  match.correlation = here + 0.25 * (after - before) * shift;
  match.peak = peaks[k];
  // The reference window starts at its rounded sample, so the shift is relative to that sample.
  match.time_s = mark_s + (static_cast<double>(offset_first) + static_cast<double>(k) + shift) / fs;
  return match;
}

}  // namespace

std::vector<double> FindPitchMarks(const Audio& audio, const PitchTrack& track) {
  std::vector<double> marks;
  const double fs = audio.sample_rate;
  if (!(fs > 0.0) || audio.samples.empty() || !(track.time_step_s > 0.0)) return marks;
  const double duration = static_cast<double>(audio.samples.size()) / fs;
  double global_peak = 0.0;
  for (float s : audio.samples) global_peak = std::max(global_peak, double{std::abs(s)});
  if (!(global_peak > 0.0)) return marks;

  // The last mark of the previous stretch: a short unvoiced gap must not get its period twice.
  double last_right = -std::numeric_limits<double>::infinity();
  for (const Stretch& stretch : VoicedStretches(track, duration)) {
    const std::optional<double> start = StrongestPeak(audio, stretch.begin_s, stretch.end_s);
    if (!start || track.F0At(*start) <= 0.0) continue;
    marks.push_back(*start);

    for (int direction : {-1, +1}) {
      double t = *start;
      while (true) {
        const double f0 = track.F0At(t);
        // Unvoiced here; or a track that is not this audio's, whose periods would not fit it.
        if (!(f0 > 0.0 && f0 * duration > 1.0 && f0 < 0.5 * fs)) break;
        const double period = 1.0 / f0;
        const double near = t + direction * kNearestPeriods * period;
        const double far = t + direction * kFarthestPeriods * period;
        const std::optional<Match> match =
            BestMatch(audio, t, period, std::min(near, far), std::max(near, far));
        // Without a usable match (none, or one that would not move on) step one period, unmarked.
        const bool moved = match && direction * (match->time_s - t) > 0.5 * period;
        t = moved ? match->time_s : t + direction * period;
        const bool beyond = direction < 0 ? t < stretch.begin_s : t > stretch.end_s;
        const double min_correlation = beyond ? kMinEdgeCorrelation : kMinCorrelation;
        const double min_peak = (beyond ? kMinEdgeRelativePeak : kMinRelativePeak) * global_peak;
        const bool clear = moved && match->correlation > min_correlation && match->peak > min_peak;
        const bool clear_of_previous = direction > 0 || t - last_right > kNearestPeriods * period;
        if (clear && clear_of_previous && t >= 0.0 && t < duration) {
          marks.push_back(t);
          if (direction > 0) last_right = t;
        }
        if (beyond) break;
      }
    }
  }
  std::sort(marks.begin(), marks.end());
  // Neighbouring stretches can mark the same period: keep marks half a shortest period apart.
  std::vector<double> kept;
  double min_gap = std::numeric_limits<double>::infinity();
  for (const PitchFrame& frame : track.frames) {
    if (frame.f0_hz > 0.0) min_gap = std::min(min_gap, 0.5 / frame.f0_hz);
  }
  for (double mark : marks) {
    if (kept.empty() || mark - kept.back() >= min_gap) kept.push_back(mark);
  }
  return kept;
}

}  // namespace mimic::speech
