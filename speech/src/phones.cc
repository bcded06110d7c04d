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

struct VisemeOf {
  std::string_view symbol;
  std::string_view viseme;
};

// Lower case, stress removed. The report's visemes: /A/ as in "cat", /Ah/ "cut", /Aah/ "father",
// /E-K/ the spread front vowels and the velars, /Oh/ "go", /Ooh-Q/ "who" and /w/.
constexpr std::array kArpabetVisemes = {
    VisemeOf{"aa", "Aah"},  VisemeOf{"ae", "A"},      VisemeOf{"ah", "Ah"},      VisemeOf{"ao", "Oh"},
    VisemeOf{"aw", "Aah"},  VisemeOf{"ax", "Ah"},     VisemeOf{"axr", "R"},      VisemeOf{"ax-h", "Ah"},
    VisemeOf{"ay", "Aah"},  VisemeOf{"eh", "E-K"},    VisemeOf{"er", "R"},       VisemeOf{"ey", "E-K"},
    VisemeOf{"ih", "E-K"},  VisemeOf{"ix", "E-K"},    VisemeOf{"iy", "E-K"},     VisemeOf{"ow", "Oh"},
    VisemeOf{"oy", "Oh"},   VisemeOf{"uh", "Ooh-Q"},  VisemeOf{"uw", "Ooh-Q"},   VisemeOf{"ux", "Ooh-Q"},
    VisemeOf{"el", "L-N"},  VisemeOf{"em", "B-M-P"},  VisemeOf{"en", "L-N"},     VisemeOf{"eng", "E-K"},
    VisemeOf{"b", "B-M-P"}, VisemeOf{"d", "D-T"},     VisemeOf{"g", "E-K"},      VisemeOf{"p", "B-M-P"},
    VisemeOf{"t", "D-T"},   VisemeOf{"k", "E-K"},     VisemeOf{"ch", "Ch-J-Sh"}, VisemeOf{"jh", "Ch-J-Sh"},
    VisemeOf{"dx", "D-T"},  VisemeOf{"q", ""},        VisemeOf{"bcl", "B-M-P"},  VisemeOf{"dcl", "D-T"},
    VisemeOf{"gcl", "E-K"}, VisemeOf{"pcl", "B-M-P"}, VisemeOf{"tcl", "D-T"},    VisemeOf{"kcl", "E-K"},
    VisemeOf{"f", "F-V"},   VisemeOf{"v", "F-V"},     VisemeOf{"th", "Th"},      VisemeOf{"dh", "Th"},
    VisemeOf{"s", "S"},     VisemeOf{"z", "S"},       VisemeOf{"sh", "Ch-J-Sh"}, VisemeOf{"zh", "Ch-J-Sh"},
    VisemeOf{"hh", ""},     VisemeOf{"hv", ""},       VisemeOf{"m", "B-M-P"},    VisemeOf{"n", "L-N"},
    VisemeOf{"ng", "E-K"},  VisemeOf{"nx", "L-N"},    VisemeOf{"l", "L-N"},      VisemeOf{"r", "R"},
    VisemeOf{"w", "Ooh-Q"}, VisemeOf{"wh", "Ooh-Q"},  VisemeOf{"y", "E-K"},
};

// X-SAMPA consonants by place: lips, lip and teeth, teeth, alveolar ridge, palate, velum and back.
constexpr std::array kXSampaConsonantVisemes = {
    VisemeOf{"p", "B-M-P"},    VisemeOf{"b", "B-M-P"},     VisemeOf{"m", "B-M-P"},
    VisemeOf{"B", "B-M-P"},    VisemeOf{"p\\", "B-M-P"},   VisemeOf{"pf", "B-M-P"},
    VisemeOf{"f", "F-V"},      VisemeOf{"v", "F-V"},       VisemeOf{"F", "F-V"},
    VisemeOf{"P", "F-V"},      VisemeOf{"v\\", "F-V"},     VisemeOf{"T", "Th"},
    VisemeOf{"D", "Th"},       VisemeOf{"t", "D-T"},       VisemeOf{"d", "D-T"},
    VisemeOf{"t`", "D-T"},     VisemeOf{"d`", "D-T"},      VisemeOf{"4", "D-T"},
    VisemeOf{"*", "D-T"},      VisemeOf{"t#", "D-T"},      VisemeOf{"d#", "D-T"},
    VisemeOf{"s", "S"},        VisemeOf{"z", "S"},         VisemeOf{"ts", "S"},
    VisemeOf{"dz", "S"},       VisemeOf{"s\\", "S"},       VisemeOf{"z\\", "S"},
    VisemeOf{"tS", "Ch-J-Sh"}, VisemeOf{"dZ", "Ch-J-Sh"},  VisemeOf{"S", "Ch-J-Sh"},
    VisemeOf{"Z", "Ch-J-Sh"},  VisemeOf{"s`", "Ch-J-Sh"},  VisemeOf{"z`", "Ch-J-Sh"},
    VisemeOf{"C", "Ch-J-Sh"},  VisemeOf{"j\\", "Ch-J-Sh"}, VisemeOf{"n", "L-N"},
    VisemeOf{"n`", "L-N"},     VisemeOf{"J", "L-N"},       VisemeOf{"l", "L-N"},
    VisemeOf{"l`", "L-N"},     VisemeOf{"L", "L-N"},       VisemeOf{"L\\", "L-N"},
    VisemeOf{"5", "L-N"},      VisemeOf{"K", "L-N"},       VisemeOf{"K\\", "L-N"},
    VisemeOf{"r", "R"},        VisemeOf{"r\\", "R"},       VisemeOf{"r\\`", "R"},
    VisemeOf{"r-", "R"},       VisemeOf{"r`", "R"},        VisemeOf{"R", "R"},
    VisemeOf{"w", "Ooh-Q"},    VisemeOf{"W", "Ooh-Q"},     VisemeOf{"H", "Ooh-Q"},
    VisemeOf{"j", "E-K"},      VisemeOf{"c", "E-K"},       VisemeOf{"J\\", "E-K"},
    VisemeOf{"k", "E-K"},      VisemeOf{"g", "E-K"},       VisemeOf{"q", "E-K"},
    VisemeOf{"G\\", "E-K"},    VisemeOf{"N", "E-K"},       VisemeOf{"N\\", "E-K"},
    VisemeOf{"x", "E-K"},      VisemeOf{"X", "E-K"},       VisemeOf{"x\\", "E-K"},
    VisemeOf{"G", "E-K"},      VisemeOf{"M\\", "E-K"},     VisemeOf{"X\\", "E-K"},
    VisemeOf{"?\\", ""},       VisemeOf{"h", ""},          VisemeOf{"h\\", ""},
    VisemeOf{"?", ""},
};
// X-SAMPA and IPA vowels by their first letter, group by group: front spread, front rounded, close
// back rounded, "cat", open, mid rounded, and the central mid ones.
constexpr std::array<std::string_view, 7> kVowelGroupVisemes = {
    "E-K", "Ooh-Q", "Ooh-Q", "A", "Aah", "Oh", "Ah"};
constexpr std::array<std::string_view, 7> kXSampaVowelGroups = {
    "iIeE1M", "yY29", "u}U", "{", "aA&", "oOQ0", "@83V67"};
constexpr std::array<std::u32string_view, 7> kIpaVowelGroups = {
    U"iɪeɛɨɯ", U"yʏøœ", U"uʉʊ", U"æ", U"aɑɶ", U"oɔɒɵ", U"əɘɜɞʌɐɤ"};

// The viseme of the group holding `letter`; a central vowel's (Ah) for one in none.
template <typename Char>
std::string_view VowelViseme(const std::array<std::basic_string_view<Char>, 7>& groups, Char letter) {
  for (size_t g = 0; g < groups.size(); ++g) {
    if (groups[g].find(letter) != std::basic_string_view<Char>::npos) return kVowelGroupVisemes[g];
  }
  return "Ah";
}

// IPA consonants by their first code point, affricates by their second (tʃ, ts).
constexpr std::array<std::pair<std::u32string_view, std::string_view>, 9> kIpaConsonantVisemes = {{
    {U"pbmɓʙɸβɱ", "B-M-P"},
    {U"fvʋ", "F-V"},
    {U"θð", "Th"},
    {U"tdɾʈɖⱱɗ", "D-T"},
    {U"szɕʑ", "S"},
    {U"ʃʒʂʐçʝ", "Ch-J-Sh"},
    {U"nɳɲlɭʎɫɬɮɺ", "L-N"},
    {U"rɹɻɽʀʁ", "R"},
    {U"wʍɥ", "Ooh-Q"},
}};
constexpr std::u32string_view kIpaBack = U"kɡgqɢŋɴxɣχʟɰjcɟɠʛħʕɧ";
constexpr std::u32string_view kIpaNoShape = U"hɦʔʡʜʢ";

template <size_t N>
std::optional<std::string_view> FindViseme(const std::array<VisemeOf, N>& table, std::string_view symbol) {
  for (const VisemeOf& entry : table) {
    if (entry.symbol == symbol) return entry.viseme;
  }
  return std::nullopt;
}

std::string_view XSampaViseme(std::string_view label) {
  std::string_view base = label;
  if (!base.empty() && std::string_view("'\",%").find(base.front()) != std::string_view::npos)
    base.remove_prefix(1);
  base = base.substr(0, base.find('_', 1));
  while (base.size() > 1 && base.back() == ':') base.remove_suffix(1);
  if (auto viseme = FindViseme(kXSampaConsonantVisemes, base)) return *viseme;
  if (base.size() >= 2 && (base.back() == '=' || base.back() == '-')) {
    if (auto viseme = FindViseme(kXSampaConsonantVisemes, base.substr(0, base.size() - 1))) return *viseme;
  }
  if (base.find('`') != std::string_view::npos) return "R";
  if (base == "@L") return "L-N";
  return VowelViseme(kXSampaVowelGroups, base.front());
}

std::string_view IpaViseme(std::string_view label) {
  std::u32string base;
  bool rhotic = false;
  const std::u32string code_points = DecodeUtf8(label).value_or(U"");
  for (const char32_t c : code_points) {
    if (c == U'˞') rhotic = true;
    if (c == U'ˈ' || c == U'ˌ' || (c >= 0x0300 && c <= 0x036F) || (c >= 0x02B0 && c <= 0x02FF) || c == U'ⁿ' ||
        c == U':') {
      continue;
    }
    base += c;
  }
  const char32_t first = base.front();
  if (first == U'ɚ' || first == U'ɝ') return "R";
  if (first == U'ᵻ') return "E-K";
  if (first == U'ᵿ') return "Ooh-Q";
  if (In(kIpaVowels, first)) return rhotic ? "R" : VowelViseme(kIpaVowelGroups, first);
  // An affricate shows its release: tʃ dʒ as /Ch-J-Sh/, ts dz as /S/; pf keeps its closure.
  const char32_t shape = base.size() == 2 && first != U'p' ? base[1] : first;
  for (const auto& [letters, viseme] : kIpaConsonantVisemes) {
    if (In(letters, shape)) return viseme;
  }
  if (In(kIpaBack, shape)) return "E-K";
  if (In(kIpaNoShape, shape)) return "";
  return "E-K";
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

Result<std::string_view> VisemeOfPhone(std::string_view label, PhoneSet set) {
  auto info = ClassifyPhone(label, set);
  if (!info.ok()) return info.status();
  if (info->phone_class == PhoneClass::kPause) return std::string_view("rest");
  const std::string_view trimmed = TrimLabel(label);
  switch (set) {
    case PhoneSet::kArpabet: {
      std::string base = AsciiLower(trimmed);
      if (base.back() >= '0' && base.back() <= '9') base.pop_back();
      if (auto viseme = FindViseme(kArpabetVisemes, base)) return *viseme;
      return NotFound("ARPAbet phone '" + std::string(trimmed) + "' has no viseme");
    }
    case PhoneSet::kXSampa: return XSampaViseme(trimmed);
    case PhoneSet::kIpa: return IpaViseme(trimmed);
  }
  return std::string_view("rest");
}

}  // namespace mimic::speech
