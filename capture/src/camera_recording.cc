#include "mimic/capture/camera_recording.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "little_endian.h"
#include "mimic/capture/replay_source.h"
#include "mimic/core/json_text.h"
#include "mimic/core/spsc_ring.h"

namespace mimic::capture {
namespace {

constexpr const char* kFormat = "mimic-camera-images";
constexpr int kVersion = 1;
constexpr uint32_t kSetRecord = 16;
constexpr size_t kSetHeaderBytes = 8 + 8 + 4;                // number, exposure, images
constexpr size_t kImageHeaderBytes = 4 + 4 + 4 + 8 + 8 + 1;  // index, size, sequence, exposure, valid
constexpr int kMaxEveryN = 1000;
constexpr int kMaxQueueSets = 4096;
constexpr size_t kMaxCameras = 64;
constexpr int kMaxSide = 65535;
constexpr size_t kMaxWarnings = 64;
// A longer step between recorded exposures (damage, a clock jump) is replayed as none.
constexpr int64_t kMaxPacingStepNs = int64_t{60} * 1'000'000'000;
// How long the writer sleeps when the queue is empty: a few sets at 120 Hz, far inside the queue.
constexpr auto kWriterIdle = std::chrono::milliseconds(2);

// How long after `previous` a set exposed at `exposure_ns` is due, without overflowing on
// damaged times: a step backwards or over the limit counts as none.
int64_t PacingStepNs(int64_t previous_ns, int64_t exposure_ns) {
  if (exposure_ns <= previous_ns) return 0;
  const uint64_t step = uint64_t(exposure_ns) - uint64_t(previous_ns);
  return step > uint64_t(kMaxPacingStepNs) ? 0 : int64_t(step);
}

size_t SetBytes(const std::vector<CameraInfo>& cameras) {
  size_t bytes = kSetHeaderBytes;
  for (const CameraInfo& c : cameras) bytes += kImageHeaderBytes + size_t(c.width) * size_t(c.height);
  return bytes;
}

std::string MetadataJson(const std::vector<CameraInfo>& cameras, int every_n) {
  nlohmann::json list = nlohmann::json::array();
  for (const CameraInfo& c : cameras) {
    list.push_back({{"id", c.id},
                    {"label", c.label},
                    {"width", c.width},
                    {"height", c.height},
                    {"frames_per_second", c.frames_per_second},
                    {"pixel_format", c.pixel_format},
                    {"timestamp_end_of_frame", c.timestamp_end_of_frame}});
  }
  // Labels from device names need not be UTF-8: replace what is not rather than fail.
  return nlohmann::json{{"format", kFormat}, {"version", kVersion}, {"every_n", every_n}, {"cameras", list}}
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

struct Metadata {
  std::vector<CameraInfo> cameras;
  int every_n = 1;
};

// Fields read by type before use: the metadata is outside input like the records.
Result<Metadata> ParseMetadata(std::span<const uint8_t> bytes, const std::string& name) {
  const std::string where = name + ": camera recording metadata";
  auto parsed = ParseJsonText(
      {reinterpret_cast<const char*>(bytes.data()), bytes.size()}, where, StatusCode::kDataLoss);
  if (!parsed.ok()) return parsed.status();
  const nlohmann::json& meta = *parsed;
  auto bad = [&](const std::string& field, const std::string& what) {
    return DataLoss(where + ": " + field + ": " + what);
  };
  auto integer =
      [](const nlohmann::json& j, const char* key, int64_t low, int64_t high) -> std::optional<int64_t> {
    if (!j.contains(key) || !j[key].is_number_integer()) return std::nullopt;
    const int64_t value = j[key].get<int64_t>();
    if (value < low || value > high) return std::nullopt;
    return value;
  };
  auto text = [](const nlohmann::json& j, const char* key) { return j.contains(key) && j[key].is_string(); };
  if (!meta.is_object() || !text(meta, "format") || meta["format"].get<std::string>() != kFormat) {
    return bad("format", std::string("is not \"") + kFormat + "\"");
  }
  if (!meta.contains("version") || !meta["version"].is_number_integer()) return bad("version", "missing");
  if (meta["version"].get<int64_t>() != kVersion) {
    return Unsupported(where + ": version " + meta["version"].dump() + "; this build reads version " +
                       std::to_string(kVersion));
  }
  Metadata out;
  const auto every_n = integer(meta, "every_n", 1, kMaxEveryN);
  if (!every_n) return bad("every_n", "must be an integer 1.." + std::to_string(kMaxEveryN));
  out.every_n = int(*every_n);
  if (!meta.contains("cameras") || !meta["cameras"].is_array() || meta["cameras"].empty() ||
      meta["cameras"].size() > kMaxCameras) {
    return bad("cameras", "must list 1.." + std::to_string(kMaxCameras) + " cameras");
  }
  std::set<std::string> ids;
  for (size_t i = 0; i < meta["cameras"].size(); ++i) {
    const nlohmann::json& c = meta["cameras"][i];
    const std::string field = "cameras[" + std::to_string(i) + "]";
    if (!c.is_object()) return bad(field, "must be an object");
    CameraInfo info;
    if (!text(c, "id") || c["id"].get<std::string>().empty()) return bad(field + ".id", "must be a name");
    info.id = c["id"].get<std::string>();
    if (!ids.insert(info.id).second) return bad(field + ".id", "\"" + info.id + "\" is listed twice");
    const auto width = integer(c, "width", 1, kMaxSide), height = integer(c, "height", 1, kMaxSide);
    if (!width || !height) {
      return bad(field, "width and height must be integers 1.." + std::to_string(kMaxSide));
    }
    info.width = int(*width);
    info.height = int(*height);
    if (!c.contains("frames_per_second") || !c["frames_per_second"].is_number() ||
        !std::isfinite(c["frames_per_second"].get<double>()) || c["frames_per_second"].get<double>() < 0.0) {
      return bad(field + ".frames_per_second", "must be a number >= 0");
    }
    info.frames_per_second = c["frames_per_second"].get<double>();
    if (!text(c, "label") || !text(c, "pixel_format"))
      return bad(field, "label and pixel_format must be text");
    info.label = c["label"].get<std::string>();
    info.pixel_format = c["pixel_format"].get<std::string>();
    if (!c.contains("timestamp_end_of_frame") || !c["timestamp_end_of_frame"].is_boolean()) {
      return bad(field + ".timestamp_end_of_frame", "must be true or false");
    }
    info.timestamp_end_of_frame = c["timestamp_end_of_frame"].get<bool>();
    out.cameras.push_back(std::move(info));
  }
  return out;
}

// Stores into a buffer sized for the largest set, so writing a set never allocates.
class SetWriter {
 public:
  explicit SetWriter(std::vector<uint8_t>* buffer) : buffer_(buffer) {}
  template <typename T>
  void Put(T value) {
    StoreLittleEndian(buffer_->data() + at_, value);
    at_ += sizeof(T);
  }
  void PutBytes(const uint8_t* bytes, size_t count) {
    std::copy(bytes, bytes + count, buffer_->data() + at_);
    at_ += count;
  }
  std::span<const uint8_t> written() const { return {buffer_->data(), at_}; }

 private:
  std::vector<uint8_t>* buffer_;
  size_t at_ = 0;
};

// An image is kept when it is what its camera delivers: valid, of the camera's size, and its
// buffer holds every row.
bool Recordable(const CameraImage& image, const CameraInfo& camera) {
  return image.valid && image.width == camera.width && image.height == camera.height &&
         image.stride >= image.width &&
         image.pixels.size() >= size_t(image.stride) * size_t(image.height - 1) + size_t(image.width);
}

std::span<const uint8_t> EncodeSet(const CameraFrameSet& set,
                                   const std::vector<CameraInfo>& cameras,
                                   std::vector<uint8_t>* buffer) {
  SetWriter w(buffer);
  w.Put(set.number);
  w.Put(set.exposure_ns);
  w.Put(uint32_t(cameras.size()));
  static const CameraImage kMissing;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const CameraImage& image = c < set.images.size() ? set.images[c] : kMissing;
    const bool kept = Recordable(image, cameras[c]);
    w.Put(uint32_t(c));
    w.Put(uint32_t(kept ? image.width : 0));
    w.Put(uint32_t(kept ? image.height : 0));
    w.Put(image.sequence);
    w.Put(image.exposure_ns);
    w.Put(uint8_t(kept));
    if (!kept) continue;
    for (int y = 0; y < image.height; ++y) w.PutBytes(image.row(y), size_t(image.width));
  }
  return w.written();
}

// Bounds-checked reading of one record's payload.
class SetReader {
 public:
  explicit SetReader(std::span<const uint8_t> bytes) : bytes_(bytes) {}
  template <typename T>
  bool Get(T* value) {
    if (bytes_.size() - at_ < sizeof(T)) return false;
    *value = LoadLittleEndian<T>(bytes_.data() + at_);
    at_ += sizeof(T);
    return true;
  }
  const uint8_t* Take(size_t count) {
    if (bytes_.size() - at_ < count) return nullptr;
    const uint8_t* p = bytes_.data() + at_;
    at_ += count;
    return p;
  }
  size_t at() const { return at_; }
  size_t left() const { return bytes_.size() - at_; }

 private:
  std::span<const uint8_t> bytes_;
  size_t at_ = 0;
};

// Fills `out` from a set record, reusing its storage. Empty on success, else what is wrong and
// `*at` where in the payload.
std::string DecodeSet(std::span<const uint8_t> payload,
                      const std::vector<CameraInfo>& cameras,
                      CameraFrameSet* out,
                      size_t* at) {
  SetReader r(payload);
  uint32_t images = 0;
  if (!r.Get(&out->number) || !r.Get(&out->exposure_ns) || !r.Get(&images)) {
    *at = r.at();
    return "the set's header is cut off";
  }
  if (images != cameras.size()) {
    *at = r.at() - 4;
    return std::to_string(images) + " images for " + std::to_string(cameras.size()) + " cameras";
  }
  out->images.resize(cameras.size());
  for (size_t c = 0; c < cameras.size(); ++c) {
    CameraImage& image = out->images[c];
    const auto which = [&] { return "image " + std::to_string(c) + " (" + cameras[c].id + ")"; };
    uint32_t index = 0, width = 0, height = 0;
    uint8_t valid = 0;
    *at = r.at();
    if (!r.Get(&index) || !r.Get(&width) || !r.Get(&height) || !r.Get(&image.sequence) ||
        !r.Get(&image.exposure_ns) || !r.Get(&valid)) {
      return which() + ": header cut off";
    }
    if (index != c) return which() + ": says camera " + std::to_string(index);
    if (valid > 1) return which() + ": valid flag " + std::to_string(valid) + " is not 0 or 1";
    const bool sized = valid ? width == uint32_t(cameras[c].width) && height == uint32_t(cameras[c].height)
                             : width == 0 && height == 0;
    if (!sized) {
      return which() + ": " + std::to_string(width) + "x" + std::to_string(height) +
             (valid ? " is not the camera's size" : " for an image that is not valid");
    }
    image.valid = valid == 1;
    image.width = image.stride = int(width);
    image.height = int(height);
    const size_t bytes = size_t(width) * size_t(height);
    *at = r.at();
    const uint8_t* pixels = r.Take(bytes);
    if (pixels == nullptr) {
      return which() + ": " + std::to_string(bytes) + " pixels, " + std::to_string(r.left()) + " bytes left";
    }
    image.pixels.assign(pixels, pixels + bytes);
  }
  *at = r.at();
  if (r.left() != 0) return std::to_string(r.left()) + " bytes after the last image";
  return {};
}

}  // namespace

Status CameraRecordingOptions::Validate() const {
  if (every_n < 1 || every_n > kMaxEveryN) {
    return InvalidArgument("camera recording: every_n must be 1.." + std::to_string(kMaxEveryN) + ", not " +
                           std::to_string(every_n));
  }
  if (queue_sets < 1 || queue_sets > kMaxQueueSets) {
    return InvalidArgument("camera recording: queue_sets must be 1.." + std::to_string(kMaxQueueSets) +
                           ", not " + std::to_string(queue_sets));
  }
  return journal.Validate();
}

struct RecordingCameraSource::Impl {
  std::unique_ptr<CameraFrameSource> source;
  CameraRecordingOptions options;
  std::filesystem::path path;
  std::vector<CameraInfo> cameras;       // the writer's copy, as recorded in the header
  std::optional<JournalWriter> journal;  // the writer's (thread's) own
  std::unique_ptr<SpscRing<CameraFrameSet>> queue;
  std::vector<uint8_t> payload;  // the writer's, sized for the largest set
  CameraFrameSet writing;        // the writer's
  int64_t sets_seen = 0;         // the capture side's
  bool closed = false;           // the capture side's
  std::atomic<int64_t> recorded{0}, left_out{0};
  std::atomic<uint64_t> bytes{0};
  std::atomic<bool> failed{false};
  mutable std::mutex error_mutex;
  Status error;
  std::jthread writer;

  Status Error() const {
    std::lock_guard lock(error_mutex);
    return error;
  }
  void Fail(const Status& status) {
    std::lock_guard lock(error_mutex);
    if (error.ok()) error = status;
    failed = true;
  }
  // Writes every queued set (dropping them after a failure, so nothing waits on a dead disk); true
  // when there was one.
  bool Drain() {
    bool any = false;
    while (queue->TryPop(&writing)) {
      any = true;
      if (failed.load(std::memory_order_relaxed)) continue;
      const std::span<const uint8_t> record = EncodeSet(writing, cameras, &payload);
      Check(journal->Append(kSetRecord, writing.exposure_ns, record));
    }
    return any;
  }
  // Publishes what the journal holds durably, and its first error.
  void Check(const Status& status) {
    if (!status.ok()) Fail(status);
    recorded.store(journal->records_durable(), std::memory_order_relaxed);
    bytes.store(journal->bytes_durable(), std::memory_order_relaxed);
  }
  void Write(std::stop_token stop) {
    while (true) {
      const bool stopping = stop.stop_requested();
      if (Drain()) continue;
      if (stopping) break;
      if (!failed.load(std::memory_order_relaxed)) Check(journal->FlushIfDue());
      std::this_thread::sleep_for(kWriterIdle);
    }
  }
};

RecordingCameraSource::RecordingCameraSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RecordingCameraSource::~RecordingCameraSource() { (void)Close(); }

Result<std::unique_ptr<RecordingCameraSource>> RecordingCameraSource::Create(
    std::unique_ptr<CameraFrameSource> source,
    const std::filesystem::path& path,
    const CameraRecordingOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (!source) return InvalidArgument(path.string() + ": no camera source to record");
  const std::vector<CameraInfo>& cameras = source->cameras();
  if (cameras.empty() || cameras.size() > kMaxCameras) {
    return InvalidArgument(path.string() + ": a camera recording holds 1.." + std::to_string(kMaxCameras) +
                           " cameras, not " + std::to_string(cameras.size()));
  }
  for (const CameraInfo& c : cameras) {
    if (c.id.empty() || c.width < 1 || c.width > kMaxSide || c.height < 1 || c.height > kMaxSide) {
      return InvalidArgument(path.string() + ": camera \"" + c.id + "\" of " + std::to_string(c.width) + "x" +
                             std::to_string(c.height) + " cannot be recorded");
    }
  }
  const size_t set_bytes = SetBytes(cameras);
  if (set_bytes > kJournalMaxPayloadBytes) {
    return InvalidArgument(path.string() + ": a set of these " + std::to_string(cameras.size()) +
                           " cameras has " + std::to_string(set_bytes) +
                           " bytes, more than a journal record holds (" +
                           std::to_string(kJournalMaxPayloadBytes) + ")");
  }
  if (path.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
    if (ec) return IoError(path.parent_path().string() + ": cannot create the folder: " + ec.message());
  }
  const std::string metadata = MetadataJson(cameras, options.every_n);
  auto journal = JournalWriter::Create(path,
                                       kCameraJournalKind,
                                       {reinterpret_cast<const uint8_t*>(metadata.data()), metadata.size()},
                                       options.journal);
  if (!journal.ok()) return journal.status();

  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->path = path;
  impl->cameras = cameras;
  impl->bytes = journal->bytes_durable();
  impl->journal.emplace(std::move(journal.value()));
  impl->payload.resize(set_bytes);
  CameraFrameSet prototype;
  prototype.images.resize(cameras.size());
  for (size_t c = 0; c < cameras.size(); ++c) {
    prototype.images[c].pixels.resize(size_t(cameras[c].width) * size_t(cameras[c].height));
  }
  impl->queue = std::make_unique<SpscRing<CameraFrameSet>>(size_t(options.queue_sets), prototype);
  impl->writing = prototype;
  impl->source = std::move(source);
  Impl* raw = impl.get();
  if (options.writer_thread) impl->writer = std::jthread([raw](std::stop_token stop) { raw->Write(stop); });
  return std::unique_ptr<RecordingCameraSource>(new RecordingCameraSource(std::move(impl)));
}

const std::vector<CameraInfo>& RecordingCameraSource::cameras() const { return impl_->source->cameras(); }
CameraSourceHealth RecordingCameraSource::Health() const { return impl_->source->Health(); }
const std::filesystem::path& RecordingCameraSource::path() const { return impl_->path; }

Result<bool> RecordingCameraSource::Next(CameraFrameSet* out, int timeout_ms) {
  Impl& m = *impl_;
  auto got = m.source->Next(out, timeout_ms);
  if (!got.ok() || !*got) return got;
  const bool due = m.sets_seen++ % m.options.every_n == 0;
  if (due && !m.closed && !m.failed.load(std::memory_order_relaxed)) {
    if (!m.queue->TryPush(*out)) m.left_out.fetch_add(1, std::memory_order_relaxed);
  }
  return true;
}

CameraRecordingHealth RecordingCameraSource::RecordingHealth() const {
  CameraRecordingHealth health;
  health.sets_recorded = impl_->recorded.load(std::memory_order_relaxed);
  health.sets_left_out = impl_->left_out.load(std::memory_order_relaxed);
  health.bytes = impl_->bytes.load(std::memory_order_relaxed);
  if (impl_->failed.load()) health.error = impl_->Error().ToString();
  return health;
}

Status RecordingCameraSource::WriteQueued() {
  Impl& m = *impl_;
  if (m.options.writer_thread) {
    return FailedPrecondition(m.path.string() + ": the writer thread drains the queue");
  }
  if (m.closed) return m.Error();
  m.Drain();
  if (!m.failed.load()) m.Check(m.journal->FlushIfDue());
  return m.Error();
}

Status RecordingCameraSource::Close() {
  Impl& m = *impl_;
  if (m.closed) return m.Error();
  m.closed = true;
  if (m.writer.joinable()) {
    m.writer.request_stop();
    m.writer.join();
  } else {
    m.Drain();
  }
  if (!m.failed.load()) m.Check(m.journal->Close());
  return m.Error();
}

struct RecordedCameraSource::Impl {
  std::string name;
  RecordedCameraOptions options;
  Metadata metadata;
  std::optional<JournalReader> reader;  // the playing thread's
  JournalRecord record;
  CameraFrameSet next;  // read ahead: not yet due
  bool have_next = false;
  // Real time: when `next` is due on the steady clock, and the exposure of the set before it.
  int64_t due_ns = 0, last_exposure_ns = 0;
  bool started = false, stepped = false;
  size_t journal_warnings = 0;  // of reader->warnings(), copied into `warnings`
  size_t warnings_dropped = 0;
  std::vector<int64_t> last_sequence;  // per camera, -1 before its first image
  std::atomic<bool> ended{false};
  mutable std::mutex shared_mutex;  // guards what follows
  std::vector<std::string> warnings;
  CameraSourceHealth health;

  static Result<std::unique_ptr<Impl>> Open(Result<JournalReader> reader,
                                            std::string name,
                                            const RecordedCameraOptions& options) {
    if (!reader.ok()) return reader.status();
    if (reader->kind() != kCameraJournalKind) {
      return InvalidArgument(name + ": not a camera recording (a \"" + reader->kind() + "\" journal)");
    }
    auto metadata = ParseMetadata(reader->metadata(), name);
    if (!metadata.ok()) return metadata.status();
    auto impl = std::make_unique<Impl>();
    impl->name = std::move(name);
    impl->options = options;
    impl->metadata = std::move(metadata.value());
    impl->reader.emplace(std::move(reader.value()));
    impl->last_sequence.assign(impl->metadata.cameras.size(), -1);
    impl->health.cameras.resize(impl->metadata.cameras.size());
    for (CameraSourceHealth::Camera& camera : impl->health.cameras) camera.streaming = true;
    return impl;
  }

  void Warn(std::string warning) {
    std::lock_guard lock(shared_mutex);
    if (warnings.size() < kMaxWarnings) {
      warnings.push_back(std::move(warning));
    } else {
      ++warnings_dropped;
    }
  }
  void CopyJournalWarnings() {
    const std::vector<std::string>& from = reader->warnings();
    std::lock_guard lock(shared_mutex);
    for (; journal_warnings < from.size(); ++journal_warnings) warnings.push_back(from[journal_warnings]);
  }
  // The next camera set into `next`; false at the end.
  Result<bool> ReadNext() {
    while (true) {
      auto more = reader->Next(&record);
      CopyJournalWarnings();
      if (!more.ok()) return more.status();
      if (!*more) return false;
      const uint64_t record_at = reader->offset() - kJournalRecordHeaderBytes - record.payload.size();
      const uint64_t payload_at = record_at + kJournalRecordHeaderBytes;
      if (record.type != kSetRecord) {
        Warn(name + ": byte " + std::to_string(record_at) + ": record of type " +
             std::to_string(record.type) + " is not a camera set; skipped");
        continue;
      }
      size_t at = 0;
      const std::string wrong = DecodeSet(record.payload, metadata.cameras, &next, &at);
      if (wrong.empty()) return true;
      Warn(name + ": byte " + std::to_string(payload_at + at) + ": camera set record: " + wrong +
           "; skipped");
    }
  }
  void Count(const CameraFrameSet& set) {
    std::lock_guard lock(shared_mutex);
    ++health.sets;
    bool complete = true;
    for (size_t c = 0; c < set.images.size(); ++c) {
      const CameraImage& image = set.images[c];
      complete = complete && image.valid;
      if (!image.valid) continue;
      CameraSourceHealth::Camera& camera = health.cameras[c];
      ++camera.frames;
      // Both non-negative, so the gap cannot overflow; the sum saturates (damaged numbers).
      if (last_sequence[c] >= 0 && image.sequence > last_sequence[c]) {
        const int64_t gap = image.sequence - last_sequence[c] - 1;
        camera.dropped = gap > INT64_MAX - camera.dropped ? INT64_MAX : camera.dropped + gap;
      }
      last_sequence[c] = image.sequence;
    }
    if (!complete) ++health.incomplete_sets;
  }
  void End() {
    std::lock_guard lock(shared_mutex);
    if (warnings_dropped > 0) {
      warnings.push_back(name + ": " + std::to_string(warnings_dropped) + " more skipped records not listed");
      warnings_dropped = 0;
    }
    for (CameraSourceHealth::Camera& camera : health.cameras) {
      camera.streaming = false;
      camera.problem = "the recording has played out";
    }
    ended = true;
  }
};

RecordedCameraSource::RecordedCameraSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RecordedCameraSource::~RecordedCameraSource() = default;

Result<std::unique_ptr<RecordedCameraSource>> RecordedCameraSource::Open(
    const std::filesystem::path& path, const RecordedCameraOptions& options) {
  auto impl = Impl::Open(JournalReader::Open(path), path.string(), options);
  if (!impl.ok()) return impl.status();
  return std::unique_ptr<RecordedCameraSource>(new RecordedCameraSource(std::move(impl.value())));
}

Result<std::unique_ptr<RecordedCameraSource>> RecordedCameraSource::OpenBytes(
    std::span<const uint8_t> bytes, std::string name, const RecordedCameraOptions& options) {
  auto impl = Impl::Open(JournalReader::OpenBytes(bytes, name), name, options);
  if (!impl.ok()) return impl.status();
  return std::unique_ptr<RecordedCameraSource>(new RecordedCameraSource(std::move(impl.value())));
}

const std::vector<CameraInfo>& RecordedCameraSource::cameras() const { return impl_->metadata.cameras; }
int RecordedCameraSource::every_n() const { return impl_->metadata.every_n; }
bool RecordedCameraSource::finished() const { return impl_->ended.load(); }

CameraSourceHealth RecordedCameraSource::Health() const {
  std::lock_guard lock(impl_->shared_mutex);
  return impl_->health;
}

std::vector<std::string> RecordedCameraSource::warnings() const {
  std::lock_guard lock(impl_->shared_mutex);
  return impl_->warnings;
}

Result<bool> RecordedCameraSource::Next(CameraFrameSet* out, int timeout_ms) {
  Impl& m = *impl_;
  if (m.ended.load(std::memory_order_relaxed)) return false;
  if (!m.have_next) {
    auto more = m.ReadNext();
    if (!more.ok()) return more.status();
    if (!*more) {
      m.End();
      return false;
    }
    m.have_next = true;
  }
  if (m.options.real_time) {
    const int64_t now = SteadyNowNs();
    if (!m.started) {
      m.started = true;
      m.due_ns = now;
    } else if (!m.stepped) {
      m.due_ns += PacingStepNs(m.last_exposure_ns, m.next.exposure_ns);
    }
    m.stepped = true;
    if (m.due_ns > now) {
      const int64_t timeout_ns = std::max(timeout_ms, 0) * int64_t{1'000'000};
      if (m.due_ns - now > timeout_ns) {
        std::this_thread::sleep_for(std::chrono::nanoseconds(timeout_ns));
        return false;
      }
      std::this_thread::sleep_for(std::chrono::nanoseconds(m.due_ns - now));
    }
  }
  m.last_exposure_ns = m.next.exposure_ns;
  m.stepped = false;
  std::swap(*out, m.next);
  m.have_next = false;
  m.Count(*out);
  return true;
}

}  // namespace mimic::capture
