#include "mimic/face/speech_animation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "mimic/face/pose_library.h"
#include "support/ict_rig.h"
#include "support/viseme_peaks.h"

namespace mimic::face {
namespace {

using mimic::testing::ShippedIctRig;

const PoseLibrary& ShippedPoses() {
  static const PoseLibrary* library = [] {
    auto read = ReadPoseLibrary(std::filesystem::path(MIMIC_ASSET_DIR) / "face" / "ict" / "poses.json",
                                ShippedIctRig());
    if (!read.ok()) {
      ADD_FAILURE() << read.status().ToString();
      return new PoseLibrary;
    }
    return new PoseLibrary(std::move(*read));
  }();
  return *library;
}

// "Bob, bee, moo, pa, fee" at a brisk rate: every viseme class the checks need, the bilabials
// between open vowels, where coarticulation pulls hardest against closing the lips.
SpeechTimeline Syllables(const std::vector<std::pair<std::string, double>>& segments) {
  SpeechTimeline timeline;
  double t = 0.3;
  timeline.segments.push_back({0.0, t, "rest"});
  for (const auto& [viseme, duration] : segments) {
    timeline.segments.push_back({t, t + duration, viseme, 0});
    t += duration;
  }
  timeline.segments.push_back({t, t + 0.4, "rest"});
  timeline.duration_s = t + 0.4;
  timeline.words.push_back({0.3, t, 0.0f});
  return timeline;
}

const std::vector<std::pair<std::string, double>> kSentence = {{"B-M-P", 0.06},
                                                               {"Aah", 0.14},
                                                               {"B-M-P", 0.05},
                                                               {"E-K", 0.12},
                                                               {"B-M-P", 0.07},
                                                               {"Ooh-Q", 0.15},
                                                               {"B-M-P", 0.045},
                                                               {"Ah", 0.13},
                                                               {"F-V", 0.08},
                                                               {"E-K", 0.11},
                                                               {"S", 0.09},
                                                               {"Oh", 0.16},
                                                               {"D-T", 0.05},
                                                               {"A", 0.12},
                                                               {"L-N", 0.06},
                                                               {"Ooh-Q", 0.14}};

struct Track {
  std::vector<double> time_s;
  std::vector<FaceMeasures> measures;
  std::vector<float> jaw;
};

Track Measure(const SpeechAnimation& animation, double fps) {
  const FaceRig& rig = ShippedIctRig();
  const FaceMeasurer measurer(rig);
  RigPose pose = rig.NeutralPose();
  RigState state;
  Eigen::Isometry3f head;
  Track track;
  for (double t = 0.0; t <= animation.duration_s(); t += 1.0 / fps) {
    animation.Sample(t, &pose, &head);
    rig.Evaluate(pose, &state);
    track.time_s.push_back(t);
    track.measures.push_back(measurer.Measure(state));
    track.jaw.push_back(pose.muscles[0].contraction);
  }
  return track;
}

SpeechAnimation Build(const SpeechTimeline& timeline, const std::string& emotion = "neutral") {
  SpeechAnimationOptions options;
  options.emotion = emotion;
  auto built = SpeechAnimation::Build(ShippedIctRig(), ShippedPoses(), timeline, options);
  EXPECT_TRUE(built.ok()) << built.status().ToString();
  return std::move(*built);
}

FaceMeasures Neutral() {
  RigState state;
  ShippedIctRig().Evaluate(ShippedIctRig().NeutralPose(), &state);
  return FaceMeasurer(ShippedIctRig()).Measure(state);
}

TEST(PoseLibrary, ShipsEveryVisemeAndEveryEmotionAndRoundTrips) {
  const PoseLibrary& library = ShippedPoses();
  for (std::string_view viseme : kVisemes) EXPECT_NE(library.Find(viseme, "neutral"), nullptr) << viseme;
  for (std::string_view emotion : kEmotions) {
    const EmotionStyle* style = library.FindStyle(emotion);
    ASSERT_NE(style, nullptr) << emotion;
    EXPECT_FALSE(style->expression.contraction.empty()) << emotion;
  }
  auto again = ParsePoseLibrary(PoseLibraryJson(library), "again", ShippedIctRig());
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_EQ(PoseLibraryJson(*again), PoseLibraryJson(library));
  ASSERT_EQ(again->poses.size(), library.poses.size());
  EXPECT_EQ(again->poses[6].lip_dominance, library.poses[6].lip_dominance);
}

TEST(PoseLibrary, ErrorsNameThePoseAndField) {
  const FaceRig& rig = ShippedIctRig();
  const auto error = [&](const std::string& poses) {
    auto parsed = ParsePoseLibrary(
        R"({"format": "mimic-poses", "version": 1, "poses": [)" + poses + "]}", "P.json", rig);
    return parsed.ok() ? std::string("parsed") : parsed.status().message();
  };
  EXPECT_NE(error(R"({"name": "A", "muscles": {"nose": 1}})").find("P.json.poses[0].muscles.nose"),
            std::string::npos);
  EXPECT_NE(error(R"({"name": "A", "muscles": {"jaw": 1.5}})").find("within [0, 1]"), std::string::npos);
  EXPECT_NE(error(R"({"name": "A", "emotion": "boredom"})").find("P.json.poses[0].emotion"),
            std::string::npos);
  EXPECT_NE(error(R"({"name": "A"}, {"name": "A"})").find("P.json.poses[1]: a second pose 'A'"),
            std::string::npos);
  EXPECT_NE(error(R"({"muscles": {}})").find("needs a name"), std::string::npos);
  EXPECT_NE(error(R"({"name": "A", "tongue": "X"})").find("tongue visemes"), std::string::npos);
  auto wrong = ParsePoseLibrary(R"({"format": "mimic-keys"})", "K.json", rig);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("K.json: not a mimic poses file"), std::string::npos);
}

TEST(PoseLibrary, ACapturedPoseReplacesTheShippedOne) {
  PoseLibrary library = ShippedPoses();
  PoseLibrary captured;
  FacePose aah, au12;
  aah.name = "Aah";
  aah.contraction = {{"jaw", 0.2f}};
  au12.name = "AU12";
  au12.contraction = {{"zygomatic_major", 1.0f}};
  captured.poses = {aah, au12};
  ASSERT_NE(library.Find("Aah", "anger"), nullptr);
  const size_t aah_poses = size_t(std::count_if(
      library.poses.begin(), library.poses.end(), [](const FacePose& p) { return p.name == "Aah"; }));
  const size_t before = library.poses.size();
  library.Merge(captured);
  // The actor's neutral /Aah/ replaces the shipped one and its shipped emotional variants.
  EXPECT_EQ(library.poses.size(), before - aah_poses + 2);
  EXPECT_FLOAT_EQ(library.Find("Aah", "neutral")->contraction.at("jaw"), 0.2f);
  EXPECT_EQ(library.Find("Aah", "anger"), nullptr);
  EXPECT_NE(library.Find("A", "anger"), nullptr);
  RigPose pose = ShippedIctRig().NeutralPose();
  ApplyFacePose(ShippedIctRig(), *library.Find("AU12", "neutral"), &pose);
  const FacePose back = FacePoseFromRigPose(ShippedIctRig(), pose);
  EXPECT_EQ(back.contraction, (std::map<std::string, float>{{"zygomatic_major", 1.0f}}));
}

TEST(SpeechAnimation, LipsCloseInEveryBilabialLongerThan40MsUnderEveryEmotion) {
  const SpeechTimeline timeline = Syllables(kSentence);
  for (std::string_view emotion :
       {"neutral", "happiness", "sadness", "disgust", "anger", "surprise", "fear"}) {
    const Track track = Measure(Build(timeline, std::string(emotion)), 60.0);
    for (const VisemeSegment& s : timeline.segments) {
      if (s.viseme != "B-M-P" || s.end_s - s.start_s <= 0.04) continue;
      float gap = INFINITY;
      for (size_t i = 0; i < track.time_s.size(); ++i) {
        if (track.time_s[i] >= s.start_s && track.time_s[i] <= s.end_s)
          gap = std::min(gap, track.measures[i].lip_gap_mm);
      }
      EXPECT_LT(gap, 1.0f) << emotion << ": bilabial at " << s.start_s << " s";
    }
  }
}

TEST(SpeechAnimation, RoundedVowelsNarrowTheMouthAndOpenVowelsOpenTheJaw) {
  const SpeechTimeline timeline = Syllables(kSentence);
  const Track track = Measure(Build(timeline), 240.0);
  const float neutral_width = Neutral().mouth_width_mm;
  std::map<std::string, float> jaw_peak;
  for (const VisemeSegment& s : timeline.segments) {
    float narrowest = INFINITY, widest_jaw = 0.0f;
    for (size_t i = 0; i < track.time_s.size(); ++i) {
      if (track.time_s[i] < s.start_s || track.time_s[i] > s.end_s) continue;
      narrowest = std::min(narrowest, track.measures[i].mouth_width_mm);
      widest_jaw = std::max(widest_jaw, track.jaw[i]);
    }
    if (s.viseme == "Ooh-Q" || s.viseme == "Oh") {
      EXPECT_LT(narrowest, neutral_width - 2.0f) << s.viseme << " at " << s.start_s;
    }
    jaw_peak[s.viseme] = std::max(jaw_peak[s.viseme], widest_jaw);
  }
  for (const char* open : {"Aah", "Ah", "A"}) {
    for (const char* close : {"E-K", "Ooh-Q"})
      EXPECT_GT(jaw_peak[open], jaw_peak[close] + 0.05f) << open << " vs " << close;
  }
}

TEST(SpeechAnimation, EachVisemePeaksWithin40MsOfItsSegmentsCentre) {
  const SpeechTimeline timeline = Syllables(kSentence);
  const SpeechAnimation animation = Build(timeline);
  for (size_t k = 0; k < timeline.segments.size(); ++k) {
    const VisemeSegment& s = timeline.segments[k];
    if (s.viseme == "rest") continue;
    const double peak = mimic::testing::VisemePeakTime(animation, s, k);
    const double centre = 0.5 * (s.start_s + s.end_s);
    EXPECT_LT(std::abs(peak - centre), 0.04) << s.viseme << " at " << s.start_s << ": peak " << peak;
  }
}

TEST(SpeechAnimation, JawAndTongueMoveWithinTheirLimitsUnderEveryEmotion) {
  SpeechAnimationOptions options;
  const FaceRig& rig = ShippedIctRig();
  for (std::string_view emotion :
       {"neutral", "happiness", "sadness", "disgust", "anger", "surprise", "fear"}) {
    SCOPED_TRACE(emotion);
    const SpeechAnimation animation = Build(Syllables(kSentence), std::string(emotion));
    RigPose pose = rig.NeutralPose();
    Eigen::Isometry3f head;
    const double dt = 1.0 / SpeechAnimation::kRateHz;
    std::vector<float> jaw, tip;
    for (double t = 0.0; t <= animation.duration_s(); t += dt) {
      animation.Sample(t, &pose, &head);
      jaw.push_back(pose.muscles[0].contraction);
      tip.push_back(pose.tongue.tip_up_mm);
    }
    const auto& tongue = rig.definition().tongue;
    // From one row to the next, speed and acceleration (second differences).
    const size_t k = 1;
    const double h = dt;
    for (size_t i = 2 * k; i < jaw.size(); ++i) {
      ASSERT_LE(std::abs(jaw[i] - jaw[i - 1]) / dt, options.jaw_max_speed * 1.01) << i;
      ASSERT_LE(std::abs(tip[i] - tip[i - 1]) / dt, tongue.max_speed_mm_s * 1.01) << i;
      ASSERT_LE(std::abs(jaw[i] - 2 * jaw[i - k] + jaw[i - 2 * k]) / (h * h),
                options.jaw_max_acceleration * 1.01)
          << i;
      ASSERT_LE(std::abs(tip[i] - 2 * tip[i - k] + tip[i - 2 * k]) / (h * h),
                tongue.max_acceleration_mm_s2 * 1.01)
          << i;
    }
    EXPECT_GT(*std::max_element(tip.begin(), tip.end()), 2.0f);  // the tongue does rise for D-T and L-N
  }
}

TEST(SpeechAnimation, TheSixEmotionsShowOnTheFace) {
  const SpeechTimeline timeline = Syllables(kSentence);
  // Over the whole utterance, and before it starts, where speech does not move the mouth.
  std::map<std::string, FaceMeasures> mean, before;
  for (std::string_view emotion :
       {"neutral", "happiness", "sadness", "disgust", "anger", "surprise", "fear"}) {
    const Track track = Measure(Build(timeline, std::string(emotion)), 30.0);
    before[std::string(emotion)] = track.measures[3];
    FaceMeasures& m = mean[std::string(emotion)];
    for (const FaceMeasures& f : track.measures) {
      m.lip_corner_up_mm += f.lip_corner_up_mm / float(track.measures.size());
      m.brow_up_mm += f.brow_up_mm / float(track.measures.size());
      m.mouth_width_mm += f.mouth_width_mm / float(track.measures.size());
    }
  }
  for (const auto& [emotion, m] : mean) {
    RecordProperty(emotion + "_lip_corner_up_mm", std::to_string(m.lip_corner_up_mm));
    RecordProperty(emotion + "_brow_up_mm", std::to_string(m.brow_up_mm));
    RecordProperty(emotion + "_mouth_width_mm", std::to_string(m.mouth_width_mm));
  }
  EXPECT_GT(mean["happiness"].lip_corner_up_mm, mean["neutral"].lip_corner_up_mm + 1.0f);
  EXPECT_GT(mean["happiness"].lip_corner_up_mm, mean["sadness"].lip_corner_up_mm + 2.0f);
  EXPECT_LT(before["sadness"].lip_corner_up_mm, before["neutral"].lip_corner_up_mm - 0.5f);
  EXPECT_GT(mean["surprise"].brow_up_mm, mean["neutral"].brow_up_mm + 2.0f);
  EXPECT_GT(mean["fear"].brow_up_mm, mean["neutral"].brow_up_mm + 1.0f);
  EXPECT_LT(mean["anger"].brow_up_mm, mean["neutral"].brow_up_mm - 0.5f);
  EXPECT_LT(mean["disgust"].brow_up_mm, mean["neutral"].brow_up_mm - 0.3f);
  EXPECT_GT(mean["fear"].mouth_width_mm, mean["neutral"].mouth_width_mm + 1.0f);
}

TEST(SpeechAnimation, AStutteredRepetitionClosesTheLipsOncePerUnit) {
  // "b-b-baby": three repetitions of the onset before the word proper.
  const SpeechTimeline timeline = Syllables({{"B-M-P", 0.06},
                                             {"Ah", 0.08},
                                             {"B-M-P", 0.06},
                                             {"Ah", 0.08},
                                             {"B-M-P", 0.06},
                                             {"Ah", 0.08},
                                             {"B-M-P", 0.07},
                                             {"E-K", 0.14}});
  const Track track = Measure(Build(timeline), 240.0);
  int closures = 0;
  bool closed = false;
  for (const FaceMeasures& m : track.measures) {
    if (!closed && m.lip_gap_mm < 1.0f) ++closures;
    closed = m.lip_gap_mm < 1.0f ? true : m.lip_gap_mm > 2.0f ? false : closed;
  }
  EXPECT_EQ(closures, 4 + 1);  // four bilabials, and the closed mouth at rest after the word
}

TEST(SpeechAnimation, AnEmphasisedWordNodsTheHeadAndRaisesTheBrows) {
  SpeechTimeline timeline = Syllables(kSentence);
  timeline.segments[2].stressed = true;
  const SpeechAnimation plain = Build(timeline);
  timeline.words[0].emphasis = 1.0f;
  const SpeechAnimation emphatic = Build(timeline);
  const FaceRig& rig = ShippedIctRig();
  RigPose a = rig.NeutralPose(), b = rig.NeutralPose();
  Eigen::Isometry3f ha, hb;
  const double accent = 0.5 * (timeline.segments[2].start_s + timeline.segments[2].end_s);
  double nod_peak_t = 0.0, nod_peak = 0.0;
  for (double t = 0.0; t < timeline.duration_s; t += 0.005) {
    plain.Sample(t, &a, &ha);
    emphatic.Sample(t, &b, &hb);
    const double nod = Eigen::AngleAxisf(hb.linear() * ha.linear().transpose()).angle() * 180.0 / M_PI;
    if (nod > nod_peak) nod_peak = nod, nod_peak_t = t;
  }
  EXPECT_NEAR(nod_peak, 4.0, 0.3);
  EXPECT_NEAR(nod_peak_t, accent + 0.03, 0.02);
  plain.Sample(accent, &a, &ha);
  emphatic.Sample(accent, &b, &hb);
  const uint32_t brow = rig.FindMuscles("inner_frontalis")[0];
  EXPECT_GT(b.muscles[brow].contraction, a.muscles[brow].contraction + 0.4f);
}

TEST(SpeechAnimation, BlinksAndLooksAroundAndRejectsWhatItCannotSpeak) {
  RigPose pose = ShippedIctRig().NeutralPose();
  Eigen::Isometry3f head;
  float most_closed = 0.0f;
  std::vector<float> gaze_x;
  SpeechTimeline long_timeline = Syllables(kSentence);
  long_timeline.duration_s = 12.0;
  const SpeechAnimation long_one = Build(long_timeline);
  for (double t = 0.0; t < 12.0; t += 0.01) {
    long_one.Sample(t, &pose, &head);
    most_closed = std::max(most_closed, pose.blink_l);
    gaze_x.push_back(pose.gaze_target_mm->x());
  }
  EXPECT_GT(most_closed, 0.9f);
  EXPECT_GT(*std::max_element(gaze_x.begin(), gaze_x.end()) - *std::min_element(gaze_x.begin(), gaze_x.end()),
            20.0f);

  SpeechTimeline unknown = Syllables({{"Zz", 0.1}});
  auto built = SpeechAnimation::Build(ShippedIctRig(), ShippedPoses(), unknown, {});
  ASSERT_FALSE(built.ok());
  EXPECT_NE(built.status().message().find("segment 2 ('Zz'"), std::string::npos) << built.status().message();
  SpeechAnimationOptions bad;
  bad.emotion = "boredom";
  EXPECT_FALSE(SpeechAnimation::Build(ShippedIctRig(), ShippedPoses(), Syllables(kSentence), bad).ok());
}

}  // namespace
}  // namespace mimic::face
