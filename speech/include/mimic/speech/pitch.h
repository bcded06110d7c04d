// Fundamental frequency with voicing, and glottal epochs (pitch marks), the analysis a TD-PSOLA
// needs. Follows Boersma (1993), "Accurate short-term analysis of the fundamental frequency and the
// harmonics-to-noise ratio of a sampled sound", as Praat's "Sound: To Pitch (ac)..." and
// "Sound & Pitch: To PointProcess (cc)" do, so that Praat re-measuring our output agrees with us.
// Times are in seconds with sample i of the audio at i / sample_rate.
#pragma once

#include <vector>

#include "mimic/core/status.h"
#include "mimic/speech/audio.h"

namespace mimic::speech {

// Praat's "To Pitch (ac)" defaults and meanings.
struct PitchOptions {
  double floor_hz = 75;                // lowest f0; also sets the window (3 periods of the floor)
  double ceiling_hz = 600;             // highest f0; candidates at or above it count as voiceless
  double time_step_s = 0;              // 0: 0.75 / floor_hz, as Praat
  int max_candidates = 15;             // per frame, voiceless included; raised to ceiling / floor if smaller
  double silence_threshold = 0.03;     // frames whose peak is below this fraction of the global peak
                                       // lean to voiceless
  double voicing_threshold = 0.45;     // autocorrelation peak needed to call a frame voiced
  double octave_cost = 0.01;           // per octave, favours higher candidates (against sub-octaves)
  double octave_jump_cost = 0.35;      // per octave of f0 change between frames (per 10 ms)
  double voiced_unvoiced_cost = 0.14;  // per voicing change between frames (per 10 ms)
  Status Validate() const;
};

struct PitchFrame {
  double time_s = 0;    // centre of the analysis window
  double f0_hz = 0;     // 0 = unvoiced
  double strength = 0;  // normalised autocorrelation peak of f0; of the strongest candidate if
                        // unvoiced (0 when the frame has none)
};

struct PitchTrack {
  double time_step_s = 0;
  std::vector<PitchFrame> frames;  // equally spaced by time_step_s
  // f0 at t: linear between neighbouring voiced frames, 0 where t is in an unvoiced stretch. As
  // Praat: t takes the nearest frame's voicing; next to an unvoiced frame the voiced neighbour's
  // value is held; more than half a step beyond the first or last frame is unvoiced.
  double F0At(double t_s) const;
  double MedianF0() const;  // over voiced frames, 0 if none
  double VoicedFraction() const;
};

// Boersma's autocorrelation method: Hanning window, autocorrelation via FFT divided by the window's
// autocorrelation, sinc-interpolated peaks, candidates with the octave cost, and a Viterbi path
// with the octave-jump and voiced/unvoiced costs. Frames are placed as Praat places them: as many
// whole windows as fit, centred in the audio. Errors name the option or sample at fault, and
// audio shorter than one window (3 / floor_hz).
Result<PitchTrack> TrackPitch(const Audio& audio, const PitchOptions& options = {});

// Glottal epochs: one time per period in each voiced stretch, as Praat's "To PointProcess (cc)":
// start at the stretch's strongest peak, step by the local period either way and place each mark
// at the cross-correlation maximum with the previous period's waveform; marks follow one
// consistent waveform feature (so mark-to-mark spacing equals the local period to a small
// fraction of a sample; parabolic interpolation gives sub-sample times). Increasing; empty when
// nothing is voiced or the track does not belong to the audio.
std::vector<double> FindPitchMarks(const Audio& audio, const PitchTrack& track);

}  // namespace mimic::speech
