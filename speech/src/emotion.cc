#include "mimic/speech/emotion.h"

#include <string>

#include "text.h"

namespace mimic::speech {

// Sources, abbreviated in the comments:
//   R     the report this project follows (chapter 4.2): sadness slow, quiet, low, slow pitch
//         transitions, little stress, long pauses; anger fast, loud, high, fast transitions, much
//         stress, very few pauses; fear between them in rate, the highest pitch, fast transitions,
//         very few pauses; disgust slow, low, extreme transitions, few pauses.
//   M&A   Murray & Arnott 1993, Table 1: the direction of every change (rate, pitch average and
//         range, intensity, pitch changes).
//   Moz   Mozziconacci 1998: perceptually optimal duration and excursion per emotion, and her
//         actor's f0 means (joy +52 %, anger +43 %, fear +70 % over neutral) and log-range
//         factors (joy 1.35, anger 1.65, sadness 0.79, fear 0.83); indignation stretched accented
//         syllables by about 40 %.
//   MARY  Schroeder's EmoSpeak rules in MARY TTS: volume 50 + 0.33 x activation, so the most
//         active emotions gain several dB; vowel and continuant durations move with evaluation.
//   est   our estimate: sizes kept below the actor's for PSOLA on one speaker, extremes where an
//         emphasis of 1 goes, accents of 2-4 semitones and 0-3 dB.
// "value" is every word of the sentence; "extreme" is an emphasised word at emphasis 1.
const std::vector<EmotionPreset>& EmotionPresets() {
  static const std::vector<EmotionPreset> presets = [] {
    std::vector<EmotionPreset> table;
    EmotionPreset neutral;
    neutral.name = "neutral";
    neutral.pitch_range = {1.0, 1.3};  // est: an emphasised word still widens its excursion
    neutral.gain_db = {0.0, 1.0};      // est
    neutral.accent_st = 3.0;           // est
    neutral.accent_db = 2.0;           // est
    neutral.accent_stretch = 0.3;      // est; Moz: accented syllables up to +40 %
    table.push_back(neutral);

    EmotionPreset happiness;
    happiness.name = "happiness";
    happiness.duration = 0.90;             // Moz joy 83 % optimum, actor 101 %; M&A faster or slower
    happiness.pitch_level = {1.25, 1.52};  // M&A much higher; Moz actor +52 % as the extreme
    happiness.pitch_range = {1.5, 2.0};    // M&A much wider; Moz 10 st against 5 st neutral
    happiness.gain_db = {3.0, 5.0};        // M&A higher; MARY volume slope
    happiness.pause_factor = 0.8;          // est: fewer, shorter pauses
    happiness.final_st = 1.0;              // M&A upward inflections
    happiness.accent_st = 3.0;             // est
    happiness.accent_db = 2.0;             // est
    happiness.accent_stretch = 0.3;        // est
    happiness.transition_s = 0.08;         // M&A smooth pitch changes
    table.push_back(happiness);

    EmotionPreset sadness;
    sadness.name = "sadness";
    sadness.duration = 1.25;             // R slower; Moz 129 % optimum, actor 120 %
    sadness.pitch_level = {0.92, 0.88};  // M&A slightly lower (Moz's actor rose: we follow M&A)
    sadness.pitch_range = {0.7, 0.6};    // M&A slightly narrower; Moz log-range 0.79
    sadness.gain_db = {-4.0, -6.0};      // M&A lower
    sadness.pause_factor = 1.5;          // R long fluent pauses
    sadness.hesitation_rate = 0.2;       // est: extra hesitation pauses
    sadness.hesitation_s = 0.35;         // est
    sadness.declination_st = -2.0;       // M&A downward inflections
    sadness.final_st = -2.0;             // M&A downward inflections
    sadness.accent_st = 1.5;             // R words not stressed much
    sadness.accent_db = 1.0;             // est
    sadness.accent_stretch = 0.2;        // est
    sadness.transition_s = 0.10;         // R slow pitch transitions
    table.push_back(sadness);

    EmotionPreset anger;
    anger.name = "anger";
    anger.duration = 0.85;             // Moz 79 % optimum, actor 89 %; M&A slightly faster
    anger.pitch_level = {1.35, 1.43};  // M&A very much higher; Moz actor +43 %
    anger.pitch_range = {1.7, 2.0};    // M&A much wider; Moz log-range 1.65, 10 st
    anger.gain_db = {6.0, 9.0};        // M&A higher; MARY: highest activation, loudest
    anger.pause_factor = 0.7;          // R very few pauses
    anger.final_st = -1.0;             // est: assertive fall
    anger.accent_st = 4.0;             // R words very much stressed; M&A abrupt; est size
    anger.accent_db = 3.0;             // est
    anger.accent_stretch = 0.4;        // Moz indignation +40 % on accented syllables
    anger.transition_s = 0.02;         // R fast transitions; M&A abrupt
    table.push_back(anger);

    EmotionPreset fear;
    fear.name = "fear";
    fear.duration = 0.90;           // R between anger and sadness; Moz 89 % optimum, actor 86 %
    fear.pitch_level = {1.5, 1.7};  // R the highest; M&A very much higher; Moz actor +70 %
    fear.pitch_range = {1.0, 1.5};  // M&A much wider, Moz's actor narrower (0.83): est between
    fear.gain_db = {0.0, 2.0};      // M&A normal intensity
    fear.pause_factor = 0.7;        // R very few pauses
    fear.final_st = 2.0;            // est: rising
    fear.accent_st = 3.0;           // est
    fear.accent_db = 1.0;           // est
    fear.accent_stretch = 0.2;      // est
    fear.transition_s = 0.02;       // R fast pitch transitions
    fear.jitter_st = 0.6;           // M&A irregular voicing
    table.push_back(fear);

    EmotionPreset disgust;
    disgust.name = "disgust";
    disgust.duration = 1.30;             // R slow; M&A very much slower
    disgust.pitch_level = {0.85, 0.80};  // R low; M&A very much lower
    disgust.pitch_range = {1.2, 1.6};    // R extreme transitions; M&A slightly wider
    disgust.gain_db = {-3.0, -4.0};      // M&A lower
    disgust.pause_factor = 0.8;          // R few pauses
    disgust.final_st = -4.0;             // M&A wide, downward terminal inflections
    disgust.accent_st = 3.0;             // est
    disgust.accent_db = 2.0;             // est
    disgust.accent_stretch = 0.4;        // est: drawn-out stressed words
    disgust.transition_s = 0.03;         // R extreme transitions
    table.push_back(disgust);

    EmotionPreset surprise;
    surprise.name = "surprise";
    surprise.duration = 0.90;             // Wikibooks' surprise column: much faster
    surprise.pitch_level = {1.30, 1.45};  // much higher
    surprise.pitch_range = {1.6, 2.0};    // much wider
    surprise.gain_db = {3.0, 5.0};        // higher
    surprise.pause_factor = 0.9;          // est
    surprise.focus_pause_s = 0.2;         // est: a short pause before the focus word
    surprise.final_st = 5.0;              // rising contour
    surprise.accent_st = 4.0;             // est
    surprise.accent_db = 3.0;             // est
    surprise.accent_stretch = 0.3;        // est
    surprise.transition_s = 0.05;         // est
    table.push_back(surprise);
    return table;
  }();
  return presets;
}

Result<const EmotionPreset*> FindEmotion(std::string_view name) {
  const std::string lower = AsciiLower(name);
  std::string known;
  for (const EmotionPreset& preset : EmotionPresets()) {
    if (preset.name == lower) return &preset;
    known += (known.empty() ? "" : ", ") + std::string(preset.name);
  }
  return NotFound("unknown emotion \"" + std::string(name) + "\" (known: " + known + ")");
}

}  // namespace mimic::speech
