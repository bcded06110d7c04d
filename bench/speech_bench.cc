// The speech engine on Festival's "Do not impose so many rules on me." (3.16 s at 16 kHz), one
// core: each analysis step, the resynthesis, and the whole change as `mimic speak` runs it, the
// last two for the plain change Praat is compared on (f0 x1.2, duration x1.3; bench/speech-vs-praat
// prints Praat's own figures beside). Counter: times real time.
#include <benchmark/benchmark.h>

#include "mimic/speech/expressive.h"
#include "mimic/speech/intensity.h"
#include "mimic/speech/textgrid.h"

namespace mimic::speech {
namespace {

struct Fixture {
  Audio audio;
  Utterance utterance;
  PitchTrack track;
  std::vector<double> marks;
};

const Fixture& Rules() {
  static const Fixture fixture = [] {
    Fixture f;
    const std::filesystem::path dir = MIMIC_SPEECH_DATA;
    f.audio = *ReadAudio(dir / "festival_rules.wav");
    f.utterance =
        *BuildUtterance(*ReadTextGrid(dir / "festival_rules.TextGrid"), f.audio.duration(), "rules");
    f.track = *TrackPitch(f.audio);
    f.marks = FindPitchMarks(f.audio, f.track);
    return f;
  }();
  return fixture;
}

void RealTime(benchmark::State& state, double seconds_of_audio) {
  state.counters["x_real_time"] = benchmark::Counter(
      seconds_of_audio * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_TrackPitch(benchmark::State& state) {
  const Fixture& f = Rules();
  for (auto _ : state) benchmark::DoNotOptimize(TrackPitch(f.audio));
  RealTime(state, f.audio.duration());
}
BENCHMARK(BM_TrackPitch)->Unit(benchmark::kMillisecond);

void BM_FindPitchMarks(benchmark::State& state) {
  const Fixture& f = Rules();
  for (auto _ : state) benchmark::DoNotOptimize(FindPitchMarks(f.audio, f.track));
  RealTime(state, f.audio.duration());
}
BENCHMARK(BM_FindPitchMarks)->Unit(benchmark::kMillisecond);

void BM_Intensity(benchmark::State& state) {
  const Fixture& f = Rules();
  for (auto _ : state) benchmark::DoNotOptimize(ComputeIntensity(f.audio));
  RealTime(state, f.audio.duration());
}
BENCHMARK(BM_Intensity)->Unit(benchmark::kMillisecond);

void BM_Resynthesize(benchmark::State& state) {
  const Fixture& f = Rules();
  ProsodyOptions options;
  options.pitch_factor = 1.2;
  options.duration_factor = 1.3;
  const ProsodyPlan plan = *PlanProsody(f.utterance, f.audio.duration(), options);
  PsolaOptions psola;
  psola.keep_loudness = state.range(0) != 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(Resynthesize({&f.audio, &f.track, &f.marks}, plan.manipulation, psola));
  RealTime(state, f.audio.duration());
}
BENCHMARK(BM_Resynthesize)->Arg(0)->Arg(1)->ArgName("keep_loudness")->Unit(benchmark::kMillisecond);

void BM_MakeExpressive(benchmark::State& state) {
  const Fixture& f = Rules();
  ExpressiveOptions options;
  if (state.range(0) == 0) {
    options.prosody.pitch_factor = 1.2;
    options.prosody.duration_factor = 1.3;
  } else {
    options.prosody.emotion = "anger";
    options.prosody.emphasis = {{{"rules", 0}, 1.0}};
  }
  for (auto _ : state) benchmark::DoNotOptimize(MakeExpressive(f.audio, &f.utterance, options));
  RealTime(state, f.audio.duration());
}
BENCHMARK(BM_MakeExpressive)->Arg(0)->Arg(1)->ArgName("anger")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mimic::speech
