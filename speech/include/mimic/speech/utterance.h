// A segmented recording: its phones, syllables and words with times, built from a TextGrid.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/speech/phones.h"
#include "mimic/speech/textgrid.h"

namespace mimic::speech {

// Times in seconds from the start of the audio. Indices point into Utterance's vectors; -1 = none.
struct Phone {
  double start = 0, end = 0;
  std::string label;  // as in the TextGrid, trimmed
  PhoneInfo info;
  int syllable = -1;
  int word = -1;
};

struct Syllable {
  double start = 0, end = 0;
  int word = -1;
  int stress = -1;                        // as PhoneInfo::stress
  size_t first_phone = 0, phone_end = 0;  // phones [first_phone, phone_end)
  std::string text;                       // the label, as in the TextGrid
};

struct Word {
  double start = 0, end = 0;
  std::string text;
  size_t first_phone = 0, phone_end = 0;       // phones [first_phone, phone_end)
  int first_syllable = -1, syllable_end = -1;  // syllables [first, end); -1 without a syllable tier
};

// Every interval of the phone tier is a Phone, pauses included, so the phones tile the tier.
struct Utterance {
  std::vector<Phone> phones;
  std::vector<Syllable> syllables;  // empty without a syllable tier
  std::vector<Word> words;          // empty without a word tier
  PhoneSet phone_set = PhoneSet::kArpabet;
  double duration = 0;  // the audio's
};

struct UtteranceTiers {
  std::string phones, syllables, words;  // exact tier names; empty = find by name
};

// The phone tier is required ("phones", "phone", "phonemes", "segments", or "<speaker> - phones" as
// MFA writes, case-insensitive); words ("words", "word") and syllables ("syllables", "syllable") are
// optional and matched the same way. Pause intervals (empty or pause labels) on the word and syllable
// tiers are not words or syllables. Phones go to the word and syllable containing their midpoint.
// Syllable stress = the stress of its vowel, else the last stress digit of the syllable's label
// ("p-ow-z1"). Errors name `source`, the tier and the interval: the grid failing ValidateTextGrid,
// any time outside the audio [0, audio_duration] by more than 1 ms, a phone label no set knows, a
// word or syllable boundary cutting a phone in two (by more than 1 ms), no phone tier (naming the
// tiers there are).
Result<Utterance> BuildUtterance(const TextGrid& grid,
                                 double audio_duration,
                                 std::string_view source,
                                 const UtteranceTiers& tiers = {});

}  // namespace mimic::speech
