// Reads C3D files (c3d.org) from any of the processors that write them (Intel, DEC, SGI/MIPS), in
// integer or float storage, into a Session. The reader follows the format as real systems write
// it, not only as the specification describes it: it follows every pointer rather than reading
// sequentially, treats counts as unsigned, prefers parameters over the header and never trusts a
// count beyond what the file holds. A file cut short yields its complete frames and a warning.
//
// Errors name the file and the byte offset at fault. Nothing here throws.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/capture/c3d_parameters.h"
#include "mimic/core/session.h"
#include "mimic/core/status.h"

namespace mimic::capture {

enum class C3dProcessor : uint8_t { kIntel = 84, kDec = 85, kMips = 86 };
enum class C3dStorage : uint8_t { kInteger, kFloat };

const char* C3dProcessorName(C3dProcessor processor);

struct C3dHeaderEvent {
  float time_s = 0.0f;
  bool displayed = false;
  std::string label;  // four characters, as stored
};

// The 512-byte header block, decoded in the file's byte order. Frame numbers are raw words.
struct C3dHeader {
  int parameter_block = 0;
  int point_count = 0;
  int analog_measurements_per_frame = 0;
  int first_frame = 0;
  int last_frame = 0;
  int max_interpolation_gap = 0;
  float scale_factor = 0.0f;
  int data_start_block = 0;
  int analog_samples_per_frame = 0;
  float frame_rate = 0.0f;
  int label_range_key = 0;  // word 148
  int event_label_key = 0;  // word 150; 0x3039 means 4-character event labels
  std::vector<C3dHeaderEvent> events;
};

// Everything the reader learned about the file's layout, for `mimic info` and for tools that
// write the file back.
struct C3dFileInfo {
  std::string source;  // the file name used in messages
  uint64_t file_size = 0;
  uint64_t base_offset = 0;  // leading zero bytes skipped before the header
  C3dProcessor processor = C3dProcessor::kIntel;
  C3dStorage storage = C3dStorage::kFloat;
  C3dHeader header;
  int parameter_block_count = 0;
  C3dParameters parameters;

  double point_scale = 0.0;  // POINT:SCALE as stored (negative for float storage)
  int points_used = 0;
  int analog_channels = 0;
  int analog_samples_per_frame = 0;
  std::string point_units;  // as stored; positions are converted to mm when the unit is known
  double unit_to_mm = 1.0;
  bool analog_unsigned = false;  // ANALOG:FORMAT is UNSIGNED
  uint64_t data_offset = 0;      // byte offset of frame 0
  uint64_t frame_bytes = 0;
  int64_t declared_frames = 0;  // what the file claims
  int64_t frames_present = 0;   // complete frames actually in the file
  int64_t frame_count = 0;      // frames read: min(declared, present)
  std::vector<std::string> warnings;
};

struct C3dTake {
  Session session;
  C3dFileInfo info;
};

Result<C3dTake> ReadC3d(const std::filesystem::path& path);
Result<C3dTake> ReadC3dBytes(std::span<const uint8_t> bytes, std::string_view source_name);

class ByteSource;

// Frame-at-a-time access with bounded memory, for replaying sessions of any length.
// Not thread-safe; one reader per thread.
class C3dFrameReader {
 public:
  static Result<C3dFrameReader> Open(const std::filesystem::path& path);
  C3dFrameReader(C3dFrameReader&&) noexcept;
  C3dFrameReader& operator=(C3dFrameReader&&) noexcept;
  ~C3dFrameReader();

  const C3dFileInfo& info() const { return info_; }
  // The session's labels, rate, analog set-up and events; it holds no frames.
  const Session& layout() const { return layout_; }

  // Decodes stored frame `index` (0-based) into `frame`, reusing its storage. `analog_raw`, when
  // given, receives samples_per_frame x channels raw values.
  Status Read(int64_t index, LabeledFrame* frame, std::vector<float>* analog_raw = nullptr);

 private:
  C3dFrameReader() = default;
  std::unique_ptr<ByteSource> source_;
  C3dFileInfo info_;
  Session layout_;
  std::vector<uint8_t> buffer_;
  std::vector<float> analog_scratch_;
  int64_t buffer_first_frame_ = 0;
  int64_t buffer_frames_ = 0;
};

}  // namespace mimic::capture
