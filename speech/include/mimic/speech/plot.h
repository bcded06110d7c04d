// A picture of speech like Praat's sound window: waveform, f0 and the segmentation's tiers, for a
// recording before and after a change, one above the other on the same time scale.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/speech/audio.h"
#include "mimic/speech/pitch.h"
#include "mimic/speech/textgrid.h"

namespace mimic::speech {

struct SpeechPanel {
  std::string title;
  const Audio* audio = nullptr;
  const PitchTrack* pitch = nullptr;
  const TextGrid* textgrid = nullptr;  // may be null
};

struct SpeechPlotOptions {
  int width_px = 1600;
  double f0_min_hz = 50;  // the f0 axis
  double f0_max_hz = 400;
};

// PNG. Panels share the time axis, as long as the longest.
Status WriteSpeechPlot(const std::filesystem::path& path,
                       const std::vector<SpeechPanel>& panels,
                       const SpeechPlotOptions& options = {});

}  // namespace mimic::speech
