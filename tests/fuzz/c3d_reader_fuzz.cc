// libFuzzer entry for the C3D reader. Any bytes must give a consistent take or an error naming the
// source; anything else aborts so the fuzzer keeps the input. scripts/fuzz seeds it with the
// real sample files.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "mimic/capture/c3d_reader.h"

namespace {

constexpr const char* kName = "fuzz.c3d";

void Check(bool condition) {
  if (!condition) std::abort();
}

// What a caller does with a take: parameters by name, every value decoded, a frame copied out.
void UseTake(const mimic::capture::C3dTake& take, size_t size) {
  const mimic::capture::C3dFileInfo& info = take.info;
  const mimic::Session& session = take.session;
  Check(session.frame_count() == info.frame_count);
  Check(info.frame_count >= 0 && info.frame_count <= info.frames_present);
  Check(info.frame_bytes == 0 || uint64_t(info.frames_present) * info.frame_bytes <= size);
  Check(session.labels.size() == size_t(info.points_used));
  Check(session.analog.raw.size() == size_t(info.frame_count) * session.analog.SamplesPerFrameAllChannels());

  Check(mimic::capture::C3dProcessorName(info.processor) != nullptr);
  for (const auto& group : info.parameters.groups) {
    for (const auto& parameter : group.parameters) {
      Check(parameter.Numbers().size() * parameter.element_size() <= parameter.data.size());
      for (const auto& s : parameter.Strings()) Check(s.size() <= parameter.data.size());
      static_cast<void>(parameter.Count(1));
    }
  }
  static_cast<void>(info.parameters.ConcatenatedNumbers("ANALOG", "SCALE"));
  static_cast<void>(session.Validate());
  if (session.frame_count() == 0) return;

  const int64_t last = session.frame_count() - 1;
  const mimic::LabeledFrame frame = session.CopyFrame(last);
  Check(frame.markers.size() == session.marker_count());
  for (const auto& m : frame.markers) Check(!m.valid || m.position_mm.allFinite());
  static_cast<void>(session.CaptureTimeNs(last));
  const mimic::AnalogData& analog = session.analog;
  if (!analog.channels.empty()) {
    static_cast<void>(analog.Value(last, analog.samples_per_frame - 1, analog.channels.size() - 1));
  }
}

// Where one parameter record's fields lie in the input.
struct Record {
  size_t next;  // the next-offset word; the type byte follows it
  size_t end;   // the end of the record, as far as the input holds it
};

// The records of the parameter section, walked by their next-offsets as the reader does.
std::vector<Record> FindRecords(const uint8_t* data, size_t size, bool big_endian) {
  std::vector<Record> records;
  const size_t start = (size_t(data[0]) - 1) * 512;
  size_t pos = start + 4;
  while (pos + 2 <= size && records.size() < 10000) {
    const int name_length = std::abs(int(int8_t(data[pos])));
    if (name_length == 0 || data[pos + 1] == 0) break;
    const size_t next = pos + 2 + size_t(name_length);
    if (next + 2 > size) break;
    const size_t to_next =
        big_endian ? size_t(data[next] << 8 | data[next + 1]) : size_t(data[next] | data[next + 1] << 8);
    const size_t end = std::min(size, next + std::max<size_t>(to_next, 2));
    records.push_back({next, end});
    if (to_next < 2) break;
    pos = end;
  }
  return records;
}

void PutWord(uint8_t* p, uint16_t v, bool big_endian) {
  p[big_endian ? 1 : 0] = uint8_t(v & 0xFF);
  p[big_endian ? 0 : 1] = uint8_t(v >> 8);
}

// Intel and SGI order; DEC floats come out garbled, which is as good a test.
void PutFloat(uint8_t* p, float f, bool big_endian) {
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  PutWord(p + (big_endian ? 0 : 2), uint16_t(bits >> 16), big_endian);
  PutWord(p + (big_endian ? 2 : 0), uint16_t(bits & 0xFFFF), big_endian);
}

template <typename T, size_t N>
T Pick(std::minstd_rand& rng, const T (&values)[N]) {
  return values[rng() % N];
}

// Breaks one parameter record the way hostile files do: another type, dimension count, dimension,
// next-offset, or an edge value in its data. Byte-level mutation seldom lands on the few bytes that
// set a file's layout (a float POINT:USED of 3e9 needs a type byte and four data bytes at once).
bool MutateParameter(uint8_t* data, size_t size, std::minstd_rand& rng) {
  if (size < 1024 || data[0] < 2 || (size_t(data[0]) - 1) * 512 + 4 > size) return false;
  const uint8_t processor = data[(size_t(data[0]) - 1) * 512 + 3];
  const bool big_endian = processor == 86;
  const auto records = FindRecords(data, size, big_endian);
  if (records.empty()) return false;
  const Record r = records[rng() % records.size()];
  const size_t type = r.next + 2;
  const size_t dims = type + 1;
  const size_t values = dims + 1 + (dims < r.end ? data[dims] : 0);
  static constexpr uint8_t kTypes[] = {0xFF, 1, 2, 4, 0, 3};
  static constexpr uint8_t kCounts[] = {0, 1, 2, 7, 8, 0xFF};
  static constexpr uint8_t kDimensions[] = {0, 1, 2, 0x7F, 0xFF};
  static constexpr uint16_t kWords[] = {0, 1, 2, 0x7FFF, 0x8000, 0xFFFF};
  static constexpr float kFloats[] = {std::numeric_limits<float>::quiet_NaN(),
                                      std::numeric_limits<float>::infinity(),
                                      -1.0f,
                                      0.0f,
                                      1e-30f,
                                      65536.0f,
                                      2147483648.0f,
                                      3e9f,
                                      1e30f,
                                      -1e30f};
  switch (rng() % 6) {
    case 0:
      if (type >= r.end) return false;
      data[type] = Pick(rng, kTypes);
      return true;
    case 1:
      if (dims >= r.end) return false;
      data[dims] = Pick(rng, kCounts);
      return true;
    case 2:
      if (dims + 1 >= values || values > r.end) return false;
      data[dims + 1 + rng() % (values - dims - 1)] = Pick(rng, kDimensions);
      return true;
    case 3:
      if (values + 2 > r.end) return false;
      PutWord(data + values, Pick(rng, kWords), big_endian);
      return true;
    case 4:
      if (values + 4 > r.end) return false;
      PutFloat(data + values, Pick(rng, kFloats), big_endian);
      return true;
    default: PutWord(data + r.next, Pick(rng, kWords), big_endian); return true;
  }
}

}  // namespace

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

// Half the mutations are structure-aware (MutateParameter), the rest libFuzzer's own.
extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  std::minstd_rand rng(seed);
  if (rng() % 2 == 0 && MutateParameter(data, size, rng)) return size;
  return LLVMFuzzerMutate(data, size, max_size);
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto take = mimic::capture::ReadC3dBytes(std::span<const uint8_t>(data, size), kName);
  if (take.ok()) {
    UseTake(take.value(), size);
  } else {
    Check(take.status().message().starts_with(std::string(kName) + ": "));
  }
  return 0;
}
