#include "mimic/speech/audio.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sndfile.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include "support/temp_dir.h"
#include "support/test_data.h"

namespace mimic::speech {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::vector<float> Sine(size_t count, double rate, double hz = 220.0, double amplitude = 0.5) {
  std::vector<float> samples(count);
  for (size_t i = 0; i < count; ++i) {
    samples[i] = float(amplitude * std::sin(2 * std::numbers::pi * hz * double(i) / rate));
  }
  return samples;
}

// Writes interleaved frames with libsndfile itself, in formats WriteWav does not produce.
void WriteWithSndfile(const std::filesystem::path& path,
                      int format,
                      int rate,
                      int channels,
                      const std::vector<float>& interleaved) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = channels;
  info.format = format;
  SNDFILE* file = sf_open(path.c_str(), SFM_WRITE, &info);
  ASSERT_NE(file, nullptr) << sf_strerror(nullptr);
  sf_command(file, SFC_SET_CLIPPING, nullptr, SF_TRUE);
  EXPECT_EQ(sf_writef_float(file, interleaved.data(), sf_count_t(interleaved.size()) / channels),
            sf_count_t(interleaved.size()) / channels);
  EXPECT_EQ(sf_close(file), 0);
}

TEST(Audio, RoundTripsPcm16) {
  mimic::testing::TempDir dir;
  Audio audio;
  audio.sample_rate = 16000;
  audio.samples = Sine(16000, 16000);
  audio.samples.push_back(-1.0f);
  audio.samples.push_back(12345.0f / 32768.0f);
  size_t clipped = 99;
  ASSERT_TRUE(WriteWav(dir / "a.wav", audio, SampleFormat::kPcm16, &clipped).ok());
  EXPECT_EQ(clipped, 0u);
  EXPECT_FALSE(std::filesystem::exists(dir / "a.wav.partial"));
  EXPECT_EQ(std::filesystem::file_size(dir / "a.wav"), 44u + 2u * audio.samples.size());
  std::string notice = "stale";
  auto back = ReadAudio(dir / "a.wav", &notice);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(notice, "");
  EXPECT_EQ(back->sample_rate, 16000);
  ASSERT_EQ(back->samples.size(), audio.samples.size());
  EXPECT_DOUBLE_EQ(back->duration(), 16002.0 / 16000.0);
  for (size_t i = 0; i < audio.samples.size(); ++i) {
    ASSERT_NEAR(back->samples[i], audio.samples[i], 0.5 / 32768 + 1e-9) << i;  // half a step
  }
  EXPECT_EQ(back->samples[16000], -1.0f);
  EXPECT_EQ(back->samples[16001], 12345.0f / 32768.0f);  // 16-bit values come back exactly
}

TEST(Audio, RoundTripsFloat32Exactly) {
  mimic::testing::TempDir dir;
  Audio audio;
  audio.sample_rate = 44100;
  audio.samples = Sine(4410, 44100, 1000.0, 1.7);  // beyond full scale: float keeps it
  audio.samples.push_back(1e-30f);
  size_t clipped = 99;
  ASSERT_TRUE(WriteWav(dir / "f.wav", audio, SampleFormat::kFloat32, &clipped).ok());
  EXPECT_EQ(clipped, 0u);
  auto back = ReadAudio(dir / "f.wav");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->sample_rate, 44100);
  EXPECT_EQ(back->samples, audio.samples);
}

TEST(Audio, Pcm16ClipsAtFullScaleAndCounts) {
  mimic::testing::TempDir dir;
  Audio audio;
  audio.sample_rate = 8000;
  audio.samples = {0.5f, 1.2f, -1.5f, 1.0f, -1.0f, 0.0f};
  size_t clipped = 0;
  ASSERT_TRUE(WriteWav(dir / "c.wav", audio, SampleFormat::kPcm16, &clipped).ok());
  EXPECT_EQ(clipped, 2u);
  auto back = ReadAudio(dir / "c.wav");
  ASSERT_TRUE(back.ok());
  const std::vector<float> expected = {0.5f, 32767 / 32768.0f, -1.0f, 32767 / 32768.0f, -1.0f, 0.0f};
  EXPECT_EQ(back->samples, expected);
}

TEST(Audio, StereoIsMixedDownWithANotice) {
  mimic::testing::TempDir dir;
  std::vector<float> stereo;
  for (int i = 0; i < 1000; ++i) {
    stereo.push_back(0.5f);
    stereo.push_back(-0.25f);
  }
  WriteWithSndfile(dir / "stereo.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 22050, 2, stereo);
  std::string notice;
  auto audio = ReadAudio(dir / "stereo.wav", &notice);
  ASSERT_TRUE(audio.ok()) << audio.status().ToString();
  EXPECT_THAT(notice, AllOf(HasSubstr("stereo.wav"), HasSubstr("stereo mixed down to mono")));
  ASSERT_EQ(audio->samples.size(), 1000u);
  EXPECT_EQ(audio->samples[0], 0.125f);
  EXPECT_EQ(audio->samples[999], 0.125f);

  std::vector<float> three(3 * 10, 0.3f);
  WriteWithSndfile(dir / "three.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 22050, 3, three);
  ASSERT_TRUE(ReadAudio(dir / "three.wav", &notice).ok());
  EXPECT_THAT(notice, HasSubstr("3 channels mixed down to mono"));
}

TEST(Audio, ReadsOtherSampleFormatsAndRates) {
  mimic::testing::TempDir dir;
  struct Case {
    const char* name;
    int format;
    int rate;
    double tolerance;  // the format's step
  };
  const Case cases[] = {
      {"u8.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_U8, 8000, 1.0 / 128},
      {"s24.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_24, 44100, 1.0 / 8388608},
      {"s32.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_32, 11025, 1e-7},
      {"double.wav", SF_FORMAT_WAV | SF_FORMAT_DOUBLE, 96000, 1e-7},
      {"s8.aiff", SF_FORMAT_AIFF | SF_FORMAT_PCM_S8, 12000, 1.0 / 128},
      {"s16.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16, 48000, 1.0 / 32768},
      {"vorbis.ogg", SF_FORMAT_OGG | SF_FORMAT_VORBIS, 32000, 0.05},  // lossy
  };
  for (const Case& c : cases) {
    const std::vector<float> samples = Sine(size_t(c.rate) / 10, c.rate);
    WriteWithSndfile(dir / c.name, c.format, c.rate, 1, samples);
    auto audio = ReadAudio(dir / c.name);
    ASSERT_TRUE(audio.ok()) << c.name << ": " << audio.status().ToString();
    EXPECT_EQ(audio->sample_rate, c.rate) << c.name;
    ASSERT_EQ(audio->samples.size(), samples.size()) << c.name;
    double worst = 0;
    for (size_t i = 0; i < samples.size(); ++i)
      worst = std::max(worst, double(std::abs(audio->samples[i] - samples[i])));
    EXPECT_LE(worst, c.tolerance) << c.name;
  }
}

TEST(Audio, FestivalFixtureIs16kHzMono) {
  auto audio = ReadAudio(mimic::testing::TestDataDir() / "speech" / "festival_rules.wav");
  ASSERT_TRUE(audio.ok()) << audio.status().ToString();
  EXPECT_EQ(audio->sample_rate, 16000);
  EXPECT_EQ(audio->samples.size(), 50562u);
  auto espeak = ReadAudio(mimic::testing::TestDataDir() / "speech" / "espeak_neutral.wav");
  ASSERT_TRUE(espeak.ok()) << espeak.status().ToString();
  EXPECT_EQ(espeak->sample_rate, 22050);
}

TEST(Audio, NonAudioFileIsAnErrorNamingIt) {
  mimic::testing::TempDir dir;
  std::ofstream(dir / "notes.wav") << "these are my notes, not audio\n";
  auto audio = ReadAudio(dir / "notes.wav");
  ASSERT_FALSE(audio.ok());
  EXPECT_THAT(audio.status().message(),
              HasSubstr("notes.wav: cannot read as audio: libsndfile says \"Format not recognised"));
}

TEST(Audio, EmptyFilesAreErrors) {
  mimic::testing::TempDir dir;
  WriteWithSndfile(dir / "silent.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_16, 16000, 1, {});
  auto no_frames = ReadAudio(dir / "silent.wav");
  ASSERT_FALSE(no_frames.ok());
  EXPECT_THAT(no_frames.status().message(), AllOf(HasSubstr("silent.wav"), HasSubstr("0 frames")));

  std::ofstream(dir / "zero.wav").close();
  auto zero_bytes = ReadAudio(dir / "zero.wav");
  ASSERT_FALSE(zero_bytes.ok());
  EXPECT_THAT(zero_bytes.status().message(), HasSubstr("zero.wav: cannot read as audio"));

  auto missing = ReadAudio(dir / "missing.wav");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("missing.wav: no such file"));
}

TEST(Audio, WriteRefusesBadInputAndLeavesNoPartial) {
  mimic::testing::TempDir dir;
  Audio audio;
  audio.sample_rate = 16000.5;
  audio.samples = {0.1f};
  EXPECT_THAT(WriteWav(dir / "rate.wav", audio).message(), HasSubstr("rate.wav: sample rate"));
  audio.sample_rate = 16000;
  audio.samples = {0.1f, std::nanf(""), 0.2f};
  EXPECT_THAT(WriteWav(dir / "nan.wav", audio).message(),
              HasSubstr("nan.wav: sample 1 is not a finite number"));
  audio.samples = {0.1f};
  const Status no_dir = WriteWav(dir / "no" / "such" / "dir.wav", audio);
  EXPECT_EQ(no_dir.code(), StatusCode::kIoError);
  EXPECT_THAT(no_dir.message(), HasSubstr("dir.wav.partial: cannot create"));
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

}  // namespace
}  // namespace mimic::speech
