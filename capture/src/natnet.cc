#include "mimic/capture/natnet.h"

#include <algorithm>
#include <bit>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string_view>
#include <type_traits>

#include "little_endian.h"

namespace mimic::capture::natnet {
namespace {

constexpr size_t kHeaderBytes = 4;
constexpr size_t kMaxPayloadBytes = 65535;  // the header counts the payload in 16 bits
constexpr size_t kSenderNameBytes = 256;
constexpr size_t kVector3Bytes = 12;
constexpr size_t kQuaternionBytes = 16;
constexpr size_t kAssetRigidBodyBytes = 4 + kVector3Bytes + kQuaternionBytes + 4 + 2;
constexpr size_t kAssetMarkerBytes = 4 + kVector3Bytes + 4 + 2 + 4;
// Force plate description after its serial number: width, length, origin, the 12 x 12
// calibration matrix, 4 corners, plate type and channel data type.
constexpr size_t kForcePlateFixedBytes = 4 + 4 + kVector3Bytes + 12 * 12 * 4 + 4 * kVector3Bytes + 4 + 4;
constexpr size_t kNoBounds = std::numeric_limits<size_t>::max();

bool HasSectionByteCounts(const Version& v) { return v.AtLeast(4, 1); }
// 4.1 is the newest layout known field by field: a newer server may append what its byte counts
// let mimic skip, so only then are bytes left over not an error.
bool MayExtendLayout(const Version& v) { return v.AtLeast(4, 2); }

Status CheckSupported(const Version& v, const char* message) {
  if (v.AtLeast(2, 0) && v.major <= 4) return Status::Ok();
  return Unsupported(std::string(message) + ": NatNet " + v.ToString() +
                     " is not supported (mimic decodes 2.0 to 4.x)");
}

// Bounds-checked reading of one payload. Reads return false once one fails, and error() says where
// it was: the message, the nested list elements ("skeleton 2 of 3: bone 1 of 21"), the field and
// the byte offset. That text is built only on failure, so a good message costs no formatting.
class Reader {
 public:
  Reader(std::span<const uint8_t> payload, const char* message)
      : data_(payload.data()), size_(payload.size()), limit_(payload.size()), message_(message) {}

  size_t offset() const { return pos_; }
  size_t left() const { return limit_ - pos_; }

  class [[nodiscard]] Scope {
   public:
    explicit Scope(Reader& reader) : reader_(reader) {}
    ~Scope() { --reader_.depth_; }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    Reader& reader_;
  };
  // An element of a list, `index` counted from 0.
  Scope Enter(const char* name, int index, int count) {
    if (depth_ < kMaxDepth) scopes_[depth_] = {name, index, count};
    ++depth_;
    return Scope(*this);
  }

  bool Fail(size_t at, const char* field, const std::string& what) {
    std::string text = message_;
    for (int i = 0; i < std::min(depth_, kMaxDepth); ++i) {
      text += std::string(": ") + scopes_[i].name + " " + std::to_string(scopes_[i].index + 1) + " of " +
              std::to_string(scopes_[i].count);
    }
    if (field != nullptr) text += std::string(": ") + field;
    error_ = DataLoss(text + ": byte " + std::to_string(at) + ": " + what);
    return false;
  }
  bool FailUnsupported(const std::string& what) {
    Fail(pos_, nullptr, what);
    error_ = Unsupported(error_.message());
    return false;
  }
  Status error() const { return error_; }

  bool Need(size_t bytes, const char* field) {
    if (bytes <= left()) return true;
    return Fail(pos_, field, "needs " + std::to_string(bytes) + " bytes, " + LeftText());
  }

  // Unchecked: only for bytes a Need() has covered.
  template <typename T>
  T Take() {
    const T value = LoadLittleEndian<T>(data_ + pos_);
    pos_ += sizeof(T);
    return value;
  }
  Eigen::Vector3f TakeVector3() {
    Eigen::Vector3f v;
    for (int i = 0; i < 3; ++i) v[i] = Take<float>();
    return v;
  }
  Eigen::Vector4f TakeVector4() {
    Eigen::Vector4f v;
    for (int i = 0; i < 4; ++i) v[i] = Take<float>();
    return v;
  }

  template <typename T>
  bool Read(const char* field, T* value) {
    if (!Need(sizeof(T), field)) return false;
    *value = Take<T>();
    return true;
  }

  bool Skip(size_t bytes, const char* field) {
    if (!Need(bytes, field)) return false;
    pos_ += bytes;
    return true;
  }

  // A NUL-terminated string; assigning keeps the string's capacity.
  bool ReadString(const char* field, std::string* text) {
    const void* nul = left() > 0 ? std::memchr(data_ + pos_, 0, left()) : nullptr;
    if (nul == nullptr) return Fail(pos_, field, "no NUL ends the string, " + LeftText());
    const size_t length = size_t(static_cast<const uint8_t*>(nul) - (data_ + pos_));
    if (text != nullptr) text->assign(reinterpret_cast<const char*>(data_ + pos_), length);
    pos_ += length + 1;
    return true;
  }

  // A list's element count, read as int32 and checked against the least bytes an element takes,
  // so no count makes a decoder allocate more than the payload could fill.
  bool ReadCount(const char* field, size_t min_element_bytes, int* count) {
    const size_t at = pos_;
    int32_t raw = 0;
    if (!Read(field, &raw)) return false;
    return CheckCount(field, at, raw, min_element_bytes, count);
  }
  bool CheckCount(const char* field, size_t at, int32_t raw, size_t min_element_bytes, int* count) {
    if (raw < 0) return Fail(at, field, "count " + std::to_string(raw) + " is negative");
    if (uint64_t(raw) * min_element_bytes > left()) {
      return Fail(at,
                  field,
                  "count " + std::to_string(raw) + " needs at least " +
                      std::to_string(uint64_t(raw) * min_element_bytes) + " bytes, " + LeftText());
    }
    *count = raw;
    return true;
  }

  // NatNet 4.1 puts a byte count before each frame section and model description. Reads stop at
  // its end until EndBounded(), which checks the contents took exactly that many bytes (or, when
  // `may_extend`, skips what they did not take).
  struct Bounds {
    size_t at = 0;  // where the byte count is
    size_t begin = 0, end = kNoBounds, outer_limit = 0;
  };
  bool BeginBounded(const char* field, Bounds* bounds) {
    bounds->at = pos_;
    int32_t bytes = 0;
    if (!Read(field, &bytes)) return false;
    if (bytes < 0 || size_t(bytes) > left()) {
      return Fail(bounds->at,
                  field,
                  "byte count " + std::to_string(bytes) + " runs past the payload, " +
                      std::to_string(left()) + " bytes left");
    }
    bounds->begin = pos_;
    bounds->end = pos_ + size_t(bytes);
    bounds->outer_limit = limit_;
    limit_ = bounds->end;
    return true;
  }
  bool EndBounded(const char* field, const Bounds& bounds, bool may_extend) {
    if (bounds.end == kNoBounds) return true;
    limit_ = bounds.outer_limit;
    if (pos_ != bounds.end && !may_extend) {
      return Fail(bounds.at,
                  field,
                  "byte count is " + std::to_string(bounds.end - bounds.begin) + " but the contents take " +
                      std::to_string(pos_ - bounds.begin));
    }
    pos_ = bounds.end;
    return true;
  }

  bool ExpectEnd(const char* after, bool may_extend) {
    if (pos_ == size_ || may_extend) return true;
    return Fail(pos_,
                nullptr,
                std::to_string(size_ - pos_) + " bytes follow the " + after + " (another NatNet version?)");
  }

 private:
  static constexpr int kMaxDepth = 4;

  std::string LeftText() const {
    return std::to_string(left()) + (limit_ < size_ ? " left in the section" : " left");
  }
  struct Element {
    const char* name;
    int index, count;
  };

  const uint8_t* data_;
  size_t size_, limit_;
  size_t pos_ = 0;
  const char* message_;
  Element scopes_[kMaxDepth] = {};
  int depth_ = 0;
  Status error_;
};

// A list section of a frame: its count, then from 4.1 the byte count its elements fill.
bool BeginList(Reader& r,
               const Version& v,
               const char* name,
               size_t min_element_bytes,
               int* count,
               Reader::Bounds* bounds) {
  const size_t at = r.offset();
  int32_t raw = 0;
  if (!r.Read(name, &raw)) return false;
  if (HasSectionByteCounts(v) && !r.BeginBounded(name, bounds)) return false;
  return r.CheckCount(name, at, raw, min_element_bytes, count);
}

size_t RigidBodyBytes(const Version& v) {
  const bool markers_inline = !v.AtLeast(3, 0);
  return 4 + kVector3Bytes + kQuaternionBytes + (markers_inline ? 4 : 0) + 4 + (v.AtLeast(2, 6) ? 2 : 0);
}

size_t LabeledMarkerBytes(const Version& v) {
  return 4 + kVector3Bytes + 4 + (v.AtLeast(2, 6) ? 2 : 0) + (v.AtLeast(3, 0) ? 4 : 0);
}

class FrameDecoder {
 public:
  FrameDecoder(std::span<const uint8_t> payload, const Version& version, FrameOfData* out)
      : r_(payload, "frame of data"), v_(version), f_(*out) {}

  Status Decode() { return Frame() ? Status::Ok() : r_.error(); }

 private:
  bool Frame() {
    return r_.Read("frame number", &f_.frame_number) && MarkerSets() && OtherMarkers() && RigidBodies() &&
           Skeletons() && Assets() && LabeledMarkers() && ForcePlates() && Devices() && Suffix() &&
           r_.ExpectEnd("end-of-data tag", MayExtendLayout(v_));
  }

  bool EndList(const char* name, const Reader::Bounds& bounds) {
    return r_.EndBounded(name, bounds, MayExtendLayout(v_));
  }

  bool Vectors(const char* field, int count, std::vector<Eigen::Vector3f>* out) {
    if (!r_.Need(size_t(count) * kVector3Bytes, field)) return false;
    out->resize(size_t(count));
    for (auto& p : *out) p = r_.TakeVector3();
    return true;
  }

  bool MarkerSets() {
    int count = 0;
    Reader::Bounds bounds;
    if (!BeginList(r_, v_, "marker sets", 1 + 4, &count, &bounds)) return false;
    f_.marker_sets.resize(size_t(count));
    for (int i = 0; i < count; ++i) {
      auto scope = r_.Enter("marker set", i, count);
      MarkerSet& set = f_.marker_sets[size_t(i)];
      if (!r_.ReadString("name", &set.name)) return false;
      int markers = 0;
      if (!r_.ReadCount("marker count", kVector3Bytes, &markers)) return false;
      if (!Vectors("markers", markers, &set.markers_m)) return false;
    }
    return EndList("marker sets", bounds);
  }

  bool OtherMarkers() {
    int count = 0;
    Reader::Bounds bounds;
    if (!BeginList(r_, v_, "other markers", kVector3Bytes, &count, &bounds)) return false;
    if (!Vectors("other markers", count, &f_.other_markers_m)) return false;
    return EndList("other markers", bounds);
  }

  bool RigidBodyRecord(RigidBody* body) {
    const bool markers_inline = !v_.AtLeast(3, 0);
    if (!r_.Need(4 + kVector3Bytes + kQuaternionBytes, nullptr)) return false;
    body->id = r_.Take<int32_t>();
    body->position_m = r_.TakeVector3();
    body->orientation_xyzw = r_.TakeVector4();
    if (markers_inline) {
      // Positions, then ids and sizes (2.0+, so always here).
      int markers = 0;
      constexpr size_t kMarkerBytes = kVector3Bytes + 4 + 4;
      if (!r_.ReadCount("marker count", kMarkerBytes, &markers) ||
          !r_.Need(size_t(markers) * kMarkerBytes, "markers")) {
        return false;
      }
      body->marker_positions_m.resize(size_t(markers));
      for (auto& p : body->marker_positions_m) p = r_.TakeVector3();
      body->marker_ids.resize(size_t(markers));
      for (auto& id : body->marker_ids) id = r_.Take<int32_t>();
      body->marker_sizes_m.resize(size_t(markers));
      for (auto& size : body->marker_sizes_m) size = r_.Take<float>();
    } else {
      body->marker_positions_m.clear();
      body->marker_ids.clear();
      body->marker_sizes_m.clear();
    }
    if (!r_.Read("mean error", &body->mean_error_m)) return false;
    body->tracked = true;
    if (v_.AtLeast(2, 6)) {
      uint16_t params = 0;
      if (!r_.Read("params", &params)) return false;
      body->tracked = (params & 0x01) != 0;
    }
    return true;
  }

  bool RigidBodies() {
    int count = 0;
    Reader::Bounds bounds;
    if (!BeginList(r_, v_, "rigid bodies", RigidBodyBytes(v_), &count, &bounds)) return false;
    f_.rigid_bodies.resize(size_t(count));
    for (int i = 0; i < count; ++i) {
      auto scope = r_.Enter("rigid body", i, count);
      if (!RigidBodyRecord(&f_.rigid_bodies[size_t(i)])) return false;
    }
    return EndList("rigid bodies", bounds);
  }

  bool Skeletons() {
    if (!v_.AtLeast(2, 1)) {
      f_.skeletons.clear();
      return true;
    }
    int count = 0;
    Reader::Bounds bounds;
    if (!BeginList(r_, v_, "skeletons", 4 + 4, &count, &bounds)) return false;
    f_.skeletons.resize(size_t(count));
    for (int i = 0; i < count; ++i) {
      auto scope = r_.Enter("skeleton", i, count);
      Skeleton& skeleton = f_.skeletons[size_t(i)];
      if (!r_.Read("id", &skeleton.id)) return false;
      int bones = 0;
      if (!r_.ReadCount("bone count", RigidBodyBytes(v_), &bones)) return false;
      skeleton.bones.resize(size_t(bones));
      for (int j = 0; j < bones; ++j) {
        auto bone_scope = r_.Enter("bone", j, bones);
        if (!RigidBodyRecord(&skeleton.bones[size_t(j)])) return false;
      }
    }
    return EndList("skeletons", bounds);
  }

  bool Assets() {
    if (!v_.AtLeast(4, 1)) {
      f_.assets.clear();
      return true;
    }
    int count = 0;
    Reader::Bounds bounds;
    if (!BeginList(r_, v_, "assets", 4 + 4 + 4, &count, &bounds)) return false;
    f_.assets.resize(size_t(count));
    for (int i = 0; i < count; ++i) {
      auto scope = r_.Enter("asset", i, count);
      Asset& asset = f_.assets[size_t(i)];
      if (!r_.Read("id", &asset.id)) return false;
      int bodies = 0;
      if (!r_.ReadCount("rigid body count", kAssetRigidBodyBytes, &bodies)) return false;
      if (!r_.Need(size_t(bodies) * kAssetRigidBodyBytes, "rigid bodies")) return false;
      asset.rigid_bodies.resize(size_t(bodies));
      for (AssetRigidBody& body : asset.rigid_bodies) {
        body.id = r_.Take<int32_t>();
        body.position_m = r_.TakeVector3();
        body.orientation_xyzw = r_.TakeVector4();
        body.mean_error_m = r_.Take<float>();
        body.params = r_.Take<int16_t>();
      }
      int markers = 0;
      if (!r_.ReadCount("marker count", kAssetMarkerBytes, &markers)) return false;
      if (!r_.Need(size_t(markers) * kAssetMarkerBytes, "markers")) return false;
      asset.markers.resize(size_t(markers));
      for (AssetMarker& marker : asset.markers) {
        marker.id = r_.Take<int32_t>();
        marker.position_m = r_.TakeVector3();
        marker.size_m = r_.Take<float>();
        marker.params = r_.Take<int16_t>();
        marker.residual_m = r_.Take<float>();
      }
    }
    return EndList("assets", bounds);
  }

  bool LabeledMarkers() {
    if (!v_.AtLeast(2, 3)) {
      f_.labeled_markers.clear();
      return true;
    }
    const size_t record_bytes = LabeledMarkerBytes(v_);
    int count = 0;
    Reader::Bounds bounds;
    if (!BeginList(r_, v_, "labeled markers", record_bytes, &count, &bounds)) return false;
    f_.labeled_markers.resize(size_t(count));
    const bool has_flags = v_.AtLeast(2, 6), has_residual = v_.AtLeast(3, 0);
    for (int i = 0; i < count; ++i) {
      auto scope = r_.Enter("labeled marker", i, count);
      if (!r_.Need(record_bytes, nullptr)) return false;
      LabeledMarker& marker = f_.labeled_markers[size_t(i)];
      marker.id = r_.Take<int32_t>();
      marker.position_m = r_.TakeVector3();
      marker.size_m = r_.Take<float>();
      marker.flags = has_flags ? r_.Take<uint16_t>() : 0;
      marker.residual_m = has_residual ? r_.Take<float>() : 0.0f;
    }
    return EndList("labeled markers", bounds);
  }

  bool ForcePlates() {
    if (v_.AtLeast(2, 9)) return AnalogDevices("force plates", "force plate", &f_.force_plates);
    f_.force_plates.clear();
    return true;
  }
  bool Devices() {
    if (v_.AtLeast(2, 11)) return AnalogDevices("devices", "device", &f_.devices);
    f_.devices.clear();
    return true;
  }

  // Channels x frames of floats; only the counts are kept.
  bool AnalogDevices(const char* list, const char* element, std::vector<AnalogDevice>* out) {
    int count = 0;
    Reader::Bounds bounds;
    if (!BeginList(r_, v_, list, 4 + 4, &count, &bounds)) return false;
    out->resize(size_t(count));
    for (int i = 0; i < count; ++i) {
      auto scope = r_.Enter(element, i, count);
      AnalogDevice& device = (*out)[size_t(i)];
      if (!r_.Read("id", &device.id)) return false;
      if (!r_.ReadCount("channel count", 4, &device.channels)) return false;
      device.frames = 0;
      for (int c = 0; c < device.channels; ++c) {
        auto channel_scope = r_.Enter("channel", c, device.channels);
        int frames = 0;
        if (!r_.ReadCount("frame count", 4, &frames)) return false;
        if (!r_.Skip(size_t(frames) * 4, "samples")) return false;
        // Motive sends every channel of a device with the same count; keep the largest if not.
        device.frames = std::max(device.frames, frames);
      }
    }
    return EndList(list, bounds);
  }

  bool Suffix() {
    f_.software_latency_s = 0.0f;
    if (!v_.AtLeast(3, 0) && !r_.Read("software latency", &f_.software_latency_s)) return false;
    if (!r_.Read("timecode", &f_.timecode)) return false;
    if (!r_.Read("timecode subframe", &f_.timecode_subframe)) return false;
    if (v_.AtLeast(2, 7)) {
      if (!r_.Read("timestamp", &f_.timestamp_s)) return false;
    } else {
      float timestamp_s = 0.0f;
      if (!r_.Read("timestamp", &timestamp_s)) return false;
      f_.timestamp_s = timestamp_s;
    }
    f_.mid_exposure_ticks = f_.data_received_ticks = f_.transmit_ticks = 0;
    if (v_.AtLeast(3, 0)) {
      if (!r_.Read("mid-exposure timestamp", &f_.mid_exposure_ticks)) return false;
      if (!r_.Read("data-received timestamp", &f_.data_received_ticks)) return false;
      if (!r_.Read("transmit timestamp", &f_.transmit_ticks)) return false;
    }
    f_.precision_timestamp_s = f_.precision_timestamp_fraction = 0;
    if (v_.AtLeast(4, 1)) {
      if (!r_.Read("precision timestamp", &f_.precision_timestamp_s)) return false;
      if (!r_.Read("precision timestamp fraction", &f_.precision_timestamp_fraction)) return false;
    }
    if (!r_.Read("params", &f_.params)) return false;
    return r_.Skip(4, "end-of-data tag");
  }

  Reader r_;
  const Version& v_;
  FrameOfData& f_;
};

class ModelDecoder {
 public:
  ModelDecoder(std::span<const uint8_t> payload, const Version& version, ModelDefinitions* out)
      : r_(payload, "model definitions"), v_(version), m_(*out) {}

  Status Decode() { return Models() ? Status::Ok() : r_.error(); }

 private:
  bool Models() {
    m_.marker_sets.clear();
    m_.rigid_bodies.clear();
    m_.skeletons.clear();
    m_.other_descriptions = 0;
    int count = 0;
    if (!r_.ReadCount("dataset count", HasSectionByteCounts(v_) ? 8 : 4, &count)) return false;
    for (int i = 0; i < count; ++i) {
      auto scope = r_.Enter("dataset", i, count);
      int32_t type = 0;
      if (!r_.Read("type", &type)) return false;
      Reader::Bounds bounds;
      if (HasSectionByteCounts(v_) && !r_.BeginBounded("description", &bounds)) return false;
      if (!Dataset(type, bounds.end != kNoBounds) ||
          !r_.EndBounded("description", bounds, MayExtendLayout(v_))) {
        return false;
      }
    }
    return r_.ExpectEnd("last dataset", MayExtendLayout(v_));
  }

  bool Dataset(int32_t type, bool bounded) {
    switch (type) {
      case 0: return DecodeMarkerSet(&m_.marker_sets.emplace_back());
      case 1: return DecodeRigidBody(&m_.rigid_bodies.emplace_back());
      case 2: return DecodeSkeleton(&m_.skeletons.emplace_back());
      case 3:
        ++m_.other_descriptions;
        return v_.AtLeast(3, 0) ? SkipForcePlate() : NoLayout("force plate (type 3)", bounded);
      case 4:
        ++m_.other_descriptions;
        return v_.AtLeast(3, 0) ? SkipDevice() : NoLayout("device (type 4)", bounded);
      case 5: ++m_.other_descriptions; return SkipCamera();
      case 6:
        ++m_.other_descriptions;
        return v_.AtLeast(4, 1) ? SkipAsset() : NoLayout("asset (type 6)", bounded);
      default:
        ++m_.other_descriptions;
        return NoLayout(("unknown type " + std::to_string(type)).c_str(), bounded);
    }
  }

  // A description whose layout this version does not define: skipped when a byte count bounds it,
  // else nothing after it can be found.
  bool NoLayout(const char* what, bool bounded) {
    if (bounded) return r_.Skip(r_.left(), what);
    return r_.FailUnsupported(std::string(what) + " has no known layout in NatNet " + v_.ToString() +
                              " and no byte count to skip it");
  }

  bool DecodeMarkerSet(MarkerSetDescription* set) {
    if (!r_.ReadString("name", &set->name)) return false;
    int markers = 0;
    if (!r_.ReadCount("marker count", 1, &markers)) return false;
    set->marker_names.resize(size_t(markers));
    for (auto& name : set->marker_names) {
      if (!r_.ReadString("marker name", &name)) return false;
    }
    return true;
  }

  size_t RigidBodyMinBytes() const { return 1 + 4 + 4 + kVector3Bytes + (v_.AtLeast(3, 0) ? 4 : 0); }

  bool DecodeRigidBody(RigidBodyDescription* body) {
    if (!r_.ReadString("name", &body->name)) return false;
    if (!r_.Need(4 + 4 + kVector3Bytes, nullptr)) return false;
    body->id = r_.Take<int32_t>();
    body->parent_id = r_.Take<int32_t>();
    body->offset_m = r_.TakeVector3();
    body->marker_offsets_m.clear();
    body->marker_required_labels.clear();
    body->marker_names.clear();
    if (!v_.AtLeast(3, 0)) return true;
    const bool named = v_.AtLeast(4, 0);
    int markers = 0;
    if (!r_.ReadCount("marker count", kVector3Bytes + 4 + (named ? 1 : 0), &markers)) return false;
    if (!r_.Need(size_t(markers) * (kVector3Bytes + 4), "markers")) return false;
    body->marker_offsets_m.resize(size_t(markers));
    for (auto& offset : body->marker_offsets_m) offset = r_.TakeVector3();
    body->marker_required_labels.resize(size_t(markers));
    for (auto& label : body->marker_required_labels) label = r_.Take<int32_t>();
    if (named) {
      body->marker_names.resize(size_t(markers));
      for (auto& name : body->marker_names) {
        if (!r_.ReadString("marker name", &name)) return false;
      }
    }
    return true;
  }

  bool DecodeSkeleton(SkeletonDescription* skeleton) {
    if (!r_.ReadString("name", &skeleton->name)) return false;
    if (!r_.Read("id", &skeleton->id)) return false;
    int bones = 0;
    if (!r_.ReadCount("bone count", RigidBodyMinBytes(), &bones)) return false;
    skeleton->bones.resize(size_t(bones));
    for (int j = 0; j < bones; ++j) {
      auto scope = r_.Enter("bone", j, bones);
      if (!DecodeRigidBody(&skeleton->bones[size_t(j)])) return false;
    }
    return true;
  }

  bool SkipNames(const char* count_field, const char* name_field) {
    int names = 0;
    if (!r_.ReadCount(count_field, 1, &names)) return false;
    for (int k = 0; k < names; ++k) {
      if (!r_.ReadString(name_field, nullptr)) return false;
    }
    return true;
  }

  bool SkipForcePlate() {
    return r_.Skip(4, "id") && r_.ReadString("serial number", nullptr) &&
           r_.Skip(kForcePlateFixedBytes, "geometry and calibration") &&
           SkipNames("channel count", "channel name");
  }

  bool SkipDevice() {
    return r_.Skip(4, "id") && r_.ReadString("name", nullptr) && r_.ReadString("serial number", nullptr) &&
           r_.Skip(4 + 4, "device and channel data types") && SkipNames("channel count", "channel name");
  }

  bool SkipCamera() {
    return r_.ReadString("name", nullptr) && r_.Skip(kVector3Bytes + kQuaternionBytes, "pose");
  }

  bool SkipAsset() {
    int bodies = 0;
    if (!r_.ReadString("name", nullptr) || !r_.Skip(4 + 4, "asset type and id") ||
        !r_.ReadCount("rigid body count", RigidBodyMinBytes(), &bodies)) {
      return false;
    }
    RigidBodyDescription scratch;
    for (int j = 0; j < bodies; ++j) {
      auto scope = r_.Enter("asset rigid body", j, bodies);
      if (!DecodeRigidBody(&scratch)) return false;
    }
    constexpr size_t kMarkerFixedBytes = 4 + kVector3Bytes + 4 + 2;  // id, position, size, params
    int markers = 0;
    if (!r_.ReadCount("marker count", 1 + kMarkerFixedBytes, &markers)) return false;
    for (int j = 0; j < markers; ++j) {
      auto scope = r_.Enter("asset marker", j, markers);
      if (!r_.ReadString("name", nullptr) || !r_.Skip(kMarkerFixedBytes, nullptr)) return false;
    }
    return true;
  }

  Reader r_;
  const Version& v_;
  ModelDefinitions& m_;
};

// Appends little-endian values to a datagram. While writing, the vector is kept at its capacity so
// that a value costs a store, not a resize; it is cut to what was written when the Writer goes.
class Writer {
 public:
  explicit Writer(std::vector<uint8_t>* out) : out_(*out) {
    out_.resize(std::max(out_.capacity(), kFirstCapacity));
  }
  ~Writer() { out_.resize(pos_); }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  size_t size() const { return pos_; }

  template <typename T>
  void Put(T value) {
    StoreLittleEndian(Grow(sizeof(T)), value);
  }
  void PutVector3(const Eigen::Vector3f& v) {
    for (int i = 0; i < 3; ++i) Put(v[i]);
  }
  void PutVector4(const Eigen::Vector4f& v) {
    for (int i = 0; i < 4; ++i) Put(v[i]);
  }
  void PutBytes(const void* bytes, size_t count) {
    if (count > 0) std::memcpy(Grow(count), bytes, count);
  }
  // Up to the first NUL, as the reader will see it.
  void PutString(const std::string& text) {
    PutBytes(text.data(), std::strlen(text.c_str()));
    Put<uint8_t>(0);
  }
  void PutZeros(size_t bytes) { std::memset(Grow(bytes), 0, bytes); }

  // A 32-bit count written later, when what it counts is known.
  size_t Placeholder() {
    const size_t at = pos_;
    Put<uint32_t>(0);
    return at;
  }
  void PatchByteCount(size_t at) { StoreLittleEndian(out_.data() + at, uint32_t(pos_ - at - 4)); }

  void Header(MessageId id) {
    Put(uint16_t(id));
    Put<uint16_t>(0);
  }
  Status FinishHeader(const char* message) {
    const size_t payload = pos_ - kHeaderBytes;
    if (payload > kMaxPayloadBytes) return TooLarge(message, payload);
    StoreLittleEndian(out_.data() + 2, uint16_t(payload));
    return Status::Ok();
  }
  static Status TooLarge(const char* message, uint64_t bytes) {
    return InvalidArgument(std::string(message) + ": the payload needs at least " + std::to_string(bytes) +
                           " bytes, more than the 65535 a NatNet header can count");
  }

 private:
  static constexpr size_t kFirstCapacity = 512;

  uint8_t* Grow(size_t bytes) {
    if (bytes > out_.size() - pos_) out_.resize(std::max(2 * out_.size(), pos_ + bytes));
    uint8_t* at = out_.data() + pos_;
    pos_ += bytes;
    return at;
  }

  std::vector<uint8_t>& out_;
  size_t pos_ = 0;
};

template <typename T>
T At(const std::vector<T>& values, size_t i) {
  return i < values.size() ? values[i] : T{};
}

class FrameEncoder {
 public:
  FrameEncoder(const FrameOfData& frame, const Version& version, std::vector<uint8_t>* out)
      : f_(frame), v_(version), w_(out) {}

  Status Encode() {
    w_.Header(MessageId::kFrameOfData);
    w_.Put(f_.frame_number);
    MIMIC_RETURN_IF_ERROR(BeginList(f_.marker_sets.size()));
    for (const MarkerSet& set : f_.marker_sets) {
      w_.PutString(set.name);
      MIMIC_RETURN_IF_ERROR(Count(set.markers_m.size()));
      for (const auto& p : set.markers_m) w_.PutVector3(p);
    }
    EndList();
    MIMIC_RETURN_IF_ERROR(BeginList(f_.other_markers_m.size()));
    for (const auto& p : f_.other_markers_m) w_.PutVector3(p);
    EndList();
    MIMIC_RETURN_IF_ERROR(BeginList(f_.rigid_bodies.size()));
    for (const RigidBody& body : f_.rigid_bodies) MIMIC_RETURN_IF_ERROR(RigidBodyRecord(body));
    EndList();
    if (v_.AtLeast(2, 1)) {
      MIMIC_RETURN_IF_ERROR(BeginList(f_.skeletons.size()));
      for (const Skeleton& skeleton : f_.skeletons) {
        w_.Put(skeleton.id);
        MIMIC_RETURN_IF_ERROR(Count(skeleton.bones.size()));
        for (const RigidBody& bone : skeleton.bones) MIMIC_RETURN_IF_ERROR(RigidBodyRecord(bone));
      }
      EndList();
    }
    if (v_.AtLeast(4, 1)) MIMIC_RETURN_IF_ERROR(Assets());
    if (v_.AtLeast(2, 3)) {
      MIMIC_RETURN_IF_ERROR(BeginList(f_.labeled_markers.size()));
      for (const LabeledMarker& marker : f_.labeled_markers) {
        w_.Put(marker.id);
        w_.PutVector3(marker.position_m);
        w_.Put(marker.size_m);
        if (v_.AtLeast(2, 6)) w_.Put(marker.flags);
        if (v_.AtLeast(3, 0)) w_.Put(marker.residual_m);
      }
      EndList();
    }
    if (v_.AtLeast(2, 9)) MIMIC_RETURN_IF_ERROR(AnalogDevices(f_.force_plates));
    if (v_.AtLeast(2, 11)) MIMIC_RETURN_IF_ERROR(AnalogDevices(f_.devices));
    if (!v_.AtLeast(3, 0)) w_.Put(f_.software_latency_s);
    w_.Put(f_.timecode);
    w_.Put(f_.timecode_subframe);
    if (v_.AtLeast(2, 7)) {
      w_.Put(f_.timestamp_s);
    } else {
      w_.Put(float(f_.timestamp_s));
    }
    if (v_.AtLeast(3, 0)) {
      w_.Put(f_.mid_exposure_ticks);
      w_.Put(f_.data_received_ticks);
      w_.Put(f_.transmit_ticks);
    }
    if (v_.AtLeast(4, 1)) {
      w_.Put(f_.precision_timestamp_s);
      w_.Put(f_.precision_timestamp_fraction);
    }
    w_.Put(f_.params);
    w_.Put<int32_t>(0);  // end-of-data tag
    return w_.FinishHeader("frame of data");
  }

 private:
  // Every element takes at least a byte, so a longer list cannot fit: refusing it here keeps a
  // huge vector from being written out before the final size check.
  Status Count(size_t count) {
    if (count > kMaxPayloadBytes) return Writer::TooLarge("frame of data", count);
    w_.Put(int32_t(count));
    return Status::Ok();
  }
  Status BeginList(size_t count) {
    MIMIC_RETURN_IF_ERROR(Count(count));
    section_ = HasSectionByteCounts(v_) ? w_.Placeholder() : kNoBounds;
    return Status::Ok();
  }
  void EndList() {
    if (section_ != kNoBounds) w_.PatchByteCount(section_);
  }

  Status RigidBodyRecord(const RigidBody& body) {
    w_.Put(body.id);
    w_.PutVector3(body.position_m);
    w_.PutVector4(body.orientation_xyzw);
    if (!v_.AtLeast(3, 0)) {
      const size_t markers = body.marker_positions_m.size();
      MIMIC_RETURN_IF_ERROR(Count(markers));
      for (const auto& p : body.marker_positions_m) w_.PutVector3(p);
      for (size_t k = 0; k < markers; ++k) w_.Put(At(body.marker_ids, k));
      for (size_t k = 0; k < markers; ++k) w_.Put(At(body.marker_sizes_m, k));
    }
    w_.Put(body.mean_error_m);
    if (v_.AtLeast(2, 6)) w_.Put(uint16_t(body.tracked ? 0x01 : 0));
    return Status::Ok();
  }

  Status Assets() {
    MIMIC_RETURN_IF_ERROR(BeginList(f_.assets.size()));
    for (const Asset& asset : f_.assets) {
      w_.Put(asset.id);
      MIMIC_RETURN_IF_ERROR(Count(asset.rigid_bodies.size()));
      for (const AssetRigidBody& body : asset.rigid_bodies) {
        w_.Put(body.id);
        w_.PutVector3(body.position_m);
        w_.PutVector4(body.orientation_xyzw);
        w_.Put(body.mean_error_m);
        w_.Put(body.params);
      }
      MIMIC_RETURN_IF_ERROR(Count(asset.markers.size()));
      for (const AssetMarker& marker : asset.markers) {
        w_.Put(marker.id);
        w_.PutVector3(marker.position_m);
        w_.Put(marker.size_m);
        w_.Put(marker.params);
        w_.Put(marker.residual_m);
      }
    }
    EndList();
    return Status::Ok();
  }

  // Only the counts are kept, so every sample goes out as 0.
  Status AnalogDevices(const std::vector<AnalogDevice>& devices) {
    MIMIC_RETURN_IF_ERROR(BeginList(devices.size()));
    for (const AnalogDevice& device : devices) {
      const size_t channels = size_t(std::max(device.channels, 0)),
                   frames = size_t(std::max(device.frames, 0));
      const uint64_t bytes = uint64_t(channels) * (4 + 4 * uint64_t(frames));
      if (bytes > kMaxPayloadBytes) return Writer::TooLarge("frame of data", bytes);
      w_.Put(device.id);
      w_.Put(int32_t(channels));
      for (size_t c = 0; c < channels; ++c) {
        w_.Put(int32_t(frames));
        w_.PutZeros(4 * frames);
      }
    }
    EndList();
    return Status::Ok();
  }

  const FrameOfData& f_;
  const Version& v_;
  Writer w_;
  size_t section_ = kNoBounds;
};

void PutRigidBodyDescription(Writer& w, const Version& v, const RigidBodyDescription& body) {
  w.PutString(body.name);
  w.Put(body.id);
  w.Put(body.parent_id);
  w.PutVector3(body.offset_m);
  if (!v.AtLeast(3, 0)) return;
  const size_t markers = body.marker_offsets_m.size();
  w.Put(int32_t(markers));
  for (const auto& p : body.marker_offsets_m) w.PutVector3(p);
  for (size_t k = 0; k < markers; ++k) w.Put(At(body.marker_required_labels, k));
  if (v.AtLeast(4, 0)) {
    for (size_t k = 0; k < markers; ++k) w.PutString(At(body.marker_names, k));
  }
}

}  // namespace

std::string Version::ToString() const {
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(build) + "." +
         std::to_string(revision);
}

Result<Version> ParseVersion(const std::string& text) {
  uint8_t parts[4] = {0, 0, 0, 0};
  int count = 0;
  bool well_formed = true;
  for (size_t start = 0; well_formed;) {
    const size_t dot = text.find('.', start);
    const std::string_view piece =
        std::string_view(text).substr(start, dot == std::string::npos ? dot : dot - start);
    well_formed = count < 4 && !piece.empty() && piece.size() <= 3 &&
                  std::all_of(piece.begin(), piece.end(), [](char c) { return c >= '0' && c <= '9'; });
    int value = 0;
    for (char c : piece) value = value * 10 + (c - '0');
    well_formed = well_formed && value <= 255;
    if (well_formed) parts[count++] = uint8_t(value);
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  if (!well_formed || count < 2) {
    return InvalidArgument("NatNet version \"" + text +
                           "\": expected major.minor[.build[.revision]], such as 3.0");
  }
  const Version version{parts[0], parts[1], parts[2], parts[3]};
  const bool known = (version.major == 2 && version.minor <= 11) ||
                     (version.major == 3 && version.minor <= 1) || version.major == 4;
  if (!known) return Unsupported("NatNet version " + text + ": mimic decodes 2.0 to 2.11, 3.0, 3.1 and 4.x");
  return version;
}

std::string FormatTimecode(uint32_t timecode, uint32_t subframe) {
  char text[32];
  std::snprintf(text,
                sizeof text,
                "%02u:%02u:%02u:%02u.%u",
                (timecode >> 24) & 0xffu,
                (timecode >> 16) & 0xffu,
                (timecode >> 8) & 0xffu,
                timecode & 0xffu,
                subframe);
  return text;
}

Result<Header> DecodeHeader(std::span<const uint8_t> datagram) {
  if (datagram.size() < kHeaderBytes) {
    return DataLoss("header: datagram is " + std::to_string(datagram.size()) +
                    " bytes, shorter than the 4-byte NatNet header");
  }
  Header header;
  header.id = MessageId(LoadLittleEndian<uint16_t>(datagram.data()));
  header.payload_bytes = LoadLittleEndian<uint16_t>(datagram.data() + 2);
  if (header.payload_bytes > datagram.size() - kHeaderBytes) {
    return DataLoss("header: byte 2: payload count " + std::to_string(header.payload_bytes) +
                    " exceeds the " + std::to_string(datagram.size() - kHeaderBytes) +
                    " bytes after the header");
  }
  return header;
}

namespace {

// Ticks between two server clock stamps in milliseconds, as the SDK's SampleClient computes it:
// the tick difference times 1000 in integers, then divided by the frequency.
double TicksToMs(uint64_t from, uint64_t to, uint64_t clock_frequency_hz) {
  if (from == 0 || to == 0 || clock_frequency_hz == 0) return 0.0;
  const double frequency = double(clock_frequency_hz);
  return to >= from ? double((to - from) * 1000) / frequency : -double((from - to) * 1000) / frequency;
}

}  // namespace

double FrameOfData::SystemLatencyMs(uint64_t clock_frequency_hz) const {
  return TicksToMs(mid_exposure_ticks, transmit_ticks, clock_frequency_hz);
}

double FrameOfData::SoftwareLatencyMs(uint64_t clock_frequency_hz) const {
  return TicksToMs(data_received_ticks, transmit_ticks, clock_frequency_hz);
}

Status DecodeFrameOfData(std::span<const uint8_t> payload, const Version& version, FrameOfData* out) {
  MIMIC_RETURN_IF_ERROR(CheckSupported(version, "frame of data"));
  return FrameDecoder(payload, version, out).Decode();
}

Status DecodeServerInfo(std::span<const uint8_t> payload, ServerInfo* out) {
  Reader r(payload, "server info");
  if (!r.Need(kSenderNameBytes, "application name")) return r.error();
  // Motive leaves whatever its buffer held after the name's NUL.
  const auto* name = reinterpret_cast<const char*>(payload.data());
  const void* nul = std::memchr(name, 0, kSenderNameBytes);
  out->application.assign(name,
                          nul != nullptr ? size_t(static_cast<const char*>(nul) - name) : kSenderNameBytes);
  if (!r.Skip(kSenderNameBytes, "application name") || !r.Need(8, "versions")) return r.error();
  for (uint8_t& part : out->application_version) part = r.Take<uint8_t>();
  Version& v = out->natnet_version;
  v = {r.Take<uint8_t>(), r.Take<uint8_t>(), r.Take<uint8_t>(), r.Take<uint8_t>()};
  const ServerInfo defaults;
  out->clock_frequency_hz = defaults.clock_frequency_hz;
  out->data_port = defaults.data_port;
  out->multicast = defaults.multicast;
  out->multicast_group = defaults.multicast_group;
  if (!v.AtLeast(3, 0)) return Status::Ok();
  if (!r.Need(8 + 2 + 1 + 4, "connection info")) return r.error();
  out->clock_frequency_hz = r.Take<uint64_t>();
  out->data_port = r.Take<uint16_t>();
  out->multicast = r.Take<uint8_t>() != 0;
  for (uint8_t& part : out->multicast_group) part = r.Take<uint8_t>();
  return Status::Ok();
}

Status DecodeModelDefinitions(std::span<const uint8_t> payload,
                              const Version& version,
                              ModelDefinitions* out) {
  MIMIC_RETURN_IF_ERROR(CheckSupported(version, "model definitions"));
  return ModelDecoder(payload, version, out).Decode();
}

Status EncodeFrameOfData(const FrameOfData& frame, const Version& version, std::vector<uint8_t>* out) {
  MIMIC_RETURN_IF_ERROR(CheckSupported(version, "frame of data"));
  return FrameEncoder(frame, version, out).Encode();
}

Status EncodeServerInfo(const ServerInfo& info, std::vector<uint8_t>* out) {
  Writer w(out);
  w.Header(MessageId::kServerInfo);
  // The name field keeps its terminating NUL.
  const size_t name_bytes = std::min(std::strlen(info.application.c_str()), kSenderNameBytes - 1);
  w.PutBytes(info.application.data(), name_bytes);
  w.PutZeros(kSenderNameBytes - name_bytes);
  for (uint8_t part : info.application_version) w.Put(part);
  const Version& v = info.natnet_version;
  for (uint8_t part : {v.major, v.minor, v.build, v.revision}) w.Put(part);
  if (v.AtLeast(3, 0)) {
    w.Put(info.clock_frequency_hz);
    w.Put(info.data_port);
    w.Put(uint8_t(info.multicast ? 1 : 0));
    for (uint8_t part : info.multicast_group) w.Put(part);
  }
  return w.FinishHeader("server info");
}

Status EncodeModelDefinitions(const ModelDefinitions& models,
                              const Version& version,
                              std::vector<uint8_t>* out) {
  MIMIC_RETURN_IF_ERROR(CheckSupported(version, "model definitions"));
  Writer w(out);
  w.Header(MessageId::kModelDef);
  const size_t datasets = models.rigid_bodies.size() + models.skeletons.size() + models.marker_sets.size();
  if (datasets > kMaxPayloadBytes) return Writer::TooLarge("model definitions", datasets);
  w.Put(int32_t(datasets));
  const bool counted = HasSectionByteCounts(version);
  size_t byte_count_at = 0;
  auto begin_dataset = [&](int32_t type) {
    w.Put(type);
    if (counted) byte_count_at = w.Placeholder();
  };
  auto end_dataset = [&]() {
    if (counted) w.PatchByteCount(byte_count_at);
  };
  // Rigid bodies first and marker sets last, as Motive sends them.
  for (const RigidBodyDescription& body : models.rigid_bodies) {
    begin_dataset(1);
    PutRigidBodyDescription(w, version, body);
    end_dataset();
  }
  for (const SkeletonDescription& skeleton : models.skeletons) {
    begin_dataset(2);
    w.PutString(skeleton.name);
    w.Put(skeleton.id);
    w.Put(int32_t(skeleton.bones.size()));
    for (const RigidBodyDescription& bone : skeleton.bones) PutRigidBodyDescription(w, version, bone);
    end_dataset();
  }
  for (const MarkerSetDescription& set : models.marker_sets) {
    begin_dataset(0);
    w.PutString(set.name);
    w.Put(int32_t(set.marker_names.size()));
    for (const std::string& name : set.marker_names) w.PutString(name);
    end_dataset();
  }
  return w.FinishHeader("model definitions");
}

void EncodeMessage(MessageId id, std::span<const uint8_t> payload, std::vector<uint8_t>* out) {
  // A longer payload is cut to what the header can count.
  Writer w(out);
  w.Header(id);
  w.PutBytes(payload.data(), std::min(payload.size(), kMaxPayloadBytes));
  static_cast<void>(w.FinishHeader("message"));
}

void EncodeStringMessage(MessageId id, const std::string& text, std::vector<uint8_t>* out) {
  // Up to the first NUL and cut, like any payload, to what the header can count.
  Writer w(out);
  w.Header(id);
  w.PutBytes(text.data(), std::min(std::strlen(text.c_str()), kMaxPayloadBytes - 1));
  w.Put<uint8_t>(0);
  static_cast<void>(w.FinishHeader("message"));
}

}  // namespace mimic::capture::natnet
