// The cameras' own images on disk, so a session can be processed again later (a better
// calibration, other blob settings) and a real-camera session replayed, in CI too, through exactly
// the code a live run uses. RecordingCameraSource sits between the cameras and whatever reads them
// and records what passes; RecordedCameraSource plays a recording back as a camera source.
//
// Storage is a crash-safe journal (journal.h) of kind "camera-images". Its metadata is JSON:
// {"format": "mimic-camera-images", "version": 1, "every_n": N, "cameras": [{"id", "label",
// "width", "height", "frames_per_second", "pixel_format", "timestamp_end_of_frame"}, ...]}, the
// sources' cameras in set order. Each record (type 16; the session's journals use 0 and 1, time
// the set's exposure) is one whole set, little-endian: i64 number, i64 exposure_ns, u32 images;
// then per image u32 camera index, u32 width, u32 height, i64 sequence, i64 exposure_ns, u8 valid,
// and width x height bytes of 8-bit grey, row after row without padding. An image that is not
// valid, or whose size is not its camera's, is recorded as not valid, without size or pixels (the
// pipeline would have counted it missing anyway).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "mimic/capture/camera_source.h"
#include "mimic/capture/journal.h"
#include "mimic/core/status.h"

namespace mimic::capture {

inline constexpr const char* kCameraJournalKind = "camera-images";

struct CameraRecordingOptions {
  int every_n = 1;  // record every Nth set (1..1000), from the first: 4 x 640x480 at 120 Hz is 147 MB/s
  // Sets held between Next() and the writer, rounded up to a power of two (1..4096); a set that
  // finds the queue full is left out of the recording and counted. Each holds a whole set (1.2 MB
  // for 4 x 640x480).
  int queue_sets = 64;
  // False: no writer thread; the caller drains the queue with WriteQueued() (a recorder thread of
  // its own, or a test that wants the queue to fill).
  bool writer_thread = true;
  JournalOptions journal;

  Status Validate() const;
};

struct CameraRecordingHealth {
  int64_t sets_recorded = 0;  // durable: a power loss now would keep them (see journal.sync_interval_s)
  int64_t sets_left_out = 0;  // found the queue full (the disk fell behind)
  uint64_t bytes = 0;         // of the file that are durable, header included
  std::string error;          // the write error that stopped the recording, naming the file; empty: none
};

// Passes every set of `source` on unchanged and copies every Nth into a bounded queue, which a
// writer thread drains into the journal, so recording never holds up capture: Next() neither waits
// for the disk nor allocates once the queue's slots have grown to the sets' size. A write error
// stops the recording for good (RecordingHealth().error names the file); the sets go on passing.
// Thread safety: Next(), WriteQueued() and Close() from one thread (the capture side);
// RecordingHealth() from any; Health() and cameras() as the wrapped source allows.
class RecordingCameraSource final : public CameraFrameSource {
 public:
  // Creates `path` (never overwriting; the folder is made if missing) and writes the cameras into
  // its header. An error names the file, also when a whole set of these cameras would not fit a
  // journal record.
  static Result<std::unique_ptr<RecordingCameraSource>> Create(std::unique_ptr<CameraFrameSource> source,
                                                               const std::filesystem::path& path,
                                                               const CameraRecordingOptions& options = {});
  ~RecordingCameraSource() override;  // Close(), its error lost: call Close()

  const std::vector<CameraInfo>& cameras() const override;
  Result<bool> Next(CameraFrameSet* out, int timeout_ms) override;
  CameraSourceHealth Health() const override;

  CameraRecordingHealth RecordingHealth() const;
  // Without the writer thread: writes what is queued now. Returns the recording's error, if any.
  Status WriteQueued();
  // Writes what is queued, syncs and closes the file; later sets pass unrecorded. Idempotent:
  // returns the recording's error, if any.
  Status Close();
  const std::filesystem::path& path() const;

 private:
  struct Impl;
  explicit RecordingCameraSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct RecordedCameraOptions {
  // Next() waits until each set is due, as live cameras deliver: the first at once, each later one
  // its recorded exposure step after the one before (a step backwards or over a minute, as damage
  // can leave, counts as none). Otherwise sets come as fast as they are asked for.
  bool real_time = false;
};

// Plays a recording back, set by set in recorded order, with the recorded numbers (so the sets
// left out while recording show as gaps), sequences and exposure times. A damaged or cut-off file
// plays up to the damage and on past it where the journal finds the next whole record; each
// damage is a warning naming the file and byte offsets, as is a record that is not a camera set
// of these cameras. Thread safety: Next() from one thread; cameras(), Health(), warnings() and
// finished() from any.
class RecordedCameraSource final : public CameraFrameSource {
 public:
  // A missing file, one that is not a journal or not a camera recording, or a damaged header is an
  // error naming the file.
  static Result<std::unique_ptr<RecordedCameraSource>> Open(const std::filesystem::path& path,
                                                            const RecordedCameraOptions& options = {});
  // Plays `bytes`, which must outlive the source; messages call them `name`. For tests and fuzzers.
  static Result<std::unique_ptr<RecordedCameraSource>> OpenBytes(std::span<const uint8_t> bytes,
                                                                 std::string name,
                                                                 const RecordedCameraOptions& options = {});
  ~RecordedCameraSource() override;

  const std::vector<CameraInfo>& cameras() const override;
  // False on timeout (real time) and once the recording has played out; an error only when the
  // file cannot be read any more.
  Result<bool> Next(CameraFrameSet* out, int timeout_ms) override;
  CameraSourceHealth Health() const override;

  int every_n() const;
  std::vector<std::string> warnings() const;
  bool finished() const;  // every set has been delivered

 private:
  struct Impl;
  explicit RecordedCameraSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mimic::capture
