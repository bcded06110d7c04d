#include "visual_speech.h"

#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "commands.h"
#include "face_render.h"
#include "mimic/speech/phones.h"
#include "video_sink.h"

namespace mimic::app {

Result<face::SpeechTimeline> VisemeTimeline(const speech::Utterance& utterance,
                                            std::span<const float> word_emphasis) {
  if (!word_emphasis.empty() && word_emphasis.size() != utterance.words.size())
    return InvalidArgument("one emphasis per word: " + std::to_string(utterance.words.size()) + " words, " +
                           std::to_string(word_emphasis.size()) + " values");
  face::SpeechTimeline timeline;
  timeline.duration_s = utterance.duration;
  for (const speech::Phone& phone : utterance.phones) {
    Result<std::string_view> viseme = speech::VisemeOfPhone(phone.label, utterance.phone_set);
    if (!viseme.ok()) return viseme.status();
    timeline.segments.push_back({phone.start, phone.end, std::string(*viseme), phone.word, false});
  }
  for (size_t w = 0; w < utterance.words.size(); ++w) {
    const speech::Word& word = utterance.words[w];
    timeline.words.push_back({word.start, word.end, word_emphasis.empty() ? 0.0f : word_emphasis[w]});
    // The last primary-stressed vowel: a stuttered word's repetitions come before its own.
    int stressed = -1;
    for (size_t p = word.first_phone; p < word.phone_end; ++p) {
      const speech::PhoneInfo& info = utterance.phones[p].info;
      if (info.phone_class != speech::PhoneClass::kVowel) continue;
      if (stressed < 0 || info.stress == 1) stressed = int(p);
    }
    if (stressed >= 0) timeline.segments[size_t(stressed)].stressed = true;
  }
  return timeline;
}

Result<face::PoseLibrary> LoadPoseLibrary(const face::FaceRig& rig, std::span<const std::string> extra) {
  Result<face::PoseLibrary> library = face::ReadPoseLibrary(AssetDir() / "face" / "ict" / "poses.json", rig);
  if (!library.ok()) return library.status();
  for (const std::string& path : extra) {
    Result<face::PoseLibrary> more = face::ReadPoseLibrary(path, rig);
    if (!more.ok()) return more.status();
    library->Merge(*more);
  }
  return library;
}

Status RenderSpeech(const face::FaceRig& rig,
                    const face::SpeechAnimation& animation,
                    const SpeechVideoOptions& options) {
  std::unique_ptr<FaceImageRenderer> renderer;
  std::unique_ptr<VideoSink> sink;
  if (!options.video.empty()) {
    auto made = FaceImageRenderer::Create(rig, options.view, options.width, options.height);
    if (!made.ok()) return made.status();
    renderer = std::move(*made);
    auto opened = VideoSink::Open(options.video, options.width, options.height, options.fps, options.audio);
    if (!opened.ok()) return opened.status();
    sink = std::move(*opened);
  }
  if (!options.obj_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(options.obj_dir, ec);
    if (ec) return IoError(options.obj_dir.string() + ": cannot create: " + ec.message());
  }
  const int frames = int(std::floor(animation.duration_s() * options.fps)) + 1;
  face::RigPose pose = rig.NeutralPose();
  face::RigState state;
  Eigen::Isometry3f head;
  for (int frame = 0; frame < frames; ++frame) {
    animation.Sample(double(frame) / options.fps, &pose, &head);
    rig.Evaluate(pose, &state);
    for (Eigen::Vector3f& p : state.positions_mm) p = head * p;
    if (sink) MIMIC_RETURN_IF_ERROR(sink->Write(renderer->Render(state, {})));
    if (!options.obj_dir.empty()) {
      std::ostringstream name;
      name << "frame_" << std::setw(5) << std::setfill('0') << frame << ".obj";
      MIMIC_RETURN_IF_ERROR(face::WriteFaceObj(options.obj_dir / name.str(), rig.mesh(), state.positions_mm));
    }
    if ((frame + 1) % options.fps == 0 || frame + 1 == frames)
      std::cerr << "speak: frame " << (frame + 1) << "/" << frames << "\n";
  }
  if (sink) return sink->Close();
  return Status::Ok();
}

}  // namespace mimic::app
