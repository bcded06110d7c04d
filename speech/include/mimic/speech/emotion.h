// Emotion presets: how each basic emotion changes the prosody of a neutral sentence. The table
// (emotion.cc) is data, with the source of every value beside it.
#pragma once

#include <string_view>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::speech {

// A setting for an ordinary word of the emotion, and the extreme an emphasis of 1 reaches.
struct PresetRange {
  double value = 1.0;
  double extreme = 1.0;
  // Emphasis 0..1 between them.
  double At(double emphasis) const { return value + emphasis * (extreme - value); }
};

struct EmotionPreset {
  std::string_view name;
  double duration = 1.0;         // speech-rate factor on phone durations (below 1: faster)
  PresetRange pitch_level;       // f0 level factor
  PresetRange pitch_range;       // f0 excursion factor in log f0
  PresetRange gain_db;           // loudness change
  double pause_factor = 1.0;     // the recording's own pauses
  double hesitation_rate = 0.0;  // chance of a hesitation pause at each word boundary
  double hesitation_s = 0.0;     // its length
  double focus_pause_s = 0.0;    // a pause before the most emphasised word
  double declination_st = 0.0;   // pitch drift from the first word to the last
  double final_st = 0.0;         // rise (+) or fall (-) over the last word
  double accent_st = 0.0;        // pitch accent on an emphasised word's stressed syllable
  double accent_db = 0.0;        // its loudness
  double accent_stretch = 0.0;   // stretch of an emphasised word's vowels and continuants
  double transition_s = 0.05;    // how long pitch takes to move: short is abrupt
  double jitter_st = 0.0;        // irregular pitch, every 40 ms
};

const std::vector<EmotionPreset>& EmotionPresets();
// Case-insensitive; an unknown name lists the known ones.
Result<const EmotionPreset*> FindEmotion(std::string_view name);

}  // namespace mimic::speech
