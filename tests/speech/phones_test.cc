#include "mimic/speech/phones.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace mimic::speech {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

PhoneInfo Classify(std::string_view label, PhoneSet set) {
  auto info = ClassifyPhone(label, set);
  EXPECT_TRUE(info.ok()) << PhoneSetName(set) << " '" << label << "': " << info.status().ToString();
  return info.ok() ? *info : PhoneInfo{};
}

std::vector<std::string> Split(std::string_view text, char separator) {
  std::vector<std::string> tokens;
  std::string token;
  for (const char c : text) {
    if (c == separator || c == ' ' || c == '\n') {
      if (!token.empty()) tokens.push_back(token);
      token.clear();
    } else {
      token += c;
    }
  }
  if (!token.empty()) tokens.push_back(token);
  return tokens;
}

TEST(Phones, EveryCmuArpabetPhoneUpperAndLowerCase) {
  struct Case {
    const char* label;
    PhoneClass phone_class;
  };
  constexpr PhoneClass V = PhoneClass::kVowel, C = PhoneClass::kContinuant, S = PhoneClass::kStop;
  const Case cmu[] = {{"AA", V}, {"AE", V}, {"AH", V}, {"AO", V}, {"AW", V}, {"AY", V}, {"B", S}, {"CH", S},
                      {"D", S},  {"DH", C}, {"EH", V}, {"ER", V}, {"EY", V}, {"F", C},  {"G", S}, {"HH", C},
                      {"IH", V}, {"IY", V}, {"JH", S}, {"K", S},  {"L", C},  {"M", C},  {"N", C}, {"NG", C},
                      {"OW", V}, {"OY", V}, {"P", S},  {"R", C},  {"S", C},  {"SH", C}, {"T", S}, {"TH", C},
                      {"UH", V}, {"UW", V}, {"V", C},  {"W", C},  {"Y", C},  {"Z", C},  {"ZH", C}};
  ASSERT_EQ(std::size(cmu), 39u);
  for (const Case& c : cmu) {
    std::string lower = c.label;
    for (char& ch : lower) ch = char(ch - 'A' + 'a');
    EXPECT_EQ(Classify(c.label, PhoneSet::kArpabet).phone_class, c.phone_class) << c.label;
    EXPECT_EQ(Classify(lower, PhoneSet::kArpabet).phone_class, c.phone_class) << lower;
    EXPECT_EQ(Classify(c.label, PhoneSet::kArpabet).stress, -1) << c.label;
  }
  // Festival's radio set and TIMIT's additions.
  EXPECT_TRUE(Classify("ax", PhoneSet::kArpabet).weak_vowel);
  EXPECT_TRUE(Classify("axr", PhoneSet::kArpabet).weak_vowel);
  EXPECT_EQ(Classify("dx", PhoneSet::kArpabet).phone_class, S);  // flap
  EXPECT_EQ(Classify("q", PhoneSet::kArpabet).phone_class, S);   // glottal stop
  EXPECT_EQ(Classify("nx", PhoneSet::kArpabet).phone_class, C);
  EXPECT_EQ(Classify("hv", PhoneSet::kArpabet).phone_class, C);
  EXPECT_EQ(Classify("tcl", PhoneSet::kArpabet).phone_class, S);
  const PhoneInfo syllabic_n = Classify("en", PhoneSet::kArpabet);
  EXPECT_EQ(syllabic_n.phone_class, V);
  EXPECT_TRUE(syllabic_n.weak_vowel);
  EXPECT_FALSE(Classify("aa", PhoneSet::kArpabet).weak_vowel);
}

TEST(Phones, ArpabetStressDigits) {
  const PhoneInfo ah0 = Classify("AH0", PhoneSet::kArpabet);
  EXPECT_EQ(ah0.stress, 0);
  EXPECT_TRUE(ah0.weak_vowel);
  const PhoneInfo ah1 = Classify("ah1", PhoneSet::kArpabet);
  EXPECT_EQ(ah1.stress, 1);
  EXPECT_FALSE(ah1.weak_vowel);
  EXPECT_EQ(Classify("ow1", PhoneSet::kArpabet).stress, 1);
  EXPECT_EQ(Classify("EY2", PhoneSet::kArpabet).stress, 2);
  EXPECT_TRUE(Classify("ER0", PhoneSet::kArpabet).weak_vowel);
  EXPECT_TRUE(Classify("ax1", PhoneSet::kArpabet).weak_vowel);  // Festival stresses some schwas
  EXPECT_THAT(ClassifyPhone("m1", PhoneSet::kArpabet).status().message(),
              AllOf(HasSubstr("'m1'"), HasSubstr("stress digit on a consonant")));
  EXPECT_THAT(ClassifyPhone("aa3", PhoneSet::kArpabet).status().message(),
              AllOf(HasSubstr("'aa3'"), HasSubstr("0, 1 and 2")));
}

TEST(Phones, PauseLabelsInEverySet) {
  for (const PhoneSet set : {PhoneSet::kArpabet, PhoneSet::kIpa, PhoneSet::kXSampa}) {
    for (const char* label :
         {"", " ", "sil", "SIL", "sp", "spn", "pau", "h#", "#", "_", "_:", "_!", "<p:>", "<sil>", "brth"}) {
      const PhoneInfo info = Classify(label, set);
      EXPECT_EQ(info.phone_class, PhoneClass::kPause) << PhoneSetName(set) << " '" << label << "'";
      EXPECT_EQ(info.stress, -1);
      EXPECT_TRUE(IsPauseLabel(label)) << label;
    }
  }
  EXPECT_FALSE(IsPauseLabel("s"));
  EXPECT_FALSE(IsPauseLabel("_a"));
}

// espeak-ng 1.51 (Debian 12): espeak-ng -v en-us -q --ipa --sep=' ' and -x --sep=_ on
// "Do not impose so many rules on me.", "Bobby saw five big lambs near the mill.", "She thought the
// young child would enjoy a measure of pleasure.", "The little button in the video was better than
// the cotton.", "Hello, world. How are you?" (IPA words end at double spaces, X-SAMPA's at spaces).
constexpr std::string_view kEspeakIpa =
    "d uː n ˌɑː t  ɪ m p ˈoʊ z  s ˌoʊ  m ˈɛ n i  ɹ ˈuː l z  ˈɔ n  m ˌiː\n"
    "b ˈɑː b i  s ˈɔː  f ˈaɪ v  b ˈɪ ɡ  l ˈæ m z  n ˌɪɹ  ð ə  m ˈɪ l\n"
    "ʃ iː  θ ˈɔː t  ð ə  j ˈʌ ŋ  tʃ ˈaɪ l d  w ʊ d  ɛ n dʒ ˈɔɪ  ɐ  m ˈɛ ʒ ɚ ɹ  ʌ v  p l ˈɛ ʒ ɚ\n"
    "ð ə  l ˈɪ ɾ əl  b ˈʌ ʔ n̩  ɪ n ð ə  v ˈɪ d ɪ  oʊ  w ʌ z  b ˈɛ ɾ ɚ  ð ɐ n  ð ə  k ˈɑː ʔ n̩\n"
    "h ə l ˈoʊ\n"
    "w ˈɜː l d\n"
    "h ˈaʊ  ɑːɹ  j uː\n";
constexpr std::string_view kEspeakXSampa =
    "d_u:_n_,0_t I_m_p_'oU_z s_,oU m_'E_n_i r_'u:_l_z 'O2_n m_,i:\n"
    "b_'0_b_i s_'O: f_'aI_v b_'I_g l_'a_m_z n_,i@3 D_@2 m_'I_l\n"
    "S_i: T_'O:_t D_@2 j_'V_N tS_'aI_l_d w_U_d E_n_dZ_'OI a# m_'E_Z_3_r- V_v p_l_'E_Z_3\n"
    "D_@2 l_'I_t#_@L b_'V_?_n- I_n_D_@2 v_'I_d_I2_;_oU w_V_z b_'E_t#_3 D_a#_n D_@2 k_'0_?_n-\n"
    "h_@_l_'oU\n"
    "w_'3:_l_d\n"
    "h_'aU A@ j_u:\n";

TEST(Phones, EspeakIpaAndXSampaOutput) {
  std::vector<std::string> ipa = Split(kEspeakIpa, ' ');
  std::vector<std::string> x_sampa;
  for (const std::string& token : Split(kEspeakXSampa, '_')) {
    if (token != ";") x_sampa.push_back(token);  // espeak-ng's syllable break, which has no sound
  }
  ASSERT_EQ(ipa.size(), 129u);
  ASSERT_EQ(ipa.size(), x_sampa.size());  // one IPA phone for each X-SAMPA one
  for (size_t i = 0; i < ipa.size(); ++i) {
    const PhoneInfo a = Classify(ipa[i], PhoneSet::kIpa);
    const PhoneInfo b = Classify(x_sampa[i], PhoneSet::kXSampa);
    EXPECT_EQ(a.phone_class, b.phone_class) << ipa[i] << " " << x_sampa[i];
    EXPECT_EQ(a.stress, b.stress) << ipa[i] << " " << x_sampa[i];
    EXPECT_EQ(a.weak_vowel, b.weak_vowel) << ipa[i] << " " << x_sampa[i];
  }
  auto ipa_set = DetectPhoneSet(ipa);
  ASSERT_TRUE(ipa_set.ok()) << ipa_set.status().ToString();
  EXPECT_EQ(*ipa_set, PhoneSet::kIpa);
  auto x_sampa_set = DetectPhoneSet(x_sampa);
  ASSERT_TRUE(x_sampa_set.ok()) << x_sampa_set.status().ToString();
  EXPECT_EQ(*x_sampa_set, PhoneSet::kXSampa);

  struct Case {
    const char* label;
    PhoneSet set;
    PhoneClass phone_class;
    int stress;
    bool weak;
  };
  constexpr PhoneClass V = PhoneClass::kVowel, C = PhoneClass::kContinuant, S = PhoneClass::kStop;
  const Case cases[] = {
      {"ˈoʊ", PhoneSet::kIpa, V, 1, false},     {"ˌɑː", PhoneSet::kIpa, V, 2, false},
      {"ə", PhoneSet::kIpa, V, -1, true},       {"ɚ", PhoneSet::kIpa, V, -1, true},
      {"ɐ", PhoneSet::kIpa, V, -1, true},       {"əl", PhoneSet::kIpa, V, -1, true},
      {"n̩", PhoneSet::kIpa, V, -1, true},       {"ˌɪɹ", PhoneSet::kIpa, V, 2, false},
      {"ɾ", PhoneSet::kIpa, S, -1, false},      {"ʔ", PhoneSet::kIpa, S, -1, false},
      {"tʃ", PhoneSet::kIpa, S, -1, false},     {"t͡ʃ", PhoneSet::kIpa, S, -1, false},
      {"dʒ", PhoneSet::kIpa, S, -1, false},     {"ŋ", PhoneSet::kIpa, C, -1, false},
      {"ʒ", PhoneSet::kIpa, C, -1, false},      {"ɹ", PhoneSet::kIpa, C, -1, false},
      {"tʰ", PhoneSet::kIpa, S, -1, false},     {"m", PhoneSet::kIpa, C, -1, false},
      {"'oU", PhoneSet::kXSampa, V, 1, false},  {",0", PhoneSet::kXSampa, V, 2, false},
      {"@", PhoneSet::kXSampa, V, -1, true},    {"@2", PhoneSet::kXSampa, V, -1, true},
      {"3", PhoneSet::kXSampa, V, -1, true},    {"'3:", PhoneSet::kXSampa, V, 1, false},
      {"a#", PhoneSet::kXSampa, V, -1, true},   {"I2", PhoneSet::kXSampa, V, -1, false},
      {"@L", PhoneSet::kXSampa, V, -1, true},   {"n-", PhoneSet::kXSampa, V, -1, true},
      {"l=", PhoneSet::kXSampa, V, -1, true},   {"u:", PhoneSet::kXSampa, V, -1, false},
      {"t#", PhoneSet::kXSampa, S, -1, false},  {"?", PhoneSet::kXSampa, S, -1, false},
      {"tS", PhoneSet::kXSampa, S, -1, false},  {"r-", PhoneSet::kXSampa, C, -1, false},
      {"T", PhoneSet::kXSampa, C, -1, false},   {"N", PhoneSet::kXSampa, C, -1, false},
      {"t_h", PhoneSet::kXSampa, S, -1, false}, {"\"a:", PhoneSet::kXSampa, V, 1, false},
      {"%E", PhoneSet::kXSampa, V, 2, false},
  };
  for (const Case& c : cases) {
    const PhoneInfo info = Classify(c.label, c.set);
    EXPECT_EQ(info.phone_class, c.phone_class) << c.label;
    EXPECT_EQ(info.stress, c.stress) << c.label;
    EXPECT_EQ(info.weak_vowel, c.weak) << c.label;
  }
}

TEST(Phones, UnknownLabelIsNamed) {
  for (const auto& [label, set] : {std::pair{"xyz", PhoneSet::kArpabet},
                                   std::pair{"ʌʃʃ", PhoneSet::kIpa},
                                   std::pair{"ə", PhoneSet::kXSampa},
                                   std::pair{"@", PhoneSet::kIpa},
                                   std::pair{"t__h", PhoneSet::kXSampa},
                                   std::pair{"aˈb", PhoneSet::kIpa}}) {
    auto info = ClassifyPhone(label, set);
    ASSERT_FALSE(info.ok()) << label;
    EXPECT_EQ(info.status().code(), StatusCode::kNotFound);
    EXPECT_THAT(info.status().message(),
                AllOf(HasSubstr(std::string("'") + label + "'"), HasSubstr(PhoneSetName(set))));
  }
}

TEST(Phones, DetectPhoneSet) {
  const auto detect = [](std::vector<std::string> labels) {
    auto set = DetectPhoneSet(labels);
    EXPECT_TRUE(set.ok()) << set.status().ToString();
    return set.ok() ? *set : PhoneSet::kArpabet;
  };
  EXPECT_EQ(detect({"", "d", "uw1", "n", "aa1", "t", "pau"}), PhoneSet::kArpabet);    // Festival
  EXPECT_EQ(detect({"sil", "D", "UW1", "N", "AA1", "T", "sp"}), PhoneSet::kArpabet);  // MFA
  EXPECT_EQ(detect({"d", "n", "t"}), PhoneSet::kArpabet);                             // a tie
  EXPECT_EQ(detect({"d", "u:", "n", "@"}), PhoneSet::kXSampa);
  EXPECT_EQ(detect({"d", "uː", "n", "ə"}), PhoneSet::kIpa);
  EXPECT_EQ(detect({"", "sil"}), PhoneSet::kArpabet);

  auto unknown = DetectPhoneSet({"d", "uw1", "xyz1", "qqq"});
  ASSERT_FALSE(unknown.ok());
  EXPECT_THAT(unknown.status().message(), HasSubstr("label 3 'xyz1'"));
  auto mixed = DetectPhoneSet({"d", "uw1", "ə"});
  ASSERT_FALSE(mixed.ok());
  EXPECT_THAT(mixed.status().message(),
              AllOf(HasSubstr("mix phone sets"),
                    HasSubstr("ARPAbet does not know label 3 'ə'"),
                    HasSubstr("IPA does not know label 2 'uw1'")));
}

TEST(Phones, Names) {
  EXPECT_STREQ(PhoneClassName(PhoneClass::kContinuant), "continuant");
  EXPECT_STREQ(PhoneClassName(PhoneClass::kPause), "pause");
  EXPECT_STREQ(PhoneSetName(PhoneSet::kXSampa), "X-SAMPA");
  EXPECT_STREQ(PhoneSetName(PhoneSet::kIpa), "IPA");
}

}  // namespace
}  // namespace mimic::speech
