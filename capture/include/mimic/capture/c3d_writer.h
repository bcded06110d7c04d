// Writes C3D files in Intel float storage, which every reader opens.
//
// C3dStreamWriter is the recording path: frames are appended with bounded memory to
// `<path>.partial`, flushed every `flush_interval_s` of capture time with the header counts
// patched after the data is on disk, so a file cut off at any moment (kill -9, power loss) opens
// with every frame up to the last flush. Close() pads the file, writes events and renames it to
// `<path>`. WriteC3d writes a whole Session through the same code.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "mimic/capture/c3d_parameters.h"
#include "mimic/core/session.h"
#include "mimic/core/status.h"

namespace mimic::capture {

struct C3dWriteOptions {
  // |POINT:SCALE| (mm): the unit of the stored residual, which holds up to 255 of them. 0 takes
  // the largest coordinate / 32000, as the format advises; streams need it up front.
  double point_scale = 0.0;
  // Groups and parameters to carry over from a source file (FORCE_PLATFORM, SUBJECTS...). The
  // writer replaces whatever describes the data layout, labels, events and the writer itself.
  const C3dParameters* carry_parameters = nullptr;
  std::string software = "mimic";
  // Capture time between flushes (s). Each flush makes the frames so far durable.
  double flush_interval_s = 1.0;
  // fdatasync at every flush (survives power loss); off for offline conversion, which syncs once
  // at Close().
  bool sync_each_flush = true;
  // Refuse to replace an existing file at the final path.
  bool overwrite = false;
  // Spare parameter blocks kept for events added while recording.
  int reserve_parameter_blocks = 8;
  // Frames of missing data the stream writer inserts for a gap in frame numbers before it calls
  // the input broken (10 s at 120 fps).
  int64_t max_frame_gap = 1200;

  Status Validate() const;
};

Status WriteC3d(const std::filesystem::path& path,
                const Session& session,
                const C3dWriteOptions& options = {});

// Not thread-safe: one writer thread owns it (the recorder's).
class C3dStreamWriter {
 public:
  // `layout` gives labels, rate, first frame number, analog set-up and initial events; its frames
  // are not written.
  static Result<C3dStreamWriter> Create(const std::filesystem::path& path,
                                        const Session& layout,
                                        const C3dWriteOptions& options = {});
  C3dStreamWriter(C3dStreamWriter&&) noexcept;
  // No assignment: replacing an open writer would have to close its take behind the caller's back.
  C3dStreamWriter& operator=(C3dStreamWriter&&) = delete;
  // Closes if Close() was not called; errors then only reach the log-less void, so call Close().
  ~C3dStreamWriter();

  // Appends one frame. Frame numbers must increase; a gap is filled with missing samples so the
  // file's time base stays true. `analog_raw` holds samples_per_frame x channels values or is empty.
  Status Append(const LabeledFrame& frame, std::span<const float> analog_raw = {});
  // Appends the next frame in sequence, numbers implied.
  Status AppendMarkers(std::span<const MarkerPoint> markers, std::span<const float> analog_raw = {});
  void AddEvent(Event event);
  // Writes buffered frames, makes them durable (per options) and patches the header counts.
  Status Flush();
  // Final flush, events, padding, rename from .partial to the final path.
  Status Close();

  int64_t frames_written() const { return frames_; }
  int64_t frames_durable() const { return frames_durable_; }
  // The error that stopped recording, or Ok.
  const Status& error() const { return error_; }
  const std::filesystem::path& partial_path() const { return partial_path_; }

 private:
  C3dStreamWriter() = default;
  Status WriteAt(uint64_t offset, std::span<const uint8_t> bytes);
  Status WriteParameterSection();
  Status PatchCounts();
  Status Sync();
  // Records the first I/O error: after it the writer refuses frames and keeps the .partial.
  Status Fail(Status status);
  Status CheckWritable() const;
  Status CheckFrame(size_t markers, size_t analog_values) const;
  void EncodeMarkers(std::span<const MarkerPoint> markers);

  // The open .partial; a moved-from writer holds none, so its destructor does nothing.
  struct Fd {
    int value = -1;
    Fd() = default;
    Fd(Fd&& o) noexcept : value(std::exchange(o.value, -1)) {}
    Fd& operator=(Fd&&) = delete;
  };
  Fd fd_;
  std::filesystem::path path_;
  std::filesystem::path partial_path_;
  C3dWriteOptions options_;
  Session layout_;
  double scale_ = 0.1;
  uint64_t parameter_blocks_ = 0;  // including the spare ones
  uint64_t file_bytes_ = 0;        // end of the durable data
  int64_t frames_ = 0;
  int64_t frames_durable_ = 0;
  int64_t frames_per_flush_ = 120;
  int64_t next_frame_number_ = -1;
  std::vector<uint8_t> pending_;
  std::vector<uint8_t> missing_frame_;
  // Byte offsets, in the file, of the values patched at each flush.
  uint64_t frames_at_ = 0, long_frames_at_ = 0, trial_start_at_ = 0, trial_end_at_ = 0;
  bool sealed_ = false;
  Status error_;
};

}  // namespace mimic::capture
