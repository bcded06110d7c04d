// An ALSA capture and playback pair at one rate, mono float, in small periods: what live
// auditory feedback needs to hear the speaker and answer within a few milliseconds.
#pragma once

#include <alsa/asoundlib.h>

#include <memory>
#include <string>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::app {

// Sets `pcm` (called `name` in errors) to interleaved mono 32-bit float at about *rate, in periods
// of about *period frames and a buffer of about *buffer; each returns what the device settled on.
Status ConfigureMonoFloat(snd_pcm_t* pcm,
                          const std::string& name,
                          unsigned* rate,
                          snd_pcm_uframes_t* period,
                          snd_pcm_uframes_t* buffer);

struct DuplexOptions {
  std::string capture_device = "default";
  std::string playback_device = "default";
  unsigned rate_hz = 48000;
  unsigned period_frames = 64;  // 1.3 ms at 48 kHz
  unsigned periods = 3;         // in the playback buffer
};

class AlsaDuplex {
 public:
  static Result<std::unique_ptr<AlsaDuplex>> Open(const DuplexOptions& options);
  ~AlsaDuplex();
  AlsaDuplex(const AlsaDuplex&) = delete;
  AlsaDuplex& operator=(const AlsaDuplex&) = delete;

  unsigned rate_hz() const { return rate_hz_; }
  unsigned period_frames() const { return period_frames_; }
  // What the devices add: one capture period and the playback queue kept ahead of it.
  double device_latency_ms() const;
  // One period each way; an overrun or underrun is recovered from and counted.
  Status Read(float* period);
  Status Write(const float* period);
  int xruns() const { return xruns_; }

 private:
  AlsaDuplex() = default;
  Status Prime();  // queues the silence that keeps playback ahead
  struct Devices;
  std::unique_ptr<Devices> devices_;
  unsigned rate_hz_ = 0;
  unsigned period_frames_ = 0;
  std::vector<float> silence_;
  int xruns_ = 0;
};

}  // namespace mimic::app
