// The performer's voice for `mimic live --audio-in`: an ALSA capture device, or a sound file played
// in real time as a device would deliver it (for tests and machines without a microphone). Either
// gives mono float periods, each stamped with the steady clock time of its first sample, the clock
// the live pipeline stamps marker frames with on arrival.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>

#include "mimic/core/status.h"

namespace mimic::app {

// One capture stream; Read is called from one thread (the pipeline's audio thread).
class AudioCapture {
 public:
  virtual ~AudioCapture() = default;

  // "hw:1,0", "file:voice.wav": what the user named, for messages and the record.
  virtual const std::string& name() const = 0;
  virtual unsigned rate_hz() const = 0;
  virtual unsigned period_frames() const = 0;
  // Waits up to `timeout_ms` for the next period: its samples into `period` (period_frames()
  // long) and the steady clock time of its first sample, ns, into *start_ns. Returns the frames
  // delivered: period_frames(), fewer for the last of a file, 0 when nothing came in time or the
  // source has ended (finished()). A device overrun is recovered from and counted.
  virtual Result<size_t> Read(std::span<float> period, int64_t* start_ns, int timeout_ms) = 0;
  virtual bool finished() const = 0;
  // Times the device overran (samples lost before the next period) so far.
  virtual int64_t overruns() const = 0;
};

// Periods produced by `fill` and delivered in real time: period k starts `k * period_frames` samples
// after the first Read and is returned once its last sample is due, so stamps advance exactly with
// the samples, as a device's would without jitter. What the file source is; tests use it to place
// sounds at chosen moments.
class PacedAudioCapture : public AudioCapture {
 public:
  // Writes the period starting at sample `first_sample` (stamped `start_ns`) into `period` and
  // returns how many frames it holds; fewer than period.size() ends the source.
  using Fill = std::function<size_t(int64_t first_sample, int64_t start_ns, std::span<float> period)>;

  PacedAudioCapture(std::string name, unsigned rate_hz, unsigned period_frames, Fill fill);

  const std::string& name() const override { return name_; }
  unsigned rate_hz() const override { return rate_hz_; }
  unsigned period_frames() const override { return period_frames_; }
  Result<size_t> Read(std::span<float> period, int64_t* start_ns, int timeout_ms) override;
  bool finished() const override { return finished_; }
  int64_t overruns() const override { return 0; }

 private:
  int64_t SampleTimeNs(int64_t sample) const;

  std::string name_;
  unsigned rate_hz_, period_frames_;
  Fill fill_;
  int64_t first_ns_ = -1;  // steady clock of sample 0, set by the first Read
  int64_t next_sample_ = 0;
  bool finished_ = false;
};

// The periods a capture stream is read in: 10 ms, short enough that stopping waits little.
unsigned AudioPeriodFrames(unsigned rate_hz);

// `spec` is `file:PATH` (any file libsndfile reads, mixed down to mono, at `rate_hz`) or an ALSA
// capture device ("default", "hw:1,0", "plughw:1,0"). Errors name the device or file and say what
// to try.
Result<std::unique_ptr<AudioCapture>> OpenAudioCapture(const std::string& spec, unsigned rate_hz);

}  // namespace mimic::app
