// The face speaking real expressive speech: the report's sentence through the speech module, its
// modified segmentation turned into visemes, and the face checked where it must close, round and
// open, at the right times.
#include "visual_speech.h"

#include <gtest/gtest.h>

#include <cmath>
#include <tuple>

#include "mimic/speech/audio.h"
#include "mimic/speech/expressive.h"
#include "mimic/speech/phones.h"
#include "mimic/speech/textgrid.h"
#include "support/ict_rig.h"
#include "support/test_data.h"
#include "support/viseme_peaks.h"

namespace mimic::app {
namespace {

using mimic::testing::ShippedIctRig;

struct Spoken {
  speech::Utterance output;
  face::SpeechTimeline timeline;
  face::SpeechAnimation animation;
};

Spoken Speak(const std::string& name, speech::ProsodyOptions prosody) {
  const auto dir = mimic::testing::TestDataDir() / "speech";
  auto audio = speech::ReadAudio(dir / (name + ".wav"));
  EXPECT_TRUE(audio.ok()) << audio.status().ToString();
  auto grid = speech::ReadTextGrid(dir / (name + ".TextGrid"));
  EXPECT_TRUE(grid.ok()) << grid.status().ToString();
  auto utterance = speech::BuildUtterance(*grid, audio->duration(), name);
  EXPECT_TRUE(utterance.ok()) << utterance.status().ToString();
  speech::ExpressiveOptions options;
  options.prosody = std::move(prosody);
  auto made = speech::MakeExpressive(*audio, &*utterance, options);
  EXPECT_TRUE(made.ok()) << made.status().ToString();
  std::vector<float> emphasis(made->plan.output.words.size(), 0.0f);
  for (const auto& change : made->plan.changes) emphasis[change.word] = float(change.emphasis);
  auto timeline = VisemeTimeline(made->plan.output, emphasis);
  EXPECT_TRUE(timeline.ok()) << timeline.status().ToString();
  timeline->duration_s = made->audio.duration();
  auto library = LoadPoseLibrary(ShippedIctRig(), {});
  EXPECT_TRUE(library.ok()) << library.status().ToString();
  face::SpeechAnimationOptions face_options;
  face_options.emotion = options.prosody.emotion;
  auto animation = face::SpeechAnimation::Build(ShippedIctRig(), *library, *timeline, face_options);
  EXPECT_TRUE(animation.ok()) << animation.status().ToString();
  return {made->plan.output, *timeline, std::move(*animation)};
}

// The face at 240 fps over [start, end]: its measures and jaw opening.
std::vector<std::pair<face::FaceMeasures, float>> Watch(const face::SpeechAnimation& animation,
                                                        double start,
                                                        double end) {
  const face::FaceRig& rig = ShippedIctRig();
  const face::FaceMeasurer measurer(rig);
  face::RigPose pose = rig.NeutralPose();
  face::RigState state;
  Eigen::Isometry3f head;
  std::vector<std::pair<face::FaceMeasures, float>> seen;
  for (double t = start; t <= end; t += 1.0 / 240.0) {
    animation.Sample(t, &pose, &head);
    rig.Evaluate(pose, &state);
    seen.push_back({measurer.Measure(state), pose.muscles[0].contraction});
  }
  return seen;
}

speech::ProsodyOptions Anger() {
  speech::ProsodyOptions prosody;
  prosody.emotion = "anger";
  prosody.emphasis.push_back({{"rules", 0}, 1.0});
  return prosody;
}

TEST(VisualSpeech, EveryPhoneSetMapsToTheReportsVisemes) {
  using speech::PhoneSet;
  const std::vector<std::tuple<std::string, PhoneSet, std::string>> phones = {
      {"p", PhoneSet::kArpabet, "B-M-P"}, {"UW1", PhoneSet::kArpabet, "Ooh-Q"},
      {"hh", PhoneSet::kArpabet, ""},     {"sil", PhoneSet::kArpabet, "rest"},
      {"AE1", PhoneSet::kArpabet, "A"},   {"AX", PhoneSet::kArpabet, "Ah"},
      {"'oU", PhoneSet::kXSampa, "Oh"},   {"tS", PhoneSet::kXSampa, "Ch-J-Sh"},
      {"D", PhoneSet::kXSampa, "Th"},     {"n=", PhoneSet::kXSampa, "L-N"},
      {"3`", PhoneSet::kXSampa, "R"},     {"@", PhoneSet::kXSampa, "Ah"},
      {"{", PhoneSet::kXSampa, "A"},      {"0", PhoneSet::kXSampa, "Oh"},
      {"ˈoʊ", PhoneSet::kIpa, "Oh"},      {"tʃ", PhoneSet::kIpa, "Ch-J-Sh"},
      {"ð", PhoneSet::kIpa, "Th"},        {"ɑː", PhoneSet::kIpa, "Aah"},
      {"ɚ", PhoneSet::kIpa, "R"},         {"m", PhoneSet::kIpa, "B-M-P"},
      {"ə", PhoneSet::kIpa, "Ah"},        {"ɵ", PhoneSet::kIpa, "Oh"},
      {"ɞ", PhoneSet::kIpa, "Ah"},        {"æ", PhoneSet::kIpa, "A"},
      {"ts", PhoneSet::kIpa, "S"},        {"ʔ", PhoneSet::kIpa, ""},
      {"iː", PhoneSet::kIpa, "E-K"}};
  for (const auto& [label, set, expected] : phones) {
    auto viseme = speech::VisemeOfPhone(label, set);
    ASSERT_TRUE(viseme.ok()) << label << ": " << viseme.status().ToString();
    EXPECT_EQ(*viseme, expected) << label;
  }
  EXPECT_FALSE(speech::VisemeOfPhone("xx", speech::PhoneSet::kArpabet).ok());
  // Every phone of the fixtures' segmentations lands on one of the fourteen (or rest, or none).
  for (const char* name : {"festival_rules", "festival_bobby"}) {
    const Spoken spoken = Speak(name, {});
    for (const auto& segment : spoken.timeline.segments) {
      const bool known =
          segment.viseme.empty() || segment.viseme == "rest" ||
          std::find(face::kVisemes.begin(), face::kVisemes.end(), segment.viseme) != face::kVisemes.end();
      EXPECT_TRUE(known) << segment.viseme;
    }
  }
}

TEST(VisualSpeech, TheAngrySentenceClosesRoundsAndOpensWhereItsPhonesSay) {
  const Spoken spoken = Speak("festival_rules", Anger());
  const float neutral_width = [] {
    face::RigState state;
    ShippedIctRig().Evaluate(ShippedIctRig().NeutralPose(), &state);
    return face::FaceMeasurer(ShippedIctRig()).Measure(state).mouth_width_mm;
  }();
  int bilabials = 0, rounded = 0;
  float open_jaw = 0.0f, close_jaw = 0.0f;
  int open_count = 0, close_count = 0;
  float worst_gap = 0.0f, widest_rounded = 0.0f;
  double worst_peak_s = 0.0, worst_face_peak_s = 0.0;
  for (size_t k = 0; k < spoken.timeline.segments.size(); ++k) {
    const face::VisemeSegment& s = spoken.timeline.segments[k];
    const auto seen = Watch(spoken.animation, s.start_s, s.end_s);
    float gap = INFINITY, width = INFINITY, jaw = 0.0f;
    for (const auto& [m, j] : seen)
      gap = std::min(gap, m.lip_gap_mm), width = std::min(width, m.mouth_width_mm), jaw = std::max(jaw, j);
    if (s.viseme == "B-M-P" && s.end_s - s.start_s > 0.04) {
      ++bilabials;
      worst_gap = std::max(worst_gap, gap);
      EXPECT_LT(gap, 1.0f) << "bilabial " << spoken.output.phones[k].label << " at " << s.start_s << " s";
    }
    if (s.viseme == "Ooh-Q" || s.viseme == "Oh") {
      ++rounded;
      widest_rounded = std::max(widest_rounded, width);
      EXPECT_LT(width, neutral_width) << spoken.output.phones[k].label << " at " << s.start_s << " s";
    }
    if (s.viseme == "Aah" || s.viseme == "Ah" || s.viseme == "A") open_jaw += jaw, ++open_count;
    if (s.viseme == "E-K" && spoken.output.phones[k].info.phone_class == speech::PhoneClass::kVowel)
      close_jaw += jaw, ++close_count;
    // On the face itself, after the jaw's limits: the middle of a bilabial's closure, and of a full
    // open vowel's widest jaw (within 2 % of its range), sit at the phone's centre. A weak vowel
    // (the schwa of "impose") has no jaw peak of its own: its neighbours carry it.
    const bool bilabial = s.viseme == "B-M-P";
    const bool open = (s.viseme == "Aah" || s.viseme == "Ah" || s.viseme == "A") &&
                      !spoken.output.phones[k].info.weak_vowel;
    if (bilabial || open) {
      const double from = s.start_s - 0.05;
      const auto around = Watch(spoken.animation, from, s.end_s + 0.05);
      float widest = 0.0f;
      for (const auto& [m, j] : around) widest = std::max(widest, j);
      double first = INFINITY, last = -INFINITY;
      for (size_t i = 0; i < around.size(); ++i) {
        const bool at_peak =
            bilabial ? around[i].first.lip_gap_mm < 1.0f : around[i].second >= widest - 0.02f;
        if (at_peak) first = std::min(first, from + i / 240.0), last = std::max(last, from + i / 240.0);
      }
      const double offset = std::abs(0.5 * (first + last) - 0.5 * (s.start_s + s.end_s));
      worst_face_peak_s = std::max(worst_face_peak_s, offset);
      EXPECT_LT(offset, 0.04) << spoken.output.phones[k].label << " at " << s.start_s << " s, on the face";
    }
    if (s.viseme != "rest" && !s.viseme.empty()) {
      const double peak = mimic::testing::VisemePeakTime(spoken.animation, s, k);
      worst_peak_s = std::max(worst_peak_s, std::abs(peak - 0.5 * (s.start_s + s.end_s)));
      EXPECT_LT(std::abs(peak - 0.5 * (s.start_s + s.end_s)), 0.04)
          << spoken.output.phones[k].label << " at " << s.start_s;
    }
  }
  EXPECT_EQ(bilabials, 4);  // impose (m, p), many, me
  EXPECT_GE(rounded, 4);    // do, impose, so, rules
  ASSERT_GT(open_count, 0);
  ASSERT_GT(close_count, 0);
  EXPECT_GT(open_jaw / float(open_count), close_jaw / float(close_count) + 0.05f);
  // The figures behind the checks, in the test report (--gtest_output=xml).
  RecordProperty("worst_bilabial_gap_mm", std::to_string(worst_gap));
  RecordProperty("neutral_mouth_width_mm", std::to_string(neutral_width));
  RecordProperty("widest_rounded_mouth_mm", std::to_string(widest_rounded));
  RecordProperty("open_vowel_jaw", std::to_string(open_jaw / float(open_count)));
  RecordProperty("close_vowel_jaw", std::to_string(close_jaw / float(close_count)));
  RecordProperty("worst_viseme_peak_offset_ms", std::to_string(worst_peak_s * 1000.0));
  RecordProperty("worst_closure_or_jaw_peak_offset_ms", std::to_string(worst_face_peak_s * 1000.0));
}

TEST(VisualSpeech, AStutteredWordShowsEveryRepetitionOnTheLips) {
  speech::ProsodyOptions prosody;
  prosody.stutters.push_back({{"bobby", 0}, speech::StutterKind::kRepeat, 2, 0.5});
  const Spoken plain = Speak("festival_bobby", {});
  const Spoken stuttered = Speak("festival_bobby", prosody);
  const auto closures = [](const Spoken& spoken) {
    const speech::Word& word = spoken.output.words[0];
    int count = 0;
    bool closed = false;
    for (const auto& [m, jaw] : Watch(spoken.animation, word.start - 0.02, word.end)) {
      if (!closed && m.lip_gap_mm < 1.0f) ++count;
      closed = m.lip_gap_mm < 1.0f ? true : m.lip_gap_mm > 2.0f ? false : closed;
    }
    return count;
  };
  EXPECT_EQ(closures(plain), 2);      // B-o-bb-y
  EXPECT_EQ(closures(stuttered), 4);  // buh-buh-Bobby
}

}  // namespace
}  // namespace mimic::app
