// OptiTrack NatNet messages, bitstream 2.x to 4.x: decoding what a Motive server sends (frame of
// data, server info, model definitions) and encoding the same, so mimic can stand in for a
// capture system (`mimic replay`) and re-stream its labeled markers. Little-endian on the wire,
// positions in metres. Pure byte work: the sockets are in natnet_client.h and natnet_server.h.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::capture::natnet {

// Message ids, the first uint16 of every datagram (the second is the payload's byte count).
enum class MessageId : uint16_t {
  kConnect = 0,
  kServerInfo = 1,
  kRequest = 2,
  kResponse = 3,
  kRequestModelDef = 4,
  kModelDef = 5,
  kRequestFrameOfData = 6,
  kFrameOfData = 7,
  kMessageString = 8,
  kDisconnect = 9,
  kKeepAlive = 10,
  kDisconnectByTimeout = 11,
  kEchoRequest = 12,
  kEchoResponse = 13,
  kDiscovery = 14,
  kUnrecognizedRequest = 100,
};

// A bitstream version: major.minor (build and revision do not change the layout).
struct Version {
  uint8_t major = 3, minor = 0, build = 0, revision = 0;

  // Layout gates, named after the feature they switch on.
  bool AtLeast(int major_v, int minor_v) const {
    return major > major_v || (major == major_v && minor >= minor_v);
  }
  std::string ToString() const;  // "3.0.0.0"
  friend bool operator==(const Version&, const Version&) = default;
};

// "3.0", "4.1", "3.1.0.0": the versions mimic decodes, 2.0 to 4.x.
Result<Version> ParseVersion(const std::string& text);

// SMPTE timecode as the SDK prints it: "hh:mm:ss:ff.subframe", "00:00:00:00.0" without one.
std::string FormatTimecode(uint32_t timecode, uint32_t subframe);

struct Header {
  MessageId id = MessageId::kFrameOfData;
  uint16_t payload_bytes = 0;
};

// Reads the 4-byte header and checks the payload count against the datagram's length.
Result<Header> DecodeHeader(std::span<const uint8_t> datagram);

struct MarkerSet {
  std::string name;
  std::vector<Eigen::Vector3f> markers_m;
};

struct RigidBody {
  int32_t id = 0;
  Eigen::Vector3f position_m = Eigen::Vector3f::Zero();
  Eigen::Vector4f orientation_xyzw{0, 0, 0, 1};
  // Before 3.0 a rigid body carries its markers; 3.0 moved them to the labeled-marker list.
  std::vector<Eigen::Vector3f> marker_positions_m;
  std::vector<int32_t> marker_ids;
  std::vector<float> marker_sizes_m;
  float mean_error_m = 0.0f;  // mean marker error (2.0+)
  bool tracked = true;        // params bit 0 (2.6+)
};

struct Skeleton {
  int32_t id = 0;
  std::vector<RigidBody> bones;
};

// Trained markerset assets (4.1+): their rigid bodies and markers.
struct AssetRigidBody {
  int32_t id = 0;
  Eigen::Vector3f position_m = Eigen::Vector3f::Zero();
  Eigen::Vector4f orientation_xyzw{0, 0, 0, 1};
  float mean_error_m = 0.0f;
  int16_t params = 0;
};

struct AssetMarker {
  int32_t id = 0;
  Eigen::Vector3f position_m = Eigen::Vector3f::Zero();
  float size_m = 0.0f;
  int16_t params = 0;
  float residual_m = 0.0f;
};

struct Asset {
  int32_t id = 0;
  std::vector<AssetRigidBody> rigid_bodies;
  std::vector<AssetMarker> markers;
};

// Flags of a labeled marker.
enum LabeledMarkerFlag : uint16_t {
  kOccluded = 0x01,
  kPointCloudSolved = 0x02,
  kModelSolved = 0x04,
  kHasModel = 0x08,
  kUnlabeled = 0x10,
  kActiveMarker = 0x20,
};

struct LabeledMarker {
  // High 16 bits: the model (asset) id, 0 for point-cloud markers; low 16 bits: the marker's id.
  int32_t id = 0;
  Eigen::Vector3f position_m = Eigen::Vector3f::Zero();
  float size_m = 0.0f;
  uint16_t flags = 0;       // LabeledMarkerFlag bits (2.6+)
  float residual_m = 0.0f;  // (3.0+)

  int model_id() const { return int(uint32_t(id) >> 16); }
  int member_id() const { return int(uint32_t(id) & 0xffffu); }
};

// Force plates and devices are decoded (so the suffix after them can be read) but only their
// ids and channel counts are kept: mimic has no use for analog data from the stream.
struct AnalogDevice {
  int32_t id = 0;
  int channels = 0;
  int frames = 0;  // samples per channel in this frame
};

struct FrameOfData {
  int32_t frame_number = 0;
  std::vector<MarkerSet> marker_sets;
  std::vector<Eigen::Vector3f> other_markers_m;  // the legacy unlabeled list
  std::vector<RigidBody> rigid_bodies;
  std::vector<Skeleton> skeletons;
  std::vector<Asset> assets;  // 4.1+
  std::vector<LabeledMarker> labeled_markers;
  std::vector<AnalogDevice> force_plates;
  std::vector<AnalogDevice> devices;
  float software_latency_s = 0.0f;  // before 3.0 only
  uint32_t timecode = 0, timecode_subframe = 0;
  double timestamp_s = 0.0;  // seconds since the server started
  // High-resolution server clock ticks (3.0+; ServerInfo::clock_frequency_hz per second).
  uint64_t mid_exposure_ticks = 0, data_received_ticks = 0, transmit_ticks = 0;
  uint32_t precision_timestamp_s = 0, precision_timestamp_fraction = 0;  // 4.1+
  uint16_t params = 0;  // bit 0 recording, bit 1 tracked models changed

  // System latency (mid-exposure to transmit) and software latency (camera data received to
  // transmit), in milliseconds; 0 without the 3.0 stamps or a clock frequency.
  double SystemLatencyMs(uint64_t clock_frequency_hz) const;
  double SoftwareLatencyMs(uint64_t clock_frequency_hz) const;
};

struct ServerInfo {
  std::string application = "mimic";
  std::array<uint8_t, 4> application_version{0, 0, 0, 0};
  Version natnet_version;
  uint64_t clock_frequency_hz = 0;  // 3.0+
  uint16_t data_port = 1511;        // 3.0+
  bool multicast = true;            // 3.0+
  std::array<uint8_t, 4> multicast_group{239, 255, 42, 99};
};

// What Motive describes in a model-definition message, kept to what a client shows or checks.
struct MarkerSetDescription {
  std::string name;
  std::vector<std::string> marker_names;
};
struct RigidBodyDescription {
  std::string name;  // 2.0+
  int32_t id = 0, parent_id = -1;
  Eigen::Vector3f offset_m = Eigen::Vector3f::Zero();
  std::vector<Eigen::Vector3f> marker_offsets_m;  // 3.0+
  std::vector<int32_t> marker_required_labels;    // 3.0+
  std::vector<std::string> marker_names;          // 4.0+
};
struct SkeletonDescription {
  std::string name;
  int32_t id = 0;
  std::vector<RigidBodyDescription> bones;
};
struct ModelDefinitions {
  std::vector<MarkerSetDescription> marker_sets;
  std::vector<RigidBodyDescription> rigid_bodies;
  std::vector<SkeletonDescription> skeletons;
  int other_descriptions = 0;  // force plates, cameras, devices, assets: counted, skipped
};

// Decoders take the payload (after the 4-byte header) and fill `out`, reusing its storage, so a
// client decoding into the same FrameOfData every frame stops allocating. Errors name the field
// and byte offset in the payload: "frame of data: labeled marker 3 of 6: byte 212: needs 26 bytes,
// 10 left". A count beyond what the payload can hold is an error before anything is allocated.
// On an error `out` holds what was decoded before it. Versions outside 2.0 to 4.x are Unsupported,
// as is a model description this version gives neither a layout nor a byte count for. 4.2 and
// later are read as 4.1, skipping whatever their byte counts cover beyond it.
Status DecodeFrameOfData(std::span<const uint8_t> payload, const Version& version, FrameOfData* out);
Status DecodeServerInfo(std::span<const uint8_t> payload, ServerInfo* out);
Status DecodeModelDefinitions(std::span<const uint8_t> payload,
                              const Version& version,
                              ModelDefinitions* out);

// Encoders write a whole datagram (header and payload) into `out`, reusing its capacity. They
// fail only when the message would exceed the 16-bit payload count (or the version is not one
// mimic decodes). Names end at their first NUL; per-marker lists shorter than the marker
// positions go out as zeros and empty names; analog samples go out as zeros.
Status EncodeFrameOfData(const FrameOfData& frame, const Version& version, std::vector<uint8_t>* out);
Status EncodeServerInfo(const ServerInfo& info, std::vector<uint8_t>* out);
Status EncodeModelDefinitions(const ModelDefinitions& models,
                              const Version& version,
                              std::vector<uint8_t>* out);
// Messages with a plain payload: connect and request carry a NUL-terminated string (a connect may
// carry "NatNetLib" and the client's version), keep-alive and model-def requests nothing.
void EncodeMessage(MessageId id, std::span<const uint8_t> payload, std::vector<uint8_t>* out);
void EncodeStringMessage(MessageId id, const std::string& text, std::vector<uint8_t>* out);

}  // namespace mimic::capture::natnet
