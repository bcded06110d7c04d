#include "mimic/speech/pitch.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <numbers>
#include <string>
#include <tuple>
#include <vector>

namespace mimic::speech {
namespace {

constexpr double kPi = std::numbers::pi;

// The frame to frame costs are given per 10 ms and scaled to the time step, as Praat does, so the
// same options give the same path at any time step.
constexpr double kCostTimeStepS = 0.01;
// Autocorrelation lags kept, as a fraction of the window (1.5 longest periods): room for the sinc
// interpolation around the longest-period peaks; the FFT pads the window by as much, so no lag kept
// wraps around.
constexpr double kInterpolationFraction = 0.5;
constexpr int kStrengthSincDepth = 30;
constexpr int kPeakSincDepth = 70;
// Peaks at lags of a few samples need a longer kernel to place them finely.
constexpr int kShortLagSincDepth = 700;
constexpr double kShortLagFrequencyFraction = 0.3;  // of the sample rate

std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", value);
  return text;
}

// Iterative radix-2 FFT of one power-of-two size with precomputed twiddles: the pitch analysis
// needs one size only, and a small transform of our own keeps the speech module free of OpenCV.
// Real and imaginary parts live in separate arrays, which compilers vectorise well.
class Fft {
 public:
  explicit Fft(size_t n) : n_(n), cos_(n / 2), sin_(n / 2), reversed_(n, 0) {
    for (size_t k = 0; k < n / 2; ++k) {
      const double angle = -2.0 * kPi * static_cast<double>(k) / static_cast<double>(n);
      cos_[k] = std::cos(angle);
      sin_[k] = std::sin(angle);
    }
    for (size_t i = 0, j = 0; i < n; ++i) {
      reversed_[i] = j;
      size_t bit = n >> 1;
      for (; bit != 0 && (j & bit) != 0; bit >>= 1) j ^= bit;
      j |= bit;
    }
  }

  size_t size() const { return n_; }

  // Forward transform in place, exponent -2 pi i k n / N, unnormalised.
  void Forward(std::vector<double>* real, std::vector<double>* imag) const {
    double* re = real->data();
    double* im = imag->data();
    for (size_t i = 0; i < n_; ++i) {
      if (i < reversed_[i]) {
        std::swap(re[i], re[reversed_[i]]);
        std::swap(im[i], im[reversed_[i]]);
      }
    }
    for (size_t length = 2; length <= n_; length <<= 1) {
      const size_t half = length / 2, stride = n_ / length;
      for (size_t start = 0; start < n_; start += length) {
        for (size_t k = 0; k < half; ++k) {
          const double wr = cos_[k * stride], wi = sin_[k * stride];
          const size_t a = start + k, b = a + half;
          const double tr = wr * re[b] - wi * im[b], ti = wr * im[b] + wi * re[b];
          re[b] = re[a] - tr;
          im[b] = im[a] - ti;
          re[a] += tr;
          im[a] += ti;
        }
      }
    }
  }

 private:
  size_t n_;
  std::vector<double> cos_, sin_;
  std::vector<size_t> reversed_;
};

// Unnormalised autocorrelations of two real sequences at once: one is given in `real`, the other
// in `imag` (zero-padded to the FFT size), and their autocorrelations come back in the same places.
// `work_real` and `work_imag` are scratch of the same size.
void PairAutocorrelation(const Fft& fft,
                         std::vector<double>* real,
                         std::vector<double>* imag,
                         std::vector<double>* work_real,
                         std::vector<double>* work_imag) {
  const size_t n = fft.size();
  fft.Forward(real, imag);
  const std::vector<double>& zr = *real;
  const std::vector<double>& zi = *imag;
  for (size_t k = 0; k < n; ++k) {
    const size_t mirror = k == 0 ? 0 : n - k;
    // With Z the transform of a + ib: A = (Z[k] + conj Z[n-k]) / 2, B = (Z[k] - conj Z[n-k]) / 2i.
    const double sum_re = zr[k] + zr[mirror], sum_im = zi[k] - zi[mirror];
    const double diff_re = zr[k] - zr[mirror], diff_im = zi[k] + zi[mirror];
    (*work_real)[k] = 0.25 * (sum_re * sum_re + sum_im * sum_im);
    (*work_imag)[k] = 0.25 * (diff_re * diff_re + diff_im * diff_im);
  }
  // Each power spectrum is real and even, so its forward transform equals n times its inverse:
  // one more forward transform gives both autocorrelations, in the real and imaginary parts.
  fft.Forward(work_real, work_imag);
  std::swap(*real, *work_real);
  std::swap(*imag, *work_imag);
}

// Value of y at the real index x, by a sinc kernel tapered with a raised cosine of half-width
// depth + 0.5 samples; the depth shrinks near the ends of y so the kernel stays inside. The taper's
// cos and sin at whole-sample steps are tabled once per depth, so the terms do not depend on each
// other and the sum runs several at a time: the pitch search spends most of its time here.
class SincInterpolator {
 public:
  explicit SincInterpolator(int depth) : depth_(depth), step_(kPi / (depth + 0.5)) {
    for (int k = 0; k <= depth; ++k) {
      cos_k_.push_back(std::cos(k * step_));
      sin_k_.push_back(std::sin(k * step_));
      sign_k_.push_back(k % 2 == 0 ? 1.0 : -1.0);
    }
  }

  double operator()(const std::vector<double>& y, double x) const {
    const long n = static_cast<long>(y.size());
    if (x <= 0.0) return y.front();
    if (x >= static_cast<double>(n - 1)) return y.back();
    const long left = static_cast<long>(std::floor(x));
    const double phase = x - static_cast<double>(left);
    if (phase == 0.0) return y[left];
    const long depth = std::min<long>({depth_, left + 1, n - 1 - left});
    const double step = kPi / (static_cast<double>(depth) + 0.5);
    // Near the ends the kernel is shorter, and its taper another: the recurrence serves those.
    if (depth != depth_) return Recurrence(y, left, phase, depth, step);
    // Left of x the distances are phase + k, right of it 1 - phase + k; sin(pi d) alternates.
    const double left_cos = std::cos(phase * step), left_sin = std::sin(phase * step);
    const double right_cos = std::cos((1.0 - phase) * step), right_sin = std::sin((1.0 - phase) * step);
    const double* below = y.data() + left;
    const double* above = y.data() + left + 1;
    double sum = 0.0;
    for (long k = 0; k < depth; ++k) {
      const double taper_left = 1.0 + left_cos * cos_k_[k] - left_sin * sin_k_[k];
      const double taper_right = 1.0 + right_cos * cos_k_[k] - right_sin * sin_k_[k];
      sum += sign_k_[k] * (below[-k] * taper_left / (phase + k) + above[k] * taper_right / (1.0 - phase + k));
    }
    return 0.5 * std::sin(kPi * phase) / kPi * sum;
  }

 private:
  static double Recurrence(const std::vector<double>& y, long left, double phase, long depth, double step) {
    const double cos_step = std::cos(step), sin_step = std::sin(step);
    const double sin_phase = std::sin(kPi * phase);
    double result = 0.0;
    // Left of x the distances are phase, phase + 1, ...; right of it 1 - phase, 2 - phase, ...
    // and sin(pi (1 - phase)) = sin(pi phase).
    for (const auto& [first, direction, nearest] :
         {std::tuple{left, -1L, phase}, std::tuple{left + 1, 1L, 1.0 - phase}}) {
      double distance = nearest, sign_sin = sin_phase;
      double taper_cos = std::cos(distance * step), taper_sin = std::sin(distance * step);
      for (long k = 0, j = first; k < depth; ++k, j += direction) {
        result += y[j] * sign_sin / (kPi * distance) * 0.5 * (1.0 + taper_cos);
        distance += 1.0;
        sign_sin = -sign_sin;
        const double next_cos = taper_cos * cos_step - taper_sin * sin_step;
        taper_sin = taper_sin * cos_step + taper_cos * sin_step;
        taper_cos = next_cos;
      }
    }
    return result;
  }

  long depth_;
  double step_;
  std::vector<double> cos_k_, sin_k_, sign_k_;
};

const SincInterpolator kStrengthSinc(kStrengthSincDepth);
const SincInterpolator kPeakSinc(kPeakSincDepth);
const SincInterpolator kShortLagSinc(kShortLagSincDepth);

// Brent's method (golden sections with parabolic steps): the x in [a, b] where f is largest, for
// an f with one maximum there. Returns x and writes f(x).
template <typename Function>
double Maximize(Function f, double a, double b, double* value) {
  constexpr double kGolden = 0.3819660112501051;  // (3 - sqrt 5) / 2
  // A lag to a millionth of itself: f0 to 0.002 cents, far below what a frame can resolve, in
  // half the evaluations of machine precision.
  constexpr double kRelativeTolerance = 1e-6;
  constexpr double kAbsoluteTolerance = 1e-10;
  double x = a + kGolden * (b - a), w = x, v = x;
  double fx = -f(x), fw = fx, fv = fx;  // minimise -f
  double step = 0.0, previous_step = 0.0;
  for (int iteration = 0; iteration < 100; ++iteration) {
    const double middle = 0.5 * (a + b);
    const double tolerance = kRelativeTolerance * std::abs(x) + kAbsoluteTolerance;
    if (std::abs(x - middle) <= 2.0 * tolerance - 0.5 * (b - a)) break;
    bool golden = true;
    if (std::abs(previous_step) > tolerance) {
      // The vertex of the parabola through (x, fx), (w, fw), (v, fv).
      const double r = (x - w) * (fx - fv);
      double q = (x - v) * (fx - fw);
      double p = (x - v) * q - (x - w) * r;
      q = 2.0 * (q - r);
      if (q > 0.0) p = -p;
      q = std::abs(q);
      const double older_step = previous_step;
      previous_step = step;
      if (std::abs(p) < std::abs(0.5 * q * older_step) && p > q * (a - x) && p < q * (b - x)) {
        step = p / q;
        const double u = x + step;
        if (u - a < 2.0 * tolerance || b - u < 2.0 * tolerance) {
          step = x < middle ? tolerance : -tolerance;
        }
        golden = false;
      }
    }
    if (golden) {
      previous_step = x < middle ? b - x : a - x;
      step = kGolden * previous_step;
    }
    const double u = std::abs(step) >= tolerance ? x + step : x + (step > 0.0 ? tolerance : -tolerance);
    const double fu = -f(u);
    if (fu <= fx) {
      (u < x ? b : a) = x;
      v = w, fv = fw;
      w = x, fw = fx;
      x = u, fx = fu;
    } else {
      (u < x ? a : b) = u;
      if (fu <= fw || w == x) {
        v = w, fv = fw;
        w = u, fw = fu;
      } else if (fu <= fv || v == x || v == w) {
        v = u, fv = fu;
      }
    }
  }
  *value = -fx;
  return x;
}

struct Candidate {
  double f0_hz = 0;  // 0: voiceless
  double strength = 0;
  long lag = 0;  // the integer lag of the autocorrelation peak
};

struct FrameAnalysis {
  double relative_peak = 0;           // local peak over the global peak, at most 1
  std::vector<Candidate> candidates;  // voiceless first
};

// Analyses the frames of one audio, holding what they share: the window and its autocorrelation,
// the FFT and its buffers, and the audio's global peak.
class FrameAnalyzer {
 public:
  FrameAnalyzer(const Audio& audio, const PitchOptions& options, int max_candidates)
      : audio_(audio), options_(options), max_candidates_(max_candidates), fs_(audio.sample_rate) {
    const double window_s = 3.0 / options.floor_hz;
    half_window_ = static_cast<long>(std::floor(window_s * fs_)) / 2 - 1;
    window_samples_ = 2 * half_window_;
    period_samples_ = static_cast<long>(std::floor(fs_ / options.floor_hz));
    half_period_ = period_samples_ / 2 + 1;
    max_lag_ = std::min(static_cast<long>(std::floor(static_cast<double>(window_samples_) / 3.0)) + 2,
                        window_samples_);
    interpolation_lags_ =
        static_cast<long>(std::floor(static_cast<double>(window_samples_) * kInterpolationFraction));
    size_t fft_size = 1;
    while (static_cast<double>(fft_size) <
           static_cast<double>(window_samples_) * (1.0 + kInterpolationFraction)) {
      fft_size *= 2;
    }
    fft_ = Fft(fft_size);

    window_.resize(window_samples_);
    for (long i = 0; i < window_samples_; ++i) {
      window_[i] = 0.5 - 0.5 * std::cos(2.0 * kPi * static_cast<double>(i + 1) /
                                        static_cast<double>(window_samples_ + 1));
    }
    // The window's own normalised autocorrelation, by which each frame's is divided so a periodic
    // signal gives peaks near 1 at every multiple of its period.
    ResetBuffers();
    std::copy(window_.begin(), window_.end(), real_.begin());
    PairAutocorrelation(fft_, &real_, &imag_, &work_real_, &work_imag_);
    window_autocorrelation_.resize(interpolation_lags_ + 1);
    for (long lag = 0; lag <= interpolation_lags_; ++lag) {
      window_autocorrelation_[lag] = real_[lag] / real_[0];
    }

    double mean = 0.0;
    for (float s : audio.samples) mean += s;
    mean /= static_cast<double>(audio.samples.size());
    for (float s : audio.samples) global_peak_ = std::max(global_peak_, std::abs(s - mean));
  }

  double global_peak() const { return global_peak_; }

  // Analyses the frames centred at time_a and time_b: two real frames share one complex FFT.
  void AnalyzePair(double time_a, double time_b, FrameAnalysis* a, FrameAnalysis* b) {
    ResetBuffers();
    FillFrame(time_a, &real_, &a->relative_peak);
    FillFrame(time_b, &imag_, &b->relative_peak);
    PairAutocorrelation(fft_, &real_, &imag_, &work_real_, &work_imag_);
    FindCandidates(real_, a);
    FindCandidates(imag_, b);
  }

 private:
  void ResetBuffers() {
    for (std::vector<double>* buffer : {&real_, &imag_, &work_real_, &work_imag_}) {
      buffer->assign(fft_.size(), 0.0);
    }
  }

  // The Hanning-windowed frame, with the local mean (one longest period either way) removed first
  // so a DC offset does not look periodic.
  void FillFrame(double time_s, std::vector<double>* frame, double* relative_peak) {
    const long n = static_cast<long>(audio_.samples.size());
    const long centre = static_cast<long>(std::floor(time_s * fs_));
    const long mean_begin = std::max(0L, centre + 1 - period_samples_);
    const long mean_end = std::min(n, centre + period_samples_ + 1);
    double mean = 0.0;
    for (long i = mean_begin; i < mean_end; ++i) mean += audio_.samples[i];
    if (mean_end > mean_begin) mean /= static_cast<double>(mean_end - mean_begin);

    const long first = centre + 1 - half_window_;
    double peak = 0.0;
    for (long j = 0; j < window_samples_; ++j) {
      const long i = first + j;
      const double value = i >= 0 && i < n ? (audio_.samples[i] - mean) * window_[j] : 0.0;
      (*frame)[j] = value;
      // The peak near the centre, half a longest period either way, decides silence.
      if (j >= half_window_ - half_period_ && j < half_window_ + half_period_) {
        peak = std::max(peak, std::abs(value));
      }
    }
    *relative_peak = global_peak_ > 0.0 ? std::min(1.0, peak / global_peak_) : 0.0;
  }

  void FindCandidates(const std::vector<double>& autocorrelation, FrameAnalysis* frame) const {
    frame->candidates.assign(1, Candidate{});  // voiceless is always a candidate
    const double energy = autocorrelation[0];
    if (frame->relative_peak == 0.0 || !(energy > 0.0)) return;
    // r over lags -M..M (index lag + M): symmetric, so the interpolation near lag 0 has neighbours.
    const long m = interpolation_lags_;
    std::vector<double> r(2 * m + 1);
    for (long lag = 0; lag <= m; ++lag) {
      r[m + lag] = r[m - lag] = autocorrelation[lag] / (energy * window_autocorrelation_[lag]);
    }

    const double floor_hz = options_.floor_hz;
    auto octave_weighted = [&](const Candidate& c) {
      return c.strength - options_.octave_cost * std::log2(floor_hz / c.f0_hz);
    };
    for (long lag = 2; lag < max_lag_ && lag < m; ++lag) {
      const double here = r[m + lag], before = r[m + lag - 1], after = r[m + lag + 1];
      if (!(here > 0.5 * options_.voicing_threshold && here > before && here >= after)) continue;
      const double slope = 0.5 * (after - before), curvature = 2.0 * here - before - after;
      const double peak_lag = static_cast<double>(lag) + slope / curvature;
      Candidate candidate{fs_ / peak_lag, kStrengthSinc(r, static_cast<double>(m) + peak_lag), lag};
      // Short windows can overshoot 1; reflect.
      if (candidate.strength > 1.0) candidate.strength = 1.0 / candidate.strength;
      if (static_cast<int>(frame->candidates.size()) < max_candidates_) {
        frame->candidates.push_back(candidate);
        continue;
      }
      // Full: replace the weakest, where higher frequencies count as stronger.
      auto weakest = std::min_element(
          frame->candidates.begin() + 1,
          frame->candidates.end(),
          [&](const Candidate& x, const Candidate& y) { return octave_weighted(x) < octave_weighted(y); });
      if (octave_weighted(candidate) > octave_weighted(*weakest)) *weakest = candidate;
    }

    // Refine each peak by maximising the sinc interpolation of r within a sample either way.
    for (size_t i = 1; i < frame->candidates.size(); ++i) {
      Candidate& c = frame->candidates[i];
      const SincInterpolator& sinc = c.f0_hz > kShortLagFrequencyFraction * fs_ ? kShortLagSinc : kPeakSinc;
      const double centre = static_cast<double>(m + c.lag);
      double strength = 0.0;
      const double index =
          Maximize([&](double x) { return sinc(r, x); }, centre - 1.0, centre + 1.0, &strength);
      c.f0_hz = fs_ / (index - static_cast<double>(m));
      c.strength = strength > 1.0 ? 1.0 / strength : strength;
    }
  }

  const Audio& audio_;
  const PitchOptions& options_;
  int max_candidates_;
  double fs_;
  long half_window_ = 0, window_samples_ = 0, period_samples_ = 0, half_period_ = 0;
  long max_lag_ = 0, interpolation_lags_ = 0;
  Fft fft_{1};
  std::vector<double> window_, window_autocorrelation_;
  std::vector<double> real_, imag_, work_real_, work_imag_;  // FFT buffers, reused frame to frame
  double global_peak_ = 0.0;
};

// The most likely sequence of candidates: each frame's own strength, less the cost of octave jumps
// and voicing changes between frames.
std::vector<size_t> FindPath(const std::vector<FrameAnalysis>& frames,
                             const PitchOptions& options,
                             double ceiling_hz,
                             double time_step_s) {
  const double step_correction = kCostTimeStepS / time_step_s;
  const double jump_cost = options.octave_jump_cost * step_correction;
  const double voicing_cost = options.voiced_unvoiced_cost * step_correction;
  auto voiced = [&](double f) { return f > 0.0 && f < ceiling_hz; };

  std::vector<std::vector<double>> score(frames.size());
  std::vector<std::vector<size_t>> from(frames.size());
  for (size_t k = 0; k < frames.size(); ++k) {
    const FrameAnalysis& frame = frames[k];
    // Quiet frames get a stronger voiceless candidate, up to the voicing threshold plus 2.
    double unvoiced =
        options.silence_threshold <= 0.0
            ? 0.0
            : 2.0 - frame.relative_peak / (options.silence_threshold / (1.0 + options.voicing_threshold));
    unvoiced = options.voicing_threshold + std::max(0.0, unvoiced);
    score[k].resize(frame.candidates.size());
    from[k].resize(frame.candidates.size(), 0);
    for (size_t c = 0; c < frame.candidates.size(); ++c) {
      const double f = frame.candidates[c].f0_hz;
      score[k][c] = voiced(f) ? frame.candidates[c].strength - options.octave_cost * std::log2(ceiling_hz / f)
                              : unvoiced;
    }
  }
  for (size_t k = 1; k < frames.size(); ++k) {
    const std::vector<Candidate>& previous = frames[k - 1].candidates;
    const std::vector<Candidate>& current = frames[k].candidates;
    for (size_t c = 0; c < current.size(); ++c) {
      const double f2 = current[c].f0_hz;
      double best = -1e300;
      size_t best_from = 0;
      for (size_t p = 0; p < previous.size(); ++p) {
        const double f1 = previous[p].f0_hz;
        double transition = 0.0;
        if (voiced(f1) != voiced(f2)) {
          transition = voicing_cost;
        } else if (voiced(f2)) {
          transition = jump_cost * std::abs(std::log2(f1 / f2));
        }
        const double value = score[k - 1][p] - transition;
        if (value > best) {
          best = value;
          best_from = p;
        }
      }
      score[k][c] += best;
      from[k][c] = best_from;
    }
  }
  std::vector<size_t> path(frames.size(), 0);
  if (frames.empty()) return path;
  const std::vector<double>& last = score.back();
  path.back() = static_cast<size_t>(std::max_element(last.begin(), last.end()) - last.begin());
  for (size_t k = frames.size() - 1; k > 0; --k) path[k - 1] = from[k][path[k]];
  return path;
}

}  // namespace

Status PitchOptions::Validate() const {
  auto bad = [](const char* field, const std::string& what, double value) {
    return InvalidArgument(std::string("PitchOptions.") + field + ": " + what + ", got " + Number(value));
  };
  if (!(std::isfinite(floor_hz) && floor_hz > 0.0)) return bad("floor_hz", "must be positive", floor_hz);
  if (!(std::isfinite(ceiling_hz) && ceiling_hz > floor_hz)) {
    return bad("ceiling_hz", "must be above floor_hz (" + Number(floor_hz) + " Hz)", ceiling_hz);
  }
  if (!(std::isfinite(time_step_s) && time_step_s >= 0.0)) {
    return bad("time_step_s", "must be 0 (automatic) or positive", time_step_s);
  }
  if (max_candidates < 2) return bad("max_candidates", "must be at least 2", max_candidates);
  if (!(silence_threshold >= 0.0 && silence_threshold <= 1.0)) {
    return bad("silence_threshold", "must be in [0, 1]", silence_threshold);
  }
  if (!(voicing_threshold >= 0.0 && voicing_threshold <= 1.0)) {
    return bad("voicing_threshold", "must be in [0, 1]", voicing_threshold);
  }
  if (!(std::isfinite(octave_cost) && octave_cost >= 0.0)) {
    return bad("octave_cost", "must be finite and not negative", octave_cost);
  }
  if (!(std::isfinite(octave_jump_cost) && octave_jump_cost >= 0.0)) {
    return bad("octave_jump_cost", "must be finite and not negative", octave_jump_cost);
  }
  if (!(std::isfinite(voiced_unvoiced_cost) && voiced_unvoiced_cost >= 0.0)) {
    return bad("voiced_unvoiced_cost", "must be finite and not negative", voiced_unvoiced_cost);
  }
  return Status::Ok();
}

double PitchTrack::F0At(double t_s) const {
  if (frames.empty() || !(time_step_s > 0.0) || !std::isfinite(t_s)) return 0.0;
  const double position = (t_s - frames.front().time_s) / time_step_s;
  const double count = static_cast<double>(frames.size());
  if (!(position > -1.0 && position < count)) return 0.0;  // also keeps the casts below in range
  const double left = std::floor(position);
  double phase = position - left;
  long near = static_cast<long>(left), far = near + 1;
  if (phase >= 0.5) {
    std::swap(near, far);
    phase = 1.0 - phase;
  }
  const long last = static_cast<long>(frames.size()) - 1;
  if (near < 0 || near > last) return 0.0;
  const double f_near = frames[near].f0_hz;
  if (f_near <= 0.0) return 0.0;
  if (far < 0 || far > last || frames[far].f0_hz <= 0.0) return f_near;
  return f_near + phase * (frames[far].f0_hz - f_near);
}

double PitchTrack::MedianF0() const {
  std::vector<double> voiced;
  for (const PitchFrame& frame : frames) {
    if (frame.f0_hz > 0.0) voiced.push_back(frame.f0_hz);
  }
  if (voiced.empty()) return 0.0;
  const size_t middle = voiced.size() / 2;
  std::nth_element(voiced.begin(), voiced.begin() + static_cast<long>(middle), voiced.end());
  if (voiced.size() % 2 == 1) return voiced[middle];
  const double upper = voiced[middle];
  const double lower = *std::max_element(voiced.begin(), voiced.begin() + static_cast<long>(middle));
  return 0.5 * (lower + upper);
}

double PitchTrack::VoicedFraction() const {
  if (frames.empty()) return 0.0;
  const auto voiced =
      std::count_if(frames.begin(), frames.end(), [](const PitchFrame& f) { return f.f0_hz > 0.0; });
  return static_cast<double>(voiced) / static_cast<double>(frames.size());
}

Result<PitchTrack> TrackPitch(const Audio& audio, const PitchOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  const double fs = audio.sample_rate;
  if (!(std::isfinite(fs) && fs > 0.0)) {
    return InvalidArgument("pitch analysis: sample rate must be positive, got " + Number(fs));
  }
  for (size_t i = 0; i < audio.samples.size(); ++i) {
    if (!std::isfinite(audio.samples[i])) {
      return InvalidArgument("pitch analysis: sample " + std::to_string(i) + " (" +
                             Number(static_cast<double>(i) / fs) + " s) is not a finite number");
    }
  }
  const double duration = static_cast<double>(audio.samples.size()) / fs;
  const double window_s = 3.0 / options.floor_hz;
  if (duration < window_s) {
    return InvalidArgument("pitch analysis: the audio (" + Number(duration) +
                           " s) is shorter than one analysis window, 3 periods of floor_hz = " +
                           Number(options.floor_hz) + " Hz (" + Number(window_s) + " s)");
  }
  if (static_cast<long>(std::floor(window_s * fs)) / 2 - 1 < 2) {
    return InvalidArgument("pitch analysis: floor_hz = " + Number(options.floor_hz) +
                           " Hz gives a window of under 6 samples at " + Number(fs) + " Hz");
  }
  const double time_step = options.time_step_s > 0.0 ? options.time_step_s : 0.75 / options.floor_hz;
  if (time_step < 1.0 / fs) {
    return InvalidArgument("PitchOptions.time_step_s: must be at least one sample period (" +
                           Number(1.0 / fs) + " s), got " + Number(time_step));
  }
  const double ceiling = std::min(options.ceiling_hz, 0.5 * fs);
  const int max_candidates =
      std::max(options.max_candidates, static_cast<int>(std::floor(ceiling / options.floor_hz)));

  // As many whole windows as fit, spread symmetrically over the audio.
  const long frame_count = static_cast<long>(std::floor((duration - window_s) / time_step)) + 1;
  const double first_time = 0.5 * duration - 0.5 * static_cast<double>(frame_count - 1) * time_step;

  PitchTrack track;
  track.time_step_s = time_step;
  track.frames.resize(frame_count);
  for (long k = 0; k < frame_count; ++k)
    track.frames[k].time_s = first_time + static_cast<double>(k) * time_step;

  FrameAnalyzer analyzer(audio, options, max_candidates);
  if (analyzer.global_peak() == 0.0) return track;  // digital silence: all voiceless
  std::vector<FrameAnalysis> analyses(frame_count);
  FrameAnalysis spare;
  for (long k = 0; k < frame_count; k += 2) {
    const bool has_pair = k + 1 < frame_count;
    analyzer.AnalyzePair(track.frames[k].time_s,
                         track.frames[has_pair ? k + 1 : k].time_s,
                         &analyses[k],
                         has_pair ? &analyses[k + 1] : &spare);
  }

  const std::vector<size_t> path = FindPath(analyses, options, ceiling, time_step);
  for (long k = 0; k < frame_count; ++k) {
    const std::vector<Candidate>& candidates = analyses[k].candidates;
    const Candidate& chosen = candidates[path[k]];
    PitchFrame& frame = track.frames[k];
    if (chosen.f0_hz > 0.0 && chosen.f0_hz < ceiling) {
      frame.f0_hz = chosen.f0_hz;
      frame.strength = chosen.strength;
    } else {
      for (const Candidate& c : candidates) frame.strength = std::max(frame.strength, c.strength);
    }
  }
  return track;
}

}  // namespace mimic::speech
