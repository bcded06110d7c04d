// The face speaking the report's sentence in anger ("rules" emphasised, 2.7 s): planning its
// animation, evaluating every frame at 60 fps (the pose, then the whole rig), and rendering one
// frame of `mimic speak --video` offscreen.
#include <benchmark/benchmark.h>

#include "face_render.h"
#include "mimic/speech/audio.h"
#include "mimic/speech/expressive.h"
#include "mimic/speech/textgrid.h"
#include "visual_speech.h"

namespace mimic::app {
namespace {

struct Fixture {
  ShippedFace face;
  face::PoseLibrary library;
  face::SpeechTimeline timeline;
  face::SpeechAnimationOptions options;
};

// Empty `face.rig` when a step failed; `error` says which.
const Fixture& Anger(std::string* error) {
  static std::string failure;
  static const Fixture fixture = [] {
    Fixture f;
    const std::filesystem::path dir = MIMIC_SPEECH_DATA;
    auto audio = speech::ReadAudio(dir / "festival_rules.wav");
    auto grid = speech::ReadTextGrid(dir / "festival_rules.TextGrid");
    auto face = LoadShippedFace();
    if (!audio.ok() || !grid.ok() || !face.ok()) {
      failure = "cannot read the sentence or the shipped face";
      return f;
    }
    auto utterance = speech::BuildUtterance(*grid, audio->duration(), "rules");
    speech::ExpressiveOptions options;
    options.prosody.emotion = "anger";
    options.prosody.emphasis.push_back({{"rules", 0}, 1.0});
    auto made = speech::MakeExpressive(*audio, &*utterance, options);
    if (!made.ok()) {
      failure = made.status().ToString();
      return f;
    }
    std::vector<float> emphasis(made->plan.output.words.size(), 0.0f);
    for (const auto& change : made->plan.changes) emphasis[change.word] = float(change.emphasis);
    auto timeline = VisemeTimeline(made->plan.output, emphasis);
    auto library = LoadPoseLibrary(*face->rig, {});
    if (!timeline.ok() || !library.ok()) {
      failure = "cannot make the timeline or read the pose library";
      return f;
    }
    timeline->duration_s = made->audio.duration();
    f.timeline = std::move(*timeline);
    f.library = std::move(*library);
    f.options.emotion = "anger";
    f.face = std::move(*face);
    return f;
  }();
  *error = failure;
  return fixture;
}

void RealTime(benchmark::State& state, double seconds) {
  state.counters["x_real_time"] =
      benchmark::Counter(seconds * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_PlanSpeechAnimation(benchmark::State& state) {
  std::string error;
  const Fixture& f = Anger(&error);
  if (!error.empty()) return state.SkipWithError(error.c_str());
  for (auto _ : state) {
    auto animation = face::SpeechAnimation::Build(*f.face.rig, f.library, f.timeline, f.options);
    benchmark::DoNotOptimize(animation);
  }
  RealTime(state, f.timeline.duration_s);
}
BENCHMARK(BM_PlanSpeechAnimation)->Unit(benchmark::kMillisecond);

// Every frame at 60 fps: the pose alone (arg 0), or the pose and the full rig evaluation (arg 1),
// which is what a frame of video or OBJ needs.
void BM_SpeechAnimationAt60Fps(benchmark::State& state) {
  std::string error;
  const Fixture& f = Anger(&error);
  if (!error.empty()) return state.SkipWithError(error.c_str());
  const face::FaceRig& rig = *f.face.rig;
  auto animation = face::SpeechAnimation::Build(rig, f.library, f.timeline, f.options);
  if (!animation.ok()) return state.SkipWithError(animation.status().ToString().c_str());
  face::RigPose pose = rig.NeutralPose();
  face::RigState rig_state;
  Eigen::Isometry3f head;
  const int frames = int(f.timeline.duration_s * 60.0) + 1;
  for (auto _ : state) {
    for (int frame = 0; frame < frames; ++frame) {
      animation->Sample(frame / 60.0, &pose, &head);
      if (state.range(0) == 1) rig.Evaluate(pose, &rig_state);
      benchmark::DoNotOptimize(pose.muscles.data());
    }
  }
  RealTime(state, f.timeline.duration_s);
}
BENCHMARK(BM_SpeechAnimationAt60Fps)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// One frame of the default video (640x480, front) on whatever GL the machine has.
void BM_RenderSpeechFrame640x480(benchmark::State& state) {
  std::string error;
  const Fixture& f = Anger(&error);
  if (!error.empty()) return state.SkipWithError(error.c_str());
  const face::FaceRig& rig = *f.face.rig;
  auto renderer = FaceImageRenderer::Create(rig, viewer::View::kFront, 640, 480);
  if (!renderer.ok()) return state.SkipWithError(renderer.status().ToString().c_str());
  face::RigState rig_state;
  rig.Evaluate(rig.NeutralPose(), &rig_state);
  for (auto _ : state) benchmark::DoNotOptimize((*renderer)->Render(rig_state, {}).rgba.data());
}
BENCHMARK(BM_RenderSpeechFrame640x480)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace mimic::app
