// The face speaking a segmented utterance (the report's expressive audio-visual speech): each
// segment's viseme, under the emotion, blended with its neighbours by dominance functions
// (coarticulation in the manner of Cohen and Massaro), the jaw and tongue moving under speed and
// acceleration limits, the emotion's expression underneath, head nods and brow raises on
// emphasised words, blinks and gaze. The whole utterance is planned once, so sampling a frame is a
// table look-up.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/pose_library.h"
#include "mimic/face/rig.h"

namespace mimic::face {

struct VisemeSegment {
  double start_s = 0.0, end_s = 0.0;
  // One of kVisemes, "rest" for a pause, or "" for a sound with no mouth shape of its own (h),
  // which shows its neighbours'.
  std::string viseme;
  int word = -1;          // into SpeechTimeline::words
  bool stressed = false;  // the vowel that carries its word's stress: where a nod peaks
};

struct SpokenWord {
  double start_s = 0.0, end_s = 0.0;
  float emphasis = 0.0f;  // 0..1
};

struct SpeechTimeline {
  double duration_s = 0.0;
  std::vector<VisemeSegment> segments;  // in time order, not overlapping
  std::vector<SpokenWord> words;
};

struct SpeechAnimationOptions {
  std::string emotion = "neutral";  // "neutral" or one of kEmotions
  float expression = 1.0f;          // the emotion's expression, 0..1 of the library's
  // Visemes in running speech as a fraction of the library's, which are spoken alone and full.
  float articulation = 0.55f;
  // The head's nod on a word of emphasis 1: the library's "nod" pose's head rotation (under the
  // emotion, else neutral) times this, or 4 degrees down without one.
  float nod = 1.0f;
  float brow_raise = 0.5f;  // frontalis on a word of emphasis 1
  // The jaw's opening (fractions of its maximum) per second and per second squared: about
  // 150 mm/s and 4 m/s^2 at the chin.
  float jaw_max_speed = 6.0f, jaw_max_acceleration = 300.0f;
  uint32_t seed = 1;  // blinks, gaze and idle head motion
};

// The head's rigid motion turns about this point of the face frame (about the top of the neck).
inline const Eigen::Vector3f kNeckPivotMm(0.0f, -70.0f, -10.0f);

class SpeechAnimation {
 public:
  // Errors name the segment whose viseme the library lacks (under the emotion or neutral), an
  // unknown emotion, or segments out of order.
  static Result<SpeechAnimation> Build(const FaceRig& rig,
                                       const PoseLibrary& library,
                                       const SpeechTimeline& timeline,
                                       const SpeechAnimationOptions& options);

  double duration_s() const { return duration_s_; }
  // The pose at `time_s` (clamped to the utterance) into `pose` (sized as rig.NeutralPose()):
  // every activation, the jaw, tongue, blinks and gaze; and the head's motion, a rotation about
  // kNeckPivotMm. Allocates nothing.
  void Sample(double time_s, RigPose* pose, Eigen::Isometry3f* head) const;
  // What segment `index` aims for (its viseme under the emotion, articulation applied, without
  // the expression): every muscle's contraction (the jaw first), then every bulge, then the tongue's
  // tip up, tip forward, body up and body back (mm). Empty for a segment with no shape.
  const std::vector<float>& SegmentTarget(size_t index) const { return targets_[index]; }

  // How much segment `index` shapes the face at `time_s`: its share of the dominance over the
  // articulator it holds hardest (lips, jaw or tongue), 0..1. Its peak is the viseme's peak. 0 for a
  // segment with no shape.
  float Influence(size_t index, double time_s) const;

  // The table's rate: fine enough that linear interpolation between its rows is exact to the eye.
  static constexpr double kRateHz = 500.0;

 private:
  SpeechAnimation() = default;
  // Per row: contractions and bulges of every muscle, the tongue's four values, blink, gaze yaw
  // and pitch, head pitch, yaw and roll.
  size_t channels_ = 0;
  size_t muscles_ = 0;
  double duration_s_ = 0.0;
  std::vector<float> table_;
  std::vector<std::vector<float>> targets_;
  struct Dominance {
    double centre_s = 0.0, plateau_half_s = 0.0;
    std::array<float, 3> strength{};  // lips, jaw, tongue; zero for a segment with no shape
  };
  std::vector<Dominance> dominance_;  // per segment
};

// What the face shows, for checking speech animation: how far the lips at the middle of the mouth
// have parted beyond their closed rest (the mean over the skin vertex pairs that touch across the
// closed lips), the mouth's width between its corners, and how far the lip corners and brows moved
// up from rest.
struct FaceMeasures {
  float lip_gap_mm = 0.0f;
  float mouth_width_mm = 0.0f;
  float lip_corner_up_mm = 0.0f;
  float brow_up_mm = 0.0f;
};

class FaceMeasurer {
 public:
  explicit FaceMeasurer(const FaceRig& rig);
  FaceMeasures Measure(const RigState& state) const;

 private:
  const FaceRig* rig_;
  std::vector<std::array<uint32_t, 2>> central_contacts_;  // upper, lower lip within 6 mm of the middle
  std::vector<float> central_rest_mm_;                     // their distances with the lips closed
  std::array<uint32_t, 2> corners_{};                      // the outermost lip contacts, left and right
  std::vector<uint32_t> brow_;                             // skin over the eyebrows
};

}  // namespace mimic::face
