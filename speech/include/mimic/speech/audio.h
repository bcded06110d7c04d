// Mono audio in memory and its files: anything libsndfile reads comes in, WAV goes out.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::speech {

struct Audio {
  double sample_rate = 0;      // Hz
  std::vector<float> samples;  // mono, nominally [-1, 1]

  double duration() const;  // seconds
};

// Any file libsndfile reads (WAV, AIFF, FLAC, OGG, any sample format and rate). Integer samples are
// scaled to [-1, 1); float samples come as stored. More than one channel is mixed down to mono (the
// average); *notice then says so ("stereo mixed down to mono"), and is cleared otherwise.
Result<Audio> ReadAudio(const std::filesystem::path& path, std::string* notice = nullptr);

enum class SampleFormat { kPcm16, kFloat32 };

// WAV. PCM16 clips at full scale: the caller scales first; *clipped (when non-null) receives how
// many samples lay beyond [-1, 1]. Written to PATH.partial then renamed, so a failure never leaves
// a half file under the real name. The rate must be a whole number of Hz, as WAV stores it.
Status WriteWav(const std::filesystem::path& path,
                const Audio& audio,
                SampleFormat format = SampleFormat::kPcm16,
                size_t* clipped = nullptr);

}  // namespace mimic::speech
