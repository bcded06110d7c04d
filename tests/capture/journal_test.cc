// The recorder's journal: records round-trip bit-exact; durability follows the sync interval; a
// writer killed at a random moment leaves every record it reported durable; every truncation and
// every single-byte flip reads as the records that survive it, with a warning naming the byte; disk
// errors name the file and stop the writer for good.
#include "mimic/capture/journal.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "support/temp_dir.h"

namespace mimic::capture {
namespace {

using mimic::testing::TempDir;
using ::testing::HasSubstr;
using ::testing::StartsWith;
using Bytes = std::vector<uint8_t>;

std::span<const uint8_t> AsBytes(std::string_view s) {
  return {reinterpret_cast<const uint8_t*>(s.data()), s.size()};
}

// Record i of the test pattern: every tenth payload empty, the others 1..299 bytes.
uint32_t PatternType(int64_t i) { return uint32_t(i % 7); }
int64_t PatternTime(int64_t i) { return i * 1'000'000 - 3; }
Bytes PatternPayload(int64_t i) {
  Bytes p(i % 10 == 0 ? 0 : size_t((i * 37) % 299 + 1));
  for (size_t k = 0; k < p.size(); ++k) p[k] = uint8_t(i * 31 + int64_t(k) * 7);
  return p;
}

Status AppendPattern(JournalWriter* writer, int64_t i) {
  return writer->Append(PatternType(i), PatternTime(i), PatternPayload(i));
}

::testing::AssertionResult IsPattern(const JournalRecord& r, int64_t i) {
  if (r.type != PatternType(i) || r.time_ns != PatternTime(i) || r.payload != PatternPayload(i)) {
    return ::testing::AssertionFailure() << "record " << i << " differs: type " << r.type << ", time "
                                         << r.time_ns << ", " << r.payload.size() << " bytes";
  }
  return ::testing::AssertionSuccess();
}

std::vector<JournalRecord> ReadAll(JournalReader* reader) {
  std::vector<JournalRecord> records;
  for (JournalRecord r;;) {
    auto more = reader->Next(&r);
    if (!more.ok()) {
      ADD_FAILURE() << more.status().ToString();
      break;
    }
    if (!*more) break;
    records.push_back(r);
  }
  return records;
}

// Expects records[k] to be pattern record expected[k].
void ExpectPatterns(const std::vector<JournalRecord>& records, const std::vector<int64_t>& expected) {
  ASSERT_EQ(records.size(), expected.size());
  for (size_t k = 0; k < records.size(); ++k) ASSERT_TRUE(IsPattern(records[k], expected[k]));
}

std::vector<int64_t> Range(int64_t begin, int64_t end) {
  std::vector<int64_t> v;
  for (int64_t i = begin; i < end; ++i) v.push_back(i);
  return v;
}

Bytes ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}

void WriteFile(const std::filesystem::path& path, std::span<const uint8_t> bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

// A closed journal of pattern records 0..count-1. Returns where each record starts, then the end.
std::vector<uint64_t> WritePatternJournal(const std::filesystem::path& path, int64_t count) {
  auto writer = JournalWriter::Create(path, "natnet-raw", AsBytes("{\"rate\": 120}"));
  EXPECT_TRUE(writer.ok()) << writer.status().ToString();
  if (!writer.ok()) return {};
  std::vector<uint64_t> starts = {writer->bytes_durable()};
  for (int64_t i = 0; i < count; ++i) {
    EXPECT_TRUE(AppendPattern(&*writer, i).ok());
    starts.push_back(starts.back() + kJournalRecordHeaderBytes + PatternPayload(i).size());
  }
  EXPECT_TRUE(writer->Close().ok());
  return starts;
}

TEST(Journal, Crc32cIsTheCastagnoliChecksum) {
  EXPECT_EQ(Crc32c(AsBytes("123456789")), 0xE3069283u);  // the standard check value
  EXPECT_EQ(Crc32c(AsBytes("")), 0u);
  EXPECT_EQ(Crc32c(AsBytes("6789"), Crc32c(AsBytes("12345"))), 0xE3069283u);
}

TEST(Journal, RoundTripsRecordsKindAndMetadata) {
  TempDir dir;
  const auto path = dir / "take.journal";
  const std::string metadata = R"({"labels": ["Nose", "Chin"], "rate_hz": 120})";
  JournalOptions options;
  options.buffer_bytes = 4096;  // full buffers and records written straight through
  auto writer = JournalWriter::Create(path, "natnet-raw", AsBytes(metadata), options);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  for (int64_t i = 0; i < 2000; ++i) ASSERT_TRUE(AppendPattern(&*writer, i).ok());
  const Bytes large(10000, 0xA5);
  ASSERT_TRUE(writer->Append(0xFFFFFFFFu, std::numeric_limits<int64_t>::min(), large).ok());
  ASSERT_TRUE(writer->Append(0, std::numeric_limits<int64_t>::max(), {}).ok());
  EXPECT_EQ(writer->records_appended(), 2002);
  ASSERT_TRUE(writer->Close().ok());
  EXPECT_EQ(writer->records_durable(), 2002);
  EXPECT_EQ(writer->bytes_durable(), std::filesystem::file_size(path));

  auto reader = JournalReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_EQ(reader->kind(), "natnet-raw");
  EXPECT_EQ(std::string(reader->metadata().begin(), reader->metadata().end()), metadata);
  std::vector<JournalRecord> records = ReadAll(&*reader);
  ASSERT_EQ(records.size(), 2002u);
  records.resize(2000);
  ExpectPatterns(records, Range(0, 2000));
  reader = JournalReader::Open(path);
  ASSERT_TRUE(reader.ok());
  JournalRecord r;
  for (int i = 0; i <= 2000; ++i) ASSERT_TRUE(reader->Next(&r).ok());
  EXPECT_EQ(r.type, 0xFFFFFFFFu);
  EXPECT_EQ(r.time_ns, std::numeric_limits<int64_t>::min());
  EXPECT_EQ(r.payload, large);
  ASSERT_TRUE(*reader->Next(&r));
  EXPECT_EQ(r.time_ns, std::numeric_limits<int64_t>::max());
  EXPECT_TRUE(r.payload.empty());
  EXPECT_FALSE(*reader->Next(&r));
  EXPECT_FALSE(*reader->Next(&r));
  EXPECT_TRUE(reader->warnings().empty());
  EXPECT_EQ(reader->offset(), std::filesystem::file_size(path));
}

TEST(Journal, EmptyJournalHasOnlyItsHeader) {
  TempDir dir;
  auto writer = JournalWriter::Create(dir / "empty.journal", "labeled", {});
  ASSERT_TRUE(writer.ok());
  ASSERT_TRUE(writer->Close().ok());
  auto reader = JournalReader::Open(dir / "empty.journal");
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_EQ(reader->kind(), "labeled");
  EXPECT_TRUE(reader->metadata().empty());
  EXPECT_TRUE(ReadAll(&*reader).empty());
  EXPECT_TRUE(reader->warnings().empty());
}

TEST(JournalWriter, MakesRecordsDurableOnceTheIntervalPasses) {
  TempDir dir;
  const auto path = dir / "take.journal";
  JournalOptions options;
  options.sync_interval_s = 0.2;
  auto writer = JournalWriter::Create(path, "natnet-raw", {}, options);
  ASSERT_TRUE(writer.ok());
  for (int64_t i = 0; i < 10; ++i) ASSERT_TRUE(AppendPattern(&*writer, i).ok());
  EXPECT_EQ(writer->records_durable(), 0);
  ASSERT_TRUE(writer->FlushIfDue().ok());
  EXPECT_EQ(writer->records_durable(), 0);

  std::this_thread::sleep_for(std::chrono::milliseconds(250));
  ASSERT_TRUE(writer->FlushIfDue().ok());
  EXPECT_EQ(writer->records_durable(), 10);
  EXPECT_EQ(writer->bytes_durable(), std::filesystem::file_size(path));
  // A reader sees them while the writer is still open.
  auto reader = JournalReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  ExpectPatterns(ReadAll(&*reader), Range(0, 10));
  EXPECT_TRUE(reader->warnings().empty());

  // The interval runs from the oldest unsynced record, not from the last sync.
  ASSERT_TRUE(AppendPattern(&*writer, 10).ok());
  EXPECT_EQ(writer->records_durable(), 10);
  std::this_thread::sleep_for(std::chrono::milliseconds(250));
  ASSERT_TRUE(AppendPattern(&*writer, 11).ok());
  EXPECT_EQ(writer->records_durable(), 12);
  ASSERT_TRUE(writer->Close().ok());
}

TEST(JournalWriter, ZeroIntervalSyncsEveryAppend) {
  TempDir dir;
  JournalOptions options;
  options.sync_interval_s = 0.0;
  auto writer = JournalWriter::Create(dir / "take.journal", "labeled", {}, options);
  ASSERT_TRUE(writer.ok());
  for (int64_t i = 0; i < 5; ++i) {
    ASSERT_TRUE(AppendPattern(&*writer, i).ok());
    EXPECT_EQ(writer->records_durable(), i + 1);
  }
  ASSERT_TRUE(writer->Close().ok());
}

// A full buffer is handed to the OS (it survives a kill -9) without waiting for the sync.
TEST(JournalWriter, WritesAFullBufferBeforeItIsDue) {
  TempDir dir;
  const auto path = dir / "take.journal";
  JournalOptions options;
  options.sync_interval_s = 60.0;
  options.buffer_bytes = 4096;
  auto writer = JournalWriter::Create(path, "natnet-raw", {}, options);
  ASSERT_TRUE(writer.ok());
  const uint64_t header_bytes = writer->bytes_durable();
  for (int64_t i = 0; i < 100; ++i) ASSERT_TRUE(AppendPattern(&*writer, i).ok());
  EXPECT_EQ(writer->records_durable(), 0);
  EXPECT_GT(std::filesystem::file_size(path), header_bytes + 8192);
  auto reader = JournalReader::Open(path);
  ASSERT_TRUE(reader.ok());
  const std::vector<JournalRecord> written = ReadAll(&*reader);
  EXPECT_GT(written.size(), 20u);
  ExpectPatterns(written, Range(0, int64_t(written.size())));
  EXPECT_TRUE(reader->warnings().empty());  // buffers hold whole records
  ASSERT_TRUE(writer->Flush().ok());
  EXPECT_EQ(writer->records_durable(), 100);
  ASSERT_TRUE(writer->Close().ok());
}

TEST(JournalWriter, NeverOverwritesAJournalUnlessAsked) {
  TempDir dir;
  const auto path = dir / "take.journal";
  WritePatternJournal(path, 3);
  auto again = JournalWriter::Create(path, "natnet-raw", {});
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(again.status().message(), StartsWith(path.string() + ": exists"));
  auto reader = JournalReader::Open(path);
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ(ReadAll(&*reader).size(), 3u);

  JournalOptions options;
  options.overwrite = true;
  auto replaced = JournalWriter::Create(path, "labeled", {}, options);
  ASSERT_TRUE(replaced.ok()) << replaced.status().ToString();
  ASSERT_TRUE(replaced->Close().ok());
  reader = JournalReader::Open(path);
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ(reader->kind(), "labeled");
  EXPECT_TRUE(ReadAll(&*reader).empty());
}

TEST(JournalWriter, RejectsBadOptionsKindsAndPayloads) {
  TempDir dir;
  for (double interval :
       {-1.0, 1e300, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    JournalOptions options;
    options.sync_interval_s = interval;
    EXPECT_EQ(options.Validate().code(), StatusCode::kInvalidArgument) << interval;
  }
  JournalOptions tiny;
  tiny.buffer_bytes = 8;
  EXPECT_EQ(tiny.Validate().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(JournalWriter::Create(dir / "a.journal", "", {}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(JournalWriter::Create(dir / "a.journal", std::string(65, 'k'), {}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_FALSE(std::filesystem::exists(dir / "a.journal"));

  // An oversized record is the caller's mistake, not the disk's: it is refused and recording goes on.
  auto writer = JournalWriter::Create(dir / "a.journal", "natnet-raw", {});
  ASSERT_TRUE(writer.ok());
  const Bytes huge(kJournalMaxPayloadBytes + 1);
  const Status refused = writer->Append(1, 0, huge);
  EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(refused.message(), StartsWith((dir / "a.journal").string()));
  EXPECT_TRUE(writer->error().ok());
  ASSERT_TRUE(AppendPattern(&*writer, 0).ok());
  ASSERT_TRUE(writer->Close().ok());
  EXPECT_EQ(writer->records_durable(), 1);
}

TEST(JournalWriter, CloseIsIdempotentAndEndsAppending) {
  TempDir dir;
  auto writer = JournalWriter::Create(dir / "a.journal", "natnet-raw", {});
  ASSERT_TRUE(writer.ok());
  ASSERT_TRUE(AppendPattern(&*writer, 0).ok());
  ASSERT_TRUE(writer->Close().ok());
  ASSERT_TRUE(writer->Close().ok());
  EXPECT_EQ(AppendPattern(&*writer, 1).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(writer->Flush().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(writer->records_durable(), 1);

  // A moved-from writer owns nothing; the journal closes with the writer it moved to.
  auto open = JournalWriter::Create(dir / "b.journal", "natnet-raw", {});
  ASSERT_TRUE(open.ok());
  JournalWriter moved(std::move(*open));
  EXPECT_EQ(AppendPattern(&*open, 0).code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(AppendPattern(&moved, 0).ok());
  ASSERT_TRUE(moved.Close().ok());
}

// kill -9 at random moments while appending: the journal keeps at least every record the writer
// reported durable, bit-exact and in order, and ends cleanly or with a torn tail.
TEST(JournalWriter, KeepsEveryDurableRecordThroughKillNine) {
  std::random_device random;
  const unsigned seed = random();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  constexpr int kKills = 6;
  for (int attempt = 0; attempt < kKills; ++attempt) {
    TempDir dir;
    const auto path = dir / "take.journal";
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    // Up to 1.5 s: before the file exists, before the first sync, and after several.
    const int delay_ms = attempt == 0 ? 0 : std::uniform_int_distribution<int>(1, 1500)(rng);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ::close(fds[0]);
      JournalOptions options;
      options.sync_interval_s = 0.25;
      auto writer = JournalWriter::Create(path, "natnet-raw", {}, options);
      if (!writer.ok()) ::_exit(2);
      int64_t reported = 0;
      for (int64_t i = 0;; ++i) {
        if (!AppendPattern(&*writer, i).ok()) ::_exit(3);
        if (writer->records_durable() != reported) {
          reported = writer->records_durable();
          if (::write(fds[1], &reported, sizeof(reported)) != ssize_t(sizeof(reported))) ::_exit(4);
        }
        if (i % 64 == 63) ::usleep(1000);
      }
    }
    ::close(fds[1]);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the writer exited on its own with " << WEXITSTATUS(status);
    int64_t durable = 0;
    for (int64_t v; ::read(fds[0], &v, sizeof(v)) == ssize_t(sizeof(v));) durable = v;
    ::close(fds[0]);

    auto reader = JournalReader::Open(path);
    if (!reader.ok()) {
      // Killed inside Create: the header never became durable, and neither did any record.
      EXPECT_EQ(durable, 0) << reader.status().ToString();
      RecordProperty("kill_" + std::to_string(attempt),
                     "after " + std::to_string(delay_ms) + " ms: no journal yet");
      continue;
    }
    const std::vector<JournalRecord> records = ReadAll(&*reader);
    EXPECT_GE(int64_t(records.size()), durable) << "killed after " << delay_ms << " ms";
    // Syncs every 0.25 s: a second in, something must have been durable.
    if (delay_ms >= 1000) {
      EXPECT_GT(durable, 0);
    }
    ExpectPatterns(records, Range(0, int64_t(records.size())));
    ASSERT_LE(reader->warnings().size(), 1u);
    if (!reader->warnings().empty()) {
      EXPECT_THAT(reader->warnings()[0], HasSubstr("torn tail"));
    }
    RecordProperty("kill_" + std::to_string(attempt),
                   "after " + std::to_string(delay_ms) + " ms: " + std::to_string(durable) +
                       " reported durable, " + std::to_string(records.size()) + " recovered");
  }
}

TEST(JournalReader, ReadsEveryTruncationAsAPrefix) {
  TempDir dir;
  const auto path = dir / "full.journal";
  const std::vector<uint64_t> starts = WritePatternJournal(path, 12);
  const Bytes full = ReadFile(path);
  ASSERT_EQ(full.size(), starts.back());
  // Shortened in place, longest first: rewriting from scratch would make ext4 flush every copy.
  const auto cut = dir / "cut.journal";
  WriteFile(cut, full);
  for (size_t length = full.size() + 1; length-- > 0;) {
    SCOPED_TRACE("length " + std::to_string(length));
    std::filesystem::resize_file(cut, length);
    auto reader = JournalReader::Open(cut);
    if (length < starts[0]) {
      ASSERT_FALSE(reader.ok());
      EXPECT_EQ(reader.status().code(), StatusCode::kDataLoss);
      EXPECT_THAT(reader.status().message(), StartsWith(cut.string() + ": journal header cut off"));
      continue;
    }
    ASSERT_TRUE(reader.ok()) << reader.status().ToString();
    const size_t complete =
        size_t(std::upper_bound(starts.begin(), starts.end(), length) - starts.begin()) - 1;
    ExpectPatterns(ReadAll(&*reader), Range(0, int64_t(complete)));
    if (length == starts[complete]) {
      EXPECT_TRUE(reader->warnings().empty());
    } else {
      ASSERT_EQ(reader->warnings().size(), 1u);
      EXPECT_EQ(reader->warnings()[0],
                cut.string() + ": byte " + std::to_string(starts[complete]) + ": torn tail: the last " +
                    std::to_string(length - starts[complete]) +
                    " bytes hold no complete record (a write cut off by a crash)");
      EXPECT_EQ(reader->bytes_skipped(), length - starts[complete]);
    }
  }
}

// Any single flipped byte in the records costs exactly the record holding it; the reader
// resynchronises on the next one and says where. A flipped header byte fails the whole journal.
TEST(JournalReader, LosesOnlyTheRecordWhereAByteFlips) {
  TempDir dir;
  const std::vector<uint64_t> starts = WritePatternJournal(dir / "a.journal", 12);
  const Bytes original = ReadFile(dir / "a.journal");
  for (size_t at = 0; at < original.size(); ++at) {
    SCOPED_TRACE("byte " + std::to_string(at));
    Bytes bytes = original;
    bytes[at] ^= 0x10;
    auto reader = JournalReader::OpenBytes(bytes, "flipped.journal");
    if (at < starts[0]) {
      ASSERT_FALSE(reader.ok());
      EXPECT_THAT(reader.status().message(), StartsWith("flipped.journal: "));
      continue;
    }
    ASSERT_TRUE(reader.ok()) << reader.status().ToString();
    const int64_t hit = int64_t(std::upper_bound(starts.begin(), starts.end(), at) - starts.begin()) - 1;
    std::vector<int64_t> expected = Range(0, 12);
    expected.erase(expected.begin() + hit);
    ExpectPatterns(ReadAll(&*reader), expected);
    ASSERT_EQ(reader->warnings().size(), 1u);
    const std::string where = "flipped.journal: byte " + std::to_string(starts[size_t(hit)]) + ": ";
    EXPECT_THAT(
        reader->warnings()[0],
        StartsWith(where + (hit == 11 ? "torn tail"
                                      : "damaged record; skipped " +
                                            std::to_string(starts[size_t(hit) + 1] - starts[size_t(hit)]) +
                                            " bytes")));
    EXPECT_EQ(reader->bytes_skipped(), starts[size_t(hit) + 1] - starts[size_t(hit)]);
  }
}

// Power loss can leave unwritten pages (zeros) before written ones.
TEST(JournalReader, ResumesAfterAHoleOfZeros) {
  TempDir dir;
  const std::vector<uint64_t> starts = WritePatternJournal(dir / "a.journal", 20);
  Bytes bytes = ReadFile(dir / "a.journal");
  std::fill(bytes.begin() + long(starts[5] + 10), bytes.begin() + long(starts[9] + 3), 0);
  auto reader = JournalReader::OpenBytes(bytes, "hole.journal");
  ASSERT_TRUE(reader.ok());
  std::vector<int64_t> expected = Range(0, 5);
  for (int64_t i = 10; i < 20; ++i) expected.push_back(i);
  ExpectPatterns(ReadAll(&*reader), expected);
  ASSERT_EQ(reader->warnings().size(), 1u);
  EXPECT_EQ(reader->warnings()[0],
            "hole.journal: byte " + std::to_string(starts[5]) + ": damaged record; skipped " +
                std::to_string(starts[10] - starts[5]) + " bytes to the next valid record at byte " +
                std::to_string(starts[10]));
}

// Records of another journal carried in a payload (a journal sent over the network, say) are
// never taken for this journal's own, even when the damage lands right before them.
TEST(JournalReader, NeverTakesAnEmbeddedJournalForItsOwnRecords) {
  TempDir dir;
  const std::vector<uint64_t> other_starts = WritePatternJournal(dir / "other.journal", 5);
  const Bytes other = ReadFile(dir / "other.journal");
  const std::span<const uint8_t> other_records(other.data() + other_starts[0],
                                               other.size() - other_starts[0]);
  auto writer = JournalWriter::Create(dir / "a.journal", "natnet-raw", {});
  ASSERT_TRUE(writer.ok());
  const uint64_t carrier = writer->bytes_durable() + kJournalRecordHeaderBytes + PatternPayload(0).size();
  ASSERT_TRUE(AppendPattern(&*writer, 0).ok());
  ASSERT_TRUE(writer->Append(99, 0, other_records).ok());
  ASSERT_TRUE(AppendPattern(&*writer, 1).ok());
  ASSERT_TRUE(writer->Close().ok());
  Bytes bytes = ReadFile(dir / "a.journal");
  bytes[carrier] ^= 0xFF;  // the carrier's sync word
  auto reader = JournalReader::OpenBytes(bytes, "a.journal");
  ASSERT_TRUE(reader.ok());
  ExpectPatterns(ReadAll(&*reader), {0, 1});
  EXPECT_EQ(reader->bytes_skipped(), kJournalRecordHeaderBytes + other_records.size());
}

TEST(JournalReader, SkipsGarbageQuicklyAndCapsItsWarnings) {
  TempDir dir;
  WritePatternJournal(dir / "a.journal", 0);
  const Bytes header = ReadFile(dir / "a.journal");
  // A megabyte of sync words: each is a candidate the reader must reject from its header alone.
  Bytes bytes = header;
  for (int i = 0; i < (1 << 18); ++i) bytes.insert(bytes.end(), {0xE7, 0xA5, 0xC0, 0x1D});
  const auto start = std::chrono::steady_clock::now();
  auto reader = JournalReader::OpenBytes(bytes, "sync-words.journal");
  ASSERT_TRUE(reader.ok());
  EXPECT_TRUE(ReadAll(&*reader).empty());
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  ASSERT_EQ(reader->warnings().size(), 1u);
  EXPECT_THAT(reader->warnings()[0], HasSubstr("torn tail"));
  EXPECT_EQ(reader->bytes_skipped(), bytes.size() - header.size());

  std::mt19937 rng(7);
  bytes = header;
  for (int i = 0; i < 100000; ++i) bytes.push_back(uint8_t(rng()));
  reader = JournalReader::OpenBytes(bytes, "random.journal");
  ASSERT_TRUE(reader.ok());
  EXPECT_TRUE(ReadAll(&*reader).empty());
  EXPECT_EQ(reader->bytes_skipped(), 100000u);

  // 100 damaged records among good ones: 64 warnings, then one line for the rest.
  const std::vector<uint64_t> many = WritePatternJournal(dir / "many.journal", 201);
  bytes = ReadFile(dir / "many.journal");
  for (size_t i = 1; i < 201; i += 2) bytes[many[i]] ^= 1;
  reader = JournalReader::OpenBytes(bytes, "many.journal");
  ASSERT_TRUE(reader.ok());
  std::vector<int64_t> even;
  for (int64_t i = 0; i < 201; i += 2) even.push_back(i);
  ExpectPatterns(ReadAll(&*reader), even);
  ASSERT_EQ(reader->warnings().size(), 65u);
  EXPECT_THAT(reader->warnings().back(), StartsWith("many.journal: 36 more damaged regions not listed"));
}

TEST(JournalReader, OpenErrorsNameTheFile) {
  TempDir dir;
  auto missing = JournalReader::Open(dir / "missing.journal");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(), StartsWith((dir / "missing.journal").string()));

  const std::string text = "label,x,y,z\nNose,1,2,3\nChin,4,5,6\n";
  WriteFile(dir / "text.journal", AsBytes(text));
  auto not_journal = JournalReader::Open(dir / "text.journal");
  EXPECT_EQ(not_journal.status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(not_journal.status().message(),
            (dir / "text.journal").string() + ": byte 0: not a mimic journal");

  WritePatternJournal(dir / "a.journal", 1);
  Bytes bytes = ReadFile(dir / "a.journal");
  bytes[8] = 2;  // a future format version
  auto future = JournalReader::OpenBytes(bytes, "future.journal");
  EXPECT_EQ(future.status().code(), StatusCode::kUnsupported);
  EXPECT_THAT(future.status().message(), StartsWith("future.journal: byte 8: journal format version 2"));
  bytes[8] = 1;
  bytes[24] = 0xFF;  // metadata length past the limit: refused before anything is allocated
  bytes[27] = 0x7F;
  auto huge = JournalReader::OpenBytes(bytes, "huge.journal");
  EXPECT_EQ(huge.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(huge.status().message(), StartsWith("huge.journal: byte 24: metadata length"));
}

TEST(JournalWriter, CreateErrorsNameTheFile) {
  TempDir dir;
  const auto path = dir / "no-such-folder" / "take.journal";
  auto writer = JournalWriter::Create(path, "natnet-raw", {});
  ASSERT_FALSE(writer.ok());
  EXPECT_EQ(writer.status().code(), StatusCode::kIoError);
  EXPECT_EQ(writer.status().message(), path.string() + ": cannot create: " + std::strerror(ENOENT));

  JournalOptions options;
  options.overwrite = true;
  auto folder = JournalWriter::Create(dir.path(), "natnet-raw", {}, options);
  ASSERT_FALSE(folder.ok());
  EXPECT_THAT(folder.status().message(), StartsWith(dir.path().string() + ": cannot create"));
  EXPECT_TRUE(std::filesystem::is_directory(dir.path()));
}

// A disk that fills mid-take (RLIMIT_FSIZE in a child): the error names the file and the OS error,
// every later call returns it, and the journal keeps every record reported durable.
TEST(JournalWriter, StopsForGoodAfterADiskErrorAndKeepsWhatWasDurable) {
  TempDir dir;
  const auto path = dir / "full.journal";
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(fds[0]);
    ::signal(SIGXFSZ, SIG_IGN);  // writes past the limit fail with EFBIG instead of killing
    rlimit limit{65536, 65536};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    JournalOptions options;
    options.buffer_bytes = 4096;
    options.sync_interval_s = 60.0;
    auto writer = JournalWriter::Create(path, "natnet-raw", {}, options);
    if (!writer.ok()) ::_exit(2);
    int64_t i = 0;
    for (; i < 50; ++i) {
      if (!AppendPattern(&*writer, i).ok()) ::_exit(3);
    }
    if (!writer->Flush().ok()) ::_exit(4);
    Status failed;
    while (failed.ok()) failed = AppendPattern(&*writer, i++);
    const Status& error = writer->error();
    if (error.code() != StatusCode::kIoError) ::_exit(5);
    if (error.message().find(path.string() + ": write failed at byte ") != 0) ::_exit(6);
    if (error.message().find(std::strerror(EFBIG)) == std::string::npos) ::_exit(7);
    // Space comes back; the writer still refuses, so no record lands after a gap.
    limit = {RLIM_INFINITY, RLIM_INFINITY};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    for (const Status& s : {failed,
                            AppendPattern(&*writer, i),
                            writer->FlushIfDue(),
                            writer->Flush(),
                            writer->Close(),
                            writer->Close()}) {
      if (s.code() != error.code() || s.message() != error.message()) ::_exit(8);
    }
    const int64_t durable = writer->records_durable();
    if (durable < 50 || durable >= writer->records_appended()) ::_exit(9);
    if (::write(fds[1], &durable, sizeof(durable)) != ssize_t(sizeof(durable))) ::_exit(10);
    ::_exit(0);
  }
  ::close(fds[1]);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  int64_t durable = 0;
  ASSERT_EQ(::read(fds[0], &durable, sizeof(durable)), ssize_t(sizeof(durable)));
  ::close(fds[0]);
  auto reader = JournalReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  const std::vector<JournalRecord> records = ReadAll(&*reader);
  EXPECT_GE(int64_t(records.size()), durable);
  ExpectPatterns(records, Range(0, int64_t(records.size())));
  EXPECT_LE(reader->warnings().size(), 1u);
}

// Next reuses the caller's payload storage: once it holds the largest record, reading allocates
// nothing. (Append never allocates: its buffer is sized once, in Create.)
TEST(JournalReader, ReusesThePayloadStorage) {
  TempDir dir;
  const auto path = dir / "take.journal";
  auto writer = JournalWriter::Create(path, "natnet-raw", {});
  ASSERT_TRUE(writer.ok());
  ASSERT_TRUE(writer->Append(1, 0, Bytes(10000, 7)).ok());
  for (int64_t i = 0; i < 500; ++i) ASSERT_TRUE(AppendPattern(&*writer, i).ok());
  ASSERT_TRUE(writer->Close().ok());
  auto reader = JournalReader::Open(path);
  ASSERT_TRUE(reader.ok());
  JournalRecord record;
  ASSERT_TRUE(*reader->Next(&record));
  const uint8_t* storage = record.payload.data();
  const size_t capacity = record.payload.capacity();
  for (int64_t i = 0; i < 500; ++i) {
    ASSERT_TRUE(*reader->Next(&record));
    ASSERT_TRUE(IsPattern(record, i));
    if (!record.payload.empty()) {
      ASSERT_EQ(record.payload.data(), storage);
    }
  }
  EXPECT_EQ(record.payload.capacity(), capacity);
}

}  // namespace
}  // namespace mimic::capture
