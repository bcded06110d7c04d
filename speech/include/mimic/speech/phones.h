// Phone labels as aligners and synthesisers write them (ARPAbet from forced aligners and Festival,
// IPA and X-SAMPA from espeak-ng), mapped to the classes the prosody rules work on.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::speech {

// kContinuant = a stressable consonant: nasals, fricatives, liquids, glides and h, which the
// report's rules stretch under emphasis like vowels (/m l n s f/ and the other continuants).
enum class PhoneClass { kVowel, kContinuant, kStop, kPause };
enum class PhoneSet { kArpabet, kIpa, kXSampa };

struct PhoneInfo {
  PhoneClass phone_class = PhoneClass::kPause;
  int stress = -1;          // -1 unmarked, 0 unstressed, 1 primary, 2 secondary
  bool weak_vowel = false;  // schwa-like: AX, AH0, ə, ɐ, @, 3 ... and syllabic consonants
};

const char* PhoneClassName(PhoneClass phone_class);
const char* PhoneSetName(PhoneSet set);

// Pause labels, the same in every set (case-insensitive, surrounding spaces ignored): "", "sil",
// "sp", "spn", "pau", "h#", "#", "_" (and espeak-ng's "_:", "_!"), "<p:>", "<sil>", and Festival's
// "brth" and TIMIT's "epi".
bool IsPauseLabel(std::string_view label);

// ARPAbet: the CMU set and Festival's and TIMIT's additions, upper or lower case, stress digit 0/1/2
// on vowels. X-SAMPA as espeak-ng -x writes it ('oU, ,0, @2, t#), IPA as espeak-ng --ipa writes it
// (ˈoʊ, ɾ, n̩); stress marks prefixed, length marks and diacritics accepted. Syllabic consonants
// (el, n̩, n-, l=) are vowels: they are the syllable's nucleus. An unknown label is an error naming it.
Result<PhoneInfo> ClassifyPhone(std::string_view label, PhoneSet set);

// The report's viseme (/A/ ... /Th/, spelt as face::kVisemes spells them) a phone shows: "rest" for a
// pause, "" for a phone with no mouth shape of its own (h, the glottal stop), which takes its
// neighbours'. Diphthongs show their first vowel; rhotic vowels are /R/. Errors as ClassifyPhone's.
Result<std::string_view> VisemeOfPhone(std::string_view label, PhoneSet set);

// Which set a tier's labels are in: the one that classifies all non-pause labels (ARPAbet wins a tie,
// then X-SAMPA). Errors name the first label (1-based index and text) no set knows, or, when the
// labels mix sets, the first label each set rejects.
Result<PhoneSet> DetectPhoneSet(const std::vector<std::string>& labels);

}  // namespace mimic::speech
