#include "mimic/speech/expressive.h"

namespace mimic::speech {

Result<ExpressiveSpeech> MakeExpressive(const Audio& neutral,
                                        const Utterance* segmentation,
                                        const ExpressiveOptions& options) {
  if (neutral.samples.empty() || !(neutral.sample_rate > 0.0))
    return InvalidArgument("the recording is empty");
  const ProsodyOptions& prosody = options.prosody;
  if (segmentation == nullptr && (!prosody.emphasis.empty() || !prosody.stutters.empty() ||
                                  !prosody.phone_overrides.empty() || prosody.fluency < 1.0)) {
    return InvalidArgument(
        "emphasis, stutters, fluency and phone overrides need a segmentation (a TextGrid)");
  }
  ExpressiveSpeech speech;
  Result<PitchTrack> track = TrackPitch(neutral, options.pitch);
  if (!track.ok()) return track.status();
  speech.source_pitch = std::move(*track);
  speech.source_marks = FindPitchMarks(neutral, speech.source_pitch);

  const Utterance empty;
  Result<ProsodyPlan> plan = PlanProsody(segmentation ? *segmentation : empty, neutral.duration(), prosody);
  if (!plan.ok()) return plan.status();
  speech.plan = std::move(*plan);

  const PsolaSource source{&neutral, &speech.source_pitch, &speech.source_marks};
  Result<Audio> audio = Resynthesize(source, speech.plan.manipulation, options.psola);
  if (!audio.ok()) return audio.status();
  speech.audio = std::move(*audio);
  return speech;
}

}  // namespace mimic::speech
