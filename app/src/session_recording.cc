#include "mimic/app/session_recording.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>

#include "mimic/app/frame_sequence.h"
#include "mimic/capture/c3d_writer.h"
#include "mimic/core/text_file.h"

namespace mimic::app {
namespace {

constexpr uint32_t kLabeledRecord = 1;
// An audio record's payload: i64 lost frames, i64 overruns, then the float samples.
constexpr uint32_t kAudioRecord = 1;
// The periods this far into the audio place it on the clock (see WriteSessionAudio).
constexpr double kAudioStartWindowSeconds = 1.0;
// Silence filled in for one gap at most: a wilder stamp is damage, not lost samples.
constexpr double kMaxAudioGapSeconds = 600.0;
// A jump forward this many frames is a new run rather than that many empty frames.
constexpr double kMaxGapSeconds = 600.0;

template <typename T>
void Put(std::vector<uint8_t>* out, T value) {
  const size_t at = out->size();
  out->resize(at + sizeof(T));
  std::memcpy(out->data() + at, &value, sizeof(T));
}

template <typename T>
bool Get(std::span<const uint8_t> bytes, size_t* at, T* value) {
  if (bytes.size() - *at < sizeof(T) || *at > bytes.size()) return false;
  std::memcpy(value, bytes.data() + *at, sizeof(T));
  *at += sizeof(T);
  return true;
}

std::span<const uint8_t> Bytes(const std::string& text) {
  return {reinterpret_cast<const uint8_t*>(text.data()), text.size()};
}

std::string Join(const std::filesystem::path& dir, const char* name) { return (dir / name).string(); }

// The stream's rate from consecutive frames: frame steps over timestamp steps, their median,
// snapped to a whole number when within 1 %.
double EstimateRate(std::vector<double> rates) {
  if (rates.empty()) return 0.0;
  std::nth_element(rates.begin(), rates.begin() + long(rates.size() / 2), rates.end());
  const double rate = rates[rates.size() / 2];
  const double whole = std::round(rate);
  return std::fabs(rate - whole) <= 0.01 * rate ? whole : rate;
}

// Puts frames into a C3D file by their stream numbers: holds late frames until the reorder window
// has passed them, starts a new run (continuing the file) when the sender restarts.
class RunPlacer {
 public:
  RunPlacer(capture::C3dStreamWriter* writer, double rate_hz, int64_t max_gap)
      : writer_(writer), rate_hz_(rate_hz), max_gap_(max_gap) {}

  Status Add(int64_t stream_number, LabeledFrame frame) {
    const FrameSequence::Kind kind = sequence_.Classify(stream_number);
    if (kind == FrameSequence::Kind::kDuplicate) return Status::Ok();
    if (kind == FrameSequence::Kind::kFirst) {
      file_first_ = stream_number % 65536;
      run_first_ = stream_number;
    } else if (kind == FrameSequence::Kind::kRestart ||
               (kind == FrameSequence::Kind::kInOrder && stream_number - newest_number_ > max_gap_)) {
      MIMIC_RETURN_IF_ERROR(Drain(INT64_MAX));
      run_offset_ = newest_index_ + 1;
      run_first_ = stream_number;
      Event restart;
      restart.label = "stream restarted";
      restart.context = "General";
      restart.description = "frame numbers started over at " + std::to_string(stream_number);
      restart.time_s = rate_hz_ > 0 ? double(run_offset_) / rate_hz_ : 0.0;
      writer_->AddEvent(std::move(restart));
    } else if (stream_number < run_first_) {
      ++unplaced_;  // older than the run's first frame: the file starts after it
      return Status::Ok();
    }
    const int64_t index = run_offset_ + (stream_number - run_first_);
    if (index > newest_index_) {
      newest_index_ = index;
      newest_number_ = stream_number;
    }
    frame.frame_number = file_first_ + index;
    pending_.emplace(index, std::move(frame));
    return Drain(newest_index_ - FrameSequence::kMaxLateFrames);
  }

  Status Finish() { return Drain(INT64_MAX); }
  const FrameSequenceCounts& counts() const { return sequence_.counts(); }
  int64_t unplaced() const { return unplaced_; }

 private:
  Status Drain(int64_t up_to_index) {
    while (!pending_.empty() && pending_.begin()->first <= up_to_index) {
      MIMIC_RETURN_IF_ERROR(writer_->Append(pending_.begin()->second));
      pending_.erase(pending_.begin());
    }
    return Status::Ok();
  }

  capture::C3dStreamWriter* writer_;
  double rate_hz_;
  int64_t max_gap_;
  FrameSequence sequence_;
  std::map<int64_t, LabeledFrame> pending_;
  int64_t file_first_ = 0, run_first_ = 0, run_offset_ = 0, newest_index_ = -1, newest_number_ = 0;
  int64_t unplaced_ = 0;
};

struct RawJournalMeta {
  natnet::Version version;
  bool forced = false;
};

Result<RawJournalMeta> ParseRawMeta(const capture::JournalReader& reader, const std::string& path) {
  const auto meta = nlohmann::json::parse(reader.metadata().begin(), reader.metadata().end(), nullptr, false);
  if (meta.is_discarded() || !meta.is_object() || !meta.contains("natnet_version") ||
      !meta["natnet_version"].is_string()) {
    return DataLoss(path + ": the journal's metadata lacks natnet_version");
  }
  auto version = natnet::ParseVersion(meta["natnet_version"].get<std::string>());
  if (!version.ok()) return DataLoss(path + ": " + version.status().message());
  const bool forced = meta.contains("version_forced") && meta["version_forced"] == true;
  return RawJournalMeta{*version, forced};
}

// Decodes the raw journal's frames in order, tracking the version as the server announced it.
class RawFrames {
 public:
  static Result<RawFrames> Open(const std::string& path) {
    auto reader = capture::JournalReader::Open(path);
    if (!reader.ok()) return reader.status();
    auto meta = ParseRawMeta(*reader, path);
    if (!meta.ok()) return meta.status();
    return RawFrames(std::move(reader.value()), *meta);
  }

  // The next decodable frame, or false at the end.
  Result<bool> Next(natnet::FrameOfData* frame, int64_t* arrival_ns) {
    while (true) {
      auto more = reader_.Next(&record_);
      if (!more.ok()) return more.status();
      if (!*more) return false;
      ++datagrams_;
      auto header = natnet::DecodeHeader(record_.payload);
      if (!header.ok()) {
        ++decode_errors_;
        continue;
      }
      const auto payload = std::span<const uint8_t>(record_.payload).subspan(4, header->payload_bytes);
      if (header->id == natnet::MessageId::kServerInfo && !meta_.forced) {
        natnet::ServerInfo info;
        if (natnet::DecodeServerInfo(payload, &info).ok()) meta_.version = info.natnet_version;
        continue;
      }
      if (header->id != natnet::MessageId::kFrameOfData) continue;
      if (!natnet::DecodeFrameOfData(payload, meta_.version, frame).ok()) {
        ++decode_errors_;
        continue;
      }
      *arrival_ns = record_.time_ns;
      return true;
    }
  }

  const natnet::Version& version() const { return meta_.version; }
  const capture::JournalReader& reader() const { return reader_; }
  int64_t datagrams() const { return datagrams_; }
  int64_t decode_errors() const { return decode_errors_; }

 private:
  RawFrames(capture::JournalReader reader, RawJournalMeta meta) : reader_(std::move(reader)), meta_(meta) {}
  capture::JournalReader reader_;
  RawJournalMeta meta_;
  capture::JournalRecord record_;
  int64_t datagrams_ = 0, decode_errors_ = 0;
};

Status PrepareOutput(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    return FailedPrecondition(path.string() + " exists already; mimic never overwrites a take");
  }
  // An interrupted conversion's leftover: the journals hold everything it had.
  std::filesystem::path partial = path;
  partial += ".partial";
  std::filesystem::remove(partial, ec);
  return Status::Ok();
}

// Mono 32-bit float WAV, written as it goes into PATH.partial and renamed into place by Close, so
// a failure never leaves a half file under the real name.
class WavWriter {
 public:
  static Result<WavWriter> Create(const std::filesystem::path& path, unsigned rate_hz) {
    WavWriter w(path, rate_hz);
    w.file_ = std::fopen(w.partial_.c_str(), "wb");
    if (w.file_ == nullptr) return IoError(w.partial_.string() + ": cannot create: " + std::strerror(errno));
    MIMIC_RETURN_IF_ERROR(w.WriteHeader());
    return w;
  }
  WavWriter(WavWriter&& o) noexcept
      : path_(std::move(o.path_)),
        partial_(std::move(o.partial_)),
        rate_hz_(o.rate_hz_),
        file_(std::exchange(o.file_, nullptr)),
        frames_(o.frames_) {}
  WavWriter& operator=(WavWriter&&) = delete;
  ~WavWriter() {
    if (file_ == nullptr) return;
    std::fclose(file_);
    std::error_code ec;
    std::filesystem::remove(partial_, ec);  // not closed: a failure, leave nothing
  }

  Status Append(std::span<const float> samples) {
    if (uint64_t(frames_ + int64_t(samples.size())) * 4 > kMaxDataBytes) {
      return Unsupported(path_.string() + ": more audio than a WAV file holds (4 GiB)");
    }
    if (std::fwrite(samples.data(), sizeof(float), samples.size(), file_) != samples.size()) {
      return IoError(partial_.string() + ": write failed: " + std::strerror(errno));
    }
    frames_ += int64_t(samples.size());
    return Status::Ok();
  }

  Status AppendSilence(int64_t frames) {
    static constexpr std::array<float, 1024> kSilence{};
    while (frames > 0) {
      const int64_t n = std::min<int64_t>(frames, int64_t(kSilence.size()));
      MIMIC_RETURN_IF_ERROR(Append(std::span(kSilence).first(size_t(n))));
      frames -= n;
    }
    return Status::Ok();
  }

  // The sizes into the header, to disk, then under the real name.
  Status Close() {
    Status closed = WriteHeader();
    if (closed.ok() && (std::fflush(file_) != 0 || ::fsync(fileno(file_)) != 0))
      closed = IoError(partial_.string() + ": write failed: " + std::strerror(errno));
    if (std::fclose(std::exchange(file_, nullptr)) != 0 && closed.ok())
      closed = IoError(partial_.string() + ": close failed: " + std::strerror(errno));
    std::error_code ec;
    if (closed.ok()) {
      std::filesystem::rename(partial_, path_, ec);
      if (ec)
        closed =
            IoError(path_.string() + ": cannot rename the finished .partial into place: " + ec.message());
    }
    if (!closed.ok()) std::filesystem::remove(partial_, ec);
    return closed;
  }

  int64_t frames() const { return frames_; }

 private:
  // RIFF header, "fmt " (IEEE float, 18 bytes), "fact" (the frame count non-PCM data carries), "data".
  static constexpr size_t kHeaderBytes = 58;
  static constexpr uint64_t kMaxDataBytes = 0xFFFFFFFFull - kHeaderBytes;

  WavWriter(std::filesystem::path path, unsigned rate_hz) : path_(std::move(path)), rate_hz_(rate_hz) {
    partial_ = path_;
    partial_ += ".partial";
  }

  Status WriteHeader() {
    const uint32_t data_bytes = uint32_t(frames_ * 4);
    std::vector<uint8_t> header;
    header.reserve(kHeaderBytes);
    // Byte by byte: GCC 12's -Wstringop-overflow misreads a range insert here under -O1.
    auto tag = [&](const char* four) {
      for (int i = 0; i < 4; ++i) header.push_back(uint8_t(four[i]));
    };
    tag("RIFF");
    Put(&header, uint32_t(kHeaderBytes - 8 + data_bytes));
    tag("WAVE");
    tag("fmt ");
    Put(&header, uint32_t(18));
    Put(&header, uint16_t(3));  // IEEE float
    Put(&header, uint16_t(1));  // mono
    Put(&header, uint32_t(rate_hz_));
    Put(&header, uint32_t(rate_hz_ * 4));
    Put(&header, uint16_t(4));
    Put(&header, uint16_t(32));
    Put(&header, uint16_t(0));
    tag("fact");
    Put(&header, uint32_t(4));
    Put(&header, uint32_t(frames_));
    tag("data");
    Put(&header, data_bytes);
    if (std::fseek(file_, 0, SEEK_SET) != 0 ||
        std::fwrite(header.data(), 1, header.size(), file_) != header.size() ||
        std::fseek(file_, 0, SEEK_END) != 0) {
      return IoError(partial_.string() + ": write failed: " + std::strerror(errno));
    }
    return Status::Ok();
  }

  std::filesystem::path path_, partial_;
  unsigned rate_hz_;
  std::FILE* file_ = nullptr;
  int64_t frames_ = 0;
};

}  // namespace

void FramePoints(const natnet::FrameOfData& frame, const natnet::Version& version, MarkerFrame* out) {
  out->frame_number = frame.frame_number;
  out->points.clear();
  if (version.AtLeast(2, 3)) {
    for (const natnet::LabeledMarker& m : frame.labeled_markers) {
      if (m.flags & natnet::kOccluded) continue;  // a model's prediction, not a measured point
      MarkerPoint p =
          MarkerPoint::Measured(m.position_m.cast<double>() * 1000.0, double(m.residual_m) * 1000.0);
      out->points.push_back(p);
    }
  } else {
    for (const Eigen::Vector3f& m : frame.other_markers_m) {
      out->points.push_back(MarkerPoint::Measured(m.cast<double>() * 1000.0));
    }
  }
}

Result<SessionRecorder> SessionRecorder::Create(const std::filesystem::path& dir,
                                                const std::vector<std::string>& labels,
                                                const SessionRecorderOptions& options) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IoError(dir.string() + ": cannot create the session folder: " + ec.message());
  for (const char* name : {kRawC3dName, kLabeledC3dName, kAudioWavName}) {
    if (std::filesystem::exists(dir / name)) {
      return FailedPrecondition(Join(dir, name) +
                                " exists: record into a new folder, mimic never overwrites a session");
    }
  }
  const std::string raw_meta = nlohmann::json{
      {"natnet_version", options.natnet_version.ToString()},
      {"version_forced", options.version_forced},
      {"source", options.source}}.dump();
  auto raw =
      capture::JournalWriter::Create(dir / kRawJournalName, "natnet-raw", Bytes(raw_meta), options.journal);
  if (!raw.ok()) return raw.status();
  std::optional<capture::JournalWriter> labeled;
  if (!labels.empty()) {
    const std::string labeled_meta = nlohmann::json{{"labels", labels}}.dump();
    auto writer = capture::JournalWriter::Create(
        dir / kLabeledJournalName, "labeled", Bytes(labeled_meta), options.journal);
    if (!writer.ok()) return writer.status();
    labeled.emplace(std::move(writer.value()));
  }
  std::optional<capture::JournalWriter> audio;
  if (options.audio_rate_hz > 0) {
    const std::string audio_meta =
        nlohmann::json{{"source", options.audio_source}, {"sample_rate_hz", options.audio_rate_hz}}.dump();
    auto writer =
        capture::JournalWriter::Create(dir / kAudioJournalName, "audio", Bytes(audio_meta), options.journal);
    if (!writer.ok()) return writer.status();
    audio.emplace(std::move(writer.value()));
  }
  SessionRecorder recorder(std::move(raw.value()), std::move(labeled), std::move(audio));
  recorder.scratch_.reserve(64 + 16 * labels.size());
  return recorder;
}

Status SessionRecorder::AppendDatagram(const capture::NatNetDatagram& datagram) {
  return raw_.Append(datagram.on_command_socket ? 1u : 0u, datagram.arrival_ns, datagram.bytes);
}

Status SessionRecorder::AppendLabeled(const LabeledFrame& frame, double stream_timestamp_s) {
  if (!labeled_) return FailedPrecondition("session recorder: no labels, so no labeled journal");
  scratch_.clear();
  Put(&scratch_, frame.frame_number);
  Put(&scratch_, stream_timestamp_s);
  Put(&scratch_, frame.capture_time_ns);
  Put(&scratch_, uint32_t(frame.markers.size()));
  for (const MarkerPoint& m : frame.markers) {
    const bool valid = m.valid && m.position_mm.allFinite();
    for (int k = 0; k < 3; ++k) Put(&scratch_, valid ? float(m.position_mm[k]) : 0.0f);
    Put(&scratch_, valid ? float(std::max(m.residual_mm, 0.0)) : -1.0f);
  }
  return labeled_->Append(kLabeledRecord, frame.arrival_time_ns, scratch_);
}

Status SessionRecorder::AppendAudio(int64_t start_ns,
                                    int64_t lost_frames,
                                    int64_t overruns,
                                    std::span<const float> samples) {
  if (!audio_) return FailedPrecondition("session recorder: no audio journal");
  scratch_.clear();
  Put(&scratch_, lost_frames);
  Put(&scratch_, overruns);
  const size_t at = scratch_.size();
  scratch_.resize(at + samples.size_bytes());
  std::memcpy(scratch_.data() + at, samples.data(), samples.size_bytes());
  return audio_->Append(kAudioRecord, start_ns, scratch_);
}

Status SessionRecorder::FlushIfDue() {
  Status raw = raw_.FlushIfDue();
  Status labeled = labeled_ ? labeled_->FlushIfDue() : Status::Ok();
  Status audio = audio_ ? audio_->FlushIfDue() : Status::Ok();
  return !raw.ok() ? raw : !labeled.ok() ? labeled : audio;
}

Status SessionRecorder::Close() {
  Status raw = raw_.Close();
  Status labeled = labeled_ ? labeled_->Close() : Status::Ok();
  Status audio = audio_ ? audio_->Close() : Status::Ok();
  return !raw.ok() ? raw : !labeled.ok() ? labeled : audio;
}

std::string SessionC3dReport::ToText() const {
  char text[512];
  std::snprintf(
      text,
      sizeof text,
      "%lld datagrams (%lld undecodable), %lld frames received at %.3g Hz: %lld duplicates, %lld out of "
      "order, %lld never arrived, %lld restarts; raw.c3d %lld frames x %zu points, labeled.c3d %lld frames",
      (long long)datagrams,
      (long long)decode_errors,
      (long long)frames_received,
      rate_hz,
      (long long)duplicates,
      (long long)out_of_order,
      (long long)missing,
      (long long)restarts,
      (long long)raw_frames,
      raw_points,
      (long long)labeled_frames);
  std::string out = text;
  for (const std::string& w : warnings) out += "\nwarning: " + w;
  return out;
}

Result<SessionC3dReport> WriteSessionC3d(const std::filesystem::path& dir,
                                         const std::function<void(double)>& progress) {
  const std::string raw_path = Join(dir, kRawJournalName);
  std::error_code ec;
  const uintmax_t raw_size = std::filesystem::file_size(raw_path, ec);
  if (ec) return NotFound(raw_path + ": no raw journal: " + ec.message());
  const std::filesystem::path labeled_path = dir / kLabeledJournalName;
  const bool has_labeled = std::filesystem::exists(labeled_path);
  const uintmax_t labeled_size = has_labeled ? std::filesystem::file_size(labeled_path, ec) : 0;
  const double total = double(2 * raw_size + labeled_size);
  auto report_progress = [&](double done_bytes) {
    if (progress) progress(total > 0 ? done_bytes / total : 1.0);
  };

  // Pass 1: the rate, and the most points a frame carries.
  SessionC3dReport report;
  std::vector<double> timestamp_rates, arrival_rates;
  {
    auto frames = RawFrames::Open(raw_path);
    if (!frames.ok()) return frames.status();
    natnet::FrameOfData frame;
    MarkerFrame points;
    int64_t arrival = 0, last_number = 0, last_arrival = 0;
    double last_timestamp = 0.0;
    bool have_last = false;
    for (int64_t n = 0;; ++n) {
      auto more = frames->Next(&frame, &arrival);
      if (!more.ok()) return more.status();
      if (!*more) break;
      FramePoints(frame, frames->version(), &points);
      report.raw_points = std::max(report.raw_points, points.points.size());
      const int64_t step = int64_t(frame.frame_number) - last_number;
      if (have_last && step > 0 && step < 16) {
        if (frame.timestamp_s > last_timestamp)
          timestamp_rates.push_back(double(step) / (frame.timestamp_s - last_timestamp));
        if (arrival > last_arrival)
          arrival_rates.push_back(double(step) * 1e9 / double(arrival - last_arrival));
      }
      last_number = frame.frame_number;
      last_timestamp = frame.timestamp_s;
      last_arrival = arrival;
      have_last = true;
      if (n % 4096 == 0) report_progress(double(frames->reader().offset()));
    }
    report.datagrams = frames->datagrams();
    report.decode_errors = frames->decode_errors();
    for (const std::string& w : frames->reader().warnings()) report.warnings.push_back(raw_path + ": " + w);
  }
  report.rate_hz = EstimateRate(timestamp_rates.size() >= 2 ? timestamp_rates : arrival_rates);
  if (!(report.rate_hz > 0.0)) {
    report.rate_hz = 120.0;
    report.warnings.push_back("fewer than two consecutive frames: the rate is taken as 120 Hz");
  }
  const int64_t max_gap = int64_t(report.rate_hz * kMaxGapSeconds);
  capture::C3dWriteOptions write_options;
  write_options.max_frame_gap = max_gap;
  write_options.sync_each_flush = false;  // the journals are the durable record; one sync at close

  // Pass 2: raw.c3d.
  {
    MIMIC_RETURN_IF_ERROR(PrepareOutput(dir / kRawC3dName));
    Session layout;
    layout.point_rate_hz = report.rate_hz;
    for (size_t i = 0; i < report.raw_points; ++i) {
      char label[32];
      std::snprintf(label, sizeof label, "M%03zu", i + 1);
      layout.labels.push_back(label);
    }
    auto writer = capture::C3dStreamWriter::Create(dir / kRawC3dName, layout, write_options);
    if (!writer.ok()) return writer.status();
    auto frames = RawFrames::Open(raw_path);
    if (!frames.ok()) return frames.status();
    RunPlacer placer(&*writer, report.rate_hz, max_gap);
    natnet::FrameOfData frame;
    MarkerFrame points;
    LabeledFrame out;
    int64_t arrival = 0;
    for (int64_t n = 0;; ++n) {
      auto more = frames->Next(&frame, &arrival);
      if (!more.ok()) return more.status();
      if (!*more) break;
      FramePoints(frame, frames->version(), &points);
      out.markers.assign(report.raw_points, MarkerPoint{});
      std::copy(points.points.begin(), points.points.end(), out.markers.begin());
      out.arrival_time_ns = arrival;
      MIMIC_RETURN_IF_ERROR(placer.Add(frame.frame_number, out));
      if (n % 4096 == 0) report_progress(double(raw_size + frames->reader().offset()));
    }
    MIMIC_RETURN_IF_ERROR(placer.Finish());
    MIMIC_RETURN_IF_ERROR(writer->Close());
    report.raw_frames = writer->frames_written();
    const FrameSequenceCounts& counts = placer.counts();
    report.frames_received = counts.received;
    report.duplicates = counts.duplicates;
    report.out_of_order = counts.out_of_order;
    report.missing = counts.missing;
    report.restarts = counts.restarts;
    if (placer.unplaced() > 0) {
      report.warnings.push_back(
          std::to_string(placer.unplaced()) +
          " frames arrived late, older than the first frame of their run, and are only in the journal");
    }
  }

  // Pass 3: labeled.c3d.
  if (has_labeled) {
    MIMIC_RETURN_IF_ERROR(PrepareOutput(dir / kLabeledC3dName));
    auto reader = capture::JournalReader::Open(labeled_path);
    if (!reader.ok()) return reader.status();
    const auto meta =
        nlohmann::json::parse(reader->metadata().begin(), reader->metadata().end(), nullptr, false);
    if (meta.is_discarded() || !meta.contains("labels") || !meta["labels"].is_array()) {
      return DataLoss(labeled_path.string() + ": the journal's metadata lacks labels");
    }
    Session layout;
    layout.point_rate_hz = report.rate_hz;
    for (const auto& label : meta["labels"]) {
      if (!label.is_string()) return DataLoss(labeled_path.string() + ": a label is not a string");
      layout.labels.push_back(label.get<std::string>());
    }
    auto writer = capture::C3dStreamWriter::Create(dir / kLabeledC3dName, layout, write_options);
    if (!writer.ok()) return writer.status();
    RunPlacer placer(&*writer, report.rate_hz, max_gap);
    capture::JournalRecord record;
    LabeledFrame frame;
    frame.markers.resize(layout.labels.size());
    for (int64_t n = 0;; ++n) {
      auto more = reader->Next(&record);
      if (!more.ok()) return more.status();
      if (!*more) break;
      const std::span<const uint8_t> bytes = record.payload;
      size_t at = 0;
      int64_t number = 0;
      double timestamp = 0.0;
      uint32_t count = 0;
      if (!Get(bytes, &at, &number) || !Get(bytes, &at, &timestamp) ||
          !Get(bytes, &at, &frame.capture_time_ns) || !Get(bytes, &at, &count) ||
          count != layout.labels.size() || bytes.size() - at != size_t(count) * 16) {
        report.warnings.push_back(labeled_path.string() + ": record " + std::to_string(n) +
                                  " is not a labeled frame of " + std::to_string(layout.labels.size()) +
                                  " markers; skipped");
        continue;
      }
      for (MarkerPoint& m : frame.markers) {
        float xyz[3], residual;
        for (float& v : xyz) Get(bytes, &at, &v);
        Get(bytes, &at, &residual);
        m = residual >= 0.0f ? MarkerPoint::Measured(Eigen::Vector3d(xyz[0], xyz[1], xyz[2]), residual)
                             : MarkerPoint{};
      }
      frame.arrival_time_ns = record.time_ns;
      MIMIC_RETURN_IF_ERROR(placer.Add(number, frame));
      if (n % 4096 == 0) report_progress(double(2 * raw_size + reader->offset()));
    }
    MIMIC_RETURN_IF_ERROR(placer.Finish());
    MIMIC_RETURN_IF_ERROR(writer->Close());
    report.labeled_frames = writer->frames_written();
    for (const std::string& w : reader->warnings())
      report.warnings.push_back(labeled_path.string() + ": " + w);
  }
  report_progress(total);
  return report;
}

std::string SessionAudioReport::ToText() const {
  char text[512];
  std::snprintf(text,
                sizeof text,
                "audio.wav %.2f s at %u Hz from %s, %lld overruns (%.3f s of silence in their place), ",
                rate_hz > 0 ? double(samples) / rate_hz : 0.0,
                rate_hz,
                source.c_str(),
                (long long)overruns,
                rate_hz > 0 ? double(filled_samples) / rate_hz : 0.0);
  std::string out = text;
  if (offset_s) {
    std::snprintf(text, sizeof text, "starting %+.4f s from the first marker frame", *offset_s);
    out += text;
  } else {
    out += "no marker frame to place it against";
  }
  for (const std::string& w : warnings) out += "\nwarning: " + w;
  return out;
}

Result<SessionAudioReport> WriteSessionAudio(const std::filesystem::path& dir) {
  const std::string journal_path = Join(dir, kAudioJournalName);
  auto reader = capture::JournalReader::Open(journal_path);
  if (!reader.ok()) return reader.status();
  const auto meta =
      nlohmann::json::parse(reader->metadata().begin(), reader->metadata().end(), nullptr, false);
  if (meta.is_discarded() || !meta.is_object() || !meta.contains("sample_rate_hz") ||
      !meta["sample_rate_hz"].is_number_unsigned() || meta["sample_rate_hz"].get<unsigned>() == 0) {
    return DataLoss(journal_path + ": the journal's metadata lacks sample_rate_hz");
  }
  SessionAudioReport report;
  report.rate_hz = meta["sample_rate_hz"].get<unsigned>();
  if (meta.contains("source") && meta["source"].is_string())
    report.source = meta["source"].get<std::string>();
  const double rate = report.rate_hz;

  // The first marker frame, which raw.c3d starts with.
  const std::string raw_path = Join(dir, kRawJournalName);
  if (auto frames = RawFrames::Open(raw_path); frames.ok()) {
    natnet::FrameOfData frame;
    int64_t arrival_ns = 0;
    auto first = frames->Next(&frame, &arrival_ns);
    if (first.ok() && *first) {
      report.first_marker_arrival_ns = arrival_ns;
      report.first_marker_frame_number = frame.frame_number;
    }
  } else {
    report.warnings.push_back(frames.status().message() + ": the audio is not placed against the markers");
  }

  MIMIC_RETURN_IF_ERROR(PrepareOutput(dir / kAudioWavName));
  auto writer = WavWriter::Create(dir / kAudioWavName, report.rate_hz);
  if (!writer.ok()) return writer.status();
  // Each period's stamp, less the time of the samples before it, is an estimate of when the first
  // sample was captured. A stamp can only be late (the capture thread was held up between the
  // device's count and the clock), never early, so the earliest over the first second is taken.
  std::optional<int64_t> start_ns;
  capture::JournalRecord record;
  std::vector<float> samples;
  uint64_t skipped = 0;
  int64_t expected_ns = 0;  // where the next period starts if nothing is lost
  for (int64_t n = 0;; ++n) {
    auto more = reader->Next(&record);
    if (!more.ok()) return more.status();
    if (!*more) break;
    const std::span<const uint8_t> bytes = record.payload;
    size_t at = 0;
    int64_t lost = 0, overruns = 0;
    if (record.type != kAudioRecord || !Get(bytes, &at, &lost) || !Get(bytes, &at, &overruns) ||
        (bytes.size() - at) % sizeof(float) != 0 || lost < 0 || overruns < 0) {
      report.warnings.push_back(journal_path + ": record " + std::to_string(n) +
                                " is not an audio period; skipped");
      continue;
    }
    if (!start_ns) {
      lost = 0;  // nothing was recorded before the first period
    } else if (reader->bytes_skipped() > skipped) {
      // Damaged records in between: the stamps say how much is missing.
      lost = std::max<int64_t>(lost, std::llround(double(record.time_ns - expected_ns) * 1e-9 * rate));
    }
    skipped = reader->bytes_skipped();
    if (double(lost) > kMaxAudioGapSeconds * rate) {
      report.warnings.push_back(journal_path + ": record " + std::to_string(n) + " follows a gap of " +
                                std::to_string(double(lost) / rate) + " s; no silence filled in");
      lost = 0;
    }
    MIMIC_RETURN_IF_ERROR(writer->AppendSilence(lost));
    report.filled_samples += lost;
    report.overruns += overruns;
    const int64_t position_ns = int64_t(double(writer->frames()) * 1e9 / rate);
    if (!start_ns ||
        (position_ns < int64_t(kAudioStartWindowSeconds * 1e9) && record.time_ns - position_ns < *start_ns))
      start_ns = record.time_ns - position_ns;
    const size_t count = (bytes.size() - at) / sizeof(float);
    samples.resize(count);
    std::memcpy(samples.data(), bytes.data() + at, count * sizeof(float));
    MIMIC_RETURN_IF_ERROR(writer->Append(samples));
    expected_ns = record.time_ns + int64_t(double(count) * 1e9 / rate);
    report.end_ns = expected_ns;
  }
  MIMIC_RETURN_IF_ERROR(writer->Close());
  for (const std::string& w : reader->warnings()) report.warnings.push_back(journal_path + ": " + w);
  report.samples = writer->frames();
  report.start_ns = start_ns.value_or(0);
  if (start_ns && report.end_ns > *start_ns)
    report.clock_rate_hz = double(report.samples) * 1e9 / double(report.end_ns - *start_ns);
  if (start_ns && report.first_marker_arrival_ns)
    report.offset_s = double(*start_ns - *report.first_marker_arrival_ns) * 1e-9;

  nlohmann::json info = {{"file", kAudioWavName},
                         {"source", report.source},
                         {"sample_rate_hz", report.rate_hz},
                         {"samples", report.samples},
                         {"duration_s", double(report.samples) / rate},
                         {"offset_s", nullptr},
                         {"start_ns", report.start_ns},
                         {"end_ns", report.end_ns},
                         {"first_marker_arrival_ns", nullptr},
                         {"first_marker_frame_number", nullptr},
                         {"clock_rate_hz", report.clock_rate_hz},
                         {"overruns", report.overruns},
                         {"filled_samples", report.filled_samples}};
  if (report.offset_s) info["offset_s"] = *report.offset_s;
  if (report.first_marker_arrival_ns) {
    info["first_marker_arrival_ns"] = *report.first_marker_arrival_ns;
    info["first_marker_frame_number"] = report.first_marker_frame_number;
  }
  MIMIC_RETURN_IF_ERROR(WriteTextFile(dir / kAudioInfoName, info.dump(2) + "\n"));
  return report;
}

}  // namespace mimic::app
