#include "mimic/speech/audio.h"

#include <sndfile.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <memory>
#include <system_error>

namespace mimic::speech {
namespace {

struct SndfileCloser {
  void operator()(SNDFILE* file) const { sf_close(file); }
};
using SndfilePtr = std::unique_ptr<SNDFILE, SndfileCloser>;

constexpr sf_count_t kChunkFrames = 4096;

Status WriteSamples(SNDFILE* file, const Audio& audio, SampleFormat format, size_t* clipped) {
  std::vector<int16_t> pcm;
  for (size_t begin = 0; begin < audio.samples.size(); begin += kChunkFrames) {
    const size_t count = std::min(audio.samples.size() - begin, size_t(kChunkFrames));
    const float* chunk = audio.samples.data() + begin;
    sf_count_t written = 0;
    if (format == SampleFormat::kFloat32) {
      written = sf_writef_float(file, chunk, sf_count_t(count));
    } else {
      // Our own conversion with the 32768 scale libsndfile reads back with, so 16-bit values round
      // trip exactly; libsndfile's own float-to-short path scales by 32767 and wraps on overflow.
      pcm.resize(count);
      for (size_t i = 0; i < count; ++i) {
        if (chunk[i] > 1.0f || chunk[i] < -1.0f) ++*clipped;
        pcm[i] = int16_t(std::clamp(std::lrint(double(chunk[i]) * 32768.0), -32768L, 32767L));
      }
      written = sf_writef_short(file, pcm.data(), sf_count_t(count));
    }
    if (written != sf_count_t(count)) return IoError(sf_strerror(file));
  }
  return Status::Ok();
}

}  // namespace

double Audio::duration() const { return sample_rate > 0 ? double(samples.size()) / sample_rate : 0.0; }

Result<Audio> ReadAudio(const std::filesystem::path& path, std::string* notice) {
  if (notice != nullptr) notice->clear();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return NotFound(path.string() + ": no such file");
  SF_INFO info{};
  SndfilePtr file(sf_open(path.c_str(), SFM_READ, &info));
  if (file == nullptr) {
    return DataLoss(path.string() + ": cannot read as audio: libsndfile says \"" + sf_strerror(nullptr) +
                    "\"");
  }
  if (info.channels < 1 || info.samplerate < 1) {
    return DataLoss(path.string() + ": header claims " + std::to_string(info.channels) + " channels at " +
                    std::to_string(info.samplerate) + " Hz");
  }
  Audio audio;
  audio.sample_rate = info.samplerate;
  const auto channels = size_t(info.channels);
  // The header's frame count only sizes the buffer; the reads below decide what is there.
  if (info.frames > 0 && info.frames < (sf_count_t(1) << 31)) audio.samples.reserve(size_t(info.frames));
  std::vector<float> interleaved(size_t(kChunkFrames) * channels);
  while (true) {
    const sf_count_t frames = sf_readf_float(file.get(), interleaved.data(), kChunkFrames);
    if (frames <= 0) break;
    for (sf_count_t f = 0; f < frames; ++f) {
      const float* frame = interleaved.data() + size_t(f) * channels;
      float sum = 0.0f;
      for (size_t c = 0; c < channels; ++c) sum += frame[c];
      audio.samples.push_back(sum / float(channels));
    }
  }
  if (sf_error(file.get()) != SF_ERR_NO_ERROR) {
    return DataLoss(path.string() + ": read failed after " + std::to_string(audio.samples.size()) +
                    " frames: libsndfile says \"" + sf_strerror(file.get()) + "\"");
  }
  if (audio.samples.empty()) return DataLoss(path.string() + ": no audio in the file (0 frames)");
  if (channels > 1 && notice != nullptr) {
    *notice = path.string() + ": " +
              (channels == 2 ? std::string("stereo") : std::to_string(channels) + " channels") +
              " mixed down to mono";
  }
  return audio;
}

Status WriteWav(const std::filesystem::path& path, const Audio& audio, SampleFormat format, size_t* clipped) {
  size_t clipped_count = 0;
  if (clipped != nullptr) *clipped = 0;
  const double rate = std::round(audio.sample_rate);
  if (!(rate >= 1.0 && rate <= double(INT_MAX)) || std::abs(audio.sample_rate - rate) > 1e-6) {
    return InvalidArgument(path.string() + ": sample rate " + std::to_string(audio.sample_rate) +
                           " Hz is not a whole positive number of Hz, which WAV needs");
  }
  for (size_t i = 0; i < audio.samples.size(); ++i) {
    if (!std::isfinite(audio.samples[i])) {
      return InvalidArgument(path.string() + ": sample " + std::to_string(i) + " is not a finite number");
    }
  }
  std::filesystem::path partial = path;
  partial += ".partial";
  SF_INFO info{};
  info.samplerate = int(rate);
  info.channels = 1;
  info.format = SF_FORMAT_WAV | (format == SampleFormat::kFloat32 ? SF_FORMAT_FLOAT : SF_FORMAT_PCM_16);
  SndfilePtr file(sf_open(partial.c_str(), SFM_WRITE, &info));
  if (file == nullptr) {
    return IoError(partial.string() + ": cannot create: libsndfile says \"" + sf_strerror(nullptr) + "\"");
  }
  Status written = WriteSamples(file.get(), audio, format, &clipped_count);
  const int close_error = sf_close(file.release());
  std::error_code ec;
  if (written.ok() && close_error != 0) written = IoError(sf_error_number(close_error));
  if (!written.ok()) {
    std::filesystem::remove(partial, ec);
    return IoError(partial.string() + ": write failed: " + written.message());
  }
  std::filesystem::rename(partial, path, ec);
  if (ec) {
    const std::string reason = ec.message();
    std::filesystem::remove(partial, ec);
    return IoError(path.string() + ": cannot rename the finished .partial into place: " + reason);
  }
  if (clipped != nullptr) *clipped = clipped_count;
  return Status::Ok();
}

}  // namespace mimic::speech
