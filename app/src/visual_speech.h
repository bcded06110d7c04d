// The face speaking the expressive audio: the speech module's segmentation turned into the face's
// viseme timeline, the pose library the face speaks with, and the render to video (the audio muxed
// in) and OBJ frames.
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/pose_library.h"
#include "mimic/face/rig.h"
#include "mimic/face/speech_animation.h"
#include "mimic/speech/utterance.h"
#include "mimic/viewer/camera.h"

namespace mimic::app {

// Every phone as a viseme segment (pauses as "rest"), every word with its emphasis (one per
// utterance word, or none), the stressed vowel of each word marked (its last primary-stressed
// vowel, else its first).
Result<face::SpeechTimeline> VisemeTimeline(const speech::Utterance& utterance,
                                            std::span<const float> word_emphasis);

// The shipped pose library (face/ict/poses.json among the assets), with each of `extra` (POSES.json
// files, a captured actor's own) merged over it in turn.
Result<face::PoseLibrary> LoadPoseLibrary(const face::FaceRig& rig, std::span<const std::string> extra);

struct SpeechVideoOptions {
  viewer::View view = viewer::View::kFront;
  int width = 640, height = 480;
  int fps = 30;
  std::filesystem::path video;    // FILE.mp4, or a folder for PNG frames; empty: none
  std::filesystem::path audio;    // muxed into an MP4; empty: a silent video
  std::filesystem::path obj_dir;  // the head per frame as OBJ; empty: none
};

// Frame k shows the face at k / fps, from 0 to the animation's end. Progress on stderr.
Status RenderSpeech(const face::FaceRig& rig,
                    const face::SpeechAnimation& animation,
                    const SpeechVideoOptions& options);

}  // namespace mimic::app
