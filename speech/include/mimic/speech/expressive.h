// The whole change, neutral recording to expressive speech: analysis, prosody plan, PSOLA.
#pragma once

#include <optional>

#include "mimic/core/status.h"
#include "mimic/speech/audio.h"
#include "mimic/speech/pitch.h"
#include "mimic/speech/prosody.h"
#include "mimic/speech/psola.h"
#include "mimic/speech/utterance.h"

namespace mimic::speech {

struct ExpressiveOptions {
  ProsodyOptions prosody;
  PitchOptions pitch;
  PsolaOptions psola;
};

struct ExpressiveSpeech {
  Audio audio;
  ProsodyPlan plan;
  PitchTrack source_pitch;
  std::vector<double> source_marks;
};

// Without a segmentation only the plain global changes and the emotion's level, range, loudness
// and rate apply, uniformly; emphasis, stutters and phone overrides need one.
Result<ExpressiveSpeech> MakeExpressive(const Audio& neutral,
                                        const Utterance* segmentation,
                                        const ExpressiveOptions& options);

}  // namespace mimic::speech
