// libFuzzer target for the NatNet codec. Any datagram, read as each layout mimic speaks (2.9, 3.0,
// 3.1, 4.0, 4.1) into the same reused messages as a client reuses them, must decode or fail with an
// error naming the message; what decodes must encode, decode again to the same counts and encode
// again to the same bytes. scripts/fuzz seeds it with the recorded packets, with and without their
// headers.
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <span>
#include <string>
#include <vector>

#include "mimic/capture/natnet.h"

namespace {

using mimic::Status;
using mimic::StatusCode;
namespace natnet = mimic::capture::natnet;

void Check(bool condition, const char* what) {
  if (!condition) {
    std::cerr << "broken promise: " << what << "\n";
    std::abort();
  }
}

void CheckError(const Status& status, const std::string& message) {
  Check(status.code() == StatusCode::kDataLoss || status.code() == StatusCode::kUnsupported,
        "a decode error is DataLoss or Unsupported");
  Check(status.message().starts_with(message + ": "), "a decode error names its message");
}

std::span<const uint8_t> PayloadOf(const std::vector<uint8_t>& datagram) {
  return std::span<const uint8_t>(datagram).subspan(4);
}

bool SameBodyCounts(const natnet::RigidBody& a, const natnet::RigidBody& b) {
  return a.marker_positions_m.size() == b.marker_positions_m.size() &&
         a.marker_ids.size() == b.marker_ids.size() && a.marker_sizes_m.size() == b.marker_sizes_m.size();
}

bool SameCounts(const natnet::FrameOfData& a, const natnet::FrameOfData& b) {
  if (a.marker_sets.size() != b.marker_sets.size() || a.other_markers_m.size() != b.other_markers_m.size() ||
      a.rigid_bodies.size() != b.rigid_bodies.size() || a.skeletons.size() != b.skeletons.size() ||
      a.assets.size() != b.assets.size() || a.labeled_markers.size() != b.labeled_markers.size() ||
      a.force_plates.size() != b.force_plates.size() || a.devices.size() != b.devices.size()) {
    return false;
  }
  for (size_t i = 0; i < a.marker_sets.size(); ++i) {
    if (a.marker_sets[i].markers_m.size() != b.marker_sets[i].markers_m.size()) return false;
  }
  for (size_t i = 0; i < a.rigid_bodies.size(); ++i) {
    if (!SameBodyCounts(a.rigid_bodies[i], b.rigid_bodies[i])) return false;
  }
  for (size_t i = 0; i < a.skeletons.size(); ++i) {
    if (a.skeletons[i].bones.size() != b.skeletons[i].bones.size()) return false;
    for (size_t j = 0; j < a.skeletons[i].bones.size(); ++j) {
      if (!SameBodyCounts(a.skeletons[i].bones[j], b.skeletons[i].bones[j])) return false;
    }
  }
  for (size_t i = 0; i < a.assets.size(); ++i) {
    if (a.assets[i].rigid_bodies.size() != b.assets[i].rigid_bodies.size() ||
        a.assets[i].markers.size() != b.assets[i].markers.size()) {
      return false;
    }
  }
  for (size_t i = 0; i < a.force_plates.size(); ++i) {
    if (a.force_plates[i].channels != b.force_plates[i].channels) return false;
  }
  for (size_t i = 0; i < a.devices.size(); ++i) {
    if (a.devices[i].channels != b.devices[i].channels) return false;
  }
  return true;
}

bool SameCounts(const natnet::ModelDefinitions& a, const natnet::ModelDefinitions& b) {
  if (a.marker_sets.size() != b.marker_sets.size() || a.rigid_bodies.size() != b.rigid_bodies.size() ||
      a.skeletons.size() != b.skeletons.size()) {
    return false;
  }
  for (size_t i = 0; i < a.marker_sets.size(); ++i) {
    if (a.marker_sets[i].marker_names.size() != b.marker_sets[i].marker_names.size()) return false;
  }
  for (size_t i = 0; i < a.rigid_bodies.size(); ++i) {
    if (a.rigid_bodies[i].marker_offsets_m.size() != b.rigid_bodies[i].marker_offsets_m.size()) return false;
  }
  for (size_t i = 0; i < a.skeletons.size(); ++i) {
    if (a.skeletons[i].bones.size() != b.skeletons[i].bones.size()) return false;
  }
  return true;
}

void FuzzFrame(std::span<const uint8_t> payload, const natnet::Version& version) {
  static natnet::FrameOfData frame, again;
  static std::vector<uint8_t> encoded, reencoded;
  const Status decoded = natnet::DecodeFrameOfData(payload, version, &frame);
  if (!decoded.ok()) return CheckError(decoded, "frame of data");
  const Status written = natnet::EncodeFrameOfData(frame, version, &encoded);
  if (!written.ok()) {
    // Only the counts of analog samples are kept, and channels of unequal lengths go out at the
    // longest, so the datagram can outgrow what its header can count.
    Check(written.code() == StatusCode::kInvalidArgument &&
              (!frame.force_plates.empty() || !frame.devices.empty()),
          "a decoded frame encodes unless its analog channels outgrow the payload");
    return;
  }
  Check(natnet::DecodeFrameOfData(PayloadOf(encoded), version, &again).ok(), "an encoded frame decodes");
  Check(SameCounts(frame, again), "an encoded frame decodes to the same counts");
  Check(natnet::EncodeFrameOfData(again, version, &reencoded).ok() && reencoded == encoded,
        "encoding what decoded from an encoded frame gives the same bytes");
}

void FuzzModels(std::span<const uint8_t> payload, const natnet::Version& version) {
  static natnet::ModelDefinitions models, again;
  static std::vector<uint8_t> encoded, reencoded;
  const Status decoded = natnet::DecodeModelDefinitions(payload, version, &models);
  if (!decoded.ok()) return CheckError(decoded, "model definitions");
  // Skipped descriptions are not sent on, so the encoding is never longer than the payload.
  Check(natnet::EncodeModelDefinitions(models, version, &encoded).ok(), "decoded model definitions encode");
  Check(natnet::DecodeModelDefinitions(PayloadOf(encoded), version, &again).ok(),
        "encoded model definitions decode");
  Check(SameCounts(models, again), "encoded model definitions decode to the same counts");
  Check(natnet::EncodeModelDefinitions(again, version, &reencoded).ok() && reencoded == encoded,
        "encoding what decoded from encoded model definitions gives the same bytes");
}

void FuzzServerInfo(std::span<const uint8_t> payload) {
  static natnet::ServerInfo info, again;
  static std::vector<uint8_t> encoded;
  const Status decoded = natnet::DecodeServerInfo(payload, &info);
  if (!decoded.ok()) return CheckError(decoded, "server info");
  Check(natnet::EncodeServerInfo(info, &encoded).ok(), "decoded server info encodes");
  Check(natnet::DecodeServerInfo(PayloadOf(encoded), &again).ok(), "encoded server info decodes");
  Check(again.natnet_version == info.natnet_version && again.clock_frequency_hz == info.clock_frequency_hz &&
            again.data_port == info.data_port && again.multicast_group == info.multicast_group,
        "encoded server info decodes to the same versions and connection");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> datagram(data, size);
  std::span<const uint8_t> payload = datagram;
  const auto header = natnet::DecodeHeader(datagram);
  if (header.ok()) {
    payload = datagram.subspan(4, header->payload_bytes);
  } else {
    Check(header.status().message().starts_with("header: "), "a header error names the header");
  }
  static const natnet::Version kVersions[] = {
      {2, 9, 0, 0}, {3, 0, 0, 0}, {3, 1, 0, 0}, {4, 0, 0, 0}, {4, 1, 0, 0}};
  for (const natnet::Version& version : kVersions) {
    FuzzFrame(payload, version);
    FuzzModels(payload, version);
  }
  FuzzServerInfo(payload);
  return 0;
}
