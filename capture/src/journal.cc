#include "mimic/capture/journal.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <random>

#include "byte_source.h"
#include "durable_file.h"
#include "little_endian.h"

namespace mimic::capture {
namespace {

constexpr char kMagic[8] = {'M', 'I', 'M', 'I', 'C', 'J', 'N', 'L'};
constexpr uint32_t kVersion = 1;
constexpr size_t kFixedHeaderBytes = 28;  // magic, version, id, kind and metadata lengths
constexpr uint32_t kSyncWord = 0x1DC0A5E7;
constexpr size_t kScanBytes = 64 * 1024;
constexpr size_t kMaxWarnings = 64;

constexpr std::array<uint32_t, 256> MakeCrc32cTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;  // reflected 0x1EDC6F41
    table[i] = c;
  }
  return table;
}
constexpr std::array<uint32_t, 256> kCrc32cTable = MakeCrc32cTable();

// The checksum of a record header: length, type, time and payload checksum.
uint32_t HeaderCrc(uint32_t seed, const uint8_t* header) { return Crc32c({header + 4, 20}, seed); }

}  // namespace

uint32_t Crc32c(std::span<const uint8_t> bytes, uint32_t crc) {
  crc = ~crc;
  for (const uint8_t b : bytes) crc = kCrc32cTable[(crc ^ b) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

Status JournalOptions::Validate() const {
  // An hour bounds the interval well inside what the steady clock's nanoseconds can add.
  if (!(sync_interval_s >= 0.0 && sync_interval_s <= 3600.0)) {
    return InvalidArgument("journal sync_interval_s must be in 0..3600 s, not " +
                           std::to_string(sync_interval_s));
  }
  if (buffer_bytes < kJournalRecordHeaderBytes || buffer_bytes > (size_t(1) << 30)) {
    return InvalidArgument("journal buffer_bytes must be in " + std::to_string(kJournalRecordHeaderBytes) +
                           "..1 GiB, not " + std::to_string(buffer_bytes));
  }
  return Status::Ok();
}

Result<JournalWriter> JournalWriter::Create(const std::filesystem::path& path,
                                            std::string_view kind,
                                            std::span<const uint8_t> metadata,
                                            const JournalOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (kind.empty() || kind.size() > kJournalMaxKindBytes) {
    return InvalidArgument(path.string() + ": journal kind must have 1.." +
                           std::to_string(kJournalMaxKindBytes) + " bytes, not " +
                           std::to_string(kind.size()));
  }
  if (metadata.size() > kJournalMaxMetadataBytes) {
    return InvalidArgument(path.string() + ": journal metadata has " + std::to_string(metadata.size()) +
                           " bytes, more than the " + std::to_string(kJournalMaxMetadataBytes) + " allowed");
  }

  JournalWriter w;
  w.path_ = path;
  w.options_ = options;
  std::random_device random;
  const uint64_t id = uint64_t(random()) << 32 | random();
  uint8_t id_bytes[8];
  StoreLittleEndian<uint64_t>(id_bytes, id);
  w.record_seed_ = Crc32c(id_bytes);

  std::vector<uint8_t> header(kFixedHeaderBytes + kind.size() + metadata.size() + 4);
  std::memcpy(header.data(), kMagic, 8);
  StoreLittleEndian<uint32_t>(&header[8], kVersion);
  StoreLittleEndian<uint64_t>(&header[12], id);
  StoreLittleEndian<uint32_t>(&header[20], uint32_t(kind.size()));
  StoreLittleEndian<uint32_t>(&header[24], uint32_t(metadata.size()));
  std::memcpy(&header[kFixedHeaderBytes], kind.data(), kind.size());
  if (!metadata.empty()) {
    std::memcpy(&header[kFixedHeaderBytes + kind.size()], metadata.data(), metadata.size());
  }
  const size_t crc_at = header.size() - 4;
  StoreLittleEndian<uint32_t>(&header[crc_at], Crc32c({header.data(), crc_at}));

  // O_EXCL: an existing journal may be a recording that never closed; it must be recovered, not
  // replaced.
  const int flags = O_WRONLY | O_CREAT | O_CLOEXEC | (options.overwrite ? O_TRUNC : O_EXCL);
  w.fd_.value = ::open(path.c_str(), flags, 0644);
  if (w.fd_.value < 0) {
    if (errno == EEXIST) {
      return FailedPrecondition(path.string() + ": exists; mimic never overwrites a journal");
    }
    return IoError(Errno("cannot create", path));
  }
  struct stat st {};
  if (::fstat(w.fd_.value, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(std::exchange(w.fd_.value, -1));
    return IoError(path.string() + ": not a regular file");
  }
  Status started = w.WriteAt(0, header);
  if (started.ok() && ::fdatasync(w.fd_.value) != 0) started = IoError(Errno("fdatasync failed", path));
  if (started.ok()) started = SyncDirectory(path);
  if (!started.ok()) {
    // Nothing is recorded yet: leave no half-made journal behind.
    ::close(std::exchange(w.fd_.value, -1));
    std::error_code ec;
    std::filesystem::remove(path, ec);
    return started;
  }
  w.bytes_written_ = w.bytes_durable_ = header.size();
  w.buffer_.resize(options.buffer_bytes);
  return w;
}

JournalWriter::JournalWriter(JournalWriter&&) noexcept = default;

JournalWriter::~JournalWriter() {
  if (fd_.value >= 0) (void)Close();
}

Status JournalWriter::Fail(Status status) {
  if (error_.ok()) error_ = status;
  return status;
}

Status JournalWriter::CheckWritable() const {
  if (!error_.ok()) return error_;
  if (fd_.value < 0) return FailedPrecondition(path_.string() + ": journal is closed");
  return Status::Ok();
}

Status JournalWriter::WriteAt(uint64_t offset, std::span<const uint8_t> bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::pwrite(fd_.value, bytes.data() + done, bytes.size() - done, off_t(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return IoError(Errno("write failed at byte " + std::to_string(offset + done), path_));
    done += size_t(n);
  }
  return Status::Ok();
}

Status JournalWriter::WriteBuffer() {
  if (buffered_ == 0) return Status::Ok();
  MIMIC_RETURN_IF_ERROR(Fail(WriteAt(bytes_written_, {buffer_.data(), buffered_})));
  bytes_written_ += buffered_;
  buffered_ = 0;
  return Status::Ok();
}

Status JournalWriter::Append(uint32_t type, int64_t time_ns, std::span<const uint8_t> payload) {
  MIMIC_RETURN_IF_ERROR(CheckWritable());
  if (payload.size() > kJournalMaxPayloadBytes) {
    return InvalidArgument(path_.string() + ": record of " + std::to_string(payload.size()) +
                           " bytes; a journal record holds at most " +
                           std::to_string(kJournalMaxPayloadBytes));
  }
  uint8_t header[kJournalRecordHeaderBytes];
  StoreLittleEndian<uint32_t>(header, kSyncWord);
  StoreLittleEndian<uint32_t>(header + 4, uint32_t(payload.size()));
  StoreLittleEndian<uint32_t>(header + 8, type);
  StoreLittleEndian<uint64_t>(header + 12, uint64_t(time_ns));
  StoreLittleEndian<uint32_t>(header + 20, Crc32c(payload, record_seed_));
  StoreLittleEndian<uint32_t>(header + 24, HeaderCrc(record_seed_, header));

  const size_t record_bytes = sizeof(header) + payload.size();
  if (buffered_ + record_bytes > buffer_.size()) MIMIC_RETURN_IF_ERROR(WriteBuffer());
  if (record_bytes > buffer_.size()) {
    MIMIC_RETURN_IF_ERROR(Fail(WriteAt(bytes_written_, header)));
    MIMIC_RETURN_IF_ERROR(Fail(WriteAt(bytes_written_ + sizeof(header), payload)));
    bytes_written_ += record_bytes;
  } else {
    std::memcpy(buffer_.data() + buffered_, header, sizeof(header));
    if (!payload.empty()) {
      std::memcpy(buffer_.data() + buffered_ + sizeof(header), payload.data(), payload.size());
    }
    buffered_ += record_bytes;
  }
  const Clock::time_point now = Clock::now();
  if (records_appended_ == records_durable_) {
    sync_due_ = now + std::chrono::duration_cast<Clock::duration>(
                          std::chrono::duration<double>(options_.sync_interval_s));
  }
  ++records_appended_;
  return SyncIfDue(now);
}

Status JournalWriter::SyncIfDue(Clock::time_point now) {
  if (records_appended_ > records_durable_ && now >= sync_due_) return Flush();
  return Status::Ok();
}

Status JournalWriter::FlushIfDue() {
  MIMIC_RETURN_IF_ERROR(CheckWritable());
  return SyncIfDue(Clock::now());
}

Status JournalWriter::Flush() {
  MIMIC_RETURN_IF_ERROR(CheckWritable());
  if (records_appended_ == records_durable_) return Status::Ok();
  MIMIC_RETURN_IF_ERROR(WriteBuffer());
  // After a failed fdatasync the kernel may have dropped the dirty pages: nothing is known durable
  // any more, so the error sticks (and the file keeps whatever did reach the disk).
  if (::fdatasync(fd_.value) != 0) return Fail(IoError(Errno("fdatasync failed", path_)));
  records_durable_ = records_appended_;
  bytes_durable_ = bytes_written_;
  return Status::Ok();
}

Status JournalWriter::Close() {
  if (fd_.value < 0) return error_;
  const Status flushed = Flush();
  if (::close(std::exchange(fd_.value, -1)) != 0 && flushed.ok()) {
    return Fail(IoError(Errno("close failed", path_)));
  }
  return flushed;
}

Result<JournalReader> JournalReader::Open(const std::filesystem::path& path) {
  auto source = OpenFileSource(path);
  if (!source.ok()) return source.status();
  return OpenSource(std::move(source.value()), path.string());
}

Result<JournalReader> JournalReader::OpenBytes(std::span<const uint8_t> bytes, std::string name) {
  return OpenSource(MemorySource(bytes, name), name);
}

Result<JournalReader> JournalReader::OpenSource(std::unique_ptr<ByteSource> source, std::string name) {
  JournalReader r;
  r.size_ = source->size();
  r.name_ = std::move(name);
  if (r.size_ < kFixedHeaderBytes + 4) {
    return DataLoss(r.name_ + ": journal header cut off: the file has " + std::to_string(r.size_) +
                    " bytes, a header at least " + std::to_string(kFixedHeaderBytes + 4));
  }
  uint8_t fixed[kFixedHeaderBytes];
  MIMIC_RETURN_IF_ERROR(source->ReadAt(0, fixed));
  if (std::memcmp(fixed, kMagic, 8) != 0) return DataLoss(r.name_ + ": byte 0: not a mimic journal");
  const uint32_t version = LoadLittleEndian<uint32_t>(fixed + 8);
  if (version != kVersion) {
    return Unsupported(r.name_ + ": byte 8: journal format version " + std::to_string(version) +
                       "; this build reads version " + std::to_string(kVersion));
  }
  const uint32_t kind_bytes = LoadLittleEndian<uint32_t>(fixed + 20);
  const uint32_t metadata_bytes = LoadLittleEndian<uint32_t>(fixed + 24);
  if (kind_bytes == 0 || kind_bytes > kJournalMaxKindBytes) {
    return DataLoss(r.name_ + ": byte 20: kind length " + std::to_string(kind_bytes) + " is not in 1.." +
                    std::to_string(kJournalMaxKindBytes));
  }
  if (metadata_bytes > kJournalMaxMetadataBytes) {
    return DataLoss(r.name_ + ": byte 24: metadata length " + std::to_string(metadata_bytes) +
                    " is over the limit of " + std::to_string(kJournalMaxMetadataBytes));
  }
  const uint64_t header_bytes = kFixedHeaderBytes + uint64_t(kind_bytes) + metadata_bytes + 4;
  if (r.size_ < header_bytes) {
    return DataLoss(r.name_ + ": journal header cut off: the file has " + std::to_string(r.size_) +
                    " bytes, the header " + std::to_string(header_bytes));
  }
  std::vector<uint8_t> header(header_bytes);
  MIMIC_RETURN_IF_ERROR(source->ReadAt(0, header));
  const size_t crc_at = header.size() - 4;
  if (Crc32c({header.data(), crc_at}) != LoadLittleEndian<uint32_t>(&header[crc_at])) {
    return DataLoss(r.name_ + ": byte " + std::to_string(crc_at) + ": journal header checksum mismatch");
  }
  r.kind_.assign(reinterpret_cast<const char*>(&header[kFixedHeaderBytes]), kind_bytes);
  r.metadata_.assign(header.begin() + long(kFixedHeaderBytes + kind_bytes), header.begin() + long(crc_at));
  r.record_seed_ = Crc32c({fixed + 12, 8});
  r.offset_ = header_bytes;
  r.source_ = std::move(source);
  return r;
}

JournalReader::JournalReader(JournalReader&&) noexcept = default;
JournalReader& JournalReader::operator=(JournalReader&&) noexcept = default;
JournalReader::~JournalReader() = default;

void JournalReader::Warn(std::string warning) {
  if (warnings_.size() < kMaxWarnings) {
    warnings_.push_back(std::move(warning));
  } else {
    ++warnings_dropped_;
  }
}

Result<bool> JournalReader::ReadRecordAt(uint64_t at, JournalRecord* out) {
  if (size_ - at < kJournalRecordHeaderBytes) return false;
  uint8_t header[kJournalRecordHeaderBytes];
  MIMIC_RETURN_IF_ERROR(source_->ReadAt(at, header));
  if (LoadLittleEndian<uint32_t>(header) != kSyncWord ||
      HeaderCrc(record_seed_, header) != LoadLittleEndian<uint32_t>(header + 24))
    return false;
  const uint32_t length = LoadLittleEndian<uint32_t>(header + 4);
  if (length > kJournalMaxPayloadBytes || length > size_ - at - kJournalRecordHeaderBytes) return false;
  out->payload.resize(length);
  MIMIC_RETURN_IF_ERROR(source_->ReadAt(at + kJournalRecordHeaderBytes, out->payload));
  if (Crc32c(out->payload, record_seed_) != LoadLittleEndian<uint32_t>(header + 20)) return false;
  out->type = LoadLittleEndian<uint32_t>(header + 8);
  out->time_ns = int64_t(LoadLittleEndian<uint64_t>(header + 12));
  return true;
}

Result<uint64_t> JournalReader::FindSyncWord(uint64_t from) {
  uint8_t sync[4];
  StoreLittleEndian<uint32_t>(sync, kSyncWord);
  const std::string_view needle(reinterpret_cast<const char*>(sync), 4);
  while (size_ >= 4 && from <= size_ - 4) {
    // Candidates that fail come in runs: search the loaded window before reading another.
    if (from < scan_at_ || from + 4 > scan_at_ + scan_size_) {
      scan_at_ = from;
      scan_size_ = size_t(std::min<uint64_t>(kScanBytes, size_ - from));
      scan_.resize(kScanBytes);
      MIMIC_RETURN_IF_ERROR(source_->ReadAt(scan_at_, {scan_.data(), scan_size_}));
    }
    const std::string_view window(reinterpret_cast<const char*>(scan_.data()) + (from - scan_at_),
                                  size_t(scan_at_ + scan_size_ - from));
    const size_t hit = window.find(needle);
    if (hit != std::string_view::npos) return from + hit;
    from = scan_at_ + scan_size_ - 3;  // a sync word may straddle two windows
  }
  return size_;
}

Result<bool> JournalReader::Next(JournalRecord* out) {
  if (offset_ < size_) {
    auto here = ReadRecordAt(offset_, out);
    if (!here.ok()) return here.status();
    if (*here) {
      offset_ += kJournalRecordHeaderBytes + out->payload.size();
      return true;
    }
    const uint64_t damaged = offset_;
    for (uint64_t at = damaged + 1; at < size_; ++at) {
      auto found = FindSyncWord(at);
      if (!found.ok()) return found.status();
      at = *found;
      if (at >= size_) break;
      auto valid = ReadRecordAt(at, out);
      if (!valid.ok()) return valid.status();
      if (*valid) {
        Warn(name_ + ": byte " + std::to_string(damaged) + ": damaged record; skipped " +
             std::to_string(at - damaged) + " bytes to the next valid record at byte " + std::to_string(at));
        bytes_skipped_ += at - damaged;
        offset_ = at + kJournalRecordHeaderBytes + out->payload.size();
        return true;
      }
    }
    Warn(name_ + ": byte " + std::to_string(damaged) + ": torn tail: the last " +
         std::to_string(size_ - damaged) + " bytes hold no complete record (a write cut off by a crash)");
    bytes_skipped_ += size_ - damaged;
    offset_ = size_;
  }
  if (warnings_dropped_ > 0) {
    warnings_.push_back(name_ + ": " + std::to_string(warnings_dropped_) +
                        " more damaged regions not listed; " + std::to_string(bytes_skipped_) +
                        " bytes skipped in all");
    warnings_dropped_ = 0;
  }
  return false;
}

}  // namespace mimic::capture
