#include "mimic/speech/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace mimic::speech {
namespace {

constexpr int kMargin = 60;
constexpr int kTitle = 26;
constexpr int kWave = 150;
constexpr int kPitch = 120;
constexpr int kTier = 26;
constexpr int kAxis = 24;
const cv::Scalar kInk(40, 40, 40), kGrid(215, 215, 215), kWaveColour(90, 90, 90), kPitchColour(200, 80, 20),
    kBoundary(60, 60, 200), kBackground(255, 255, 255);

// Hershey fonts draw ASCII only: other characters show as '?'.
std::string Printable(const std::string& text) {
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x80) {
      out += static_cast<char>(c);
    } else if ((c & 0xC0) != 0x80) {
      out += '?';
    }
  }
  return out;
}

void Text(cv::Mat& image, const std::string& text, cv::Point at, double scale = 0.45) {
  cv::putText(image, Printable(text), at, cv::FONT_HERSHEY_SIMPLEX, scale, kInk, 1, cv::LINE_AA);
}

int PanelHeight(const SpeechPanel& panel) {
  const size_t tiers = panel.textgrid ? panel.textgrid->tiers.size() : 0;
  return kTitle + kWave + kPitch + static_cast<int>(tiers) * kTier + kAxis;
}

}  // namespace

Status WriteSpeechPlot(const std::filesystem::path& path,
                       const std::vector<SpeechPanel>& panels,
                       const SpeechPlotOptions& options) {
  if (panels.empty()) return InvalidArgument("plot: nothing to draw");
  if (options.width_px < 2 * kMargin + 100 || options.width_px > 20000) {
    return InvalidArgument("plot: the width must be 220..20000 pixels");
  }
  if (!(options.f0_min_hz > 0.0 && options.f0_max_hz > options.f0_min_hz)) {
    return InvalidArgument("plot: the f0 axis needs 0 < min < max");
  }
  double duration = 0.0;
  int height = 0;
  for (const SpeechPanel& panel : panels) {
    if (panel.audio == nullptr || panel.pitch == nullptr) {
      return InvalidArgument("plot: a panel needs audio and f0");
    }
    if (!(panel.audio->sample_rate > 0.0)) return InvalidArgument("plot: a panel's audio has no sample rate");
    duration = std::max(duration, panel.audio->duration());
    height += PanelHeight(panel);
  }
  if (!(duration > 0.0)) return InvalidArgument("plot: the audio is empty");
  const int plot_width = options.width_px - 2 * kMargin;
  auto x_of = [&](double t) { return kMargin + static_cast<int>(std::lround(t / duration * plot_width)); };

  cv::Mat image(height, options.width_px, CV_8UC3, kBackground);
  int top = 0;
  for (const SpeechPanel& panel : panels) {
    const Audio& audio = *panel.audio;
    Text(image, panel.title, {kMargin, top + 18}, 0.55);
    // Waveform: each pixel column's extremes.
    const int wave_top = top + kTitle, wave_mid = wave_top + kWave / 2;
    cv::rectangle(image, {kMargin, wave_top}, {kMargin + plot_width, wave_top + kWave}, kGrid);
    const double columns_per_sample = plot_width / (duration * audio.sample_rate);
    const int audio_columns = static_cast<int>(audio.samples.size() * columns_per_sample);
    for (int c = 0; c < audio_columns; ++c) {
      const size_t a = static_cast<size_t>(c / columns_per_sample);
      const size_t b = std::min(audio.samples.size(), static_cast<size_t>((c + 1) / columns_per_sample) + 1);
      if (a >= b) continue;
      const auto [low, high] = std::minmax_element(audio.samples.begin() + a, audio.samples.begin() + b);
      const int y0 = wave_mid - static_cast<int>(std::clamp(*high, -1.0f, 1.0f) * (kWave / 2 - 2));
      const int y1 = wave_mid - static_cast<int>(std::clamp(*low, -1.0f, 1.0f) * (kWave / 2 - 2));
      cv::line(image, {kMargin + c, y0}, {kMargin + c, y1}, kWaveColour);
    }
    // f0 on a log axis, with grid lines at round frequencies.
    const int pitch_top = wave_top + kWave, pitch_bottom = pitch_top + kPitch;
    cv::rectangle(image, {kMargin, pitch_top}, {kMargin + plot_width, pitch_bottom}, kGrid);
    const double log_min = std::log(options.f0_min_hz), log_max = std::log(options.f0_max_hz);
    auto y_of_f0 = [&](double f0) {
      return pitch_bottom - static_cast<int>((std::log(f0) - log_min) / (log_max - log_min) * kPitch);
    };
    for (double grid : {100.0, 200.0, 300.0}) {
      if (grid <= options.f0_min_hz || grid >= options.f0_max_hz) continue;
      cv::line(image, {kMargin, y_of_f0(grid)}, {kMargin + plot_width, y_of_f0(grid)}, kGrid);
      Text(image, std::to_string(static_cast<int>(grid)) + " Hz", {4, y_of_f0(grid) + 4}, 0.35);
    }
    for (const PitchFrame& frame : panel.pitch->frames) {
      if (!(frame.f0_hz > options.f0_min_hz && frame.f0_hz < options.f0_max_hz)) continue;
      cv::circle(image, {x_of(frame.time_s), y_of_f0(frame.f0_hz)}, 2, kPitchColour, cv::FILLED, cv::LINE_AA);
    }
    // Tiers: boundaries through the waveform and f0, labels in their intervals.
    int tier_top = pitch_bottom;
    if (panel.textgrid != nullptr) {
      for (const TextGridTier& tier : panel.textgrid->tiers) {
        cv::rectangle(image, {kMargin, tier_top}, {kMargin + plot_width, tier_top + kTier}, kGrid);
        Text(image, tier.name, {4, tier_top + 17}, 0.35);
        for (const TextGridInterval& interval : tier.intervals) {
          const int x = x_of(interval.xmin);
          cv::line(image, {x, tier_top}, {x, tier_top + kTier}, kBoundary);
          if (&tier == &panel.textgrid->tiers.back())
            cv::line(image, {x, wave_top}, {x, pitch_bottom}, kGrid);
          int baseline = 0;
          const std::string label = Printable(interval.text);
          const cv::Size size = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &baseline);
          const int middle = (x + x_of(interval.xmax)) / 2;
          if (size.width < x_of(interval.xmax) - x)
            Text(image, label, {middle - size.width / 2, tier_top + 17}, 0.4);
        }
        for (const TextGridPoint& point : tier.points) {
          const int x = x_of(point.time);
          cv::line(image, {x, tier_top}, {x, tier_top + kTier}, kBoundary);
          Text(image, point.mark, {x + 2, tier_top + 17}, 0.4);
        }
        tier_top += kTier;
      }
    }
    // Time axis.
    const double tick = duration > 4.0 ? 1.0 : 0.5;
    for (double t = 0.0; t <= duration + 1e-9; t += tick) {
      const int x = x_of(t);
      cv::line(image, {x, tier_top}, {x, tier_top + 5}, kInk);
      char label[16];
      std::snprintf(label, sizeof(label), "%.1f s", t);
      Text(image, label, {x - 14, tier_top + 18}, 0.35);
    }
    top += PanelHeight(panel);
  }
  const std::filesystem::path partial = path.string() + ".partial.png";
  try {
    if (!cv::imwrite(partial.string(), image)) return IoError(path.string() + ": could not write the PNG");
  } catch (const cv::Exception& e) {
    return IoError(path.string() + ": " + e.what());
  }
  std::error_code error;
  std::filesystem::rename(partial, path, error);
  if (error) return IoError(path.string() + ": " + error.message());
  return Status::Ok();
}

}  // namespace mimic::speech
