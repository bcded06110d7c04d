#include "alsa_duplex.h"

#include <algorithm>
#include <vector>

namespace mimic::app {

struct AlsaDuplex::Devices {
  snd_pcm_t* capture = nullptr;
  snd_pcm_t* playback = nullptr;
  ~Devices() {
    if (capture != nullptr) snd_pcm_close(capture);
    if (playback != nullptr) snd_pcm_close(playback);
  }
};

Status ConfigureMonoFloat(snd_pcm_t* pcm,
                          const std::string& name,
                          unsigned* rate,
                          snd_pcm_uframes_t* period,
                          snd_pcm_uframes_t* buffer) {
  snd_pcm_hw_params_t* params = nullptr;
  snd_pcm_hw_params_alloca(&params);
  auto fail = [&](const char* what, int error) {
    return IoError("audio device " + name + ": " + what + ": " + snd_strerror(error));
  };
  int error = snd_pcm_hw_params_any(pcm, params);
  if (error < 0) return fail("no configuration", error);
  if ((error = snd_pcm_hw_params_set_access(pcm, params, SND_PCM_ACCESS_RW_INTERLEAVED)) < 0) {
    return fail("interleaved access", error);
  }
  if ((error = snd_pcm_hw_params_set_format(pcm, params, SND_PCM_FORMAT_FLOAT_LE)) < 0) {
    return fail("32-bit float samples", error);
  }
  if ((error = snd_pcm_hw_params_set_channels(pcm, params, 1)) < 0) return fail("one channel", error);
  if ((error = snd_pcm_hw_params_set_rate_near(pcm, params, rate, nullptr)) < 0) return fail("rate", error);
  if ((error = snd_pcm_hw_params_set_period_size_near(pcm, params, period, nullptr)) < 0) {
    return fail("period size", error);
  }
  if ((error = snd_pcm_hw_params_set_buffer_size_near(pcm, params, buffer)) < 0)
    return fail("buffer size", error);
  if ((error = snd_pcm_hw_params(pcm, params)) < 0) return fail("applying the configuration", error);
  return Status::Ok();
}

Result<std::unique_ptr<AlsaDuplex>> AlsaDuplex::Open(const DuplexOptions& options) {
  if (options.period_frames < 16 || options.period_frames > 8192 || options.periods < 2 ||
      options.periods > 16) {
    return InvalidArgument("audio: periods of 16 to 8192 frames, 2 to 16 of them");
  }
  std::unique_ptr<AlsaDuplex> duplex(new AlsaDuplex);
  duplex->devices_ = std::make_unique<Devices>();
  Devices& d = *duplex->devices_;
  int error = snd_pcm_open(&d.capture, options.capture_device.c_str(), SND_PCM_STREAM_CAPTURE, 0);
  if (error < 0) {
    d.capture = nullptr;
    return IoError("audio input " + options.capture_device + ": " + snd_strerror(error));
  }
  error = snd_pcm_open(&d.playback, options.playback_device.c_str(), SND_PCM_STREAM_PLAYBACK, 0);
  if (error < 0) {
    d.playback = nullptr;
    return IoError("audio output " + options.playback_device + ": " + snd_strerror(error));
  }
  unsigned rate = options.rate_hz;
  snd_pcm_uframes_t period = options.period_frames, buffer = options.period_frames * options.periods;
  MIMIC_RETURN_IF_ERROR(ConfigureMonoFloat(d.capture, options.capture_device, &rate, &period, &buffer));
  unsigned playback_rate = rate;
  snd_pcm_uframes_t playback_period = period, playback_buffer = buffer;
  MIMIC_RETURN_IF_ERROR(ConfigureMonoFloat(
      d.playback, options.playback_device, &playback_rate, &playback_period, &playback_buffer));
  if (playback_rate != rate || playback_period != period) {
    return Unsupported("audio: input and output settle on different rates or periods (" +
                       std::to_string(rate) + " Hz / " + std::to_string(period) + " frames against " +
                       std::to_string(playback_rate) + " Hz / " + std::to_string(playback_period) + ")");
  }
  duplex->rate_hz_ = rate;
  duplex->period_frames_ = static_cast<unsigned>(period);
  // Playback runs this much ahead of capture: room for each period read to land in time.
  const snd_pcm_uframes_t room = playback_buffer > period ? playback_buffer - period : 0;
  duplex->silence_.assign(std::min<snd_pcm_uframes_t>(period * (options.periods - 1), room), 0.0f);
  MIMIC_RETURN_IF_ERROR(duplex->Prime());
  if ((error = snd_pcm_start(d.capture)) < 0) {
    return IoError("audio input " + options.capture_device + ": starting: " + snd_strerror(error));
  }
  return duplex;
}

AlsaDuplex::~AlsaDuplex() = default;

double AlsaDuplex::device_latency_ms() const {
  return 1e3 * static_cast<double>(period_frames_ + silence_.size()) / rate_hz_;
}

Status AlsaDuplex::Prime() {
  snd_pcm_uframes_t done = 0;
  while (done < silence_.size()) {
    const snd_pcm_sframes_t n =
        snd_pcm_writei(devices_->playback, silence_.data() + done, silence_.size() - done);
    if (n < 0) return IoError(std::string("audio output: priming: ") + snd_strerror(static_cast<int>(n)));
    done += static_cast<snd_pcm_uframes_t>(n);
  }
  return Status::Ok();
}

Status AlsaDuplex::Read(float* period) {
  snd_pcm_uframes_t done = 0;
  while (done < period_frames_) {
    const snd_pcm_sframes_t n = snd_pcm_readi(devices_->capture, period + done, period_frames_ - done);
    if (n == -EPIPE || n == -ESTRPIPE) {
      ++xruns_;
      if (snd_pcm_recover(devices_->capture, static_cast<int>(n), 1) < 0) return IoError("audio input lost");
      snd_pcm_start(devices_->capture);
      continue;
    }
    if (n < 0) return IoError(std::string("audio input: ") + snd_strerror(static_cast<int>(n)));
    done += static_cast<snd_pcm_uframes_t>(n);
  }
  return Status::Ok();
}

Status AlsaDuplex::Write(const float* period) {
  snd_pcm_uframes_t done = 0;
  while (done < period_frames_) {
    const snd_pcm_sframes_t n = snd_pcm_writei(devices_->playback, period + done, period_frames_ - done);
    if (n == -EPIPE || n == -ESTRPIPE) {
      ++xruns_;
      if (snd_pcm_recover(devices_->playback, static_cast<int>(n), 1) < 0)
        return IoError("audio output lost");
      // Ahead of capture again by as much as at the start, or the latency stated would be wrong
      // and the next period would underrun too.
      MIMIC_RETURN_IF_ERROR(Prime());
      continue;
    }
    if (n < 0) return IoError(std::string("audio output: ") + snd_strerror(static_cast<int>(n)));
    done += static_cast<snd_pcm_uframes_t>(n);
  }
  return Status::Ok();
}

}  // namespace mimic::app
