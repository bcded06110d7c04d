// The face's pose library (report chapter 3.2: "facial poses of the various expressive visemes and
// individual Facial Action Units are stored"): named poses as muscle activations, jaw and tongue,
// each under an emotion, and for each emotion the expression it lays under speech. A POSES.json
// file holds them, whether authored (the shipped visemes) or solved from a capture.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/rig.h"

namespace mimic::face {

// The report's fourteen visemes, in its order.
inline constexpr std::array<std::string_view, 14> kVisemes = {
    "A", "Ah", "Aah", "E-K", "Oh", "Ooh-Q", "B-M-P", "D-T", "Ch-J-Sh", "F-V", "L-N", "R", "S", "Th"};
// The report's six basic emotions; a pose or style without one is "neutral".
inline constexpr std::array<std::string_view, 6> kEmotions = {
    "happiness", "sadness", "disgust", "anger", "surprise", "fear"};

// "neutral" or one of kEmotions.
bool IsEmotion(std::string_view name);

// Head motion during a pose (a nod, a sway), as its largest excursion from the segment's start.
struct HeadMotion {
  // A rotation vector in degrees (axis times angle) in the face frame: +X turns the face down.
  Eigen::Vector3f rotation_deg = Eigen::Vector3f::Zero();
  Eigen::Vector3f translation_mm = Eigen::Vector3f::Zero();
};

struct FacePose {
  std::string name;  // a viseme of kVisemes, a FACS pose ("AU12"), a head motion, anything
  std::string emotion = "neutral";
  // Muscle name -> 0..1; the jaw is "jaw". A paired muscle's name without its side ("risorius")
  // means both sides and is written so when both sides agree.
  std::map<std::string, float> contraction;
  std::map<std::string, float> bulge;
  std::string tongue;  // one of the rig's tongue visemes; empty: the pose's own name if the rig
                       // has it, else the rest tongue
  std::optional<HeadMotion> head;
  // How strongly each articulator holds this pose against its neighbours in running speech
  // (coarticulation); 1 is an ordinary segment.
  float lip_dominance = 1.0f, jaw_dominance = 1.0f, tongue_dominance = 1.0f;
  // Where a solved pose came from: the segment's span in the capture, the frame it was taken at,
  // and the marker fit's RMS there. Zero for an authored pose.
  double start_s = 0.0, end_s = 0.0;
  int frame = -1;
  float fit_rms_mm = 0.0f;
};

// How an emotion changes speech on the face: the expression under it, and the scale of the jaw's
// and lips' articulation (anger opens wider, sadness barely moves).
struct EmotionStyle {
  std::string emotion;
  FacePose expression;
  float jaw_scale = 1.0f, lip_scale = 1.0f;
};

struct PoseLibrary {
  std::vector<FacePose> poses;
  std::vector<EmotionStyle> styles;

  // The pose named `name` under `emotion`; nullptr when there is none.
  const FacePose* Find(std::string_view name, std::string_view emotion) const;
  const EmotionStyle* FindStyle(std::string_view emotion) const;
  // A captured actor's own visemes over the shipped ones: every name `other` has replaces all
  // poses of that name here, under every emotion (the shipped emotional variants of a viseme the
  // actor gave do not fit the actor's face), and the rest are added. Its styles replace those of
  // the same emotion.
  void Merge(const PoseLibrary& other);
};

// Reads POSES.json. Muscle names are checked against `rig` (sided or not, "jaw"), values must lie
// in [0, 1], tongue visemes must be the rig's, emotions must be "neutral" or of kEmotions; errors
// name `source` and the pose.
Result<PoseLibrary> ParsePoseLibrary(std::string_view json_text, std::string_view source, const FaceRig& rig);
Result<PoseLibrary> ReadPoseLibrary(const std::filesystem::path& path, const FaceRig& rig);
// The text ParsePoseLibrary reads back to the same library (values to 1e-6).
std::string PoseLibraryJson(const PoseLibrary& library);
Status WritePoseLibrary(const std::filesystem::path& path, const PoseLibrary& library);

// Sets `pose`'s activations (contractions and bulges, the jaw among them) from `face_pose`,
// leaving muscles it does not name as they are.
void ApplyFacePose(const FaceRig& rig, const FacePose& face_pose, RigPose* pose);
// The FacePose of a rig pose: every muscle whose contraction or bulge is above `threshold`, with
// paired muscles written without their side when both sides agree within 1e-4.
FacePose FacePoseFromRigPose(const FaceRig& rig, const RigPose& pose, float threshold = 1e-4f);

}  // namespace mimic::face
