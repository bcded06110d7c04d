#include "mimic/capture/c3d_reader.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <utility>

#include "byte_source.h"
#include "c3d_codec.h"

namespace mimic::capture {

const char* C3dProcessorName(C3dProcessor processor) {
  switch (processor) {
    case C3dProcessor::kIntel: return "Intel";
    case C3dProcessor::kDec: return "DEC";
    case C3dProcessor::kMips: return "SGI/MIPS";
  }
  return "unknown";
}

namespace {

using c3d::kBlockBytes;

// Reading more than this per call keeps memory bounded for sessions of any length.
constexpr uint64_t kChunkBytes = uint64_t(4) << 20;
constexpr int kMaxParameterBlocks = 255;
// C3D keeps counts in 16-bit words, read unsigned. Only a float parameter can claim more, no writer
// does, and believing one would size label and channel tables without bound.
constexpr uint32_t kMaxCount = 65535;

struct Layout {
  C3dFileInfo info;
  Session session;  // labels, rates, analog set-up, events; no frames
};

class LayoutParser {
 public:
  LayoutParser(ByteSource& source, std::string name) : source_(source) {
    layout_.info.source = std::move(name);
    layout_.info.file_size = source.size();
  }

  Result<Layout> Parse() {
    MIMIC_RETURN_IF_ERROR(ReadHeaderBlock());
    MIMIC_RETURN_IF_ERROR(ReadParameterSection());
    DecodeHeader();
    MIMIC_RETURN_IF_ERROR(DerivePointLayout());
    MIMIC_RETURN_IF_ERROR(DeriveAnalogLayout());
    MIMIC_RETURN_IF_ERROR(DeriveFrameCount());
    DeriveEvents();
    return std::move(layout_);
  }

 private:
  C3dFileInfo& info() { return layout_.info; }
  Session& session() { return layout_.session; }

  Status Error(uint64_t offset, const std::string& what) const {
    return DataLoss(layout_.info.source + ": byte " + std::to_string(offset) + ": " + what);
  }
  void Warn(const std::string& what) { info().warnings.push_back(what); }

  Status ReadHeaderBlock() {
    const uint64_t size = info().file_size;
    if (size < kBlockBytes) {
      return Error(0, "file is " + std::to_string(size) + " bytes, shorter than the 512-byte C3D header");
    }
    uint8_t probe[2];
    MIMIC_RETURN_IF_ERROR(source_.ReadAt(0, probe));
    if (probe[1] != c3d::kKeyByte) {
      // Some writers put zero bytes before the header; skip them if the key byte follows.
      std::vector<uint8_t> lead(size_t(std::min<uint64_t>(size, 65536)));
      MIMIC_RETURN_IF_ERROR(source_.ReadAt(0, lead));
      const auto first = std::find_if(lead.begin(), lead.end(), [](uint8_t b) { return b != 0; });
      const size_t k = size_t(first - lead.begin());
      if (first == lead.end() || k + 1 >= lead.size() || lead[k + 1] != c3d::kKeyByte ||
          size - k < kBlockBytes) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02X", probe[1]);
        return Error(1, std::string("key byte is ") + hex + ", not 0x50: not a C3D file");
      }
      info().base_offset = k;
      Warn("skipped " + std::to_string(k) + " zero bytes before the header");
    }
    MIMIC_RETURN_IF_ERROR(source_.ReadAt(info().base_offset, header_));
    return Status::Ok();
  }

  Status ReadParameterSection() {
    const uint64_t base = info().base_offset;
    const int block = header_[0];
    if (block < 2) {
      return Error(
          base,
          "parameter section pointer is block " + std::to_string(block) + ", which would overlap the header");
    }
    parameter_offset_ = base + uint64_t(block - 1) * kBlockBytes;
    if (parameter_offset_ + 4 > info().file_size) {
      return Error(base,
                   "parameter section pointer (block " + std::to_string(block) + ", byte " +
                       std::to_string(parameter_offset_) + ") is past end of file");
    }
    uint8_t head[4];
    MIMIC_RETURN_IF_ERROR(source_.ReadAt(parameter_offset_, head));
    if (head[3] < 84 || head[3] > 86) {
      return Error(
          parameter_offset_ + 3,
          "processor type " + std::to_string(head[3]) + " is not 84 (Intel), 85 (DEC) or 86 (SGI/MIPS)");
    }
    info().processor = C3dProcessor(head[3]);
    info().parameter_block_count = head[2];
    int blocks = head[2];
    if (blocks == 0) {
      Warn("parameter section declares 0 blocks; reading up to its end marker");
      blocks = kMaxParameterBlocks;
    }
    uint64_t extent = uint64_t(blocks) * kBlockBytes;
    if (parameter_offset_ + extent > info().file_size) {
      if (head[2] != 0) {
        Warn("parameter section declares " + std::to_string(blocks) + " blocks but the file ends first");
      }
      extent = info().file_size - parameter_offset_;
    }
    section_.resize(size_t(extent));
    MIMIC_RETURN_IF_ERROR(source_.ReadAt(parameter_offset_, section_));
    ParseRecords();
    return Status::Ok();
  }

  // Walks the records by their next-offsets (never sequentially: some writers omit fields), and
  // stops at the end marker, the section end, or an offset that does not move forward.
  void ParseRecords() {
    const C3dProcessor proc = info().processor;
    const size_t n = section_.size();
    struct Pending {
      int group_id;
      C3dParameter parameter;
    };
    std::vector<Pending> pending;
    size_t pos = 4;
    while (pos + 2 <= n) {
      const int8_t name_length_raw = int8_t(section_[pos]);
      const int8_t id = int8_t(section_[pos + 1]);
      if (name_length_raw == 0 || id == 0) break;
      const uint64_t record_offset = parameter_offset_ + pos;
      const size_t name_length = size_t(std::abs(int(name_length_raw)));
      const size_t offset_at = pos + 2 + name_length;
      if (offset_at + 2 > n) {
        Warn("parameter record at byte " + std::to_string(record_offset) +
             " runs past the parameter section; stopped there");
        break;
      }
      std::string name(reinterpret_cast<const char*>(&section_[pos + 2]), name_length);
      const uint16_t to_next = c3d::U16(proc, &section_[offset_at]);
      const bool last = to_next == 0;
      size_t next = last ? n : offset_at + to_next;
      if (!last && next < offset_at + 2) {
        Warn("parameter record '" + name + "' at byte " + std::to_string(record_offset) +
             " has a next-offset of " + std::to_string(to_next) + "; stopped there");
        break;
      }
      if (next > n) {
        Warn("parameter record '" + name + "' at byte " + std::to_string(record_offset) +
             " has a next-offset of " + std::to_string(to_next) +
             ", past the end of the parameter section; stopped there");
        next = n;
      }
      const std::span<const uint8_t> body(section_.data() + offset_at + 2, next - (offset_at + 2));
      if (id < 0) {
        C3dGroup& group = info().parameters.groups.emplace_back();
        group.id = -id;
        group.name = std::move(name);
        group.locked = name_length_raw < 0;
        group.description = Description(body, 0);
      } else if (auto parameter = ParseParameter(body, record_offset, name)) {
        parameter->locked = name_length_raw < 0;
        pending.push_back({id, std::move(*parameter)});
      }
      if (last) break;
      pos = next;
    }
    auto& groups = info().parameters.groups;
    for (auto& p : pending) {
      // Parameters may come before their group; group ids need not be contiguous.
      auto it =
          std::find_if(groups.begin(), groups.end(), [&](const C3dGroup& g) { return g.id == p.group_id; });
      if (it == groups.end()) {
        Warn("parameter '" + p.parameter.name + "' at byte " + std::to_string(p.parameter.file_offset) +
             " belongs to group " + std::to_string(p.group_id) + ", which the file does not define");
        C3dGroup& orphan = groups.emplace_back();
        orphan.id = p.group_id;
        orphan.name = "GROUP" + std::to_string(p.group_id);
        it = groups.end() - 1;
      }
      it->parameters.push_back(std::move(p.parameter));
    }
  }

  static std::string Description(std::span<const uint8_t> body, size_t at) {
    if (at >= body.size()) return {};
    const size_t length = std::min<size_t>(body[at], body.size() - at - 1);
    return std::string(reinterpret_cast<const char*>(body.data() + at + 1), length);
  }

  std::optional<C3dParameter> ParseParameter(std::span<const uint8_t> body,
                                             uint64_t record_offset,
                                             const std::string& name) {
    const std::string where = "parameter '" + name + "' at byte " + std::to_string(record_offset);
    if (body.size() < 2) {
      Warn(where + " is cut short; skipped");
      return std::nullopt;
    }
    C3dParameter p;
    p.name = name;
    p.file_offset = record_offset;
    const int type = int8_t(body[0]);
    if (type != -1 && type != 1 && type != 2 && type != 4) {
      Warn(where + " has unknown type " + std::to_string(type) + "; skipped");
      return std::nullopt;
    }
    p.type = C3dType(type);
    const size_t dims = body[1];
    if (dims > 7 || 2 + dims > body.size()) {
      Warn(where + " has " + std::to_string(dims) + " dimensions that do not fit; skipped");
      return std::nullopt;
    }
    for (size_t i = 0; i < dims; ++i) p.dimensions.push_back(body[2 + i]);
    const size_t data_at = 2 + dims;
    // Saturate the product just past what the record holds: no overflow, and a later zero
    // dimension (Vicon writes empty arrays as (3, 4, 0)) still makes it 0.
    size_t bytes = p.element_size();
    for (int d : p.dimensions) bytes = std::min(bytes * size_t(d), body.size() + 1);
    if (data_at + bytes > body.size()) {
      Warn(where + " declares more data than its record holds; skipped");
      return std::nullopt;
    }
    p.data.assign(body.begin() + long(data_at), body.begin() + long(data_at + bytes));
    NormalizeToIntel(&p);
    // The description length byte is missing in some files (the next-offset ends at the data).
    p.description = Description(body, data_at + bytes);
    return p;
  }

  void NormalizeToIntel(C3dParameter* p) const {
    const C3dProcessor proc = info_processor();
    if (proc == C3dProcessor::kIntel) return;
    if (p->type == C3dType::kInt16) {
      for (size_t i = 0; i + 1 < p->data.size(); i += 2) {
        const uint16_t v = c3d::U16(proc, &p->data[i]);
        p->data[i] = uint8_t(v & 0xFF);
        p->data[i + 1] = uint8_t(v >> 8);
      }
    } else if (p->type == C3dType::kFloat) {
      for (size_t i = 0; i + 3 < p->data.size(); i += 4) {
        const float f = c3d::F32(proc, &p->data[i]);
        std::memcpy(&p->data[i], &f, 4);
      }
    }
  }
  C3dProcessor info_processor() const { return layout_.info.processor; }

  void DecodeHeader() {
    const C3dProcessor proc = info().processor;
    const uint8_t* h = header_;
    auto word = [&](int w) { return c3d::U16(proc, h + (w - 1) * 2); };
    auto real = [&](int w) { return c3d::F32(proc, h + (w - 1) * 2); };
    C3dHeader& hd = info().header;
    hd.parameter_block = h[0];
    hd.point_count = word(2);
    hd.analog_measurements_per_frame = word(3);
    hd.first_frame = word(4);
    hd.last_frame = word(5);
    hd.max_interpolation_gap = word(6);
    hd.scale_factor = real(7);
    hd.data_start_block = word(9);
    hd.analog_samples_per_frame = word(10);
    hd.frame_rate = real(11);
    hd.label_range_key = word(148);
    hd.event_label_key = word(150);
    const int count = std::min<int>(word(151), c3d::kMaxHeaderEvents);
    for (int i = 0; i < count; ++i) {
      C3dHeaderEvent e;
      e.time_s = real(153 + 2 * i);
      e.displayed = h[(189 - 1) * 2 + i] != 0;
      e.label.assign(reinterpret_cast<const char*>(h + (199 - 1) * 2 + 4 * i), 4);
      hd.events.push_back(std::move(e));
    }
  }

  const C3dParameter* Param(std::string_view group, std::string_view name) const {
    return layout_.info.parameters.Find(group, name);
  }

  Status DerivePointLayout() {
    C3dFileInfo& in = info();
    const C3dHeader& hd = in.header;
    const C3dParameters& params = in.parameters;

    in.points_used = hd.point_count;
    if (const auto* used = Param("POINT", "USED")) {
      if (auto v = used->Count()) {
        if (*v > kMaxCount) {
          return Error(used->file_offset,
                       "POINT:USED is " + std::to_string(*v) + ", more points than a C3D count word holds");
        }
        if (int(*v) != hd.point_count) {
          Warn("POINT:USED is " + std::to_string(*v) + " but the header says " +
               std::to_string(hd.point_count) + " points; using POINT:USED");
        }
        in.points_used = int(*v);
      }
    }

    in.point_scale = hd.scale_factor;
    uint64_t scale_offset = in.base_offset + 12;
    if (const auto* scale = Param("POINT", "SCALE")) {
      if (auto v = scale->Number()) {
        in.point_scale = *v;
        scale_offset = scale->file_offset;
      }
    }
    if (!std::isfinite(in.point_scale)) {
      return Error(scale_offset, "POINT:SCALE is not a finite number");
    }
    in.storage = in.point_scale < 0.0 ? C3dStorage::kFloat : C3dStorage::kInteger;
    if (in.storage == C3dStorage::kInteger && in.point_scale == 0.0 && in.points_used > 0) {
      Warn("POINT:SCALE is 0 with integer storage: every coordinate reads as 0");
    }

    double rate = hd.frame_rate;
    if (const auto* r = Param("POINT", "RATE")) {
      if (auto v = r->Number()) rate = *v;
    }
    if (!(rate > 0.0) || !std::isfinite(rate)) {
      if (hd.frame_rate > 0.0f && std::isfinite(hd.frame_rate)) {
        Warn("POINT:RATE is not positive; using the header frame rate");
        rate = hd.frame_rate;
      } else {
        Warn("neither POINT:RATE nor the header gives a positive frame rate");
        rate = 0.0;
      }
    }
    session().point_rate_hz = rate;

    if (const auto* units = Param("POINT", "UNITS")) {
      const auto strings = units->Strings();
      if (!strings.empty()) in.point_units = strings[0];
    }
    if (in.point_units.empty() || C3dNameEquals(in.point_units, "mm")) {
      if (in.point_units.empty()) Warn("POINT:UNITS is missing; positions are taken as mm");
    } else if (C3dNameEquals(in.point_units, "m")) {
      in.unit_to_mm = 1000.0;
    } else if (C3dNameEquals(in.point_units, "cm")) {
      in.unit_to_mm = 10.0;
    } else {
      Warn("POINT:UNITS is '" + in.point_units + "'; positions are left as stored");
    }

    auto labels = params.ConcatenatedStrings("POINT", "LABELS");
    if (labels.size() < size_t(in.points_used)) {
      Warn("POINT:LABELS names " + std::to_string(labels.size()) + " of " + std::to_string(in.points_used) +
           " points; the rest are named M<index>");
      for (size_t i = labels.size(); i < size_t(in.points_used); ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "M%03zu", i + 1);
        labels.emplace_back(name);
      }
    }
    labels.resize(size_t(in.points_used));
    session().labels = std::move(labels);
    auto descriptions = params.ConcatenatedStrings("POINT", "DESCRIPTIONS");
    if (!descriptions.empty()) {
      descriptions.resize(size_t(in.points_used));
      session().descriptions = std::move(descriptions);
    }
    return Status::Ok();
  }

  Status DeriveAnalogLayout() {
    C3dFileInfo& in = info();
    const C3dParameters& params = in.parameters;
    AnalogData& analog = session().analog;
    int used = 0;
    if (const auto* p = Param("ANALOG", "USED")) {
      const uint32_t v = p->Count().value_or(0);
      if (v > kMaxCount) {
        return Error(p->file_offset,
                     "ANALOG:USED is " + std::to_string(v) + ", more channels than a C3D count word holds");
      }
      used = int(v);
    }
    double rate = 0.0;
    if (const auto* p = Param("ANALOG", "RATE")) rate = p->Number().value_or(0.0);
    const double point_rate = session().point_rate_hz;
    int per_frame = in.header.analog_samples_per_frame;
    if (rate > 0.0 && point_rate > 0.0 && std::isfinite(rate)) {
      const double ratio = rate / point_rate;
      const long rounded = std::lround(std::min(ratio, 65535.0));
      if (std::fabs(ratio - double(rounded)) > 1e-3) {
        Warn("ANALOG:RATE is not a whole multiple of POINT:RATE");
      }
      if (rounded != per_frame && per_frame != 0) {
        Warn("analog samples per frame: ANALOG:RATE / POINT:RATE gives " + std::to_string(rounded) +
             ", the header " + std::to_string(per_frame) + "; using the parameters");
      }
      per_frame = int(rounded);
    } else if (used > 0) {
      rate = point_rate * per_frame;
      Warn("ANALOG:RATE is missing; derived from the header samples per frame");
    }
    if (used == 0 || per_frame == 0) {
      if (used > 0) Warn("analog channels declared but no samples per frame; analog ignored");
      used = 0;
      per_frame = 0;
    }
    in.analog_channels = used;
    in.analog_samples_per_frame = per_frame;
    analog.rate_hz = used > 0 ? rate : 0.0;
    analog.samples_per_frame = per_frame;
    if (used == 0) return Status::Ok();

    if (const auto* f = Param("ANALOG", "FORMAT")) {
      const auto s = f->Strings();
      in.analog_unsigned = !s.empty() && C3dNameEquals(s[0], "UNSIGNED");
    }
    if (const auto* g = Param("ANALOG", "GEN_SCALE")) {
      const double gen = g->Number().value_or(1.0);
      analog.gen_scale = std::isfinite(gen) ? gen : 1.0;
      if (!std::isfinite(gen)) Warn("ANALOG:GEN_SCALE is not finite; using 1");
    }
    const auto labels = params.ConcatenatedStrings("ANALOG", "LABELS");
    const auto descriptions = params.ConcatenatedStrings("ANALOG", "DESCRIPTIONS");
    const auto units = params.ConcatenatedStrings("ANALOG", "UNITS");
    auto scales = params.ConcatenatedNumbers("ANALOG", "SCALE");
    auto offsets = params.ConcatenatedNumbers("ANALOG", "OFFSET");
    if (in.analog_unsigned) {
      // Offsets of unsigned channels are unsigned too.
      const auto* p = Param("ANALOG", "OFFSET");
      if (p != nullptr && p->type == C3dType::kInt16) {
        for (auto& o : offsets) o = o < 0 ? o + 65536.0 : o;
      }
    }
    // A 0-dimensional SCALE or OFFSET applies to every channel.
    if (scales.size() == 1) scales.assign(size_t(used), scales[0]);
    if (offsets.size() == 1) offsets.assign(size_t(used), offsets[0]);
    if (scales.size() < size_t(used) || offsets.size() < size_t(used)) {
      Warn("ANALOG:SCALE or ANALOG:OFFSET has fewer entries than ANALOG:USED; missing ones are 1 and 0");
    }
    analog.channels.resize(size_t(used));
    for (size_t c = 0; c < size_t(used); ++c) {
      AnalogChannel& ch = analog.channels[c];
      if (c < labels.size()) ch.label = labels[c];
      if (ch.label.empty()) ch.label = "A" + std::to_string(c + 1);
      if (c < descriptions.size()) ch.description = descriptions[c];
      if (c < units.size()) ch.unit = units[c];
      ch.scale = c < scales.size() && std::isfinite(scales[c]) ? scales[c] : 1.0;
      ch.offset = c < offsets.size() && std::isfinite(offsets[c]) ? offsets[c] : 0.0;
    }
    return Status::Ok();
  }

  Status DeriveFrameCount() {
    C3dFileInfo& in = info();
    const C3dHeader& hd = in.header;
    const uint64_t word_bytes = in.storage == C3dStorage::kFloat ? 4 : 2;
    const uint64_t words =
        uint64_t(in.points_used) * 4 + uint64_t(in.analog_channels) * uint64_t(in.analog_samples_per_frame);
    in.frame_bytes = words * word_bytes;

    // Data start: the header pointer, checked against POINT:DATA_START (read unsigned).
    uint64_t block = uint64_t(hd.data_start_block);
    uint64_t block_offset = in.base_offset + 16;
    if (const auto* p = Param("POINT", "DATA_START")) {
      if (auto v = p->Count(); v && *v != block) {
        Warn("POINT:DATA_START is block " + std::to_string(*v) + ", the header says " +
             std::to_string(block));
        if (block == 0) {
          block = *v;
          block_offset = p->file_offset;
        }
      }
    }
    const uint64_t parameter_block = uint64_t(hd.parameter_block);
    if (block <= parameter_block) {
      return Error(block_offset,
                   "data section pointer (block " + std::to_string(block) +
                       ") does not lie after the parameter section (block " +
                       std::to_string(parameter_block) + ")");
    }
    in.data_offset = in.base_offset + (block - 1) * kBlockBytes;

    // Declared frame count: POINT:FRAMES unless it saturates, then LONG_FRAMES or TRIAL.
    std::optional<int64_t> declared;
    const auto* frames = Param("POINT", "FRAMES");
    if (frames != nullptr) {
      if (auto v = frames->Count()) declared = int64_t(*v);
    }
    if (!declared || *declared >= 65535) {
      const auto* long_frames = Param("POINT", "LONG_FRAMES");
      const auto* start = Param("TRIAL", "ACTUAL_START_FIELD");
      const auto* end = Param("TRIAL", "ACTUAL_END_FIELD");
      if (long_frames != nullptr && long_frames->Number()) {
        const double v = *long_frames->Number();
        if (v >= 0.0 && v < 9e15) declared = int64_t(v);
      } else if (start != nullptr && end != nullptr) {
        const int64_t s = int64_t(start->Count(0).value_or(0)) | int64_t(start->Count(1).value_or(0)) << 16;
        const int64_t e = int64_t(end->Count(0).value_or(0)) | int64_t(end->Count(1).value_or(0)) << 16;
        if (e >= s) declared = e - s + 1;
      }
    }
    if (!declared) {
      declared = hd.last_frame >= hd.first_frame ? int64_t(hd.last_frame - hd.first_frame + 1) : 0;
    }
    in.declared_frames = *declared;

    session().first_frame_number = hd.first_frame;
    if (const auto* start = Param("TRIAL", "ACTUAL_START_FIELD");
        start != nullptr && hd.first_frame == 65535) {
      session().first_frame_number =
          int64_t(start->Count(0).value_or(0)) | int64_t(start->Count(1).value_or(0)) << 16;
    }

    if (in.frame_bytes == 0) {
      if (in.declared_frames > 0) Warn("frames hold neither points nor analog data; no frames read");
      in.frames_present = 0;
    } else {
      in.frames_present =
          in.data_offset >= in.file_size ? 0 : int64_t((in.file_size - in.data_offset) / in.frame_bytes);
    }
    in.frame_count = std::min(in.declared_frames, in.frames_present);
    if (in.frames_present < in.declared_frames && in.frame_bytes > 0) {
      Warn("file is truncated: " + std::to_string(in.declared_frames) + " frames declared, " +
           std::to_string(in.frames_present) + " complete frames present (the data ends at byte " +
           std::to_string(in.file_size) + ")");
    }
    return Status::Ok();
  }

  void DeriveEvents() {
    const C3dParameters& params = info().parameters;
    auto& events = session().events;
    size_t used = 0;
    if (const auto* p = Param("EVENT", "USED")) used = p->Count().value_or(0);
    if (used > 0) {
      const auto* times = Param("EVENT", "TIMES");
      const auto labels = params.ConcatenatedStrings("EVENT", "LABELS");
      const auto contexts = params.ConcatenatedStrings("EVENT", "CONTEXTS");
      const auto descriptions = params.ConcatenatedStrings("EVENT", "DESCRIPTIONS");
      // Events past every list the group holds would be blank: the count alone is not believed.
      const size_t timed = times != nullptr ? (times->Numbers().size() + 1) / 2 : 0;
      const size_t described = std::max({timed, labels.size(), contexts.size(), descriptions.size()});
      if (used > described) {
        Warn("EVENT:USED is " + std::to_string(used) + " but the EVENT group describes " +
             std::to_string(described) + " events; reading those");
        used = described;
      }
      for (size_t i = 0; i < used; ++i) {
        Event e;
        if (i < labels.size()) e.label = labels[i];
        if (i < contexts.size()) e.context = contexts[i];
        if (i < descriptions.size()) e.description = descriptions[i];
        if (times != nullptr) {
          const double minutes = times->Number(2 * i).value_or(0.0);
          const double seconds = times->Number(2 * i + 1).value_or(0.0);
          e.time_s = 60.0 * minutes + seconds;
        }
        events.push_back(std::move(e));
      }
      return;
    }
    if (info().header.event_label_key != c3d::kEventLabelKey) return;
    for (const auto& h : info().header.events) {
      Event e;
      e.label = h.label;
      e.label.erase(e.label.find_last_not_of(std::string(" \0", 2)) + 1);
      e.time_s = h.time_s;
      events.push_back(std::move(e));
    }
  }

  ByteSource& source_;
  Layout layout_;
  uint8_t header_[kBlockBytes] = {};
  uint64_t parameter_offset_ = 0;
  std::vector<uint8_t> section_;
};

// What the inner decoding loop needs, gathered once per call rather than read from C3dFileInfo.
struct FrameFormat {
  size_t points;
  size_t analog_values;
  double int_to_mm;       // POINT:SCALE times the unit conversion
  double residual_to_mm;  // |POINT:SCALE| times the unit conversion
  double unit_to_mm;
  bool analog_unsigned;
};

// Decodes `count` consecutive frames from `src` into point and analog storage. Templated on the
// processor's word format and the storage so the inner loop has no branches on either.
template <typename Words, bool kFloat>
void DecodeFramesImpl(
    const FrameFormat& fmt, const uint8_t* src, int64_t count, MarkerPoint* points, float* analog) {
  constexpr size_t kWord = kFloat ? 4 : 2;
  for (int64_t f = 0; f < count; ++f) {
    MarkerPoint* frame_points = points + size_t(f) * fmt.points;
    for (size_t i = 0; i < fmt.points; ++i, src += 4 * kWord) {
      MarkerPoint& m = frame_points[i];
      double x, y, z;
      int64_t word4;
      if constexpr (kFloat) {
        x = double(Words::F32(src)) * fmt.unit_to_mm;
        y = double(Words::F32(src + 4)) * fmt.unit_to_mm;
        z = double(Words::F32(src + 8)) * fmt.unit_to_mm;
        const float w = Words::F32(src + 12);
        if (!(w > -1.0f)) {
          word4 = -1;  // negative or NaN: no data
        } else if (w >= 2147483648.0f) {
          word4 = 0;  // garbage that no writer means as "missing": keep the point
        } else {
          word4 = int64_t(w);
        }
      } else {
        x = double(int16_t(Words::U16(src))) * fmt.int_to_mm;
        y = double(int16_t(Words::U16(src + 2))) * fmt.int_to_mm;
        z = double(int16_t(Words::U16(src + 4))) * fmt.int_to_mm;
        word4 = int16_t(Words::U16(src + 6));
      }
      if (word4 < 0) {
        m = MarkerPoint{};
        continue;
      }
      m.residual_mm = double(word4 & 0xFF) * fmt.residual_to_mm;
      m.camera_mask = uint16_t((word4 >> 8) & 0x7F);
      // Some writers (model outputs) flag a sample present but store NaN: keep its residual
      // word, as other readers do, but never hand non-finite coordinates downstream.
      m.valid = std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
      m.position_mm = m.valid ? Eigen::Vector3d(x, y, z) : MarkerPoint{}.position_mm;
    }
    float* a = analog + size_t(f) * fmt.analog_values;
    for (size_t k = 0; k < fmt.analog_values; ++k, src += kWord) {
      if constexpr (kFloat) {
        a[k] = Words::F32(src);
      } else {
        const uint16_t w = Words::U16(src);
        a[k] = fmt.analog_unsigned ? float(w) : float(int16_t(w));
      }
    }
  }
}

void DecodeFrames(
    const C3dFileInfo& in, const uint8_t* src, int64_t count, MarkerPoint* points, float* analog) {
  const FrameFormat fmt{size_t(in.points_used),
                        size_t(in.analog_channels) * size_t(in.analog_samples_per_frame),
                        in.point_scale * in.unit_to_mm,
                        std::fabs(in.point_scale) * in.unit_to_mm,
                        in.unit_to_mm,
                        in.analog_unsigned};
  const bool is_float = in.storage == C3dStorage::kFloat;
  switch (in.processor) {
    case C3dProcessor::kIntel:
      return is_float ? DecodeFramesImpl<c3d::IntelWords, true>(fmt, src, count, points, analog)
                      : DecodeFramesImpl<c3d::IntelWords, false>(fmt, src, count, points, analog);
    case C3dProcessor::kDec:
      return is_float ? DecodeFramesImpl<c3d::DecWords, true>(fmt, src, count, points, analog)
                      : DecodeFramesImpl<c3d::DecWords, false>(fmt, src, count, points, analog);
    case C3dProcessor::kMips:
      return is_float ? DecodeFramesImpl<c3d::MipsWords, true>(fmt, src, count, points, analog)
                      : DecodeFramesImpl<c3d::MipsWords, false>(fmt, src, count, points, analog);
  }
}

Result<C3dTake> ReadAll(ByteSource& source, std::string name) {
  auto parsed = LayoutParser(source, std::move(name)).Parse();
  if (!parsed.ok()) return parsed.status();
  Layout& layout = parsed.value();
  C3dFileInfo& in = layout.info;
  Session& session = layout.session;
  session.ResizeFramesForOverwrite(in.frame_count);  // decoding writes every sample
  const size_t analog_per_frame = session.analog.SamplesPerFrameAllChannels();
  session.analog.raw.resize(size_t(in.frame_count) * analog_per_frame);

  if (in.frame_count > 0) {
    const int64_t chunk_frames = std::max<int64_t>(1, int64_t(kChunkBytes / in.frame_bytes));
    std::vector<uint8_t> buffer(size_t(std::min(chunk_frames, in.frame_count) * int64_t(in.frame_bytes)));
    for (int64_t first = 0; first < in.frame_count; first += chunk_frames) {
      const int64_t count = std::min(chunk_frames, in.frame_count - first);
      const std::span<uint8_t> bytes(buffer.data(), size_t(count) * in.frame_bytes);
      MIMIC_RETURN_IF_ERROR(source.ReadAt(in.data_offset + uint64_t(first) * in.frame_bytes, bytes));
      DecodeFrames(in,
                   bytes.data(),
                   count,
                   session.Frame(first).data(),
                   session.analog.raw.data() + size_t(first) * analog_per_frame);
    }
  }
  return C3dTake{std::move(session), std::move(in)};
}

}  // namespace

Result<C3dTake> ReadC3d(const std::filesystem::path& path) {
  auto source = OpenFileSource(path);
  if (!source.ok()) return source.status();
  return ReadAll(**source, path.string());
}

Result<C3dTake> ReadC3dBytes(std::span<const uint8_t> bytes, std::string_view source_name) {
  auto source = MemorySource(bytes, std::string(source_name));
  return ReadAll(*source, std::string(source_name));
}

Result<C3dFrameReader> C3dFrameReader::Open(const std::filesystem::path& path) {
  auto source = OpenFileSource(path);
  if (!source.ok()) return source.status();
  auto parsed = LayoutParser(**source, path.string()).Parse();
  if (!parsed.ok()) return parsed.status();
  C3dFrameReader reader;
  reader.source_ = std::move(source.value());
  reader.info_ = std::move(parsed->info);
  reader.layout_ = std::move(parsed->session);
  return reader;
}

C3dFrameReader::C3dFrameReader(C3dFrameReader&&) noexcept = default;
C3dFrameReader& C3dFrameReader::operator=(C3dFrameReader&&) noexcept = default;
C3dFrameReader::~C3dFrameReader() = default;

Status C3dFrameReader::Read(int64_t index, LabeledFrame* frame, std::vector<float>* analog_raw) {
  if (index < 0 || index >= info_.frame_count) {
    return InvalidArgument(info_.source + ": frame index " + std::to_string(index) + " is outside 0.." +
                           std::to_string(info_.frame_count - 1));
  }
  if (index < buffer_first_frame_ || index >= buffer_first_frame_ + buffer_frames_) {
    // Read ahead a chunk so sequential replay costs one system call per chunk, not per frame.
    const int64_t chunk_frames = std::max<int64_t>(1, int64_t(kChunkBytes / info_.frame_bytes));
    buffer_frames_ = std::min(chunk_frames, info_.frame_count - index);
    buffer_first_frame_ = index;
    buffer_.resize(size_t(buffer_frames_) * info_.frame_bytes);
    Status s = source_->ReadAt(info_.data_offset + uint64_t(index) * info_.frame_bytes, buffer_);
    if (!s.ok()) {
      buffer_frames_ = 0;
      return s;
    }
  }
  const size_t analog_values = layout_.analog.SamplesPerFrameAllChannels();
  frame->frame_number = layout_.first_frame_number + index;
  frame->capture_time_ns = layout_.CaptureTimeNs(index);
  frame->markers.resize(size_t(info_.points_used));
  analog_scratch_.resize(analog_values);
  std::vector<float>& analog = analog_raw != nullptr ? *analog_raw : analog_scratch_;
  analog.resize(analog_values);
  DecodeFrames(info_,
               buffer_.data() + size_t(index - buffer_first_frame_) * info_.frame_bytes,
               1,
               frame->markers.data(),
               analog.data());
  return Status::Ok();
}

}  // namespace mimic::capture
