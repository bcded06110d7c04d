// libFuzzer entry for the journal reader and, on the same bytes, the camera image recording that
// is stored in one. Any bytes must fail to open with an error naming the source, or read as records
// that, with the header and the bytes skipped, account for every input byte exactly; as a camera
// recording they must fail to open naming the source, or play to the end with every set shaped as
// its cameras are. Anything else aborts so the fuzzer keeps the input. Half the mutations re-seal
// the checksums afterwards, so mutated lengths and header fields get past the CRCs to the code
// behind them.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "mimic/capture/camera_recording.h"
#include "mimic/capture/journal.h"

namespace {

constexpr const char* kName = "fuzz.journal";
// The layout described in journal.h.
constexpr size_t kFixedHeaderBytes = 28;
constexpr uint32_t kSyncWord = 0x1DC0A5E7;

void Check(bool condition) {
  if (!condition) std::abort();
}

uint32_t GetU32(const uint8_t* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}
void PutU32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (8 * i));
}

// Recomputes the header checksum and those of every record whose sync word and length fit.
void Reseal(uint8_t* data, size_t size) {
  if (size < kFixedHeaderBytes + 4 || std::memcmp(data, "MIMICJNL", 8) != 0) return;
  const uint64_t crc_at = kFixedHeaderBytes + uint64_t(GetU32(data + 20)) + GetU32(data + 24);
  if (crc_at + 4 > size) return;
  PutU32(data + crc_at, mimic::capture::Crc32c({data, size_t(crc_at)}));
  const uint32_t seed = mimic::capture::Crc32c({data + 12, 8});
  size_t at = size_t(crc_at) + 4;
  while (at + mimic::capture::kJournalRecordHeaderBytes <= size) {
    uint8_t* record = data + at;
    const uint64_t length = GetU32(record + 4);
    if (GetU32(record) != kSyncWord || length > size - at - mimic::capture::kJournalRecordHeaderBytes) {
      ++at;
      continue;
    }
    uint8_t* payload = record + mimic::capture::kJournalRecordHeaderBytes;
    PutU32(record + 20, mimic::capture::Crc32c({payload, size_t(length)}, seed));
    PutU32(record + 24, mimic::capture::Crc32c({record + 4, 20}, seed));
    at += mimic::capture::kJournalRecordHeaderBytes + size_t(length);
  }
}

// `bytes` opened as a journal of `kind`.
void CheckCameraRecording(std::span<const uint8_t> bytes, const std::string& kind) {
  auto replay = mimic::capture::RecordedCameraSource::OpenBytes(bytes, kName);
  if (!replay.ok()) {
    Check(replay.status().message().starts_with(std::string(kName) + ": "));
    return;
  }
  Check(kind == mimic::capture::kCameraJournalKind);
  const std::vector<mimic::capture::CameraInfo>& cameras = (*replay)->cameras();
  Check(!cameras.empty());
  mimic::capture::CameraFrameSet set;
  int64_t sets = 0;
  while (true) {
    auto more = (*replay)->Next(&set, 0);
    Check(more.ok());
    if (!*more) break;
    ++sets;
    Check(set.images.size() == cameras.size());
    for (size_t c = 0; c < cameras.size(); ++c) {
      const mimic::capture::CameraImage& image = set.images[c];
      const int width = image.valid ? cameras[c].width : 0, height = image.valid ? cameras[c].height : 0;
      Check(image.width == width && image.height == height && image.stride == width);
      Check(image.pixels.size() == size_t(width) * size_t(height));
    }
  }
  Check((*replay)->finished() && (*replay)->Health().sets == sets);
  for (const std::string& warning : (*replay)->warnings())
    Check(warning.starts_with(std::string(kName) + ": "));
}

}  // namespace

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  size = LLVMFuzzerMutate(data, size, max_size);
  if (seed % 2 == 0) Reseal(data, size);
  return size;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto reader = mimic::capture::JournalReader::OpenBytes(std::span<const uint8_t>(data, size), kName);
  if (!reader.ok()) {
    Check(reader.status().message().starts_with(std::string(kName) + ": "));
    return 0;
  }
  Check(!reader->kind().empty() && reader->kind().size() <= mimic::capture::kJournalMaxKindBytes);
  const uint64_t header_bytes = reader->offset();
  Check(header_bytes <= size && reader->metadata().size() < header_bytes);
  uint64_t record_bytes = 0;
  mimic::capture::JournalRecord record;
  for (uint64_t previous = header_bytes;; previous = reader->offset()) {
    auto more = reader->Next(&record);
    Check(more.ok());  // reads stay within the input
    if (!*more) break;
    Check(record.payload.size() <= mimic::capture::kJournalMaxPayloadBytes);
    Check(reader->offset() > previous && reader->offset() <= size);
    record_bytes += mimic::capture::kJournalRecordHeaderBytes + record.payload.size();
  }
  Check(reader->offset() == size);
  Check(header_bytes + record_bytes + reader->bytes_skipped() == size);
  Check(reader->bytes_skipped() == 0 || !reader->warnings().empty());
  for (const std::string& warning : reader->warnings()) Check(warning.starts_with(std::string(kName) + ": "));
  auto again = reader->Next(&record);
  Check(again.ok() && !*again);
  CheckCameraRecording(std::span<const uint8_t>(data, size), reader->kind());
  return 0;
}
