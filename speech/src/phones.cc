#include "mimic/speech/phones.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>

#include "text.h"

namespace mimic::speech {
namespace {

constexpr PhoneClass kVowel = PhoneClass::kVowel;
constexpr PhoneClass kContinuant = PhoneClass::kContinuant;
constexpr PhoneClass kStop = PhoneClass::kStop;

struct Symbol {
  std::string_view label;
  PhoneClass phone_class;
  bool weak = false;
};

// Lower case. CMU's 39 phones, Festival's radio set (ax, axr, dx, el, em, en, nx, hv) and TIMIT's
// (ix, ux, ax-h, eng, q, wh and the stop closures). Syllabic el/em/en/eng are nuclei, so vowels.
constexpr std::array kArpabet = {
    Symbol{"aa", kVowel},        Symbol{"ae", kVowel},         Symbol{"ah", kVowel},
    Symbol{"ao", kVowel},        Symbol{"aw", kVowel},         Symbol{"ax", kVowel, true},
    Symbol{"axr", kVowel, true}, Symbol{"ax-h", kVowel, true}, Symbol{"ay", kVowel},
    Symbol{"eh", kVowel},        Symbol{"er", kVowel},         Symbol{"ey", kVowel},
    Symbol{"ih", kVowel},        Symbol{"ix", kVowel, true},   Symbol{"iy", kVowel},
    Symbol{"ow", kVowel},        Symbol{"oy", kVowel},         Symbol{"uh", kVowel},
    Symbol{"uw", kVowel},        Symbol{"ux", kVowel},         Symbol{"el", kVowel, true},
    Symbol{"em", kVowel, true},  Symbol{"en", kVowel, true},   Symbol{"eng", kVowel, true},
    Symbol{"b", kStop},          Symbol{"d", kStop},           Symbol{"g", kStop},
    Symbol{"p", kStop},          Symbol{"t", kStop},           Symbol{"k", kStop},
    Symbol{"ch", kStop},         Symbol{"jh", kStop},          Symbol{"dx", kStop},
    Symbol{"q", kStop},          Symbol{"bcl", kStop},         Symbol{"dcl", kStop},
    Symbol{"gcl", kStop},        Symbol{"pcl", kStop},         Symbol{"tcl", kStop},
    Symbol{"kcl", kStop},        Symbol{"f", kContinuant},     Symbol{"v", kContinuant},
    Symbol{"th", kContinuant},   Symbol{"dh", kContinuant},    Symbol{"s", kContinuant},
    Symbol{"z", kContinuant},    Symbol{"sh", kContinuant},    Symbol{"zh", kContinuant},
    Symbol{"hh", kContinuant},   Symbol{"hv", kContinuant},    Symbol{"m", kContinuant},
    Symbol{"n", kContinuant},    Symbol{"ng", kContinuant},    Symbol{"nx", kContinuant},
    Symbol{"l", kContinuant},    Symbol{"r", kContinuant},     Symbol{"w", kContinuant},
    Symbol{"wh", kContinuant},   Symbol{"y", kContinuant},
};

// X-SAMPA consonants, with espeak-ng's own names: t# and d# (flaps), r- (linking r), * (flap).
constexpr std::array kXSampaConsonants = {
    Symbol{"p", kStop},         Symbol{"b", kStop},          Symbol{"t", kStop},
    Symbol{"d", kStop},         Symbol{"k", kStop},          Symbol{"g", kStop},
    Symbol{"q", kStop},         Symbol{"c", kStop},          Symbol{"J\\", kStop},
    Symbol{"G\\", kStop},       Symbol{"?", kStop},          Symbol{"t`", kStop},
    Symbol{"d`", kStop},        Symbol{"4", kStop},          Symbol{"r`", kStop},
    Symbol{"*", kStop},         Symbol{"t#", kStop},         Symbol{"d#", kStop},
    Symbol{"tS", kStop},        Symbol{"dZ", kStop},         Symbol{"ts", kStop},
    Symbol{"dz", kStop},        Symbol{"pf", kStop},         Symbol{"f", kContinuant},
    Symbol{"v", kContinuant},   Symbol{"T", kContinuant},    Symbol{"D", kContinuant},
    Symbol{"s", kContinuant},   Symbol{"z", kContinuant},    Symbol{"S", kContinuant},
    Symbol{"Z", kContinuant},   Symbol{"s`", kContinuant},   Symbol{"z`", kContinuant},
    Symbol{"s\\", kContinuant}, Symbol{"z\\", kContinuant},  Symbol{"x", kContinuant},
    Symbol{"X", kContinuant},   Symbol{"x\\", kContinuant},  Symbol{"G", kContinuant},
    Symbol{"R", kContinuant},   Symbol{"h", kContinuant},    Symbol{"h\\", kContinuant},
    Symbol{"C", kContinuant},   Symbol{"j\\", kContinuant},  Symbol{"X\\", kContinuant},
    Symbol{"?\\", kContinuant}, Symbol{"B", kContinuant},    Symbol{"p\\", kContinuant},
    Symbol{"K", kContinuant},   Symbol{"K\\", kContinuant},  Symbol{"m", kContinuant},
    Symbol{"F", kContinuant},   Symbol{"n", kContinuant},    Symbol{"n`", kContinuant},
    Symbol{"J", kContinuant},   Symbol{"N", kContinuant},    Symbol{"N\\", kContinuant},
    Symbol{"l", kContinuant},   Symbol{"l`", kContinuant},   Symbol{"L", kContinuant},
    Symbol{"L\\", kContinuant}, Symbol{"5", kContinuant},    Symbol{"r", kContinuant},
    Symbol{"r\\", kContinuant}, Symbol{"r\\`", kContinuant}, Symbol{"r-", kContinuant},
    Symbol{"w", kContinuant},   Symbol{"W", kContinuant},    Symbol{"j", kContinuant},
    Symbol{"H", kContinuant},   Symbol{"P", kContinuant},    Symbol{"v\\", kContinuant},
    Symbol{"M\\", kContinuant},
};
// Vowel letters; espeak-ng adds 0 (the LOT vowel) and writes variants with digits and # (@2, I#, a#).
constexpr std::string_view kXSampaVowels = "iy1}MuIYUe2@87oE93VO{6a&AQ0";
// After the first vowel letter: more vowel letters (diphthongs), variant marks, rhotic `, nasal ~,
// espeak-ng's @L (syllabic l).
constexpr std::string_view kXSampaVowelTail = "iy1}MuIYUe2@87oE93VO{6a&AQ0456#`~\\L";
// Not espeak-ng's I2: its IPA output writes that reduced vowel as plain ɪ.
constexpr std::array<std::string_view, 12> kXSampaWeak = {
    "@", "@2", "@3", "@5", "@L", "@`", "@\\", "3", "6", "a#", "I#", "1"};

constexpr std::u32string_view kIpaVowels = U"iyɨʉɯuɪʏʊeøɘɵɤoəɛœɜɞʌɔæɐaɶɑɒɚɝᵻᵿ";
// espeak-ng writes rhotic and lateral offglides into the vowel (ɑːɹ, ɪɹ, əl).
constexpr std::u32string_view kIpaVowelOffglides = U"ɹɻrl";
constexpr std::u32string_view kIpaStops = U"pbtdʈɖcɟkɡgqɢʔʡɾɽⱱɺɓɗʄɠʛʘǀǃǂǁ";
constexpr std::u32string_view kIpaContinuants = U"mɱnɳɲŋɴʙrʀɸβfvθðszʃʒʂʐçʝxɣχʁħʕhɦɬɮʋɹɻjɰlɭʎʟwʍɥɫɕʑɧʜʢ";
// The second half of an affricate (tʃ, dʒ, ts, dz, pf).
constexpr std::u32string_view kIpaFricatives = U"ɸβfvθðszʃʒʂʐçʝxɣχʁɕʑɬɮh";
constexpr std::array<std::u32string_view, 7> kIpaWeak = {U"ə", U"ɚ", U"ɐ", U"ᵻ", U"ᵿ", U"ɨ", U"əl"};

constexpr std::array<std::string_view, 12> kPauses = {
    "", "sil", "sp", "spn", "pau", "h#", "#", "<p:>", "<sil>", "brth", "epi", "_"};

template <size_t N>
const Symbol* Find(const std::array<Symbol, N>& table, std::string_view label) {
  for (const Symbol& symbol : table) {
    if (symbol.label == label) return &symbol;
  }
  return nullptr;
}

Status Unknown(std::string_view label, PhoneSet set, std::string_view why = {}) {
  return NotFound("unknown " + std::string(PhoneSetName(set)) + " phone '" + std::string(label) + "'" +
                  (why.empty() ? "" : ": " + std::string(why)));
}

Result<PhoneInfo> ClassifyArpabet(std::string_view label) {
  std::string base = AsciiLower(label);
  int stress = -1;
  if (!base.empty() && base.back() >= '0' && base.back() <= '9') {
    stress = base.back() - '0';
    base.pop_back();
  }
  const Symbol* symbol = Find(kArpabet, base);
  if (symbol == nullptr) return Unknown(label, PhoneSet::kArpabet);
  if (stress >= 0 && symbol->phone_class != kVowel) {
    return Unknown(label, PhoneSet::kArpabet, "a stress digit on a consonant");
  }
  if (stress > 2) return Unknown(label, PhoneSet::kArpabet, "stress digits are 0, 1 and 2");
  // AH0 and ER0 are CMU's spelling of schwa and unstressed schwar.
  const bool weak = symbol->weak || (stress == 0 && (base == "ah" || base == "er"));
  return PhoneInfo{symbol->phone_class, stress, weak};
}

Result<PhoneInfo> ClassifyXSampa(std::string_view label) {
  std::string_view base = label;
  int stress = -1;
  if (!base.empty() && (base.front() == '\'' || base.front() == '"')) stress = 1;
  if (!base.empty() && (base.front() == ',' || base.front() == '%')) stress = 2;
  if (stress >= 0) base.remove_prefix(1);
  // Diacritics are "_" and one symbol each (t_h, n_0); espeak-ng's --sep=_ never leaves them in.
  if (const size_t underscore = base.find('_'); underscore != std::string_view::npos && underscore > 0) {
    for (size_t i = underscore; i < base.size();) {
      if (base[i] != '_' || i + 1 >= base.size() || base[i + 1] == '_')
        return Unknown(label, PhoneSet::kXSampa);
      i += 2;
      if (i < base.size() && base[i] == '\\') ++i;
    }
    base = base.substr(0, underscore);
  }
  const bool weak = std::find(kXSampaWeak.begin(), kXSampaWeak.end(), base) != kXSampaWeak.end();
  while (base.size() > 1 && base.back() == ':') base.remove_suffix(1);
  if (base.empty()) return Unknown(label, PhoneSet::kXSampa);
  if (const Symbol* consonant = Find(kXSampaConsonants, base))
    return PhoneInfo{consonant->phone_class, stress};
  // Syllabic consonants: X-SAMPA n= l=, espeak-ng n- m- l-.
  if (base.size() >= 2 && (base.back() == '=' || base.back() == '-')) {
    const Symbol* consonant = Find(kXSampaConsonants, base.substr(0, base.size() - 1));
    if (consonant != nullptr && consonant->phone_class == kContinuant) return PhoneInfo{kVowel, stress, true};
  }
  if (kXSampaVowels.find(base.front()) != std::string_view::npos &&
      base.find_first_not_of(kXSampaVowelTail, 1) == std::string_view::npos) {
    return PhoneInfo{kVowel, stress, weak};
  }
  return Unknown(label, PhoneSet::kXSampa);
}

// UTF-8 to code points; nullopt when not valid UTF-8.
std::optional<std::u32string> DecodeUtf8(std::string_view text) {
  std::u32string out;
  for (size_t i = 0; i < text.size();) {
    const auto lead = uint8_t(text[i]);
    const size_t length = lead < 0x80             ? 1
                          : (lead & 0xE0) == 0xC0 ? 2
                          : (lead & 0xF0) == 0xE0 ? 3
                          : (lead & 0xF8) == 0xF0 ? 4
                                                  : 0;
    if (length == 0 || i + length > text.size()) return std::nullopt;
    char32_t code_point = length == 1 ? lead : lead & (0x7F >> length);
    for (size_t k = 1; k < length; ++k) {
      const auto next = uint8_t(text[i + k]);
      if ((next & 0xC0) != 0x80) return std::nullopt;
      code_point = code_point << 6 | (next & 0x3F);
    }
    out += code_point;
    i += length;
  }
  return out;
}

bool In(std::u32string_view set, char32_t c) { return set.find(c) != std::u32string_view::npos; }

Result<PhoneInfo> ClassifyIpa(std::string_view label) {
  const std::optional<std::u32string> code_points = DecodeUtf8(label);
  if (!code_points) return Unknown(label, PhoneSet::kIpa, "not valid UTF-8");
  std::u32string_view rest = *code_points;
  int stress = -1;
  if (!rest.empty() && rest.front() == U'ˈ') stress = 1;
  if (!rest.empty() && rest.front() == U'ˌ') stress = 2;
  if (stress >= 0) rest.remove_prefix(1);
  std::u32string base;
  bool syllabic = false;
  for (const char32_t c : rest) {
    if (c == U'ˈ' || c == U'ˌ') return Unknown(label, PhoneSet::kIpa, "a stress mark inside the phone");
    if (c == U'\u0329' || c == U'\u030D') {
      syllabic = true;
    } else if ((c >= 0x0300 && c <= 0x036F) || (c >= 0x02B0 && c <= 0x02FF) || c == U'ⁿ' || c == U':') {
      continue;  // combining diacritics and tie bars, modifier letters (ʰ ʲ ʷ ˞ ː ˑ), length marks
    } else {
      base += c;
    }
  }
  if (base.empty()) return Unknown(label, PhoneSet::kIpa);
  if (In(kIpaVowels, base.front())) {
    for (size_t i = 1; i < base.size(); ++i) {
      if (!In(kIpaVowels, base[i]) && !In(kIpaVowelOffglides, base[i])) return Unknown(label, PhoneSet::kIpa);
    }
    const bool weak = std::find(kIpaWeak.begin(), kIpaWeak.end(), base) != kIpaWeak.end();
    return PhoneInfo{kVowel, stress, weak};
  }
  const bool stop = In(kIpaStops, base.front());
  const bool continuant = In(kIpaContinuants, base.front());
  if (base.size() == 1 && syllabic && continuant) return PhoneInfo{kVowel, stress, true};
  if (base.size() == 1 && (stop || continuant)) return PhoneInfo{stop ? kStop : kContinuant, stress};
  if (base.size() == 2 && stop && In(kIpaFricatives, base[1])) return PhoneInfo{kStop, stress};  // affricate
  return Unknown(label, PhoneSet::kIpa);
}

}  // namespace

const char* PhoneClassName(PhoneClass phone_class) {
  switch (phone_class) {
    case PhoneClass::kVowel: return "vowel";
    case PhoneClass::kContinuant: return "continuant";
    case PhoneClass::kStop: return "stop";
    case PhoneClass::kPause: return "pause";
  }
  return "unknown";
}

const char* PhoneSetName(PhoneSet set) {
  switch (set) {
    case PhoneSet::kArpabet: return "ARPAbet";
    case PhoneSet::kIpa: return "IPA";
    case PhoneSet::kXSampa: return "X-SAMPA";
  }
  return "unknown";
}

bool IsPauseLabel(std::string_view label) {
  const std::string lower = AsciiLower(TrimLabel(label));
  if (std::find(kPauses.begin(), kPauses.end(), lower) != kPauses.end()) return true;
  // espeak-ng's pauses: _ then : or ! marks (_:, _!, _!!).
  return lower.size() > 1 && lower[0] == '_' && lower.find_first_not_of(":!", 1) == std::string::npos;
}

Result<PhoneInfo> ClassifyPhone(std::string_view label, PhoneSet set) {
  if (IsPauseLabel(label)) return PhoneInfo{};
  const std::string_view trimmed = TrimLabel(label);
  switch (set) {
    case PhoneSet::kArpabet: return ClassifyArpabet(trimmed);
    case PhoneSet::kXSampa: return ClassifyXSampa(trimmed);
    case PhoneSet::kIpa: return ClassifyIpa(trimmed);
  }
  return Unknown(trimmed, set);
}

Result<PhoneSet> DetectPhoneSet(const std::vector<std::string>& labels) {
  constexpr std::array kOrder = {PhoneSet::kArpabet, PhoneSet::kXSampa, PhoneSet::kIpa};
  std::array<size_t, kOrder.size()> first_rejected;
  first_rejected.fill(labels.size());
  for (size_t i = 0; i < labels.size(); ++i) {
    if (IsPauseLabel(labels[i])) continue;
    bool known = false;
    for (size_t s = 0; s < kOrder.size(); ++s) {
      if (ClassifyPhone(labels[i], kOrder[s]).ok()) {
        known = true;
      } else if (first_rejected[s] == labels.size()) {
        first_rejected[s] = i;
      }
    }
    if (!known) {
      return NotFound("label " + std::to_string(i + 1) + " '" + labels[i] +
                      "' is no ARPAbet, X-SAMPA or IPA phone mimic knows");
    }
  }
  for (size_t s = 0; s < kOrder.size(); ++s) {
    if (first_rejected[s] == labels.size()) return kOrder[s];
  }
  std::string message = "the labels mix phone sets:";
  for (size_t s = 0; s < kOrder.size(); ++s) {
    message += std::string(s == 0 ? " " : ", ") + PhoneSetName(kOrder[s]) + " does not know label " +
               std::to_string(first_rejected[s] + 1) + " '" + labels[first_rejected[s]] + "'";
  }
  return NotFound(message);
}

}  // namespace mimic::speech
