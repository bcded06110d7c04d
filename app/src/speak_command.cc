// `mimic speak`: a neutral recording and its segmentation become expressive speech (an emotion,
// emphasised words, stuttering), with the segmentation at its new times and a before/after plot,
// and the face speaking it: an MP4 with the audio muxed in, or OBJ frames.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "commands.h"
#include "face_render.h"
#include "mimic/speech/audio.h"
#include "mimic/speech/expressive.h"
#include "mimic/speech/plot.h"
#include "mimic/speech/textgrid.h"
#include "mimic/speech/utterance.h"
#include "visual_speech.h"

namespace mimic::app {
namespace {

Result<double> ParseNumber(std::string_view text, std::string_view what) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || !std::isfinite(value)) {
    return InvalidArgument(std::string(what) + ": \"" + std::string(text) + "\" is not a number");
  }
  return value;
}

// A whole number within [low, high], checked before it becomes an int.
Result<int> ParseCount(std::string_view text, std::string_view what, int low, int high) {
  Result<double> value = ParseNumber(text, what);
  if (!value.ok()) return value.status();
  if (*value != std::floor(*value) || *value < low || *value > high) {
    return InvalidArgument(std::string(what) + ": \"" + std::string(text) +
                           "\" is not a whole number within " + std::to_string(low) + ".." +
                           std::to_string(high));
  }
  return static_cast<int>(*value);
}

// "word" or "word#2" (its second occurrence).
Result<speech::WordSelector> ParseSelector(std::string_view text, std::string_view what) {
  speech::WordSelector selector;
  const size_t hash = text.find('#');
  selector.word = std::string(text.substr(0, hash));
  if (selector.word.empty()) return InvalidArgument(std::string(what) + ": a word is missing before '='");
  if (hash != std::string_view::npos) {
    Result<int> n =
        ParseCount(text.substr(hash + 1), std::string(what) + " (the occurrence after #)", 1, 1000);
    if (!n.ok()) return n.status();
    selector.occurrence = *n;
  }
  return selector;
}

// "rules=0.8"
Result<speech::WordEmphasis> ParseEmphasis(std::string_view text) {
  const size_t equals = text.find('=');
  if (equals == std::string_view::npos)
    return InvalidArgument("--emphasis: \"" + std::string(text) + "\" is not word=0..1");
  Result<speech::WordSelector> selector = ParseSelector(text.substr(0, equals), "--emphasis");
  if (!selector.ok()) return selector.status();
  Result<double> value = ParseNumber(text.substr(equals + 1), "--emphasis");
  if (!value.ok()) return value.status();
  return speech::WordEmphasis{*selector, *value};
}

// "baby=repeat:3", "mommy=prolong:0.8", "me=block:0.4"; "baby=repeat" takes the default.
Result<speech::WordStutter> ParseStutter(std::string_view text) {
  const size_t equals = text.find('=');
  if (equals == std::string_view::npos) {
    return InvalidArgument("--stutter: \"" + std::string(text) +
                           "\" is not word=repeat:N, prolong:S or block:S");
  }
  Result<speech::WordSelector> selector = ParseSelector(text.substr(0, equals), "--stutter");
  if (!selector.ok()) return selector.status();
  speech::WordStutter stutter;
  stutter.selector = *selector;
  const std::string_view spec = text.substr(equals + 1);
  const size_t colon = spec.find(':');
  const std::string_view kind = spec.substr(0, colon);
  if (kind == "repeat") {
    stutter.kind = speech::StutterKind::kRepeat;
  } else if (kind == "prolong") {
    stutter.kind = speech::StutterKind::kProlong;
  } else if (kind == "block") {
    stutter.kind = speech::StutterKind::kBlock;
  } else {
    return InvalidArgument("--stutter: \"" + std::string(kind) + "\" is not repeat, prolong or block");
  }
  if (colon != std::string_view::npos) {
    if (stutter.kind == speech::StutterKind::kRepeat) {
      Result<int> units = ParseCount(spec.substr(colon + 1), "--stutter (repeat units)", 1, 10);
      if (!units.ok()) return units.status();
      stutter.repetitions = *units;
    } else {
      Result<double> value = ParseNumber(spec.substr(colon + 1), "--stutter");
      if (!value.ok()) return value.status();
      stutter.seconds = *value;
    }
  }
  return stutter;
}

// "12=1.5" or "12=1.5:2:3": phone 12's duration factor, pitch in semitones, gain in dB.
Result<speech::PhoneOverride> ParsePhoneOverride(std::string_view text) {
  const size_t equals = text.find('=');
  if (equals == std::string_view::npos)
    return InvalidArgument("--phone: \"" + std::string(text) + "\" is not N=FACTOR[:ST[:DB]]");
  Result<int> index = ParseCount(text.substr(0, equals), "--phone (the phone index)", 0, 1000000);
  if (!index.ok()) return index.status();
  speech::PhoneOverride phone;
  phone.phone = static_cast<size_t>(*index);
  std::string_view rest = text.substr(equals + 1);
  double* fields[] = {&phone.duration_factor, &phone.pitch_st, &phone.gain_db};
  for (double* field : fields) {
    if (rest.empty()) break;
    const size_t colon = rest.find(':');
    Result<double> value = ParseNumber(rest.substr(0, colon), "--phone");
    if (!value.ok()) return value.status();
    *field = *value;
    rest = colon == std::string_view::npos ? std::string_view() : rest.substr(colon + 1);
  }
  return phone;
}

std::string Fixed(double value, int digits) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", digits, value);
  return text;
}

}  // namespace

void AddSpeakCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand(
      "speak",
      "Make a neutral recording expressive: emotion, emphasis, stuttering, or a plain global change");
  static std::string wav_in, textgrid_in, wav_out, textgrid_out, plot_out;
  static std::string video_out, obj_dir, view_name = "front", size = "640x480";
  static std::vector<std::string> emphasis, stutters, phones, pose_files;
  static speech::ExpressiveOptions options;
  static face::SpeechAnimationOptions face_options;
  static int fps = 30;
  cmd->add_option("--wav", wav_in, "The neutral recording (any format libsndfile reads)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option(
         "--textgrid", textgrid_in, "Its segmentation: Praat TextGrid with phones (and words, syllables)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", wav_out, "The expressive speech, WAV")->required();
  cmd->add_option("--textgrid-out", textgrid_out, "The segmentation at its new times");
  cmd->add_option(
      "--emotion", options.prosody.emotion, "neutral, happiness, sadness, anger, fear, disgust or surprise");
  cmd->add_option("--emphasis", emphasis, "word=0..1[,word#2=...]: emphasised words")->delimiter(',');
  cmd->add_option("--stutter", stutters, "word=repeat:N | prolong:SECONDS | block:SECONDS[,...]")
      ->delimiter(',');
  cmd->add_option("--phone", phones, "N=FACTOR[:SEMITONES[:DB]][,...]: one phone's duration, pitch, gain")
      ->delimiter(',');
  cmd->add_option("--fluency", options.prosody.fluency, "1 fluent; lower, and words stutter on their own")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--pitch", options.prosody.pitch_factor, "Global f0 level factor")
      ->check(CLI::PositiveNumber);
  cmd->add_option(
         "--range", options.prosody.range_factor, "Global f0 range factor (log f0 around the median)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--duration", options.prosody.duration_factor, "Global duration factor")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--gain-db", options.prosody.gain_db, "Global gain, dB");
  cmd->add_option(
      "--seed", options.prosody.seed, "Hesitations and automatic stutters: the same seed, the same speech");
  cmd->add_option("--pitch-floor", options.pitch.floor_hz, "f0 analysis floor, Hz")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--pitch-ceiling", options.pitch.ceiling_hz, "f0 analysis ceiling, Hz")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--plot", plot_out, "PNG: waveform, f0 and segments, before and after");
  cmd->add_option("--video", video_out, "The face speaking it: FILE.mp4 with the audio, or a folder of PNGs");
  cmd->add_option(
      "--obj-dir", obj_dir, "Folder for the head per frame as OBJ (frame_00000.obj, face frame, mm)");
  cmd->add_option("--view", view_name, "The video's view: front, three-quarter or side");
  cmd->add_option("--fps", fps, "The video's and OBJ frames' rate: 30 or 60")->check(CLI::IsMember({30, 60}));
  cmd->add_option("--size", size, "The video's frame size WIDTHxHEIGHT (even numbers for MP4)");
  cmd->add_option(
      "--poses", pose_files, "POSES.json (mimic poses extract) over the shipped visemes; repeatable");
  cmd->add_option("--expression", face_options.expression, "The emotion's expression on the face, 0..1")
      ->check(CLI::Range(0.0, 1.0));
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic speak", exit_code);
    for (const std::string& text : emphasis) {
      Result<speech::WordEmphasis> e = ParseEmphasis(text);
      if (!e.ok()) return fail(e.status());
      options.prosody.emphasis.push_back(*e);
    }
    for (const std::string& text : stutters) {
      Result<speech::WordStutter> s = ParseStutter(text);
      if (!s.ok()) return fail(s.status());
      options.prosody.stutters.push_back(*s);
    }
    for (const std::string& text : phones) {
      Result<speech::PhoneOverride> p = ParsePhoneOverride(text);
      if (!p.ok()) return fail(p.status());
      options.prosody.phone_overrides.push_back(*p);
    }
    if (!textgrid_out.empty() && textgrid_in.empty())
      return fail(InvalidArgument("--textgrid-out needs --textgrid"));
    const bool face_wanted = !video_out.empty() || !obj_dir.empty();
    if (face_wanted && textgrid_in.empty())
      return fail(InvalidArgument("--video and --obj-dir need --textgrid: the face speaks the phones"));
    std::optional<FaceCommandInputs> face_inputs;
    std::optional<face::PoseLibrary> library;
    if (face_wanted) {
      auto prepared = PrepareFaceCommand(view_name, size);
      if (!prepared.ok()) return fail(prepared.status());
      if (std::filesystem::path(video_out).extension() == ".mp4" &&
          (prepared->width % 2 != 0 || prepared->height % 2 != 0)) {
        return fail(InvalidArgument("size " + size + ": MP4 (H.264, 4:2:0) needs an even width and height"));
      }
      face_inputs = std::move(*prepared);
      auto loaded = LoadPoseLibrary(*face_inputs->face.rig, pose_files);
      if (!loaded.ok()) return fail(loaded.status());
      library = std::move(*loaded);
    }
    const auto start = std::chrono::steady_clock::now();
    std::string notice;
    Result<speech::Audio> neutral = speech::ReadAudio(wav_in, &notice);
    if (!neutral.ok()) return fail(neutral.status());
    if (!notice.empty()) std::cerr << "mimic speak: " << wav_in << ": " << notice << "\n";
    std::optional<speech::TextGrid> grid;
    std::optional<speech::Utterance> utterance;
    if (!textgrid_in.empty()) {
      Result<speech::TextGrid> read = speech::ReadTextGrid(textgrid_in);
      if (!read.ok()) return fail(read.status());
      grid = std::move(*read);
      Result<speech::Utterance> built = speech::BuildUtterance(*grid, neutral->duration(), textgrid_in);
      if (!built.ok()) return fail(built.status());
      utterance = std::move(*built);
    }
    const auto change_start = std::chrono::steady_clock::now();
    Result<speech::ExpressiveSpeech> made =
        speech::MakeExpressive(*neutral, utterance ? &*utterance : nullptr, options);
    if (!made.ok()) return fail(made.status());
    const auto change_end = std::chrono::steady_clock::now();
    const double change_s = std::chrono::duration<double>(change_end - change_start).count();
    const double read_s = std::chrono::duration<double>(change_start - start).count();

    // PCM16 unless that would clip: the louder emotions can push peaks past full scale.
    float peak = 0.0f;
    for (float v : made->audio.samples) peak = std::max(peak, std::abs(v));
    const bool hot = peak > 1.0f;
    if (hot) {
      std::cerr << "mimic speak: peak " << Fixed(20.0 * std::log10(peak), 1)
                << " dBFS: written as 32-bit float, not clipped\n";
    }
    Status written = speech::WriteWav(
        wav_out, made->audio, hot ? speech::SampleFormat::kFloat32 : speech::SampleFormat::kPcm16);
    if (!written.ok()) return fail(written);
    if (!textgrid_out.empty()) {
      Status saved = speech::WriteTextGrid(textgrid_out, made->plan.textgrid);
      if (!saved.ok()) return fail(saved);
    }

    // The output's own f0, for the report and the plot; an output too short to measure has none.
    Result<speech::PitchTrack> measured = speech::TrackPitch(made->audio, options.pitch);
    const speech::PitchTrack after = measured.ok() ? *measured : speech::PitchTrack{};
    const double in_s = neutral->duration(), out_s = made->audio.duration();
    std::cout << "speech: " << Fixed(in_s, 3) << " s -> " << Fixed(out_s, 3) << " s (x"
              << Fixed(out_s / in_s, 4) << "), median f0 " << Fixed(made->source_pitch.MedianF0(), 1)
              << " -> " << (measured.ok() ? Fixed(after.MedianF0(), 1) : std::string("n/a"))
              << " Hz, emotion " << options.prosody.emotion << "\n";
    for (const speech::WordChange& change : made->plan.changes) {
      std::cout << "  word " << change.word + 1 << " \"" << utterance->words[change.word].text << "\":";
      if (change.emphasis > 0.0) std::cout << " emphasis " << Fixed(change.emphasis, 2);
      if (!change.stutter.empty()) std::cout << (change.emphasis > 0.0 ? "," : "") << " " << change.stutter;
      std::cout << "\n";
    }
    std::cout << "time: reading " << Fixed(read_s * 1000.0, 1) << " ms, analysis and change "
              << Fixed(change_s * 1000.0, 1) << " ms (" << Fixed(in_s / change_s, 0) << "x real time)\n";
    if (!plot_out.empty()) {
      const speech::TextGrid* before_grid = grid ? &*grid : nullptr;
      const speech::TextGrid* after_grid = utterance ? &made->plan.textgrid : nullptr;
      Status plotted =
          speech::WriteSpeechPlot(plot_out,
                                  {{"before: " + wav_in, &*neutral, &made->source_pitch, before_grid},
                                   {"after: " + wav_out, &made->audio, &after, after_grid}});
      if (!plotted.ok()) return fail(plotted);
    }
    if (face_wanted) {
      const face::FaceRig& rig = *face_inputs->face.rig;
      std::vector<float> word_emphasis(made->plan.output.words.size(), 0.0f);
      for (const speech::WordChange& change : made->plan.changes)
        word_emphasis[change.word] = float(change.emphasis);
      Result<face::SpeechTimeline> timeline = VisemeTimeline(made->plan.output, word_emphasis);
      if (!timeline.ok()) return fail(timeline.status());
      timeline->duration_s = out_s;
      face_options.emotion = options.prosody.emotion;
      face_options.seed = options.prosody.seed;
      const auto animate_start = std::chrono::steady_clock::now();
      Result<face::SpeechAnimation> animation =
          face::SpeechAnimation::Build(rig, *library, *timeline, face_options);
      if (!animation.ok()) return fail(animation.status());
      const auto render_start = std::chrono::steady_clock::now();
      SpeechVideoOptions video{
          face_inputs->view, face_inputs->width, face_inputs->height, fps, video_out, wav_out, obj_dir};
      if (Status s = RenderSpeech(rig, *animation, video); !s.ok()) return fail(s);
      const auto render_end = std::chrono::steady_clock::now();
      std::cout << "face: " << timeline->segments.size() << " visemes, animation planned in "
                << Fixed(std::chrono::duration<double>(render_start - animate_start).count() * 1000.0, 1)
                << " ms, " << int(std::floor(out_s * fps)) + 1 << " frames at " << fps << " fps in "
                << Fixed(std::chrono::duration<double>(render_end - render_start).count(), 2) << " s"
                << (video_out.empty() ? "" : ", " + video_out) << (obj_dir.empty() ? "" : ", " + obj_dir)
                << "\n";
    }
  });
}

}  // namespace mimic::app
