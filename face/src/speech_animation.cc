#include "mimic/face/speech_animation.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "mimic/face/animation.h"

namespace mimic::face {
namespace {

// Dominance (Cohen and Massaro's, with a plateau): a segment holds its pose over its middle and
// its pull on the face falls off as a Gaussian of this width beyond that, reaching into its
// neighbours as anticipation and carry-over.
constexpr double kSpreadS = 0.04;
constexpr double kPlateauMarginS = 0.03;  // the plateau stops this far inside the segment's ends
constexpr double kReachS = 4.0 * kSpreadS;
// The face relaxes to rest where no segment reaches, and a pause pulls towards rest weakly, so a
// short one keeps the neighbours' shape.
constexpr float kBackgroundDominance = 0.02f;
constexpr float kPauseDominance = 0.5f;
constexpr float kDefaultNodDeg = 4.0f;  // about +X the face turns down
// A muscle that reaches within this height over the lip line moves the lips: the viseme drives it,
// and the expression under it gives way to a bilabial's seal.
constexpr float kLipMuscleReachMm = 15.0f;

enum Group : uint8_t { kLips, kJaw, kTongue, kUpper };

struct PlannedSegment {
  double centre_s, plateau_half_s;
  std::array<float, 3> dominance;  // lips, jaw, tongue
  bool closure;                    // a bilabial: the lips seal whatever the expression
  const std::vector<float>* target;
};

float DominanceShape(double centre_s, double plateau_half_s, double t) {
  const double outside = std::max(0.0, std::abs(t - centre_s) - plateau_half_s);
  return float(std::exp(-(outside * outside) / (kSpreadS * kSpreadS)));
}

// A bump rising and falling over [centre - half, centre + half] as a raised cosine.
float RaisedCosine(double t, double centre, double half) {
  const double x = (t - centre) / half;
  if (std::abs(x) >= 1.0) return 0.0f;
  return float(0.5 + 0.5 * std::cos(std::numbers::pi * x));
}

// Follows `values` (one per row) within the speed and acceleration limits, forwards and then
// backwards, and averages the two, so the limits add no lag: each pass lags or leads by as much as
// the other, and the average of two paths within the limits is within them. Each pass steers
// towards the curve and its slope, changing its own speed by at most the acceleration per step.
void LimitWithoutLag(std::vector<float>* values, float max_speed, float max_acceleration, float dt) {
  constexpr float kGainPerS = 40.0f;  // steering gain: 25 ms to close a gap, when the limits allow
  const size_t n = values->size();
  const auto pass = [&](auto index) {
    std::vector<float> out(n);
    float x = (*values)[index(0)], v = 0.0f;
    for (size_t k = 0; k < n; ++k) {
      const float target = (*values)[index(k)];
      const float slope = k + 1 < n ? ((*values)[index(k + 1)] - target) / dt : 0.0f;
      const float wanted = std::clamp(slope + kGainPerS * (target - x), -max_speed, max_speed);
      v += std::clamp(wanted - v, -max_acceleration * dt, max_acceleration * dt);
      out[index(k)] = x;
      x += v * dt;
    }
    return out;
  };
  const std::vector<float> forward = pass([](size_t k) { return k; });
  const std::vector<float> backward = pass([n](size_t k) { return n - 1 - k; });
  for (size_t i = 0; i < n; ++i) (*values)[i] = 0.5f * (forward[i] + backward[i]);
}

}  // namespace

Result<SpeechAnimation> SpeechAnimation::Build(const FaceRig& rig,
                                               const PoseLibrary& library,
                                               const SpeechTimeline& timeline,
                                               const SpeechAnimationOptions& options) {
  if (!IsEmotion(options.emotion))
    return InvalidArgument("speech animation: unknown emotion '" + options.emotion + "'");
  if (!(timeline.duration_s > 0.0) || timeline.duration_s > 3600.0)
    return InvalidArgument("speech animation: the duration must be within (0, 3600] s");
  const auto within = [](float v, float low, float high) { return v >= low && v <= high; };
  if (!within(options.expression, 0.0f, 1.0f) || !within(options.articulation, 0.0f, 2.0f) ||
      !within(options.nod, 0.0f, 10.0f) || !within(options.brow_raise, 0.0f, 1.0f) ||
      !within(options.jaw_max_speed, 1e-3f, 1e3f) || !within(options.jaw_max_acceleration, 1e-3f, 1e5f)) {
    return InvalidArgument(
        "speech animation: expression and brow raise must be within [0, 1], articulation [0, 2], nod [0, "
        "10], "
        "the jaw's speed and acceleration positive");
  }
  for (size_t w = 0; w < timeline.words.size(); ++w) {
    const SpokenWord& word = timeline.words[w];
    if (!(word.start_s >= 0.0 && word.end_s >= word.start_s && word.end_s <= timeline.duration_s + 1.0) ||
        !within(word.emphasis, 0.0f, 1.0f)) {
      return InvalidArgument("speech animation: word " + std::to_string(w + 1) +
                             ": times must lie within the utterance and emphasis within [0, 1]");
    }
  }
  const auto& muscles = rig.muscles();
  const size_t m_count = muscles.size();
  const size_t tongue0 = 2 * m_count, blink = tongue0 + 4, gaze_yaw = blink + 1, gaze_pitch = blink + 2,
               head0 = blink + 3;
  SpeechAnimation animation;
  animation.muscles_ = m_count;
  animation.channels_ = head0 + 3;
  animation.duration_s_ = timeline.duration_s;

  // Which articulator group each channel belongs to.
  std::vector<Group> group(animation.channels_, kUpper);
  for (size_t m = 0; m < m_count; ++m) {
    bool reaches_lips = false;
    for (const auto& p : muscles[m].rest_mm) reaches_lips |= p.y() < rig.LipLineY(p.x()) + kLipMuscleReachMm;
    group[m] = group[m_count + m] = muscles[m].rigid ? kJaw : reaches_lips ? kLips : kUpper;
  }
  for (size_t k = 0; k < 4; ++k) group[tongue0 + k] = kTongue;

  const EmotionStyle* style = library.FindStyle(options.emotion);
  const float jaw_scale = style ? style->jaw_scale : 1.0f, lip_scale = style ? style->lip_scale : 1.0f;
  const auto& tongue_visemes = rig.definition().tongue.visemes;
  RigPose scratch = rig.NeutralPose();

  // Each segment's target, from its viseme under the emotion (captured or authored as such) or
  // the neutral viseme scaled by the emotion's articulation.
  std::vector<PlannedSegment> planned;
  animation.targets_.resize(timeline.segments.size());
  animation.dominance_.resize(timeline.segments.size());
  double previous_end = 0.0;
  for (size_t i = 0; i < timeline.segments.size(); ++i) {
    const VisemeSegment& segment = timeline.segments[i];
    const std::string where = "speech animation: segment " + std::to_string(i + 1) + " ('" + segment.viseme +
                              "', " + std::to_string(segment.start_s) + " s)";
    if (!(segment.end_s > segment.start_s) || !(segment.start_s >= previous_end - 1e-6) ||
        !(segment.end_s <= timeline.duration_s + 1.0)) {
      return InvalidArgument(
          where + ": segments must have positive length, be in time order and lie within the utterance");
    }
    previous_end = segment.end_s;
    if (segment.viseme.empty()) continue;
    std::vector<float>& target = animation.targets_[i];
    target.assign(tongue0 + 4, 0.0f);
    std::array<float, 3> dominance{kPauseDominance, kPauseDominance, kPauseDominance};
    if (segment.viseme != "rest") {
      const FacePose* pose = library.Find(segment.viseme, options.emotion);
      const bool emotional = pose != nullptr;
      if (!pose) pose = library.Find(segment.viseme, "neutral");
      if (!pose) return NotFound(where + ": the pose library has no viseme '" + segment.viseme + "'");
      for (auto& a : scratch.muscles) a = {};
      ApplyFacePose(rig, *pose, &scratch);
      for (size_t m = 0; m < m_count; ++m) {
        if (group[m] == kUpper) continue;
        const float scale = options.articulation * (emotional          ? 1.0f
                                                    : group[m] == kJaw ? jaw_scale
                                                                       : lip_scale);
        target[m] = std::min(1.0f, scratch.muscles[m].contraction * scale);
        target[m_count + m] = std::min(1.0f, scratch.muscles[m].bulge * scale);
      }
      const std::string& tongue_name = pose->tongue.empty() ? pose->name : pose->tongue;
      if (auto t = tongue_visemes.find(tongue_name); t != tongue_visemes.end()) {
        target[tongue0 + 0] = t->second.tip_up_mm;
        target[tongue0 + 1] = t->second.tip_forward_mm;
        target[tongue0 + 2] = t->second.body_up_mm;
        target[tongue0 + 3] = t->second.body_back_mm;
      }
      dominance = {pose->lip_dominance, pose->jaw_dominance, pose->tongue_dominance};
    }
    const double half = 0.5 * (segment.end_s - segment.start_s);
    planned.push_back({segment.start_s + half,
                       std::max(0.0, half - kPlateauMarginS),
                       dominance,
                       segment.viseme == "B-M-P",
                       &target});
    animation.dominance_[i] = {planned.back().centre_s, planned.back().plateau_half_s, dominance};
  }

  const size_t rows = size_t(std::ceil(timeline.duration_s * kRateHz)) + 1;
  const float dt = float(1.0 / kRateHz);
  std::vector<std::vector<float>> columns(animation.channels_, std::vector<float>(rows, 0.0f));
  std::vector<float> closure(rows, 0.0f);
  std::array<std::vector<float>, 3> sum;
  for (auto& s : sum) s.resize(tongue0 + 4);
  size_t first = 0;
  for (size_t r = 0; r < rows; ++r) {
    const double t = double(r) / kRateHz;
    for (auto& s : sum) std::fill(s.begin(), s.end(), 0.0f);
    std::array<float, 3> total{kBackgroundDominance, kBackgroundDominance, kBackgroundDominance};
    float closing = 0.0f;
    while (first < planned.size() && planned[first].centre_s + planned[first].plateau_half_s + kReachS < t)
      ++first;
    for (size_t i = first; i < planned.size(); ++i) {
      const PlannedSegment& p = planned[i];
      if (p.centre_s - p.plateau_half_s - kReachS > t) break;
      const float shape = DominanceShape(p.centre_s, p.plateau_half_s, t);
      for (size_t g = 0; g < 3; ++g) total[g] += shape * p.dominance[g];
      if (p.closure) closing += shape * p.dominance[kLips];
      for (size_t c = 0; c < tongue0 + 4; ++c) {
        if (group[c] != kUpper) sum[group[c]][c] += shape * p.dominance[group[c]] * (*p.target)[c];
      }
    }
    for (size_t c = 0; c < tongue0 + 4; ++c) {
      if (group[c] != kUpper) columns[c][r] = sum[group[c]][c] / total[group[c]];
    }
    closure[r] = closing / total[kLips];
  }

  // The expression underneath; a bilabial's seal wins over it on the lower face.
  if (style) {
    for (auto& a : scratch.muscles) a = {};
    ApplyFacePose(rig, style->expression, &scratch);
    for (size_t m = 0; m < m_count; ++m) {
      for (size_t c : {m, m_count + m}) {
        const float value =
            options.expression * (c == m ? scratch.muscles[m].contraction : scratch.muscles[m].bulge);
        if (value == 0.0f) continue;
        for (size_t r = 0; r < rows; ++r) {
          columns[c][r] += value * (group[c] == kUpper ? 1.0f : 1.0f - closure[r]);
        }
      }
    }
  }

  // The jaw and tongue within their limits, on what they are finally asked to do (the expression
  // included).
  const auto& tongue = rig.definition().tongue;
  const size_t jaw =
      size_t(std::find_if(muscles.begin(), muscles.end(), [](const Muscle& m) { return m.rigid; }) -
             muscles.begin());
  if (jaw < m_count) {
    for (float& v : columns[jaw]) v = std::clamp(v, 0.0f, 1.0f);
    LimitWithoutLag(&columns[jaw], options.jaw_max_speed, options.jaw_max_acceleration, dt);
  }
  for (size_t k = 0; k < 4; ++k) {
    LimitWithoutLag(&columns[tongue0 + k], tongue.max_speed_mm_s, tongue.max_acceleration_mm_s2, dt);
  }

  // Emphasis: the brows rise over the word and the head nods onto its stressed vowel.
  std::vector<uint32_t> brow_muscles;
  for (const char* name : {"inner_frontalis", "outer_frontalis"}) {
    for (uint32_t m : rig.FindMuscles(name)) brow_muscles.push_back(m);
  }
  // The nod as pitch, yaw and roll (small angles: the rotation vector's X, Y, Z).
  Eigen::Vector3f nod_deg(kDefaultNodDeg, 0.0f, 0.0f);
  const FacePose* nod_pose = library.Find("nod", options.emotion);
  if (!nod_pose || !nod_pose->head) nod_pose = library.Find("nod", "neutral");
  if (nod_pose && nod_pose->head) nod_deg = nod_pose->head->rotation_deg;
  for (size_t w = 0; w < timeline.words.size(); ++w) {
    const SpokenWord& word = timeline.words[w];
    if (!(word.emphasis > 0.0f)) continue;
    double accent = 0.5 * (word.start_s + word.end_s);
    for (const VisemeSegment& s : timeline.segments) {
      if (s.word == int(w) && s.stressed) accent = 0.5 * (s.start_s + s.end_s);
    }
    const double brow_half = std::max(0.25, 0.5 * (word.end_s - word.start_s) + 0.1);
    const size_t r0 = size_t(std::max(0.0, (accent - brow_half) * kRateHz));
    const size_t r1 = std::min(rows, size_t((accent + brow_half) * kRateHz) + 1);
    for (size_t r = r0; r < r1; ++r) {
      const double t = double(r) / kRateHz;
      const float brow = options.brow_raise * word.emphasis * RaisedCosine(t, accent, brow_half);
      for (uint32_t m : brow_muscles) columns[m][r] += brow;
      // The nod dips onto the accent and comes back up.
      const float nod = options.nod * word.emphasis * RaisedCosine(t, accent + 0.03, 0.2);
      for (size_t k = 0; k < 3; ++k) columns[head0 + k][r] += nod * nod_deg[k];
    }
  }

  // Blinks, gaze and the idle motion of a head that is never quite still.
  EyeMotion eyes(options.seed);
  std::mt19937 random(options.seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
  const std::array<double, 6> phases = {
      phase(random), phase(random), phase(random), phase(random), phase(random), phase(random)};
  for (size_t r = 0; r < rows; ++r) {
    const double t = double(r) / kRateHz;
    const EyeMotion::Sample eye = eyes.At(t);
    columns[blink][r] = eye.blink;
    columns[gaze_yaw][r] = eye.yaw_deg;
    columns[gaze_pitch][r] = eye.pitch_deg;
    columns[head0][r] += float(0.4 * std::sin(2.0 * std::numbers::pi * 0.31 * t + phases[0]) +
                               0.2 * std::sin(2.0 * std::numbers::pi * 0.83 * t + phases[1]));
    columns[head0 + 1][r] = float(0.8 * std::sin(2.0 * std::numbers::pi * 0.17 * t + phases[2]) +
                                  0.3 * std::sin(2.0 * std::numbers::pi * 0.61 * t + phases[3]));
    columns[head0 + 2][r] = float(0.5 * std::sin(2.0 * std::numbers::pi * 0.23 * t + phases[4]) +
                                  0.2 * std::sin(2.0 * std::numbers::pi * 0.71 * t + phases[5]));
  }

  animation.table_.resize(rows * animation.channels_);
  for (size_t r = 0; r < rows; ++r) {
    for (size_t c = 0; c < animation.channels_; ++c) {
      const float v = columns[c][r];
      animation.table_[r * animation.channels_ + c] = c < tongue0 ? std::clamp(v, 0.0f, 1.0f) : v;
    }
  }
  return animation;
}

void SpeechAnimation::Sample(double time_s, RigPose* pose, Eigen::Isometry3f* head) const {
  const size_t rows = table_.size() / channels_;
  const double x = (time_s >= 0.0 ? std::min(time_s, duration_s_) : 0.0) * kRateHz;  // NaN: the start
  const size_t r0 = std::min(rows - 1, size_t(x));
  const size_t r1 = std::min(rows - 1, r0 + 1);
  const float f = float(x - double(r0));
  const float* a = &table_[r0 * channels_];
  const float* b = &table_[r1 * channels_];
  const auto at = [&](size_t c) { return a[c] + f * (b[c] - a[c]); };
  for (size_t m = 0; m < muscles_; ++m) {
    pose->muscles[m].contraction = at(m);
    pose->muscles[m].bulge = at(muscles_ + m);
  }
  const size_t tongue0 = 2 * muscles_;
  pose->tongue = {at(tongue0), at(tongue0 + 1), at(tongue0 + 2), at(tongue0 + 3)};
  pose->blink_l = pose->blink_r = at(tongue0 + 4);
  EyeMotion::Sample eye;
  eye.yaw_deg = at(tongue0 + 5);
  eye.pitch_deg = at(tongue0 + 6);
  pose->gaze_target_mm = EyeMotion::GazeTarget(eye);
  const float to_rad = std::numbers::pi_v<float> / 180.0f;
  const Eigen::Matrix3f rotation = (Eigen::AngleAxisf(at(tongue0 + 8) * to_rad, Eigen::Vector3f::UnitY()) *
                                    Eigen::AngleAxisf(at(tongue0 + 7) * to_rad, Eigen::Vector3f::UnitX()) *
                                    Eigen::AngleAxisf(at(tongue0 + 9) * to_rad, Eigen::Vector3f::UnitZ()))
                                       .toRotationMatrix();
  head->setIdentity();
  head->linear() = rotation;
  head->translation() = kNeckPivotMm - rotation * kNeckPivotMm;
}

float SpeechAnimation::Influence(size_t index, double t) const {
  const Dominance& own = dominance_[index];
  const size_t group =
      size_t(std::max_element(own.strength.begin(), own.strength.end()) - own.strength.begin());
  if (!(own.strength[group] > 0.0f)) return 0.0f;
  float total = kBackgroundDominance;
  for (const Dominance& d : dominance_) {
    if (d.strength[group] > 0.0f)
      total += d.strength[group] * DominanceShape(d.centre_s, d.plateau_half_s, t);
  }
  return own.strength[group] * DominanceShape(own.centre_s, own.plateau_half_s, t) / total;
}

FaceMeasurer::FaceMeasurer(const FaceRig& rig) : rig_(&rig) {
  const auto& rest = rig.mesh().rest_positions_mm;
  float min_x = INFINITY, max_x = -INFINITY;
  for (const auto& pair : rig.lip_contacts()) {
    const float x = rest[pair[0]].x();
    if (std::abs(x) < 6.0f) {
      central_contacts_.push_back(pair);
      central_rest_mm_.push_back((rest[pair[0]] - rest[pair[1]]).norm());
    }
    if (x < min_x) min_x = x, corners_[0] = pair[0];
    if (x > max_x) max_x = x, corners_[1] = pair[0];
  }
  const MeshPart* face = rig.mesh().FindPart("face");
  for (MuscleSide side : {MuscleSide::kLeft, MuscleSide::kRight}) {
    const Eigen::Vector3f eye = rig.eyeball(side).centre_mm;
    for (uint32_t v = face ? face->first_vertex : 0; face && v < face->first_vertex + face->vertex_count;
         ++v) {
      const Eigen::Vector3f d = rest[v] - eye;
      if (d.y() > 12.0f && d.y() < 28.0f && std::abs(d.x()) < 20.0f && d.z() > 0.0f) brow_.push_back(v);
    }
  }
}

FaceMeasures FaceMeasurer::Measure(const RigState& state) const {
  const auto& p = state.positions_mm;
  const auto& rest = rig_->mesh().rest_positions_mm;
  FaceMeasures out;
  for (size_t i = 0; i < central_contacts_.size(); ++i) {
    const auto& pair = central_contacts_[i];
    out.lip_gap_mm += std::max(0.0f, (p[pair[0]] - p[pair[1]]).norm() - central_rest_mm_[i]);
  }
  if (!central_contacts_.empty()) out.lip_gap_mm /= float(central_contacts_.size());
  out.mouth_width_mm = std::abs(p[corners_[1]].x() - p[corners_[0]].x());
  out.lip_corner_up_mm =
      0.5f * ((p[corners_[0]].y() - rest[corners_[0]].y()) + (p[corners_[1]].y() - rest[corners_[1]].y()));
  for (uint32_t v : brow_) out.brow_up_mm += p[v].y() - rest[v].y();
  if (!brow_.empty()) out.brow_up_mm /= float(brow_.size());
  return out;
}

}  // namespace mimic::face
