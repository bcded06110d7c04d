// `mimic feedback`: delayed and frequency-altered auditory feedback (DAF, FAF) for fluency
// practice: applied to a recording (what the speaker would hear), or live from an audio input to
// an output, with the latency stated and the devices' health once a second.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>

#include "alsa_duplex.h"
#include "commands.h"
#include "live_command.h"
#include "mimic/speech/audio.h"
#include "mimic/speech/feedback.h"

namespace mimic::app {
namespace {

std::string Milliseconds(double ms) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f ms", ms);
  return text;
}

int RunLiveFeedback(const DuplexOptions& devices, const speech::FeedbackOptions& options, double seconds) {
  Result<std::unique_ptr<AlsaDuplex>> opened = AlsaDuplex::Open(devices);
  if (!opened.ok()) {
    std::cerr << "mimic feedback: " << opened.status().ToString() << "\n";
    return 1;
  }
  AlsaDuplex& duplex = **opened;
  Result<speech::FeedbackProcessor> processor = speech::FeedbackProcessor::Create(duplex.rate_hz(), options);
  if (!processor.ok()) {
    std::cerr << "mimic feedback: " << processor.status().ToString() << "\n";
    return 1;
  }
  std::cout << "feedback live: " << devices.capture_device << " -> " << devices.playback_device << ", "
            << duplex.rate_hz() << " Hz, periods of " << duplex.period_frames() << " frames; latency "
            << Milliseconds(processor->latency_ms() + duplex.device_latency_ms()) << " ("
            << Milliseconds(processor->latency_ms()) << " feedback + "
            << Milliseconds(duplex.device_latency_ms()) << " devices)\n";
  g_interrupted = false;
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  std::vector<float> in(duplex.period_frames()), out(duplex.period_frames());
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  long periods = 0;
  int exit_code = 0;
  while (!g_interrupted.load()) {
    const auto now = std::chrono::steady_clock::now();
    if (seconds > 0.0 && std::chrono::duration<double>(now - start).count() >= seconds) break;
    if (Status read = duplex.Read(in.data()); !read.ok()) {
      std::cerr << "mimic feedback: " << read.ToString() << "\n";
      exit_code = 1;
      break;
    }
    processor->Process(in.data(), out.data(), in.size());
    if (Status written = duplex.Write(out.data()); !written.ok()) {
      std::cerr << "mimic feedback: " << written.ToString() << "\n";
      exit_code = 1;
      break;
    }
    ++periods;
    if (now - last_report >= std::chrono::seconds(1)) {
      std::cout << "feedback live: "
                << static_cast<double>(periods) * duplex.period_frames() / duplex.rate_hz() << " s of audio, "
                << duplex.xruns() << " over/underruns\n";
      last_report = now;
    }
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  std::cout << "feedback live: stopped after " << periods << " periods, " << duplex.xruns()
            << " over/underruns\n";
  return exit_code;
}

}  // namespace

void AddFeedbackCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand(
      "feedback", "Delayed and frequency-altered auditory feedback (DAF/FAF), on a recording or live");
  static std::string in_path, out_path, device;
  static speech::FeedbackOptions options;
  static DuplexOptions devices;
  static bool live = false;
  static double seconds = 0.0;
  cmd->add_option("in", in_path, "The speaker's recording")->check(CLI::ExistingFile);
  cmd->add_option("out", out_path, "What they would hear, WAV");
  cmd->add_option("--delay-ms", options.delay_ms, "Delay, ms (50: the shortest with the full effect)");
  cmd->add_option(
      "--shift-semitones", options.shift_semitones, "Frequency shift, semitones (+-6: half an octave)");
  cmd->add_flag("--live", live, "From an audio input to an output (ALSA) instead of files");
  cmd->add_option("--device", device, "--live: the ALSA device for both ways (default: \"default\")");
  cmd->add_option("--capture", devices.capture_device, "--live: the input device");
  cmd->add_option("--playback", devices.playback_device, "--live: the output device");
  cmd->add_option("--rate", devices.rate_hz, "--live: sample rate, Hz");
  cmd->add_option("--period", devices.period_frames, "--live: frames per period (smaller answers sooner)");
  cmd->add_option("--seconds", seconds, "--live: stop after this long (default: at Ctrl-C)");
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic feedback", exit_code);
    if (live) {
      if (!in_path.empty()) return fail(InvalidArgument("--live takes no files"));
      if (!device.empty()) devices.capture_device = devices.playback_device = device;
      *exit_code = RunLiveFeedback(devices, options, seconds);
      return;
    }
    if (in_path.empty() || out_path.empty())
      return fail(InvalidArgument("give IN.wav and OUT.wav, or --live"));
    std::string notice;
    Result<speech::Audio> audio = speech::ReadAudio(in_path, &notice);
    if (!audio.ok()) return fail(audio.status());
    if (!notice.empty()) std::cerr << "mimic feedback: " << in_path << ": " << notice << "\n";
    Result<speech::FeedbackProcessor> processor =
        speech::FeedbackProcessor::Create(audio->sample_rate, options);
    if (!processor.ok()) return fail(processor.status());
    // The input runs on by the latency, so the last words are heard too.
    const size_t tail = static_cast<size_t>(std::ceil(processor->latency_ms() * 1e-3 * audio->sample_rate));
    audio->samples.resize(audio->samples.size() + tail, 0.0f);
    speech::Audio heard;
    heard.sample_rate = audio->sample_rate;
    heard.samples.resize(audio->samples.size());
    processor->Process(audio->samples.data(), heard.samples.data(), audio->samples.size());
    float peak = 0.0f;
    for (float v : heard.samples) peak = std::max(peak, std::abs(v));
    Status written = speech::WriteWav(
        out_path, heard, peak > 1.0f ? speech::SampleFormat::kFloat32 : speech::SampleFormat::kPcm16);
    if (!written.ok()) return fail(written);
    std::cout << "feedback: delay " << options.delay_ms << " ms, shift " << options.shift_semitones
              << " semitones, latency " << Milliseconds(processor->latency_ms())
              << " (before the audio device)\n";
  });
}

}  // namespace mimic::app
