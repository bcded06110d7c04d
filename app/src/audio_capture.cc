#include "audio_capture.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "alsa_duplex.h"
#include "mimic/capture/replay_source.h"
#include "mimic/speech/audio.h"

namespace mimic::app {
namespace {

using capture::SteadyNowNs;

constexpr const char* kFilePrefix = "file:";
// The device buffer: how long the audio thread may stall before samples are lost.
constexpr unsigned kBufferPeriods = 50;

class AlsaAudioCapture : public AudioCapture {
 public:
  static Result<std::unique_ptr<AudioCapture>> Open(const std::string& name, unsigned rate_hz) {
    std::unique_ptr<AlsaAudioCapture> capture(new AlsaAudioCapture(name));
    const int opened = snd_pcm_open(&capture->pcm_, name.c_str(), SND_PCM_STREAM_CAPTURE, 0);
    if (opened < 0) {
      capture->pcm_ = nullptr;
      return IoError("audio input " + name + ": cannot open: " + snd_strerror(opened) +
                     " (ALSA names look like default, hw:1,0 or plughw:1,0; --audio-in file:PATH.wav "
                     "plays a file instead)");
    }
    unsigned rate = rate_hz;
    snd_pcm_uframes_t period = AudioPeriodFrames(rate_hz), buffer = period * kBufferPeriods;
    if (Status configured = ConfigureMonoFloat(capture->pcm_, name, &rate, &period, &buffer);
        !configured.ok()) {
      return Status(configured.code(),
                    configured.message() + " (plughw:CARD,DEVICE converts channels and rates)");
    }
    if (rate != rate_hz) {
      return Unsupported("audio input " + name + ": records at " + std::to_string(rate) + " Hz, not the " +
                         std::to_string(rate_hz) + " Hz asked (give --audio-rate " + std::to_string(rate) +
                         ", or a plughw: device, which resamples)");
    }
    capture->rate_hz_ = rate;
    capture->period_frames_ = unsigned(period);
    return std::unique_ptr<AudioCapture>(std::move(capture));
  }

  ~AlsaAudioCapture() override {
    if (pcm_ != nullptr) snd_pcm_close(pcm_);
  }

  const std::string& name() const override { return name_; }
  unsigned rate_hz() const override { return rate_hz_; }
  unsigned period_frames() const override { return period_frames_; }
  bool finished() const override { return false; }
  int64_t overruns() const override { return overruns_; }

  Result<size_t> Read(std::span<float> period, int64_t* start_ns, int timeout_ms) override {
    if (period.size() < period_frames_) return InvalidArgument("audio input " + name_ + ": period too short");
    // Started on the first read, so the time between opening and starting is not an overrun.
    if (!started_) {
      if (const int error = snd_pcm_start(pcm_); error < 0) return Fail("starting", error);
      started_ = true;
    }
    const int ready = snd_pcm_wait(pcm_, timeout_ms);
    if (ready == 0) return size_t{0};
    if (ready < 0) MIMIC_RETURN_IF_ERROR(Recover(ready));
    snd_pcm_uframes_t done = 0;
    while (done < period_frames_) {
      const snd_pcm_sframes_t n = snd_pcm_readi(pcm_, period.data() + done, period_frames_ - done);
      if (n < 0) {
        MIMIC_RETURN_IF_ERROR(Recover(int(n)));
        done = 0;  // what came before the gap is not this period's start
        continue;
      }
      done += snd_pcm_uframes_t(n);
    }
    // The newest frame the device holds was digitized just now; `delay` frames lie between it and
    // the period's end.
    snd_pcm_sframes_t delay = 0;
    if (snd_pcm_delay(pcm_, &delay) < 0 || delay < 0) delay = 0;
    *start_ns = SteadyNowNs() - (int64_t(delay) + int64_t(period_frames_)) * 1'000'000'000 / rate_hz_;
    return size_t{period_frames_};
  }

 private:
  explicit AlsaAudioCapture(std::string name) : name_(std::move(name)) {}

  Status Fail(const char* what, int error) const {
    return IoError("audio input " + name_ + ": " + what + ": " + snd_strerror(error));
  }

  // An overrun (or a suspend) costs the samples in it; anything else ends the capture.
  Status Recover(int error) {
    if (error != -EPIPE && error != -ESTRPIPE) return Fail("reading", error);
    ++overruns_;
    if (const int recovered = snd_pcm_recover(pcm_, error, 1); recovered < 0) return Fail("lost", recovered);
    if (const int restarted = snd_pcm_start(pcm_); restarted < 0) return Fail("restarting", restarted);
    return Status::Ok();
  }

  std::string name_;
  snd_pcm_t* pcm_ = nullptr;
  unsigned rate_hz_ = 0, period_frames_ = 0;
  bool started_ = false;
  int64_t overruns_ = 0;
};

Result<std::unique_ptr<AudioCapture>> OpenFile(const std::string& spec, unsigned rate_hz) {
  const std::string path = spec.substr(std::char_traits<char>::length(kFilePrefix));
  auto audio = speech::ReadAudio(path);
  if (!audio.ok())
    return Status(audio.status().code(), "audio input " + spec + ": " + audio.status().message());
  if (std::lround(audio->sample_rate) != long(rate_hz)) {
    return InvalidArgument("audio input " + spec + ": the file is " +
                           std::to_string(std::lround(audio->sample_rate)) + " Hz and --audio-rate asks " +
                           std::to_string(rate_hz) + " Hz (give --audio-rate " +
                           std::to_string(std::lround(audio->sample_rate)) + ")");
  }
  auto samples = std::make_shared<const std::vector<float>>(std::move(audio->samples));
  return std::unique_ptr<AudioCapture>(std::make_unique<PacedAudioCapture>(
      spec,
      rate_hz,
      AudioPeriodFrames(rate_hz),
      [samples](int64_t first_sample, int64_t, std::span<float> period) {
        const size_t begin = std::min(size_t(first_sample), samples->size());
        const size_t frames = std::min(period.size(), samples->size() - begin);
        std::copy_n(samples->begin() + long(begin), frames, period.begin());
        return frames;
      }));
}

}  // namespace

unsigned AudioPeriodFrames(unsigned rate_hz) { return std::max(16u, rate_hz / 100); }

PacedAudioCapture::PacedAudioCapture(std::string name, unsigned rate_hz, unsigned period_frames, Fill fill)
    : name_(std::move(name)), rate_hz_(rate_hz), period_frames_(period_frames), fill_(std::move(fill)) {}

int64_t PacedAudioCapture::SampleTimeNs(int64_t sample) const {
  return first_ns_ + sample * 1'000'000'000 / int64_t(rate_hz_);
}

Result<size_t> PacedAudioCapture::Read(std::span<float> period, int64_t* start_ns, int timeout_ms) {
  if (period.size() < period_frames_) return InvalidArgument("audio input " + name_ + ": period too short");
  if (finished_) return size_t{0};
  if (first_ns_ < 0) first_ns_ = SteadyNowNs();
  const int64_t due_ns = SampleTimeNs(next_sample_ + period_frames_);
  if (due_ns - SteadyNowNs() > int64_t(timeout_ms) * 1'000'000) {
    std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
    return size_t{0};
  }
  std::this_thread::sleep_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(due_ns)));
  *start_ns = SampleTimeNs(next_sample_);
  const size_t frames =
      std::min(fill_(next_sample_, *start_ns, period.first(period_frames_)), size_t(period_frames_));
  next_sample_ += int64_t(frames);
  finished_ = frames < period_frames_;
  return frames;
}

Result<std::unique_ptr<AudioCapture>> OpenAudioCapture(const std::string& spec, unsigned rate_hz) {
  if (rate_hz < 8000 || rate_hz > 384000) {
    return InvalidArgument("--audio-rate: 8000 to 384000 Hz, not " + std::to_string(rate_hz));
  }
  if (spec.rfind(kFilePrefix, 0) == 0) return OpenFile(spec, rate_hz);
  return AlsaAudioCapture::Open(spec, rate_hz);
}

}  // namespace mimic::app
