#include "mimic/capture/c3d_writer.h"

#include <fcntl.h>
#include <stdio.h>  // renameat2
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <map>

#include "c3d_codec.h"
#include "durable_file.h"
#include "mimic/core/version.h"

namespace mimic::capture {
namespace {

using c3d::kBlockBytes;

constexpr int kMaxEntriesPerParameter = 255;  // a char array's count is one byte
constexpr size_t kMaxEvents = 255;            // EVENT:TIMES is (2, n) with n in a byte

std::vector<int> TwoWords(int64_t v) { return {int(v & 0xFFFF), int((v >> 16) & 0xFFFF)}; }

std::string Upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = (c >= 'a' && c <= 'z') ? char(c - 32) : c;
  return out;
}

void PutU16(uint8_t* p, uint32_t v) {
  p[0] = uint8_t(v & 0xFF);
  p[1] = uint8_t((v >> 8) & 0xFF);
}
void PutF32(uint8_t* p, float f) { std::memcpy(p, &f, 4); }  // Intel is little-endian IEEE

// Splits values into NAME, NAME2, NAME3... of at most 255 entries each, the C3D convention for
// more than 255 labels.
void SetSplitStrings(C3dParameters* params,
                     std::string_view group,
                     std::string_view name,
                     const std::vector<std::string>& values,
                     const std::string& description) {
  size_t part = 1;
  for (size_t at = 0; at == 0 || at < values.size(); at += kMaxEntriesPerParameter, ++part) {
    const auto end = values.begin() + long(std::min(values.size(), at + kMaxEntriesPerParameter));
    std::vector<std::string> chunk(values.begin() + long(at), end);
    C3dParameter p = C3dParameter::Chars(
        part == 1 ? std::string(name) : std::string(name) + std::to_string(part), chunk, description);
    // A char array of n entries keeps two dimensions even when n is 1, so readers see a list.
    if (p.dimensions.size() == 1) p.dimensions.push_back(1);
    params->Set(group, std::move(p));
    if (values.empty()) break;
  }
}

void SetSplitFloats(C3dParameters* params,
                    std::string_view group,
                    std::string_view name,
                    const std::vector<float>& values,
                    const std::string& description) {
  size_t part = 1;
  for (size_t at = 0; at == 0 || at < values.size(); at += kMaxEntriesPerParameter, ++part) {
    const auto end = values.begin() + long(std::min(values.size(), at + kMaxEntriesPerParameter));
    params->Set(group,
                C3dParameter::Floats(part == 1 ? std::string(name) : std::string(name) + std::to_string(part),
                                     std::vector<float>(values.begin() + long(at), end),
                                     description));
    if (values.empty()) break;
  }
}

void RemoveSplit(C3dParameters* params, std::string_view group, std::string_view name) {
  params->Remove(group, name);
  for (int i = 2; i < 1000 && params->Find(group, std::string(name) + std::to_string(i)); ++i) {
    params->Remove(group, std::string(name) + std::to_string(i));
  }
}

void Lock(C3dParameters* params, std::string_view group, std::initializer_list<std::string_view> names) {
  for (auto& g : params->groups) {
    if (!C3dNameEquals(g.name, group)) continue;
    for (auto& p : g.parameters) {
      for (auto n : names) p.locked = p.locked || C3dNameEquals(p.name, n);
    }
  }
}

// Where the data section starts and how many frames it holds, as the parameters state them.
struct DataExtent {
  uint64_t data_block = 0;
  int64_t first_frame = 1;
  int64_t frames = 0;
};

// The full parameter set for a session with the given extent. Stream writers patch the counts in
// place as frames arrive.
C3dParameters BuildParameters(const Session& s,
                              const C3dWriteOptions& options,
                              double scale,
                              const DataExtent& extent) {
  C3dParameters params;
  if (options.carry_parameters != nullptr) params = *options.carry_parameters;
  for (const char* owned : {"EVENT", "MANUFACTURER"}) params.RemoveGroup(owned);
  for (const char* name : {"USED", "SCALE", "RATE", "DATA_START", "FRAMES", "LONG_FRAMES", "UNITS"}) {
    params.Remove("POINT", name);
  }
  for (const char* name : {"LABELS", "DESCRIPTIONS"}) RemoveSplit(&params, "POINT", name);
  for (const char* name : {"USED", "RATE", "GEN_SCALE", "FORMAT", "BITS"}) params.Remove("ANALOG", name);
  for (const char* name : {"LABELS", "DESCRIPTIONS", "UNITS", "SCALE", "OFFSET"}) {
    RemoveSplit(&params, "ANALOG", name);
  }
  params.Remove("TRIAL", "ACTUAL_START_FIELD");
  params.Remove("TRIAL", "ACTUAL_END_FIELD");
  // Keep POINT, ANALOG and TRIAL first and in this order, as writers conventionally do.
  params.GetOrAddGroup("POINT", "3-D point parameters");
  params.GetOrAddGroup("ANALOG", "Analog data parameters");
  params.GetOrAddGroup("TRIAL", "Trial information");
  auto rank = [](const C3dGroup& g) {
    if (C3dNameEquals(g.name, "POINT")) return 0;
    if (C3dNameEquals(g.name, "ANALOG")) return 1;
    if (C3dNameEquals(g.name, "TRIAL")) return 2;
    return 3;
  };
  std::stable_sort(params.groups.begin(), params.groups.end(), [&](const C3dGroup& a, const C3dGroup& b) {
    return rank(a) < rank(b);
  });
  for (size_t i = 0; i < params.groups.size(); ++i) params.groups[i].id = int(i + 1);

  params.Set("POINT", C3dParameter::Int16("USED", int(s.labels.size()), "Number of points"));
  params.Set(
      "POINT",
      C3dParameter::Float("SCALE", float(-scale), "Negative: float storage; |scale| is the residual unit"));
  params.Set("POINT", C3dParameter::Float("RATE", float(s.point_rate_hz), "Frames per second"));
  params.Set("POINT",
             C3dParameter::Int16("DATA_START", int(extent.data_block), "First block of the data section"));
  params.Set(
      "POINT",
      C3dParameter::Int16(
          "FRAMES", int(std::min<int64_t>(extent.frames, 65535)), "Frames; 65535 means see LONG_FRAMES"));
  params.Set(
      "POINT",
      C3dParameter::Float("LONG_FRAMES", float(extent.frames), "Frames, for takes of 65535 frames or more"));
  params.Set("POINT", C3dParameter::Chars("UNITS", {"mm"}));
  SetSplitStrings(&params, "POINT", "LABELS", s.labels, "Point labels");
  if (!s.descriptions.empty()) SetSplitStrings(&params, "POINT", "DESCRIPTIONS", s.descriptions, "");

  const AnalogData& a = s.analog;
  params.Set("ANALOG", C3dParameter::Int16("USED", int(a.channels.size()), "Analog channels"));
  params.Set(
      "ANALOG",
      C3dParameter::Float("RATE", float(a.channels.empty() ? 0.0 : a.rate_hz), "Analog samples per second"));
  params.Set("ANALOG", C3dParameter::Float("GEN_SCALE", float(a.gen_scale)));
  params.Set("ANALOG", C3dParameter::Chars("FORMAT", {"SIGNED"}));
  if (!a.channels.empty()) {
    std::vector<std::string> labels, descriptions, units;
    std::vector<float> scales, offsets;
    bool integral_offsets = true;
    for (const auto& c : a.channels) {
      labels.push_back(c.label);
      descriptions.push_back(c.description);
      units.push_back(c.unit);
      scales.push_back(float(c.scale));
      offsets.push_back(float(c.offset));
      integral_offsets =
          integral_offsets && c.offset == std::round(c.offset) && c.offset >= -32768.0 && c.offset <= 32767.0;
    }
    SetSplitStrings(&params, "ANALOG", "LABELS", labels, "Channel labels");
    SetSplitStrings(&params, "ANALOG", "DESCRIPTIONS", descriptions, "");
    SetSplitStrings(&params, "ANALOG", "UNITS", units, "");
    SetSplitFloats(&params, "ANALOG", "SCALE", scales, "");
    // Offsets are int16 by convention; other values (unsigned channels, fractions) need float.
    if (integral_offsets) {
      for (size_t at = 0, part = 1; at < offsets.size(); at += kMaxEntriesPerParameter, ++part) {
        std::vector<int> chunk;
        for (size_t i = at; i < std::min(offsets.size(), at + kMaxEntriesPerParameter); ++i) {
          chunk.push_back(int(offsets[i]));
        }
        params.Set("ANALOG",
                   C3dParameter::Int16s(part == 1 ? "OFFSET" : "OFFSET" + std::to_string(part), chunk));
      }
    } else {
      SetSplitFloats(&params, "ANALOG", "OFFSET", offsets, "");
    }
  }
  params.Set("TRIAL",
             C3dParameter::Int16s(
                 "ACTUAL_START_FIELD", TwoWords(extent.first_frame), "First frame number, two 16-bit words"));
  params.Set("TRIAL",
             C3dParameter::Int16s("ACTUAL_END_FIELD",
                                  TwoWords(extent.first_frame + extent.frames - 1),
                                  "Last frame number, two 16-bit words"));

  if (!s.events.empty()) {
    std::vector<std::string> labels, contexts, descriptions;
    std::vector<float> times;
    const std::span<const Event> events(s.events.data(), std::min(s.events.size(), kMaxEvents));
    for (const auto& e : events) {
      labels.push_back(e.label);
      contexts.push_back(e.context);
      descriptions.push_back(e.description);
      const double minutes = std::floor(e.time_s / 60.0);
      times.push_back(float(minutes));
      times.push_back(float(e.time_s - 60.0 * minutes));
    }
    params.GetOrAddGroup("EVENT", "Events");
    params.Set("EVENT", C3dParameter::Int16("USED", int(events.size()), "Events"));
    C3dParameter t = C3dParameter::Floats("TIMES", times, "Minutes and seconds since frame number 1");
    t.dimensions = {2, int(events.size())};
    params.Set("EVENT", std::move(t));
    SetSplitStrings(&params, "EVENT", "LABELS", labels, "");
    SetSplitStrings(&params, "EVENT", "CONTEXTS", contexts, "");
    SetSplitStrings(&params, "EVENT", "DESCRIPTIONS", descriptions, "");
  }
  params.GetOrAddGroup("MANUFACTURER", "Software that wrote the file");
  params.Set("MANUFACTURER", C3dParameter::Chars("COMPANY", {"mimic"}));
  params.Set("MANUFACTURER", C3dParameter::Chars("SOFTWARE", {options.software}));
  params.Set("MANUFACTURER", C3dParameter::Chars("VERSION_LABEL", {kMimicVersion}));

  Lock(&params, "POINT", {"USED", "DATA_START", "FRAMES", "LONG_FRAMES", "SCALE"});
  Lock(&params, "ANALOG", {"USED"});
  Lock(&params, "TRIAL", {"ACTUAL_START_FIELD", "ACTUAL_END_FIELD"});
  return params;
}

struct EncodedParameters {
  std::vector<uint8_t> bytes;             // the records, starting after the 4-byte section header
  std::map<std::string, size_t> data_at;  // "GROUP:NAME" in upper case -> offset of its data
};

// Serialises records with exact next-offsets; the last record's offset is 0, as readers that
// stop on it expect.
EncodedParameters EncodeParameters(const C3dParameters& params) {
  EncodedParameters out;
  std::vector<uint8_t>& b = out.bytes;
  size_t last_offset_at = 0;
  auto put_name = [&](const std::string& name, bool locked, int id) {
    const size_t n = std::min<size_t>(name.size(), 127);
    b.push_back(uint8_t(int8_t(locked ? -int(n) : int(n))));
    b.push_back(uint8_t(int8_t(id)));
    b.insert(b.end(), name.begin(), name.begin() + long(n));
    last_offset_at = b.size();
    b.push_back(0);
    b.push_back(0);
  };
  auto put_description = [&](const std::string& d) {
    const size_t n = std::min<size_t>(d.size(), 255);
    b.push_back(uint8_t(n));
    b.insert(b.end(), d.begin(), d.begin() + long(n));
  };
  auto close_record = [&] { PutU16(&b[last_offset_at], uint32_t(b.size() - last_offset_at)); };
  for (const auto& g : params.groups) {
    put_name(g.name, g.locked, -g.id);
    put_description(g.description);
    close_record();
  }
  for (const auto& g : params.groups) {
    for (const auto& p : g.parameters) {
      put_name(p.name, p.locked, g.id);
      b.push_back(uint8_t(int8_t(p.type)));
      b.push_back(uint8_t(p.dimensions.size()));
      for (int d : p.dimensions) b.push_back(uint8_t(d));
      out.data_at[Upper(g.name) + ":" + Upper(p.name)] = b.size();
      b.insert(b.end(), p.data.begin(), p.data.end());
      put_description(p.description);
      close_record();
    }
  }
  if (last_offset_at != 0) PutU16(&b[last_offset_at], 0);
  return out;
}

double DerivedScale(const Session& s) {
  double max_abs = 0.0;
  for (int64_t f = 0; f < s.frame_count(); ++f) {
    for (const auto& m : s.Frame(f)) {
      if (m.valid) max_abs = std::max(max_abs, m.position_mm.cwiseAbs().maxCoeff());
    }
  }
  return max_abs > 0.0 ? max_abs / 32000.0 : 0.1;
}

}  // namespace

Status C3dWriteOptions::Validate() const {
  if (!(point_scale >= 0.0) || !std::isfinite(point_scale)) {
    return InvalidArgument("C3D writer: point_scale must be >= 0, got " + std::to_string(point_scale));
  }
  if (!(flush_interval_s > 0.0)) {
    return InvalidArgument("C3D writer: flush_interval_s must be positive");
  }
  if (reserve_parameter_blocks < 0 || reserve_parameter_blocks > 100) {
    return InvalidArgument("C3D writer: reserve_parameter_blocks must be in 0..100");
  }
  if (max_frame_gap < 0) return InvalidArgument("C3D writer: max_frame_gap must be >= 0");
  return Status::Ok();
}

Result<C3dStreamWriter> C3dStreamWriter::Create(const std::filesystem::path& path,
                                                const Session& layout,
                                                const C3dWriteOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (!(layout.point_rate_hz > 0.0)) {
    return InvalidArgument(path.string() + ": cannot record at a point rate of " +
                           std::to_string(layout.point_rate_hz) + " Hz");
  }
  if (layout.labels.size() > 65535 || layout.analog.channels.size() > 65535) {
    return InvalidArgument(path.string() + ": C3D holds at most 65535 points and channels");
  }
  if (!layout.analog.channels.empty() &&
      (layout.analog.samples_per_frame <= 0 || layout.analog.samples_per_frame > 65535)) {
    return InvalidArgument(path.string() + ": analog samples per frame must be in 1..65535");
  }
  if (layout.first_frame_number < 0) {
    return InvalidArgument(path.string() + ": frame numbers must not be negative");
  }
  std::error_code ec;
  if (!options.overwrite && std::filesystem::exists(path, ec)) {
    return FailedPrecondition(path.string() + ": exists; mimic never overwrites a take");
  }

  C3dStreamWriter w;
  w.path_ = path;
  w.partial_path_ = path;
  w.partial_path_ += ".partial";
  w.options_ = options;
  w.layout_ = layout.WithoutFrames();
  w.scale_ = options.point_scale > 0.0 ? options.point_scale : 0.1;
  w.frames_per_flush_ = std::max<int64_t>(1, std::llround(options.flush_interval_s * layout.point_rate_hz));
  w.next_frame_number_ = layout.first_frame_number;

  // Size the parameter section once, with room for events added while recording; the data starts
  // after it and never moves.
  const EncodedParameters probe = EncodeParameters(BuildParameters(w.layout_, options, w.scale_, {}));
  w.parameter_blocks_ =
      (4 + probe.bytes.size() + kBlockBytes - 1) / kBlockBytes + uint64_t(options.reserve_parameter_blocks);
  if (w.parameter_blocks_ > 255) {
    return InvalidArgument(path.string() + ": the parameter section needs " +
                           std::to_string(w.parameter_blocks_) + " blocks, C3D allows 255");
  }
  w.file_bytes_ = (1 + w.parameter_blocks_) * kBlockBytes;  // where frame 0 goes

  // O_EXCL: a leftover .partial is a take that never closed; it must be recovered, not replaced.
  w.fd_.value = ::open(w.partial_path_.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (w.fd_.value < 0) return IoError(Errno("cannot create", w.partial_path_));
  std::vector<uint8_t> header(kBlockBytes, 0);
  header[0] = 2;
  header[1] = c3d::kKeyByte;
  PutU16(&header[2], uint32_t(layout.labels.size()));
  PutU16(&header[4], uint32_t(layout.analog.SamplesPerFrameAllChannels()));
  PutU16(&header[10], 0);  // max interpolation gap: mimic does not interpolate while recording
  PutF32(&header[12], float(-w.scale_));
  PutU16(&header[16], uint32_t(w.parameter_blocks_ + 2));
  PutU16(&header[18], uint32_t(layout.analog.channels.empty() ? 0 : layout.analog.samples_per_frame));
  PutF32(&header[20], float(layout.point_rate_hz));
  PutU16(&header[(150 - 1) * 2], c3d::kEventLabelKey);
  Status started = w.WriteAt(0, header);
  if (started.ok()) started = w.WriteParameterSection();
  if (started.ok()) started = SyncDirectory(w.partial_path_);
  if (!started.ok()) {
    // Nothing is recorded yet: leave no half-made file behind, and no writer to close.
    ::close(std::exchange(w.fd_.value, -1));
    std::filesystem::remove(w.partial_path_, ec);
    return started;
  }
  w.missing_frame_.resize((layout.labels.size() * 4 + layout.analog.SamplesPerFrameAllChannels()) * 4, 0);
  for (size_t i = 0; i < layout.labels.size(); ++i) PutF32(&w.missing_frame_[i * 16 + 12], -1.0f);
  return w;
}

C3dStreamWriter::C3dStreamWriter(C3dStreamWriter&&) noexcept = default;

C3dStreamWriter::~C3dStreamWriter() {
  if (fd_.value >= 0) (void)Close();
}

Status C3dStreamWriter::WriteAt(uint64_t offset, std::span<const uint8_t> bytes) {
  // Positional writes make a retried write land where the failed one should have.
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::pwrite(fd_.value, bytes.data() + done, bytes.size() - done, off_t(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return IoError(Errno("write failed at byte " + std::to_string(offset + done), partial_path_));
    done += size_t(n);
  }
  return Status::Ok();
}

Status C3dStreamWriter::Sync() {
  if (::fdatasync(fd_.value) != 0) return IoError(Errno("fdatasync failed", partial_path_));
  return Status::Ok();
}

Status C3dStreamWriter::Fail(Status status) {
  if (error_.ok()) error_ = status;
  return status;
}

Status C3dStreamWriter::CheckWritable() const {
  if (fd_.value < 0 || sealed_) return FailedPrecondition(partial_path_.string() + ": writer is closed");
  if (!error_.ok()) {
    return FailedPrecondition(partial_path_.string() +
                              ": recording stopped after an error: " + error_.message());
  }
  return Status::Ok();
}

Status C3dStreamWriter::WriteParameterSection() {
  const int64_t stated_frames = frames_durable_;
  const C3dParameters params = BuildParameters(
      layout_, options_, scale_, {parameter_blocks_ + 2, layout_.first_frame_number, stated_frames});
  const EncodedParameters encoded = EncodeParameters(params);
  if (4 + encoded.bytes.size() > parameter_blocks_ * kBlockBytes) {
    return DataLoss(partial_path_.string() + ": the parameters no longer fit the " +
                    std::to_string(parameter_blocks_) + " blocks reserved for them");
  }
  std::vector<uint8_t> section(size_t(parameter_blocks_ * kBlockBytes), 0);
  section[0] = 1;
  section[1] = c3d::kKeyByte;
  section[2] = uint8_t(parameter_blocks_);
  section[3] = uint8_t(C3dProcessor::kIntel);
  std::memcpy(section.data() + 4, encoded.bytes.data(), encoded.bytes.size());
  MIMIC_RETURN_IF_ERROR(WriteAt(kBlockBytes, section));
  auto at = [&](const char* key) { return kBlockBytes + 4 + encoded.data_at.at(key); };
  frames_at_ = at("POINT:FRAMES");
  long_frames_at_ = at("POINT:LONG_FRAMES");
  trial_start_at_ = at("TRIAL:ACTUAL_START_FIELD");
  trial_end_at_ = at("TRIAL:ACTUAL_END_FIELD");
  return PatchCounts();
}

Status C3dStreamWriter::PatchCounts() {
  const int64_t first = layout_.first_frame_number;
  const int64_t last = first + frames_durable_ - 1;
  uint8_t words[4];
  // Header words hold 16 bits; past that they say 65535 and readers take TRIAL.
  PutU16(words, uint32_t(std::clamp<int64_t>(first, 0, 65535)));
  PutU16(words + 2, uint32_t(std::clamp<int64_t>(std::max(last, first), 0, 65535)));
  MIMIC_RETURN_IF_ERROR(WriteAt(6, {words, 4}));
  PutU16(words, uint32_t(std::min<int64_t>(frames_durable_, 65535)));
  MIMIC_RETURN_IF_ERROR(WriteAt(frames_at_, {words, 2}));
  PutF32(words, float(frames_durable_));
  MIMIC_RETURN_IF_ERROR(WriteAt(long_frames_at_, {words, 4}));
  PutU16(words, uint32_t(first & 0xFFFF));
  PutU16(words + 2, uint32_t((first >> 16) & 0xFFFF));
  MIMIC_RETURN_IF_ERROR(WriteAt(trial_start_at_, {words, 4}));
  PutU16(words, uint32_t(last & 0xFFFF));
  PutU16(words + 2, uint32_t((last >> 16) & 0xFFFF));
  return WriteAt(trial_end_at_, {words, 4});
}

void C3dStreamWriter::EncodeMarkers(std::span<const MarkerPoint> markers) {
  const size_t at = pending_.size();
  pending_.resize(at + markers.size() * 16);
  uint8_t* p = pending_.data() + at;
  const double inverse_scale = 1.0 / scale_;
  for (const MarkerPoint& m : markers) {
    if (m.valid) {
      PutF32(p, float(m.position_mm.x()));
      PutF32(p + 4, float(m.position_mm.y()));
      PutF32(p + 8, float(m.position_mm.z()));
      const long residual = std::clamp(std::lround(std::max(m.residual_mm, 0.0) * inverse_scale), 0L, 255L);
      PutF32(p + 12, float(residual | long(m.camera_mask & 0x7F) << 8));
    } else {
      std::memset(p, 0, 12);
      PutF32(p + 12, -1.0f);
    }
    p += 16;
  }
}

Status C3dStreamWriter::CheckFrame(size_t markers, size_t analog_values) const {
  MIMIC_RETURN_IF_ERROR(CheckWritable());
  if (markers != layout_.labels.size()) {
    return InvalidArgument(partial_path_.string() + ": frame has " + std::to_string(markers) +
                           " markers, the take has " + std::to_string(layout_.labels.size()) + " labels");
  }
  // Analog is never made up: a take with channels needs their samples in every frame.
  const size_t expected = layout_.analog.SamplesPerFrameAllChannels();
  if (analog_values != expected) {
    return InvalidArgument(partial_path_.string() + ": frame has " + std::to_string(analog_values) +
                           " analog values, the take expects " + std::to_string(expected));
  }
  return Status::Ok();
}

Status C3dStreamWriter::AppendMarkers(std::span<const MarkerPoint> markers,
                                      std::span<const float> analog_raw) {
  MIMIC_RETURN_IF_ERROR(CheckFrame(markers.size(), analog_raw.size()));
  EncodeMarkers(markers);
  const size_t at = pending_.size();
  pending_.resize(at + analog_raw.size() * 4);
  if (!analog_raw.empty()) std::memcpy(pending_.data() + at, analog_raw.data(), analog_raw.size() * 4);
  ++frames_;
  ++next_frame_number_;
  if (frames_ - frames_durable_ >= frames_per_flush_) return Flush();
  return Status::Ok();
}

Status C3dStreamWriter::Append(const LabeledFrame& frame, std::span<const float> analog_raw) {
  MIMIC_RETURN_IF_ERROR(CheckFrame(frame.markers.size(), analog_raw.size()));
  if (frames_ == 0 && frame.frame_number >= 0) {
    // The take is numbered as the source numbers it, from whatever frame recording starts on.
    layout_.first_frame_number = frame.frame_number;
    next_frame_number_ = frame.frame_number;
  }
  if (frame.frame_number < next_frame_number_) {
    return InvalidArgument(partial_path_.string() + ": frame " + std::to_string(frame.frame_number) +
                           " arrived after frame " + std::to_string(next_frame_number_ - 1));
  }
  const int64_t gap = frame.frame_number - next_frame_number_;
  if (gap > options_.max_frame_gap) {
    return InvalidArgument(partial_path_.string() + ": frame numbers jump by " + std::to_string(gap) +
                           " frames, more than max_frame_gap " + std::to_string(options_.max_frame_gap));
  }
  for (int64_t i = 0; i < gap; ++i) {
    pending_.insert(pending_.end(), missing_frame_.begin(), missing_frame_.end());
    ++frames_;
    ++next_frame_number_;
  }
  return AppendMarkers(frame.markers, analog_raw);
}

void C3dStreamWriter::AddEvent(Event event) { layout_.events.push_back(std::move(event)); }

Status C3dStreamWriter::Flush() {
  MIMIC_RETURN_IF_ERROR(CheckWritable());
  // file_bytes_ moves only once the data is durable, so a retry after a failure rewrites in place.
  Status s = WriteAt(file_bytes_, pending_);
  // Data first, then the counts that claim it: a crash between the two loses only the claim.
  if (s.ok() && options_.sync_each_flush) s = Sync();
  if (!s.ok()) return Fail(s);
  const int64_t previous = frames_durable_;
  frames_durable_ = frames_;
  s = PatchCounts();
  if (s.ok() && options_.sync_each_flush) s = Sync();
  if (!s.ok()) {
    frames_durable_ = previous;
    return Fail(s);
  }
  file_bytes_ += pending_.size();
  pending_.clear();
  return Status::Ok();
}

Status C3dStreamWriter::Close() {
  if (fd_.value < 0) return FailedPrecondition(partial_path_.string() + ": writer is closed");
  Status status = error_.ok() ? Flush() : CheckWritable();
  sealed_ = true;
  if (status.ok()) {
    // Pad the data to whole blocks, as the format asks.
    const uint64_t padded = (file_bytes_ + kBlockBytes - 1) / kBlockBytes * kBlockBytes;
    status = WriteAt(file_bytes_, std::vector<uint8_t>(size_t(padded - file_bytes_), 0));
    file_bytes_ = padded;
  }
  Status events_status;
  if (status.ok() && !layout_.events.empty()) {
    // The first 18 events also go into the header, for older readers.
    std::vector<uint8_t> header(kBlockBytes, 0);
    if (::pread(fd_.value, header.data(), kBlockBytes, 0) != ssize_t(kBlockBytes)) {
      status = IoError(Errno("cannot reread the header", partial_path_));
    }
    const size_t count = std::min<size_t>(layout_.events.size(), c3d::kMaxHeaderEvents);
    PutU16(&header[(151 - 1) * 2], uint32_t(count));
    for (size_t i = 0; i < count; ++i) {
      PutF32(&header[(153 - 1) * 2 + 4 * i], float(layout_.events[i].time_s));
      header[(189 - 1) * 2 + i] = 1;
      char label[4] = {' ', ' ', ' ', ' '};
      std::memcpy(label, layout_.events[i].label.data(), std::min<size_t>(4, layout_.events[i].label.size()));
      std::memcpy(&header[(199 - 1) * 2 + 4 * i], label, 4);
    }
    if (status.ok()) status = WriteAt(0, header);
    // The EVENT group, with the final counts, in one write: a crash before it leaves the section
    // as it was, a valid take without these events.
    if (status.ok()) events_status = WriteParameterSection();
    if (!events_status.ok() && events_status.code() != StatusCode::kDataLoss) status = events_status;
    if (events_status.ok() && layout_.events.size() > kMaxEvents) {
      events_status = DataLoss(partial_path_.string() + ": " + std::to_string(layout_.events.size()) +
                               " events, C3D's EVENT group holds " + std::to_string(kMaxEvents));
    }
  }
  if (status.ok() && ::fsync(fd_.value) != 0) status = IoError(Errno("fsync failed", partial_path_));
  if (::close(fd_.value) != 0 && status.ok()) status = IoError(Errno("close failed", partial_path_));
  fd_.value = -1;
  if (!status.ok()) return Fail(status);  // the .partial stays for recovery
  // RENAME_NOREPLACE: a take that appeared at the final path meanwhile is never replaced.
  const unsigned flags = options_.overwrite ? 0u : unsigned(RENAME_NOREPLACE);
  if (::renameat2(AT_FDCWD, partial_path_.c_str(), AT_FDCWD, path_.c_str(), flags) != 0) {
    const std::string what = errno == EEXIST ? "exists; the take stays in " + partial_path_.string()
                                             : "cannot rename from " + partial_path_.string();
    return Fail(IoError(Errno(what, path_)));
  }
  MIMIC_RETURN_IF_ERROR(SyncDirectory(path_));
  if (!events_status.ok()) {
    return Status(events_status.code(),
                  "take saved to " + path_.string() + ", but not all its events: " + events_status.message() +
                      "; the first 18 are in the header");
  }
  return Status::Ok();
}

Status WriteC3d(const std::filesystem::path& path, const Session& session, const C3dWriteOptions& options) {
  MIMIC_RETURN_IF_ERROR(session.Validate());
  C3dWriteOptions o = options;
  o.overwrite = true;
  o.sync_each_flush = false;
  o.reserve_parameter_blocks = 0;
  if (o.point_scale == 0.0) o.point_scale = DerivedScale(session);
  // Events go in with the layout: no reserve needed.
  auto writer = C3dStreamWriter::Create(path, session, o);
  if (!writer.ok()) return writer.status();
  const size_t analog_values = session.analog.SamplesPerFrameAllChannels();
  for (int64_t f = 0; f < session.frame_count(); ++f) {
    const std::span<const float> analog =
        analog_values == 0
            ? std::span<const float>()
            : std::span<const float>(session.analog.raw.data() + size_t(f) * analog_values, analog_values);
    Status s = writer->AppendMarkers(session.Frame(f), analog);
    if (!s.ok()) return s;
  }
  return writer->Close();
}

}  // namespace mimic::capture
