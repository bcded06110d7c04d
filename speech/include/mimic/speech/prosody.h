// From a neutral utterance and what the user asks for (an emotion, emphasised words, stuttered
// words, plain global changes) to the manipulation PSOLA carries out and the segmentation of the
// result, each segment at its new time.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/speech/manipulation.h"
#include "mimic/speech/textgrid.h"
#include "mimic/speech/utterance.h"

namespace mimic::speech {

// Which words a control applies to: the word's text, case-insensitive, and which occurrence
// (1 = the first; 0 = every one).
struct WordSelector {
  std::string word;
  int occurrence = 0;
};

struct WordEmphasis {
  WordSelector selector;
  double emphasis = 1.0;  // 0..1: 0 changes nothing, 1 reaches the emotion's extremes
};

enum class StutterKind {
  kRepeat,   // part-word repetition with a weak vowel: "buh-buh-baby"
  kProlong,  // the first sound held: "mmmommy"
  kBlock,    // a silent hesitation before the word
};

struct WordStutter {
  WordSelector selector;
  StutterKind kind = StutterKind::kRepeat;
  int repetitions = 2;   // kRepeat: extra units before the word
  double seconds = 0.5;  // kProlong: how long the first sound lasts; kBlock: the pause
};

// A phone's own change, on top of everything else; selected by its index in the phone tier
// (0-based).
struct PhoneOverride {
  size_t phone = 0;
  double duration_factor = 1.0;
  double pitch_st = 0.0;
  double gain_db = 0.0;
};

struct ProsodyOptions {
  std::string emotion = "neutral";
  std::vector<WordEmphasis> emphasis;
  std::vector<WordStutter> stutters;
  std::vector<PhoneOverride> phone_overrides;
  // 1 is fluent; below it words stutter on their own, more and longer the lower it goes.
  double fluency = 1.0;
  // Plain global changes, on top of the rest: f0 level and range factors, a duration factor on
  // everything (segments, pauses and stutters), a gain.
  double pitch_factor = 1.0;
  double range_factor = 1.0;
  double duration_factor = 1.0;
  double gain_db = 0.0;
  // Across the units of a repetition pitch and loudness rise, and the units are apart by a short
  // silence (shorter than fluent speakers').
  double repetition_rise_st = 1.0;
  double repetition_rise_db = 1.5;
  double repetition_gap_s = 0.06;
  uint32_t seed = 1;  // hesitations and automatic stutters: the same seed, the same choices
  Status Validate() const;
};

// What a word ended up with, for the command line to report.
struct WordChange {
  size_t word = 0;
  double emphasis = 0.0;
  std::string stutter;  // "", "repeat x2", "prolong 0.50 s", "block 0.40 s", "hesitation 0.35 s"
};

struct ProsodyPlan {
  Manipulation manipulation;
  Utterance output;   // every phone, syllable and word at its output time
  TextGrid textgrid;  // the same as tiers "words", "syllables" (when the input had them), "phones"
  std::vector<WordChange> changes;
};

// `source_duration_s` is the recording's length: stretches outside the segmentation keep the
// global duration factor. Errors name the word a control selects when the utterance lacks it.
Result<ProsodyPlan> PlanProsody(const Utterance& utterance,
                                double source_duration_s,
                                const ProsodyOptions& options);

}  // namespace mimic::speech
