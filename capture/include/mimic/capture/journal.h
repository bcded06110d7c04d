// A crash-safe, append-only journal of timestamped records: the live recorder's storage
// (`mimic live --record`). One journal keeps the raw network stream exactly as received (each
// datagram with its arrival time), another the labeled result; `mimic recover` rebuilds takes from
// them after a kill -9 or power loss at any moment.
//
// Durability: appended records are buffered, written when the buffer fills and fdatasync'ed once
// the oldest unsynced record is `sync_interval_s` old, checked (steady clock) at every Append and
// FlushIfDue. So while either keeps being called, a crash loses at most the last interval. The
// header is synced, and the file's directory entry with it, before Create returns.
//
// File format, little-endian:
//   header:  "MIMICJNL", u32 version (1), u64 journal id (random), u32 kind length K (1..64),
//            u32 metadata length M (<= 16 MiB), K bytes kind, M bytes metadata, u32 CRC-32C of
//            all the header bytes before it.
//   records: u32 sync word 0x1DC0A5E7, u32 payload length L (<= 16 MiB), u32 type, i64 time_ns,
//            u32 CRC-32C of the payload, u32 CRC-32C of the 20 bytes from length to the payload
//            CRC; then L bytes payload. No padding, no index.
// Both record checksums start from CRC-32C(journal id), so bytes that merely look like a record (a
// journal, or one of its records, carried inside a payload) never pass for one. The header CRC
// lets the reader reject a false sync word without reading the payload its length claims, which
// keeps scanning past damage linear in the damage.
//
// Damage: a record that is cut off, fails its checksum or has an impossible length does not stop
// the reader. It scans on for the next sync word that starts a valid record and warns naming the
// byte offsets skipped; damage with no valid record after it is a torn tail, and the journal ends
// there with a warning. Resynchronising rather than failing is the choice that recovers the most:
// after a power loss the unsynced tail can hold written pages after unwritten ones (writeback is
// not in append order), so damage followed by good records is often a crash, not corruption; and
// when it is corruption, each record after it is checksummed on its own and loses nothing by being
// kept. Only the header, synced before any record exists, is all or nothing.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::capture {

// Format limits: a corrupted length can never make the reader allocate more than these.
inline constexpr size_t kJournalMaxKindBytes = 64;
inline constexpr size_t kJournalMaxMetadataBytes = size_t(16) << 20;
inline constexpr size_t kJournalMaxPayloadBytes = size_t(16) << 20;
inline constexpr size_t kJournalRecordHeaderBytes = 28;

// CRC-32C (Castagnoli), continuing from `crc`: Crc32c(b, Crc32c(a)) == Crc32c(a then b).
uint32_t Crc32c(std::span<const uint8_t> bytes, uint32_t crc = 0);

struct JournalOptions {
  // Longest time (s, 0..3600) an appended record stays unsynced while Append or FlushIfDue keep
  // being called; 0 syncs at every Append.
  double sync_interval_s = 0.25;
  // Bytes of records buffered before they are written (not necessarily synced). A record larger
  // than this is written straight through.
  size_t buffer_bytes = size_t(1) << 20;
  // Replace an existing file at the path; otherwise Create refuses.
  bool overwrite = false;

  Status Validate() const;
};

struct JournalRecord {
  uint32_t type = 0;  // the caller's meaning (which port, which message)
  int64_t time_ns = 0;
  std::vector<uint8_t> payload;
};

// Appends records to a new journal. Not thread-safe: one thread (the recorder's) owns it. Append
// does not allocate once Create has sized the buffer. After the first I/O error every call returns
// that error (naming the file and the OS error): the recorder stops loudly, and nothing appended
// afterwards is silently dropped; the file keeps what was written, for `mimic recover`.
class JournalWriter {
 public:
  // `kind` is a short tag ("natnet-raw", "labeled"); `metadata` an opaque blob (say JSON: labels,
  // rate) stored once in the header.
  static Result<JournalWriter> Create(const std::filesystem::path& path,
                                      std::string_view kind,
                                      std::span<const uint8_t> metadata,
                                      const JournalOptions& options = {});
  JournalWriter(JournalWriter&&) noexcept;
  // No assignment: replacing an open writer would close its journal behind the caller's back.
  JournalWriter& operator=(JournalWriter&&) = delete;
  // Closes if Close() was not called; its error is then lost, so call Close().
  ~JournalWriter();

  // `payload` holds at most kJournalMaxPayloadBytes. Syncs when the oldest unsynced record is due.
  Status Append(uint32_t type, int64_t time_ns, std::span<const uint8_t> payload);
  // Syncs if the oldest unsynced record is due: call it every ~0.1 s while the stream pauses.
  Status FlushIfDue();
  // Writes the buffer and fdatasyncs now.
  Status Flush();
  // Flush, then close the file. Idempotent: later calls return the first call's result.
  Status Close();

  int64_t records_appended() const { return records_appended_; }
  // Records that a power loss now would keep.
  int64_t records_durable() const { return records_durable_; }
  // File bytes (header included) that a power loss now would keep.
  uint64_t bytes_durable() const { return bytes_durable_; }
  // The error that stopped the writer, or Ok.
  const Status& error() const { return error_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  using Clock = std::chrono::steady_clock;

  JournalWriter() = default;
  Status CheckWritable() const;
  Status SyncIfDue(Clock::time_point now);
  Status WriteAt(uint64_t offset, std::span<const uint8_t> bytes);
  Status WriteBuffer();
  // Records the first I/O error; every later call returns it.
  Status Fail(Status status);

  // The open file; a moved-from writer holds none.
  struct Fd {
    int value = -1;
    Fd() = default;
    Fd(Fd&& o) noexcept : value(std::exchange(o.value, -1)) {}
    Fd& operator=(Fd&&) = delete;
  };
  Fd fd_;
  std::filesystem::path path_;
  JournalOptions options_;
  uint32_t record_seed_ = 0;     // CRC-32C of the journal id
  std::vector<uint8_t> buffer_;  // sized once to options_.buffer_bytes
  size_t buffered_ = 0;          // bytes of buffer_ in use
  uint64_t bytes_written_ = 0;   // end of the data handed to the OS
  uint64_t bytes_durable_ = 0;
  int64_t records_appended_ = 0;
  int64_t records_durable_ = 0;
  Clock::time_point sync_due_{};  // when the oldest unsynced record must be durable
  Status error_;
};

class ByteSource;

// Reads a journal record by record with bounded memory. Works on a journal still being written:
// it sees the bytes present at Open (whatever is cut off there reads as a torn tail). Not
// thread-safe.
class JournalReader {
 public:
  // A missing or unreadable file, or a header that is cut off or damaged, is an error naming the
  // file: a journal whose header never became durable holds no records either.
  static Result<JournalReader> Open(const std::filesystem::path& path);
  // Reads `bytes`, which must outlive the reader; messages call them `name`. For tests and fuzzers.
  static Result<JournalReader> OpenBytes(std::span<const uint8_t> bytes, std::string name);
  JournalReader(JournalReader&&) noexcept;
  JournalReader& operator=(JournalReader&&) noexcept;
  ~JournalReader();

  const std::string& kind() const { return kind_; }
  std::span<const uint8_t> metadata() const { return metadata_; }

  // Reads the next valid record into `out`, reusing out->payload's storage; false at the end.
  // Damage is skipped with a warning (see the top of this file); only a failing read is an error.
  Result<bool> Next(JournalRecord* out);
  // One line per damaged region skipped or torn tail, naming the file and byte offsets; capped,
  // with a summary line, for a file that is mostly garbage.
  const std::vector<std::string>& warnings() const { return warnings_; }
  // Bytes of damaged records and torn tail skipped so far.
  uint64_t bytes_skipped() const { return bytes_skipped_; }
  // Where the next record starts: just past the last one returned.
  uint64_t offset() const { return offset_; }

 private:
  JournalReader() = default;
  static Result<JournalReader> OpenSource(std::unique_ptr<ByteSource> source, std::string name);
  Result<bool> ReadRecordAt(uint64_t at, JournalRecord* out);
  Result<uint64_t> FindSyncWord(uint64_t from);
  void Warn(std::string warning);

  std::unique_ptr<ByteSource> source_;
  std::string name_;
  std::string kind_;
  std::vector<uint8_t> metadata_;
  uint32_t record_seed_ = 0;
  uint64_t size_ = 0;
  uint64_t offset_ = 0;
  uint64_t bytes_skipped_ = 0;
  size_t warnings_dropped_ = 0;
  std::vector<std::string> warnings_;
  // The window of the file searched for sync words past damage.
  std::vector<uint8_t> scan_;
  uint64_t scan_at_ = 0;
  size_t scan_size_ = 0;
};

}  // namespace mimic::capture
