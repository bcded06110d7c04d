// The C3D reader on damaged and hostile input: real sample files cut short or with one field broken
// in memory, and random buffers. A malformed file gives an error naming the file and the byte at
// fault; a cut inside the data gives the complete frames and a warning. Nothing may crash, hang
// or allocate more than the file warrants.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/capture/c3d_reader.h"
#include "support/temp_dir.h"
#include "support/test_data.h"

namespace mimic::capture {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;
using Bytes = std::vector<uint8_t>;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

Bytes LoadSample(const std::string& file) {
  std::ifstream in(mimic::testing::TestDataDir() / "c3d" / file, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}

Result<C3dTake> Read(const Bytes& bytes, std::string_view name = "bad.c3d") {
  return ReadC3dBytes(bytes, name);
}

// One sample of each word format the mutations below must write correctly.
struct Sample {
  std::string file;
  C3dProcessor processor;
};

const std::vector<Sample>& Samples() {
  static const std::vector<Sample> kSamples = {
      {"amass_Eb015pr.c3d", C3dProcessor::kIntel},  // float, analog
      {"amass_Eb015pi.c3d", C3dProcessor::kIntel},  // integer, analog
      {"amass_Eb015si.c3d", C3dProcessor::kMips},
      {"amass_Eb015vr.c3d", C3dProcessor::kDec},
      {"naturalpoint_Facial-Sing.c3d", C3dProcessor::kIntel},
  };
  return kSamples;
}

void PutWord(Bytes& b, size_t at, uint16_t v, C3dProcessor processor) {
  const bool big = processor == C3dProcessor::kMips;
  b[at] = uint8_t(big ? v >> 8 : v & 0xFF);
  b[at + 1] = uint8_t(big ? v & 0xFF : v >> 8);
}

void PutFloat(Bytes& b, size_t at, float f, C3dProcessor processor) {
  uint32_t bits;
  if (processor == C3dProcessor::kDec) {
    // VAX F_floating: the IEEE bits of 4f with the two 16-bit halves swapped.
    const float scaled = f * 4.0f;
    std::memcpy(&bits, &scaled, 4);
    PutWord(b, at, uint16_t(bits >> 16), processor);
    PutWord(b, at + 2, uint16_t(bits & 0xFFFF), processor);
    return;
  }
  std::memcpy(&bits, &f, 4);
  if (processor == C3dProcessor::kMips) {
    PutWord(b, at, uint16_t(bits >> 16), processor);
    PutWord(b, at + 2, uint16_t(bits & 0xFFFF), processor);
  } else {
    PutWord(b, at, uint16_t(bits & 0xFFFF), processor);
    PutWord(b, at + 2, uint16_t(bits >> 16), processor);
  }
}

uint16_t GetWord(const Bytes& b, size_t at, C3dProcessor processor) {
  return processor == C3dProcessor::kMips ? uint16_t(b[at] << 8 | b[at + 1])
                                          : uint16_t(b[at] | b[at + 1] << 8);
}

// Header word w (1-based), as the C3D documentation numbers them.
size_t HeaderWord(int w) { return size_t(w - 1) * 2; }

size_t ParameterSection(const Bytes& b) { return (size_t(b[0]) - 1) * 512; }

// Where a parameter record's fields lie, found by reading the intact file.
struct RecordAt {
  size_t record;  // the name-length byte
  size_t next;    // the next-offset word
  size_t type;
  size_t dims;  // the dimension-count byte
  size_t data;
};

std::optional<RecordAt> Locate(const Bytes& b, std::string_view group, std::string_view name) {
  auto take = Read(b, "intact.c3d");
  if (!take.ok()) return std::nullopt;
  const C3dParameter* p = take->info.parameters.Find(group, name);
  if (p == nullptr) return std::nullopt;
  RecordAt at{};
  at.record = size_t(p->file_offset);
  at.next = at.record + 2 + size_t(std::abs(int(int8_t(b[at.record]))));
  at.type = at.next + 2;
  at.dims = at.type + 1;
  at.data = at.dims + 1 + b[at.dims];
  return at;
}

// Rewrites an int16 scalar parameter as a float, as some writers store counts. The record grows by
// two bytes, which the parameter section gives back from its zero padding so nothing after it
// moves.
void RetypeAsFloat(Bytes& b, const RecordAt& at, float value, C3dProcessor processor) {
  const size_t section_end = ParameterSection(b) + size_t(b[ParameterSection(b) + 2]) * 512;
  ASSERT_EQ(int8_t(b[at.type]), 2);
  ASSERT_EQ(b[at.dims], 0);
  ASSERT_EQ(b[section_end - 2] | b[section_end - 1], 0);
  b.erase(b.begin() + long(section_end) - 2, b.begin() + long(section_end));
  b.insert(b.begin() + long(at.data) + 2, 2, 0);
  PutWord(b, at.next, uint16_t(GetWord(b, at.next, processor) + 2), processor);
  b[at.type] = 4;
  PutFloat(b, at.data, value, processor);
}

bool HasWarning(const C3dFileInfo& info, std::string_view fragment) {
  return std::any_of(info.warnings.begin(), info.warnings.end(), [&](const std::string& w) {
    return w.find(fragment) != std::string::npos;
  });
}

std::string Warnings(const C3dFileInfo& info) {
  std::string all;
  for (const auto& w : info.warnings) all += "\n  " + w;
  return all;
}

// A DataLoss error of the form "<name>: byte <offset>: ...<what>...".
void ExpectErrorAt(const Result<C3dTake>& r,
                   const std::string& name,
                   uint64_t offset,
                   std::string_view what) {
  ASSERT_FALSE(r.ok()) << "expected an error at byte " << offset << " about '" << what << "'";
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(r.status().message(), StartsWith(name + ": byte " + std::to_string(offset) + ": "));
  EXPECT_THAT(r.status().message(), HasSubstr(std::string(what)));
}

// What every outcome must satisfy, however bad the input: an error names the file and a byte;
// a take is consistent and holds no more frames than the file has room for.
void ExpectWellFormed(const Result<C3dTake>& r, const std::string& name, size_t size) {
  if (!r.ok()) {
    EXPECT_THAT(r.status().message(), StartsWith(name + ": "));
    EXPECT_THAT(r.status().message(), HasSubstr("byte "));
    return;
  }
  const C3dFileInfo& in = r->info;
  const Session& s = r->session;
  EXPECT_GE(in.frame_count, 0);
  EXPECT_LE(in.frame_count, in.frames_present);
  if (in.frame_bytes > 0) {
    EXPECT_LE(uint64_t(in.frames_present) * in.frame_bytes, size);
  }
  EXPECT_EQ(s.frame_count(), in.frame_count);
  EXPECT_EQ(s.labels.size(), size_t(in.points_used));
  EXPECT_EQ(s.analog.raw.size(),
            size_t(in.frame_count) * size_t(in.analog_channels) * size_t(in.analog_samples_per_frame));
}

bool SameSample(const MarkerPoint& a, const MarkerPoint& b) {
  if (a.valid != b.valid) return false;
  if (!a.valid) return true;
  return a.position_mm == b.position_mm && a.residual_mm == b.residual_mm && a.camera_mask == b.camera_mask;
}

TEST(C3dBadInput, ShorterThanTheHeaderIsAnError) {
  const Bytes intact = LoadSample("amass_Eb015pr.c3d");
  ASSERT_FALSE(intact.empty());
  for (size_t n : {size_t(0), size_t(1), size_t(2), size_t(100), size_t(256), size_t(511)}) {
    SCOPED_TRACE(n);
    const Bytes cut(intact.begin(), intact.begin() + long(n));
    ExpectErrorAt(Read(cut, "short.c3d"),
                  "short.c3d",
                  0,
                  "file is " + std::to_string(n) + " bytes, shorter than the 512-byte C3D header");
  }
}

TEST(C3dBadInput, TruncatedBeforeTheParametersIsAnError) {
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    const Bytes intact = LoadSample(sample.file);
    ASSERT_FALSE(intact.empty());
    const size_t parameters = ParameterSection(intact);
    for (size_t n = 512; n < parameters + 4; n += 97) {
      const Bytes cut(intact.begin(), intact.begin() + long(n));
      ExpectErrorAt(Read(cut, "cut.c3d"), "cut.c3d", 0, "is past end of file");
    }
  }
}

TEST(C3dBadInput, TruncatedInsideTheParametersReadsNoFrames) {
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    const Bytes intact = LoadSample(sample.file);
    ASSERT_FALSE(intact.empty());
    auto whole = Read(intact);
    ASSERT_TRUE(whole.ok()) << whole.status().ToString();
    const size_t parameters = ParameterSection(intact);
    const size_t data = size_t(whole->info.data_offset);
    for (size_t n = parameters + 4; n <= data; n += 37) {
      SCOPED_TRACE(n);
      const Bytes cut(intact.begin(), intact.begin() + long(n));
      auto r = Read(cut, "cut.c3d");
      ExpectWellFormed(r, "cut.c3d", n);
      if (r.ok()) {
        EXPECT_EQ(r->info.frame_count, 0);
        EXPECT_TRUE(HasWarning(r->info, "file is truncated")) << Warnings(r->info);
      }
    }
  }
}

TEST(C3dBadInput, TruncatedDataKeepsCompleteFrames) {
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    const Bytes intact = LoadSample(sample.file);
    ASSERT_FALSE(intact.empty());
    auto whole = Read(intact);
    ASSERT_TRUE(whole.ok()) << whole.status().ToString();
    const C3dFileInfo& full = whole->info;
    const int64_t frames = full.frame_count;
    ASSERT_GT(frames, 2);
    const size_t frame_bytes = size_t(full.frame_bytes);
    const size_t analog_per_frame = whole->session.analog.SamplesPerFrameAllChannels();
    for (int64_t keep : {int64_t(0), int64_t(1), int64_t(2), frames / 2, frames - 1}) {
      for (size_t extra : {size_t(0), size_t(1), size_t(3), frame_bytes / 2, frame_bytes - 1}) {
        SCOPED_TRACE(std::to_string(keep) + " frames + " + std::to_string(extra) + " bytes");
        const size_t n = size_t(full.data_offset) + size_t(keep) * frame_bytes + extra;
        const Bytes cut(intact.begin(), intact.begin() + long(n));
        auto r = Read(cut, "cut.c3d");
        ASSERT_TRUE(r.ok()) << r.status().ToString();
        ExpectWellFormed(r, "cut.c3d", n);
        EXPECT_EQ(r->info.declared_frames, full.declared_frames);
        EXPECT_EQ(r->info.frames_present, keep);
        ASSERT_EQ(r->session.frame_count(), keep);
        EXPECT_TRUE(HasWarning(r->info,
                               std::to_string(full.declared_frames) + " frames declared, " +
                                   std::to_string(keep) + " complete frames present"))
            << Warnings(r->info);
        int64_t differing = 0;
        for (int64_t f = 0; f < keep; ++f) {
          for (size_t m = 0; m < whole->session.marker_count(); ++m) {
            differing += !SameSample(r->session.At(f, m), whole->session.At(f, m));
          }
        }
        EXPECT_EQ(differing, 0);
        const auto& raw = r->session.analog.raw;
        ASSERT_EQ(raw.size(), size_t(keep) * analog_per_frame);
        EXPECT_TRUE(
            std::equal(raw.begin(), raw.end(), whole->session.analog.raw.begin(), [](float a, float b) {
              return std::memcmp(&a, &b, 4) == 0;
            }));
      }
    }
  }
}

// The same cut read from disk, frame by frame: the frames present and no further.
TEST(C3dBadInput, TruncatedFileReadsFrameByFrameUpToTheCut) {
  const Bytes intact = LoadSample("amass_Eb015si.c3d");
  ASSERT_FALSE(intact.empty());
  auto whole = Read(intact);
  ASSERT_TRUE(whole.ok()) << whole.status().ToString();
  const Bytes cut(intact.begin(),
                  intact.begin() + long(whole->info.data_offset + 7 * whole->info.frame_bytes + 11));
  mimic::testing::TempDir dir;
  const auto path = dir / "cut.c3d";
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(cut.data()), long(cut.size()));

  auto reader = C3dFrameReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_EQ(reader->info().frame_count, 7);
  EXPECT_TRUE(HasWarning(reader->info(), "450 frames declared, 7 complete frames present"));
  LabeledFrame frame;
  std::vector<float> analog;
  ASSERT_TRUE(reader->Read(6, &frame, &analog).ok());
  for (size_t m = 0; m < frame.markers.size(); ++m) {
    EXPECT_TRUE(SameSample(frame.markers[m], whole->session.At(6, m))) << m;
  }
  const Status past = reader->Read(7, &frame);
  EXPECT_EQ(past.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(past.message(), StartsWith(path.string() + ": frame index 7 is outside 0..6"));
}

TEST(C3dBadInput, LeadingZeroBytesAreSkipped) {
  const Bytes intact = LoadSample("amass_Eb015pr.c3d");
  ASSERT_FALSE(intact.empty());
  Bytes shifted(1024, 0);
  shifted.insert(shifted.end(), intact.begin(), intact.end());
  auto r = Read(shifted);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->info.base_offset, 1024u);
  EXPECT_EQ(r->info.frame_count, 450);
  EXPECT_TRUE(HasWarning(r->info, "skipped 1024 zero bytes before the header"));
  // Cut inside the data, the frames still count from the shifted data start.
  shifted.resize(size_t(r->info.data_offset + 3 * r->info.frame_bytes + 5));
  auto cut = Read(shifted);
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  EXPECT_EQ(cut->info.frame_count, 3);
}

TEST(C3dBadInput, WrongKeyByteNamesByte1) {
  Bytes b = LoadSample("amass_Eb015pr.c3d");
  ASSERT_FALSE(b.empty());
  b[1] = 0x51;
  ExpectErrorAt(Read(b, "key.c3d"), "key.c3d", 1, "key byte is 0x51, not 0x50: not a C3D file");
  // A zero where the key belongs is not mistaken for leading padding.
  b[1] = 0x00;
  ExpectErrorAt(Read(b, "key.c3d"), "key.c3d", 1, "key byte is 0x00");
}

TEST(C3dBadInput, AllZeroBufferIsNotC3d) {
  const Bytes zeros(4096, 0);
  ExpectErrorAt(Read(zeros, "zeros.c3d"), "zeros.c3d", 1, "key byte is 0x00");
}

TEST(C3dBadInput, ParameterPointerPastEndOfFileIsAnError) {
  const Bytes intact = LoadSample("amass_Eb015pr.c3d");
  ASSERT_FALSE(intact.empty());
  Bytes b(intact.begin(), intact.begin() + 8192);
  for (uint8_t block : {uint8_t(17), uint8_t(100), uint8_t(255)}) {
    SCOPED_TRACE(int(block));
    b[0] = block;
    ExpectErrorAt(Read(b, "pointer.c3d"),
                  "pointer.c3d",
                  0,
                  "parameter section pointer (block " + std::to_string(block) + ", byte " +
                      std::to_string((block - 1) * 512) + ") is past end of file");
  }
}

TEST(C3dBadInput, ParameterPointerIntoTheHeaderIsAnError) {
  Bytes b = LoadSample("amass_Eb015pr.c3d");
  ASSERT_FALSE(b.empty());
  for (uint8_t block : {uint8_t(0), uint8_t(1)}) {
    b[0] = block;
    // Block 0 makes byte 0 zero: the reader must not take it for leading padding either.
    ExpectErrorAt(
        Read(b, "pointer.c3d"),
        "pointer.c3d",
        0,
        "parameter section pointer is block " + std::to_string(block) + ", which would overlap the header");
  }
}

TEST(C3dBadInput, BadProcessorByteNamesItsOffset) {
  Bytes b = LoadSample("amass_Eb015si.c3d");
  ASSERT_FALSE(b.empty());
  const size_t at = ParameterSection(b) + 3;
  for (uint8_t processor : {uint8_t(0), uint8_t(83), uint8_t(87), uint8_t(255)}) {
    b[at] = processor;
    ExpectErrorAt(Read(b, "processor.c3d"),
                  "processor.c3d",
                  at,
                  "processor type " + std::to_string(processor) + " is not 84");
  }
}

// Next-offsets are unsigned and counted from the offset word, so none can step back. Values a
// signed reader would take as a step back (0xFFFE = -2 lands on the offset word itself) reach past
// the section instead; 1 would point into the offset word. Each ends the walk with a warning.
TEST(C3dBadInput, NextOffsetsThatWouldLoopBackEndTheWalk) {
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    const Bytes intact = LoadSample(sample.file);
    ASSERT_FALSE(intact.empty());
    const size_t first = ParameterSection(intact) + 4;
    const size_t next_at = first + 2 + size_t(std::abs(int(int8_t(intact[first]))));
    for (uint16_t to_next :
         {uint16_t(1), uint16_t(0x8000), uint16_t(0xFFFC), uint16_t(0xFFFE), uint16_t(0xFFFF)}) {
      SCOPED_TRACE(to_next);
      Bytes b = intact;
      PutWord(b, next_at, to_next, sample.processor);
      auto r = Read(b);
      ExpectWellFormed(r, "bad.c3d", b.size());
      ASSERT_TRUE(r.ok()) << r.status().ToString();  // the header alone describes the frames
      const std::string warning = "has a next-offset of " + std::to_string(to_next);
      EXPECT_TRUE(HasWarning(r->info, warning)) << Warnings(r->info);
      // At most the first record was read, and it holds no parameter the layout needs.
      EXPECT_LE(r->info.parameters.groups.size(), 1u);
      EXPECT_EQ(r->info.points_used, r->info.header.point_count);
    }
  }
}

TEST(C3dBadInput, NextOffsetPastTheSectionStopsThere) {
  Bytes b = LoadSample("amass_Eb015pr.c3d");
  ASSERT_FALSE(b.empty());
  const auto used = Locate(b, "POINT", "USED");
  ASSERT_TRUE(used);
  PutWord(b, used->next, 0xF000, C3dProcessor::kIntel);
  auto r = Read(b);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(HasWarning(r->info,
                         "parameter record 'USED' at byte " + std::to_string(used->record) +
                             " has a next-offset of 61440, past the end of the parameter "
                             "section; stopped there"))
      << Warnings(r->info);
  // The record itself is kept: its body is cut at the section end, not dropped.
  EXPECT_NE(r->info.parameters.Find("POINT", "USED"), nullptr);
}

TEST(C3dBadInput, ParameterClaimingMoreDataThanItsRecordIsSkipped) {
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    Bytes b = LoadSample(sample.file);
    ASSERT_FALSE(b.empty());
    const auto labels = Locate(b, "POINT", "LABELS");
    ASSERT_TRUE(labels);
    ASSERT_EQ(b[labels->dims], 2);
    b[labels->dims + 1] = 0xFF;  // a "negative" dimension reads as 255
    b[labels->dims + 2] = 0xFF;
    auto r = Read(b);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_TRUE(HasWarning(r->info,
                           "parameter 'LABELS' at byte " + std::to_string(labels->record) +
                               " declares more data than its record holds; skipped"))
        << Warnings(r->info);
    ASSERT_FALSE(r->session.labels.empty());
    EXPECT_EQ(r->session.labels[0], "M001");
    EXPECT_EQ(r->info.frame_count, Read(LoadSample(sample.file))->info.frame_count);
  }
}

TEST(C3dBadInput, TooManyDimensionsIsSkipped) {
  Bytes b = LoadSample("naturalpoint_Facial-Sing.c3d");
  ASSERT_FALSE(b.empty());
  const auto labels = Locate(b, "POINT", "LABELS");
  ASSERT_TRUE(labels);
  for (uint8_t dims : {uint8_t(8), uint8_t(0x80), uint8_t(0xFF)}) {
    b[labels->dims] = dims;
    auto r = Read(b);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_TRUE(HasWarning(r->info,
                           "parameter 'LABELS' at byte " + std::to_string(labels->record) + " has " +
                               std::to_string(dims) + " dimensions that do not fit; skipped"))
        << Warnings(r->info);
    EXPECT_EQ(r->info.frame_count, 3000);
  }
}

// Vicon writes empty arrays with a zero last dimension, e.g. FORCE_PLATFORM:CORNERS (3, 4, 0). A
// zero anywhere makes the array empty, however large the dimensions before it.
TEST(C3dBadInput, ZeroDimensionMakesAnEmptyParameter) {
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    Bytes b = LoadSample(sample.file);
    ASSERT_FALSE(b.empty());
    const auto labels = Locate(b, "POINT", "LABELS");
    ASSERT_TRUE(labels);
    b[labels->dims + 1] = 0xFF;
    b[labels->dims + 2] = 0;
    auto r = Read(b);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    const C3dParameter* p = r->info.parameters.Find("POINT", "LABELS");
    ASSERT_NE(p, nullptr) << Warnings(r->info);
    EXPECT_EQ(p->dimensions, (std::vector<int>{255, 0}));
    EXPECT_TRUE(p->data.empty());
    EXPECT_TRUE(p->Strings().empty());
    EXPECT_TRUE(HasWarning(r->info, "POINT:LABELS names 0 of")) << Warnings(r->info);
    ASSERT_FALSE(r->session.labels.empty());
    EXPECT_EQ(r->session.labels[0], "M001");
  }
}

TEST(C3dBadInput, ZeroDimensionCountIsAScalar) {
  Bytes b = LoadSample("amass_Eb015pr.c3d");
  ASSERT_FALSE(b.empty());
  const auto labels = Locate(b, "POINT", "LABELS");
  ASSERT_TRUE(labels);
  // (4, 48) becomes a 0-dimensional character parameter: its dimension bytes are now data.
  b[labels->dims] = 0;
  auto r = Read(b);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const C3dParameter* p = r->info.parameters.Find("POINT", "LABELS");
  ASSERT_NE(p, nullptr);
  EXPECT_TRUE(p->dimensions.empty());
  EXPECT_EQ(p->data.size(), 1u);
  EXPECT_EQ(r->info.frame_count, 450);
}

TEST(C3dBadInput, MaximalPointUsedReadsNoFrames) {
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    Bytes b = LoadSample(sample.file);
    ASSERT_FALSE(b.empty());
    const auto used = Locate(b, "POINT", "USED");
    ASSERT_TRUE(used);
    PutWord(b, used->data, 0xFFFF, sample.processor);  // int16 -1, a count of 65535
    auto r = Read(b);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ExpectWellFormed(r, "bad.c3d", b.size());
    EXPECT_EQ(r->info.points_used, 65535);
    // A frame of 65535 points takes 0.5 or 1 MiB: at most one fits in these files.
    EXPECT_EQ(r->info.frame_count, int64_t((b.size() - r->info.data_offset) / r->info.frame_bytes));
    EXPECT_LE(r->info.frame_count, 1);
    EXPECT_TRUE(HasWarning(r->info, "complete frames present")) << Warnings(r->info);
  }
}

// A float POINT:USED can claim more points than any C3D count holds; once it sized the label
// table (2^31 labels) and, past INT_MAX, turned negative.
TEST(C3dBadInput, PointUsedBeyondAnyCountIsAnError) {
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    const Bytes intact = LoadSample(sample.file);
    ASSERT_FALSE(intact.empty());
    const auto used = Locate(intact, "POINT", "USED");
    ASSERT_TRUE(used);
    for (float count : {65536.0f, 2147483648.0f, 3e9f, 4294967040.0f}) {
      SCOPED_TRACE(count);
      Bytes b = intact;
      ASSERT_NO_FATAL_FAILURE(RetypeAsFloat(b, *used, count, sample.processor));
      ExpectErrorAt(
          Read(b),
          "bad.c3d",
          used->record,
          "POINT:USED is " + std::to_string(uint32_t(count)) + ", more points than a C3D count word holds");
    }
  }
}

TEST(C3dBadInput, MaximalAnalogUsedReadsNoFrames) {
  Bytes b = LoadSample("amass_Eb015si.c3d");
  ASSERT_FALSE(b.empty());
  const auto used = Locate(b, "ANALOG", "USED");
  ASSERT_TRUE(used);
  PutWord(b, used->data, 0xFFFF, C3dProcessor::kMips);
  auto r = Read(b);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectWellFormed(r, "bad.c3d", b.size());
  EXPECT_EQ(r->info.analog_channels, 65535);
  EXPECT_EQ(r->info.frame_count, 0);
  EXPECT_TRUE(r->session.analog.raw.empty());
}

// Past INT_MAX, ANALOG:USED became a negative channel count, which wrapped the frame size and
// threw from the channel table's resize.
TEST(C3dBadInput, AnalogUsedBeyondAnyCountIsAnError) {
  const Bytes intact = LoadSample("amass_Eb015pr.c3d");
  ASSERT_FALSE(intact.empty());
  const auto used = Locate(intact, "ANALOG", "USED");
  ASSERT_TRUE(used);
  for (float count : {65536.0f, 3e9f}) {
    Bytes b = intact;
    ASSERT_NO_FATAL_FAILURE(RetypeAsFloat(b, *used, count, C3dProcessor::kIntel));
    ExpectErrorAt(
        Read(b),
        "bad.c3d",
        used->record,
        "ANALOG:USED is " + std::to_string(uint32_t(count)) + ", more channels than a C3D count word holds");
  }
}

// EVENT:USED once sized the event list by itself: a float 3e9 meant 3e9 events.
TEST(C3dBadInput, EventUsedBeyondItsListsIsCapped) {
  const Bytes intact = LoadSample("motionanalysis_cortex_Walk1.c3d");
  ASSERT_FALSE(intact.empty());
  auto whole = Read(intact);
  ASSERT_TRUE(whole.ok()) << whole.status().ToString();
  ASSERT_EQ(whole->session.events.size(), 8u);
  const auto used = Locate(intact, "EVENT", "USED");
  ASSERT_TRUE(used);
  ASSERT_EQ(int8_t(intact[used->type]), 2);

  Bytes b = intact;
  PutWord(b, used->data, 0xFFFF, C3dProcessor::kIntel);
  auto r = Read(b);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->session.events.size(), 8u);
  EXPECT_TRUE(HasWarning(r->info, "EVENT:USED is 65535 but the EVENT group describes 8 events"))
      << Warnings(r->info);

  b = intact;
  ASSERT_NO_FATAL_FAILURE(RetypeAsFloat(b, *used, 3e9f, C3dProcessor::kIntel));
  r = Read(b);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(HasWarning(r->info, "EVENT:USED is 3000000000 but the EVENT group describes 8"))
      << Warnings(r->info);
  ASSERT_EQ(r->session.events.size(), 8u);
  EXPECT_EQ(r->session.events[7].context, whole->session.events[7].context);
  EXPECT_EQ(r->session.events[7].time_s, whole->session.events[7].time_s);
}

TEST(C3dBadInput, NonFinitePointScaleNamesItsByte) {
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    const Bytes intact = LoadSample(sample.file);
    ASSERT_FALSE(intact.empty());
    const auto scale = Locate(intact, "POINT", "SCALE");
    ASSERT_TRUE(scale);
    for (float value : {kNaN, kInf, -kInf}) {
      Bytes b = intact;
      PutFloat(b, scale->data, value, sample.processor);
      ExpectErrorAt(Read(b, "scale.c3d"), "scale.c3d", scale->record, "POINT:SCALE is not a finite number");
    }
    // Without the parameter the header's scale (word 7, byte 12) is used, and checked the same.
    Bytes b = intact;
    b[scale->record + 2 + 4] = 'X';  // SCALE -> SCALX
    PutFloat(b, HeaderWord(7), kNaN, sample.processor);
    ExpectErrorAt(Read(b, "scale.c3d"), "scale.c3d", 12, "POINT:SCALE is not a finite number");
  }
}

TEST(C3dBadInput, NonFiniteOrZeroPointRateFallsBackToTheHeader) {
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    const Bytes intact = LoadSample(sample.file);
    ASSERT_FALSE(intact.empty());
    auto whole = Read(intact);
    ASSERT_TRUE(whole.ok());
    const auto rate = Locate(intact, "POINT", "RATE");
    ASSERT_TRUE(rate);
    for (float value : {kNaN, kInf, 0.0f, -50.0f}) {
      SCOPED_TRACE(value);
      Bytes b = intact;
      PutFloat(b, rate->data, value, sample.processor);
      auto r = Read(b);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      EXPECT_EQ(r->session.point_rate_hz, double(whole->info.header.frame_rate));
      EXPECT_TRUE(HasWarning(r->info, "POINT:RATE is not positive; using the header frame rate"));
      EXPECT_EQ(r->info.frame_count, whole->info.frame_count);

      PutFloat(b, HeaderWord(11), value, sample.processor);
      r = Read(b);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      EXPECT_EQ(r->session.point_rate_hz, 0.0);
      EXPECT_TRUE(HasWarning(r->info, "neither POINT:RATE nor the header gives a positive frame rate"));
      EXPECT_EQ(r->info.frame_count, whole->info.frame_count);
      EXPECT_EQ(r->session.CaptureTimeNs(r->info.frame_count - 1), 0);
    }
  }
}

TEST(C3dBadInput, NonFiniteAnalogRateUsesTheHeaderSubframes) {
  const Bytes intact = LoadSample("amass_Eb015vr.c3d");
  ASSERT_FALSE(intact.empty());
  const auto rate = Locate(intact, "ANALOG", "RATE");
  ASSERT_TRUE(rate);
  for (float value : {kNaN, -kInf, 0.0f}) {
    Bytes b = intact;
    PutFloat(b, rate->data, value, C3dProcessor::kDec);
    auto r = Read(b);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_EQ(r->info.analog_samples_per_frame, 4);
    EXPECT_EQ(r->session.analog.rate_hz, 200.0);
    EXPECT_TRUE(HasWarning(r->info, "ANALOG:RATE is missing"));
    EXPECT_EQ(r->info.frame_count, 450);
  }
}

TEST(C3dBadInput, DataStartBeforeTheParametersIsAnError) {
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    const Bytes intact = LoadSample(sample.file);
    ASSERT_FALSE(intact.empty());
    for (uint16_t block : {uint16_t(1), uint16_t(intact[0])}) {
      Bytes b = intact;
      PutWord(b, HeaderWord(9), block, sample.processor);
      ExpectErrorAt(Read(b, "start.c3d"),
                    "start.c3d",
                    16,
                    "data section pointer (block " + std::to_string(block) +
                        ") does not lie after the parameter section (block 2)");
    }
    // With no header pointer, POINT:DATA_START is used, and the error names its record.
    const auto start = Locate(intact, "POINT", "DATA_START");
    ASSERT_TRUE(start);
    Bytes b = intact;
    PutWord(b, HeaderWord(9), 0, sample.processor);
    PutWord(b, start->data, 1, sample.processor);
    ExpectErrorAt(Read(b, "start.c3d"),
                  "start.c3d",
                  start->record,
                  "data section pointer (block 1) does not lie after the parameter section");
  }
}

TEST(C3dBadInput, DataStartPastEndOfFileReadsNoFrames) {
  Bytes b = LoadSample("amass_Eb015si.c3d");
  ASSERT_FALSE(b.empty());
  PutWord(b, HeaderWord(9), 0xFFFF, C3dProcessor::kMips);
  auto r = Read(b);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->info.data_offset, uint64_t(0xFFFE) * 512);
  EXPECT_EQ(r->info.frame_count, 0);
  EXPECT_TRUE(HasWarning(r->info, "450 frames declared, 0 complete frames present"));
}

TEST(C3dBadInput, AllOnesBufferIsNotC3d) {
  for (size_t n : {size_t(512), size_t(513), size_t(4096), size_t(70000)}) {
    const Bytes ones(n, 0xFF);
    ExpectErrorAt(Read(ones, "ones.c3d"), "ones.c3d", 1, "key byte is 0xFF, not 0x50");
  }
  // With a valid key byte and processor the rest still reads as 0xFF everywhere.
  Bytes ones(8192, 0xFF);
  ones[0] = 2;
  ones[1] = 0x50;
  ones[512 + 3] = 84;
  auto r = Read(ones, "ones.c3d");
  ExpectWellFormed(r, "ones.c3d", ones.size());
}

TEST(C3dBadInput, RandomGarbageNeverCrashes) {
  std::mt19937 rng(20240613);
  for (int i = 0; i < 400; ++i) {
    SCOPED_TRACE(i);
    Bytes b(std::uniform_int_distribution<size_t>(0, 6000)(rng));
    for (auto& byte : b) byte = uint8_t(rng());
    // Half the buffers get past the first checks, to reach the parameter and frame parsing.
    if (i % 2 == 0 && b.size() >= 1024) {
      b[0] = 2;
      b[1] = 0x50;
      b[512 + 3] = uint8_t(84 + rng() % 3);
    }
    ExpectWellFormed(Read(b, "garbage.c3d"), "garbage.c3d", b.size());
  }
}

TEST(C3dBadInput, RandomlyDamagedParametersNeverCrash) {
  std::mt19937 rng(7);
  for (const Sample& sample : Samples()) {
    SCOPED_TRACE(sample.file);
    const Bytes intact = LoadSample(sample.file);
    ASSERT_FALSE(intact.empty());
    auto whole = Read(intact);
    ASSERT_TRUE(whole.ok());
    // The header and parameter section, where damage changes the layout rather than a value.
    std::uniform_int_distribution<size_t> where(0, size_t(whole->info.data_offset) - 1);
    for (int i = 0; i < 100; ++i) {
      SCOPED_TRACE(i);
      Bytes b = intact;
      const int flips = 1 + int(rng() % 16);
      for (int k = 0; k < flips; ++k) b[where(rng)] = uint8_t(rng());
      ExpectWellFormed(Read(b, "damaged.c3d"), "damaged.c3d", b.size());
    }
  }
}

}  // namespace
}  // namespace mimic::capture
