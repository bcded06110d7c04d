// The NatNet codec against datagrams recorded from Motive 2.1 (tests/data/natnet, SOURCES.md there),
// against what OptiTrack's own SampleClient decoded from the same capture, through round trips in
// every layout mimic speaks, and against broken input.
#include "mimic/capture/natnet.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <regex>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "support/pcapng.h"
#include "support/test_data.h"

namespace mimic::capture::natnet {
namespace {

std::filesystem::path DataDir() { return mimic::testing::TestDataDir() / "natnet"; }

std::vector<uint8_t> ReadBytes(const std::string& name) {
  std::ifstream in(DataDir() / name, std::ios::binary);
  EXPECT_TRUE(in) << name;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The payload after a header that must carry `id` and count exactly the rest of the datagram.
std::span<const uint8_t> Payload(std::span<const uint8_t> datagram, MessageId id) {
  const auto header = DecodeHeader(datagram);
  EXPECT_TRUE(header.ok()) << header.status().ToString();
  if (!header.ok()) return {};
  EXPECT_EQ(header->id, id);
  EXPECT_EQ(size_t(header->payload_bytes) + 4, datagram.size());
  return datagram.subspan(4, header->payload_bytes);
}

const Version kV3{3, 0, 0, 0};

// Little-endian payloads built by hand, for layouts no encoder writes.
struct Bytes {
  template <typename T>
  Bytes& Add(T value) {
    const auto bits = std::bit_cast<
        std::conditional_t<sizeof(T) == 2, uint16_t, std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>>>(
        value);
    for (size_t i = 0; i < sizeof(T); ++i) data.push_back(uint8_t(bits >> (8 * i)));
    return *this;
  }
  Bytes& Text(const std::string& text) {
    data.insert(data.end(), text.begin(), text.end());
    data.push_back(0);
    return *this;
  }
  Bytes& Zeros(size_t count) {
    data.insert(data.end(), count, 0);
    return *this;
  }
  Bytes& Append(const Bytes& other) {
    data.insert(data.end(), other.data.begin(), other.data.end());
    return *this;
  }
  std::vector<uint8_t> data;
};

void PutI32(std::vector<uint8_t>* bytes, size_t at, int32_t value) {
  for (int i = 0; i < 4; ++i) (*bytes)[at + size_t(i)] = uint8_t(uint32_t(value) >> (8 * i));
}

// --- Golden packets: the values python_natnet's tests check, and what Motive sent besides. ---

TEST(NatNetGolden, FrameOfData) {
  const auto datagram = ReadBytes("mocapframe_packet_v3.bin");
  FrameOfData frame;
  const Status status = DecodeFrameOfData(Payload(datagram, MessageId::kFrameOfData), kV3, &frame);
  ASSERT_TRUE(status.ok()) << status.ToString();

  EXPECT_EQ(frame.frame_number, 162734);
  EXPECT_TRUE(frame.marker_sets.empty());
  ASSERT_EQ(frame.other_markers_m.size(), 5u);
  EXPECT_TRUE(frame.other_markers_m[0].isApprox(Eigen::Vector3f(0.1272162f, 1.5050275f, -0.8858284f), 1e-6f));
  EXPECT_TRUE(frame.other_markers_m[4].isApprox(Eigen::Vector3f(0.3213989f, 1.4146513f, -0.7529538f), 1e-6f));

  ASSERT_EQ(frame.rigid_bodies.size(), 1u);
  const RigidBody& body = frame.rigid_bodies[0];
  EXPECT_EQ(body.id, 2);
  EXPECT_TRUE(body.position_m.isApprox(Eigen::Vector3f(0.1744466f, 1.4471314f, -0.7343040f), 1e-6f));
  EXPECT_TRUE(body.orientation_xyzw.isApprox(
      Eigen::Vector4f(-0.05459423f, 0.5099482f, 0.04370357f, -0.8573577f), 1e-6f));
  EXPECT_NEAR(body.mean_error_m, 0.0005152203f, 1e-10f);
  EXPECT_TRUE(body.tracked);
  EXPECT_TRUE(body.marker_positions_m.empty());  // 3.0 sends them as labeled markers
  EXPECT_TRUE(frame.skeletons.empty());
  EXPECT_TRUE(frame.assets.empty());

  ASSERT_EQ(frame.labeled_markers.size(), 6u);
  const LabeledMarker& first = frame.labeled_markers[0];
  EXPECT_EQ(first.model_id(), 2);
  EXPECT_EQ(first.member_id(), 1);
  EXPECT_TRUE(first.position_m.isApprox(Eigen::Vector3f(0.1272162f, 1.5050275f, -0.8858284f), 1e-6f));
  EXPECT_NEAR(first.size_m, 0.02143982f, 1e-8f);
  EXPECT_EQ(first.flags, kPointCloudSolved | kHasModel);
  EXPECT_NEAR(first.residual_m, 0.0002074828f, 1e-10f);
  const LabeledMarker& unlabeled = frame.labeled_markers[5];
  EXPECT_EQ(unlabeled.model_id(), 0);
  EXPECT_EQ(unlabeled.member_id(), 50007);
  EXPECT_TRUE(unlabeled.position_m.isApprox(Eigen::Vector3f(0.1708117f, 1.5076591f, -0.8402346f), 1e-6f));
  EXPECT_NEAR(unlabeled.size_m, 0.02015734f, 1e-8f);
  EXPECT_EQ(unlabeled.flags, kPointCloudSolved | kUnlabeled);
  EXPECT_NEAR(unlabeled.residual_m, 0.0005593782f, 2e-10f);
  for (const LabeledMarker& marker : frame.labeled_markers) {
    EXPECT_GT(marker.residual_m, 0.0002f);  // 0.2 to 0.7 mm
    EXPECT_LT(marker.residual_m, 0.0007f);
    EXPECT_EQ(marker.flags & kOccluded, 0);
  }
  // The legacy list repeats the labeled markers' positions.
  for (size_t i = 0; i < 5; ++i) EXPECT_EQ(frame.other_markers_m[i], frame.labeled_markers[i].position_m);

  EXPECT_TRUE(frame.force_plates.empty());
  EXPECT_TRUE(frame.devices.empty());
  EXPECT_EQ(frame.timecode, 0u);
  EXPECT_EQ(frame.timecode_subframe, 0u);
  EXPECT_NEAR(frame.timestamp_s, 1356.117, 1e-3);
  EXPECT_EQ(frame.mid_exposure_ticks, 1416497730518u);
  EXPECT_EQ(frame.data_received_ticks, 1416497745808u);
  EXPECT_EQ(frame.transmit_ticks, 1416497748722u);
  EXPECT_EQ(frame.params, 0);
  EXPECT_EQ(frame.software_latency_s, 0.0f);
}

TEST(NatNetGolden, FrameReencodesToTheSameBytes) {
  const auto datagram = ReadBytes("mocapframe_packet_v3.bin");
  FrameOfData frame;
  ASSERT_TRUE(DecodeFrameOfData(Payload(datagram, MessageId::kFrameOfData), kV3, &frame).ok());
  std::vector<uint8_t> encoded;
  ASSERT_TRUE(EncodeFrameOfData(frame, kV3, &encoded).ok());
  EXPECT_EQ(encoded, datagram);
}

TEST(NatNetGolden, OccludedFrame) {
  const auto datagram = ReadBytes("mocapframe_packet_occluded_v3.bin");
  FrameOfData frame;
  const Status status = DecodeFrameOfData(Payload(datagram, MessageId::kFrameOfData), kV3, &frame);
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_EQ(frame.frame_number, 269007);
  ASSERT_EQ(frame.marker_sets.size(), 2u);
  EXPECT_EQ(frame.marker_sets[0].name, "FakeTree");
  EXPECT_EQ(frame.marker_sets[1].name, "all");
  ASSERT_EQ(frame.marker_sets[0].markers_m.size(), 5u);
  EXPECT_EQ(frame.marker_sets[0].markers_m, frame.marker_sets[1].markers_m);
  EXPECT_TRUE(frame.other_markers_m.empty());
  ASSERT_EQ(frame.rigid_bodies.size(), 1u);
  EXPECT_EQ(frame.rigid_bodies[0].id, 7);
  EXPECT_TRUE(frame.rigid_bodies[0].tracked);

  // Rigid body 7's four markers; the first is hidden and its position solved from the others.
  ASSERT_EQ(frame.labeled_markers.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    const LabeledMarker& marker = frame.labeled_markers[i];
    EXPECT_EQ(marker.model_id(), 7);
    EXPECT_EQ(marker.member_id(), int(i) + 2);
    EXPECT_EQ(marker.flags,
              i == 0 ? kOccluded | kPointCloudSolved | kHasModel : kPointCloudSolved | kHasModel);
  }
  // An occluded marker is where the set puts it.
  EXPECT_TRUE(frame.labeled_markers[0].position_m.isApprox(frame.marker_sets[0].markers_m[1], 1e-6f));

  std::vector<uint8_t> encoded;
  ASSERT_TRUE(EncodeFrameOfData(frame, kV3, &encoded).ok());
  EXPECT_EQ(encoded, datagram);
}

TEST(NatNetGolden, ServerInfo) {
  const auto datagram = ReadBytes("serverinfo_packet_v3.bin");
  ServerInfo info;
  const Status status = DecodeServerInfo(Payload(datagram, MessageId::kServerInfo), &info);
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_EQ(info.application, "Motive");
  EXPECT_EQ(info.application_version, (std::array<uint8_t, 4>{2, 1, 0, 0}));
  EXPECT_EQ(info.natnet_version, (Version{3, 0, 0, 0}));
  EXPECT_EQ(info.natnet_version.ToString(), "3.0.0.0");
  EXPECT_EQ(info.clock_frequency_hz, 3312787u);
  EXPECT_EQ(info.data_port, 1511);
  EXPECT_TRUE(info.multicast);
  EXPECT_EQ(info.multicast_group, (std::array<uint8_t, 4>{239, 255, 42, 99}));

  // Motive leaves its buffer's old bytes after the name's NUL; mimic sends zeros there.
  std::vector<uint8_t> expected = datagram;
  std::fill(expected.begin() + 4 + 7, expected.begin() + 4 + 256, 0);
  std::vector<uint8_t> encoded;
  ASSERT_TRUE(EncodeServerInfo(info, &encoded).ok());
  EXPECT_EQ(encoded, expected);
}

TEST(NatNetGolden, ModelDefinitions) {
  const auto datagram = ReadBytes("modeldef_packet_v3.bin");
  ModelDefinitions models;
  const Status status = DecodeModelDefinitions(Payload(datagram, MessageId::kModelDef), kV3, &models);
  ASSERT_TRUE(status.ok()) << status.ToString();
  ASSERT_EQ(models.rigid_bodies.size(), 1u);
  const RigidBodyDescription& body = models.rigid_bodies[0];
  EXPECT_EQ(body.name, "RaceQuad");
  EXPECT_EQ(body.id, 2);
  EXPECT_EQ(body.parent_id, -1);
  EXPECT_EQ(body.offset_m, Eigen::Vector3f::Zero());
  ASSERT_EQ(body.marker_offsets_m.size(), 5u);
  EXPECT_TRUE(
      body.marker_offsets_m[0].isApprox(Eigen::Vector3f(0.16115899f, 0.0350516f, -0.0321813f), 1e-6f));
  EXPECT_TRUE(
      body.marker_offsets_m[3].isApprox(Eigen::Vector3f(-0.0748715f, 6.68607e-05f, 0.0329233f), 1e-6f));
  EXPECT_TRUE(
      body.marker_offsets_m[4].isApprox(Eigen::Vector3f(-0.0580382f, -0.0319419f, -0.136807f), 1e-6f));
  EXPECT_EQ(body.marker_required_labels, std::vector<int32_t>(5, 0));
  EXPECT_TRUE(body.marker_names.empty());  // 4.0+

  ASSERT_EQ(models.marker_sets.size(), 2u);
  EXPECT_EQ(models.marker_sets[0].name, "RaceQuad");
  EXPECT_EQ(models.marker_sets[0].marker_names,
            (std::vector<std::string>{"Marker1", "Marker2", "Marker3", "Marker4", "Marker5"}));
  EXPECT_EQ(models.marker_sets[1].name, "all");
  EXPECT_EQ(models.marker_sets[1].marker_names,
            (std::vector<std::string>{"RaceQuad_1", "RaceQuad_2", "RaceQuad_3", "RaceQuad_4", "RaceQuad_5"}));
  EXPECT_TRUE(models.skeletons.empty());
  EXPECT_EQ(models.other_descriptions, 0);

  std::vector<uint8_t> encoded;
  ASSERT_TRUE(EncodeModelDefinitions(models, kV3, &encoded).ok());
  EXPECT_EQ(encoded, datagram);
}

TEST(NatNetGolden, PlainMessages) {
  const auto request = ReadBytes("requestmodeldef_packet_v3.bin");
  std::vector<uint8_t> encoded;
  EncodeMessage(MessageId::kRequestModelDef, {}, &encoded);
  EXPECT_EQ(encoded, request);

  const auto echo = ReadBytes("echorequest_packet_v3.bin");
  const auto payload = Payload(echo, MessageId::kEchoRequest);
  EXPECT_EQ(payload.size(), 8u);
  EncodeMessage(MessageId::kEchoRequest, payload, &encoded);
  EXPECT_EQ(encoded, echo);
  EXPECT_EQ(Payload(ReadBytes("echoresponse_packet_v3.bin"), MessageId::kEchoResponse).size(), 16u);

  // Connect and discovery carry the client's sSender: name, its version and its NatNet version.
  for (const char* name : {"connect_packet_v3.bin", "discovery_packet_v3.bin"}) {
    const auto datagram = ReadBytes(name);
    const auto header = DecodeHeader(datagram);
    ASSERT_TRUE(header.ok());
    EXPECT_TRUE(header->id == MessageId::kConnect || header->id == MessageId::kDiscovery) << name;
    EXPECT_EQ(header->payload_bytes, 264);
    EXPECT_EQ(std::string(reinterpret_cast<const char*>(datagram.data() + 4)), "NatNetLib");
    EXPECT_EQ(datagram[4 + 256 + 4], 3);  // NatNet 3.0
  }

  EncodeStringMessage(MessageId::kRequest, "FrameRate", &encoded);
  const std::vector<uint8_t> expected = {2, 0, 10, 0, 'F', 'r', 'a', 'm', 'e', 'R', 'a', 't', 'e', 0};
  EXPECT_EQ(encoded, expected);
}

// --- The capture against the SDK SampleClient's printout of it. ---

// One frame as the SampleClient printed it.
struct PrintedFrame {
  std::string timestamp, software_latency, system_latency, timecode;
  int other_marker_count = -1, rigid_body_count = -1, labeled_marker_count = -1;
  std::vector<std::string> other_markers;  // "x y z"
  std::vector<std::string> rigid_bodies;   // "ID=.. Error=.. Valid=.." then the pose line
  std::vector<std::string> labeled_markers;
};

// The printout interleaves connection messages and the model descriptions with the frames, even in
// the middle of one, so every line is recognised by its own pattern and others are ignored.
std::map<int, PrintedFrame> ParseSampleClientOutput(const std::filesystem::path& path) {
  static const std::regex kFrameId(R"(^FrameID : (\d+)$)");
  static const std::regex kTimestamp(R"(^Timestamp : (\S+)$)");
  static const std::regex kSoftware(R"(^Software latency : (\S+) milliseconds$)");
  static const std::regex kSystem(R"(^System latency : (\S+) milliseconds$)");
  static const std::regex kTimecode(R"(^Timecode : (\S+)$)");
  static const std::regex kCount(R"(^(Other Markers|Rigid Bodies|Labeled Markers) \[Count=(\d+)\]$)");
  static const std::regex kOther(R"(^Other Marker (\d+) : (\S+)\t(\S+)\t(\S+)$)");
  static const std::regex kBody(R"(^Rigid Body \[ID=(\d+)  Error=(\S+)  Valid=(\d)\]$)");
  static const std::regex kPose(R"(^\t(-?\d+\.\d+(\t-?\d+\.\d+){6})$)");
  static const std::regex kLabeled(
      R"(^Labeled Marker \[ModelID=(\d+), MarkerID=(\d+), Occluded=(\d), PCSolved=(\d), ModelSolved=(\d)\] )"
      R"(\[size=(\S+)\] \[pos=(\S+),(\S+),(\S+)\]$)");
  std::map<int, PrintedFrame> frames;
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  PrintedFrame* frame = nullptr;
  std::string line;
  std::smatch m;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();  // written on Windows
    if (std::regex_match(line, m, kFrameId)) {
      frame = &frames[std::stoi(m[1])];
    } else if (frame == nullptr) {
      continue;
    } else if (std::regex_match(line, m, kTimestamp)) {
      frame->timestamp = m[1];
    } else if (std::regex_match(line, m, kSoftware)) {
      frame->software_latency = m[1];
    } else if (std::regex_match(line, m, kSystem)) {
      frame->system_latency = m[1];
    } else if (std::regex_match(line, m, kTimecode)) {
      frame->timecode = m[1];
    } else if (std::regex_match(line, m, kCount)) {
      int* count = &frame->labeled_marker_count;
      if (m[1] == "Other Markers") count = &frame->other_marker_count;
      if (m[1] == "Rigid Bodies") count = &frame->rigid_body_count;
      *count = std::stoi(m[2]);
    } else if (std::regex_match(line, m, kOther)) {
      frame->other_markers.push_back(m[2].str() + " " + m[3].str() + " " + m[4].str());
    } else if (std::regex_match(line, m, kBody)) {
      frame->rigid_bodies.push_back("ID=" + m[1].str() + " Error=" + m[2].str() + " Valid=" + m[3].str());
    } else if (std::regex_match(line, m, kPose) && !frame->rigid_bodies.empty()) {
      std::string pose = m[1];
      std::replace(pose.begin(), pose.end(), '\t', ' ');
      frame->rigid_bodies.back() += " " + pose;
    } else if (std::regex_match(line, m, kLabeled)) {
      frame->labeled_markers.push_back(m[1].str() + " " + m[2].str() + " " + m[3].str() + m[4].str() +
                                       m[5].str() + " " + m[6].str() + " " + m[7].str() + " " + m[8].str() +
                                       " " + m[9].str());
    }
  }
  return frames;
}

// The SampleClient ran on Windows, whose C runtime's printf rounds from the value's first 17
// significant digits, half away from zero: 1356.175 (a double just below it) prints "1356.18"
// there but "1356.17" with glibc, and the tie 1356.125 prints "1356.13" there, "1356.12" here.
// 14 of the 251 printed timestamps are such values.
std::string PrintedLikeWindows(double value, int decimals = 2) {
  char text[40];
  std::snprintf(text, sizeof text, "%.16e", value);  // correctly rounded to 17 digits
  const std::string repr = text;
  const bool negative = repr[0] == '-';
  const size_t e = repr.find('e');
  std::string digits =
      repr.substr(negative ? 1 : 0, 1) + repr.substr(negative ? 3 : 2, e - (negative ? 3 : 2));
  int point = std::stoi(repr.substr(e + 1)) + 1;  // digits before the decimal point
  if (point < 1) {
    digits.insert(0, size_t(1 - point), '0');
    point = 1;
  }
  const size_t keep = size_t(point + decimals);
  if (digits.size() <= keep) digits.append(keep + 1 - digits.size(), '0');
  const bool round_up = digits[keep] >= '5';
  digits.resize(keep);
  for (size_t i = keep; round_up && i-- > 0;) {
    if (digits[i] != '9') {
      ++digits[i];
      break;
    }
    digits[i] = '0';
    if (i == 0) {
      digits.insert(0, "1");
      ++point;
    }
  }
  std::string integer = digits.substr(0, size_t(point));
  integer.erase(0, std::min(integer.find_first_not_of('0'), integer.size() - 1));
  return (negative ? "-" : "") + integer + "." + digits.substr(size_t(point));
}

TEST(NatNetGolden, WindowsPrintfRounding) {
  EXPECT_EQ(PrintedLikeWindows(1356.175), "1356.18");
  EXPECT_EQ(PrintedLikeWindows(1356.125), "1356.13");
  EXPECT_EQ(PrintedLikeWindows(1356.117), "1356.12");
  EXPECT_EQ(PrintedLikeWindows(-0.8858284), "-0.89");
  EXPECT_EQ(PrintedLikeWindows(0.0005152203), "0.00");
  EXPECT_EQ(PrintedLikeWindows(9.996), "10.00");
  EXPECT_EQ(PrintedLikeWindows(0.0), "0.00");
}

PrintedFrame PrintedByMimic(const FrameOfData& frame, uint64_t clock_frequency_hz) {
  PrintedFrame out;
  out.timestamp = PrintedLikeWindows(frame.timestamp_s);
  out.software_latency = PrintedLikeWindows(frame.SoftwareLatencyMs(clock_frequency_hz));
  out.system_latency = PrintedLikeWindows(frame.SystemLatencyMs(clock_frequency_hz));
  out.timecode = FormatTimecode(frame.timecode, frame.timecode_subframe);
  auto xyz = [](const Eigen::Vector3f& p, const char* separator) {
    return PrintedLikeWindows(p.x()) + separator + PrintedLikeWindows(p.y()) + separator +
           PrintedLikeWindows(p.z());
  };
  out.other_marker_count = int(frame.other_markers_m.size());
  for (const auto& p : frame.other_markers_m) out.other_markers.push_back(xyz(p, " "));
  out.rigid_body_count = int(frame.rigid_bodies.size());
  for (const RigidBody& body : frame.rigid_bodies) {
    std::string text = "ID=" + std::to_string(body.id) + " Error=" + PrintedLikeWindows(body.mean_error_m) +
                       " Valid=" + (body.tracked ? "1" : "0") + " " + xyz(body.position_m, " ");
    for (int i = 0; i < 4; ++i) text += " " + PrintedLikeWindows(body.orientation_xyzw[i]);
    out.rigid_bodies.push_back(text);
  }
  out.labeled_marker_count = int(frame.labeled_markers.size());
  for (const LabeledMarker& marker : frame.labeled_markers) {
    out.labeled_markers.push_back(
        std::to_string(marker.model_id()) + " " + std::to_string(marker.member_id()) + " " +
        ((marker.flags & kOccluded) ? "1" : "0") + ((marker.flags & kPointCloudSolved) ? "1" : "0") +
        ((marker.flags & kModelSolved) ? "1" : "0") + " " + PrintedLikeWindows(marker.size_m) + " " +
        xyz(marker.position_m, " "));
  }
  return out;
}

TEST(NatNetGolden, CaptureMatchesSampleClient) {
  const auto datagrams = mimic::testing::ReadPcapngUdpFile(DataDir() / "traffic.pcapng");
  ASSERT_TRUE(datagrams.ok()) << datagrams.status().ToString();
  ASSERT_EQ(datagrams->size(), 550u);

  std::optional<ServerInfo> server;
  std::map<int, FrameOfData> decoded;
  FrameOfData frame;
  int frames_seen = 0;
  for (const auto& datagram : *datagrams) {
    const auto header = DecodeHeader(datagram.payload);
    ASSERT_TRUE(header.ok()) << header.status().ToString();
    const auto payload = std::span<const uint8_t>(datagram.payload).subspan(4, header->payload_bytes);
    if (header->id == MessageId::kServerInfo && !server) {
      ServerInfo info;
      const Status status = DecodeServerInfo(payload, &info);
      ASSERT_TRUE(status.ok()) << status.ToString();
      server = info;
    } else if (header->id == MessageId::kFrameOfData && datagram.destination_port == 1511) {
      ASSERT_TRUE(server) << "a frame came before the server info that gives its version";
      const Status status = DecodeFrameOfData(payload, server->natnet_version, &frame);
      ASSERT_TRUE(status.ok()) << status.ToString();
      decoded[frame.frame_number] = frame;
      ++frames_seen;
    }
  }
  ASSERT_TRUE(server);
  EXPECT_EQ(server->natnet_version, kV3);
  EXPECT_EQ(server->clock_frequency_hz, 3312787u);
  EXPECT_EQ(frames_seen, 518);
  EXPECT_EQ(decoded.size(), 518u);
  EXPECT_EQ(decoded.begin()->first, 162734);
  EXPECT_EQ(decoded.rbegin()->first, 163251);

  const auto printed = ParseSampleClientOutput(DataDir() / "SampleClient_output.txt");
  int in_both = 0, compared = 0;
  for (const auto& [frame_id, expected] : printed) {
    const auto it = decoded.find(frame_id);
    if (it == decoded.end()) continue;
    ++in_both;
    const PrintedFrame actual = PrintedByMimic(it->second, server->clock_frequency_hz);
    SCOPED_TRACE("FrameID " + std::to_string(frame_id));
    EXPECT_EQ(actual.timestamp, expected.timestamp);
    EXPECT_EQ(actual.software_latency, expected.software_latency);
    EXPECT_EQ(actual.system_latency, expected.system_latency);
    EXPECT_EQ(actual.timecode, expected.timecode);
    EXPECT_EQ(actual.other_marker_count, expected.other_marker_count);
    EXPECT_EQ(actual.other_markers, expected.other_markers);
    EXPECT_EQ(actual.rigid_body_count, expected.rigid_body_count);
    EXPECT_EQ(actual.rigid_bodies, expected.rigid_bodies);
    EXPECT_EQ(actual.labeled_marker_count, expected.labeled_marker_count);
    EXPECT_EQ(actual.labeled_markers, expected.labeled_markers);
    ++compared;
  }
  EXPECT_EQ(printed.size(), 251u);
  EXPECT_EQ(in_both, 251);
  EXPECT_EQ(compared, in_both);
}

// --- Round trips through every layout. ---

RigidBody Body(int32_t id, bool tracked, const Version& v) {
  RigidBody body;
  body.id = id;
  body.position_m = {0.1f * float(id), 1.45f, -0.73f};
  body.orientation_xyzw = {-0.05f, 0.51f, 0.04f, -0.86f};
  body.mean_error_m = 0.0005f;
  body.tracked = tracked || !v.AtLeast(2, 6);  // tracked is all a body without params can say
  if (!v.AtLeast(3, 0)) {
    body.marker_positions_m = {{0.1f, 0.2f, 0.3f}, {0.4f, 0.5f, 0.6f}};
    body.marker_ids = {id << 16 | 1, id << 16 | 2};
    body.marker_sizes_m = {0.02f, 0.021f};
  }
  return body;
}

// Every section the version carries, filled.
FrameOfData FullFrame(const Version& v) {
  FrameOfData f;
  f.frame_number = 162734;
  f.marker_sets = {{"face", {{0.1f, 0.2f, 0.3f}, {0.4f, 0.5f, 0.6f}}}, {"all", {{1.0f, 2.0f, 3.0f}}}};
  f.other_markers_m = {{0.13f, 1.51f, -0.89f}, {0.21f, 1.48f, -0.71f}, {-0.05f, 1.43f, -0.83f}};
  f.rigid_bodies = {Body(2, true, v), Body(3, false, v)};
  if (v.AtLeast(2, 1))
    f.skeletons = {{5, {Body(5 << 16 | 1, true, v), Body(5 << 16 | 2, false, v)}}, {6, {}}};
  if (v.AtLeast(4, 1)) {
    Asset asset;
    asset.id = 9;
    asset.rigid_bodies = {{1, {0.1f, 0.2f, 0.3f}, {0, 0, 0, 1}, 0.001f, 1},
                          {2, {0.4f, 0.5f, 0.6f}, {0, 1, 0, 0}, 0.002f, 0}};
    asset.markers = {{9 << 16 | 1, {0.7f, 0.8f, 0.9f}, 0.015f, 0x0a, 0.0003f}};
    f.assets = {asset, Asset{10, {}, {}}};
  }
  for (int i = 0; i < 4; ++i) {
    LabeledMarker marker;
    marker.id = i == 3 ? 50007 : 2 << 16 | (i + 1);
    marker.position_m = {0.1f * float(i), 1.5f, -0.8f};
    marker.size_m = 0.02f;
    if (v.AtLeast(2, 6)) marker.flags = uint16_t(i == 0 ? kOccluded | kHasModel : kPointCloudSolved);
    if (v.AtLeast(3, 0)) marker.residual_m = 0.0002f * float(i + 1);
    f.labeled_markers.push_back(marker);
  }
  f.force_plates = {{1, 12, 2}, {2, 0, 0}};
  if (v.AtLeast(2, 11)) f.devices = {{7, 8, 10}};
  if (!v.AtLeast(3, 0)) f.software_latency_s = 0.004f;
  f.timecode = 1u << 24 | 2u << 16 | 3u << 8 | 4u;
  f.timecode_subframe = 1;
  f.timestamp_s = 1356.1166666666667;
  if (v.AtLeast(3, 0)) {
    f.mid_exposure_ticks = 1416497730518;
    f.data_received_ticks = 1416497745808;
    f.transmit_ticks = 1416497748722;
  }
  if (v.AtLeast(4, 1)) {
    f.precision_timestamp_s = 1700000000;
    f.precision_timestamp_fraction = 123456789;
  }
  f.params = 0x02;
  return f;
}

void ExpectSameBody(const RigidBody& a, const RigidBody& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.position_m, b.position_m);
  EXPECT_EQ(a.orientation_xyzw, b.orientation_xyzw);
  EXPECT_EQ(a.marker_positions_m, b.marker_positions_m);
  EXPECT_EQ(a.marker_ids, b.marker_ids);
  EXPECT_EQ(a.marker_sizes_m, b.marker_sizes_m);
  EXPECT_EQ(a.mean_error_m, b.mean_error_m);
  EXPECT_EQ(a.tracked, b.tracked);
}

void ExpectSameFrame(const FrameOfData& a, const FrameOfData& b) {
  EXPECT_EQ(a.frame_number, b.frame_number);
  ASSERT_EQ(a.marker_sets.size(), b.marker_sets.size());
  for (size_t i = 0; i < a.marker_sets.size(); ++i) {
    EXPECT_EQ(a.marker_sets[i].name, b.marker_sets[i].name);
    EXPECT_EQ(a.marker_sets[i].markers_m, b.marker_sets[i].markers_m);
  }
  EXPECT_EQ(a.other_markers_m, b.other_markers_m);
  ASSERT_EQ(a.rigid_bodies.size(), b.rigid_bodies.size());
  for (size_t i = 0; i < a.rigid_bodies.size(); ++i) ExpectSameBody(a.rigid_bodies[i], b.rigid_bodies[i]);
  ASSERT_EQ(a.skeletons.size(), b.skeletons.size());
  for (size_t i = 0; i < a.skeletons.size(); ++i) {
    EXPECT_EQ(a.skeletons[i].id, b.skeletons[i].id);
    ASSERT_EQ(a.skeletons[i].bones.size(), b.skeletons[i].bones.size());
    for (size_t j = 0; j < a.skeletons[i].bones.size(); ++j) {
      ExpectSameBody(a.skeletons[i].bones[j], b.skeletons[i].bones[j]);
    }
  }
  ASSERT_EQ(a.assets.size(), b.assets.size());
  for (size_t i = 0; i < a.assets.size(); ++i) {
    EXPECT_EQ(a.assets[i].id, b.assets[i].id);
    ASSERT_EQ(a.assets[i].rigid_bodies.size(), b.assets[i].rigid_bodies.size());
    for (size_t j = 0; j < a.assets[i].rigid_bodies.size(); ++j) {
      const AssetRigidBody &x = a.assets[i].rigid_bodies[j], &y = b.assets[i].rigid_bodies[j];
      EXPECT_EQ(x.id, y.id);
      EXPECT_EQ(x.position_m, y.position_m);
      EXPECT_EQ(x.orientation_xyzw, y.orientation_xyzw);
      EXPECT_EQ(x.mean_error_m, y.mean_error_m);
      EXPECT_EQ(x.params, y.params);
    }
    ASSERT_EQ(a.assets[i].markers.size(), b.assets[i].markers.size());
    for (size_t j = 0; j < a.assets[i].markers.size(); ++j) {
      const AssetMarker &x = a.assets[i].markers[j], &y = b.assets[i].markers[j];
      EXPECT_EQ(x.id, y.id);
      EXPECT_EQ(x.position_m, y.position_m);
      EXPECT_EQ(x.size_m, y.size_m);
      EXPECT_EQ(x.params, y.params);
      EXPECT_EQ(x.residual_m, y.residual_m);
    }
  }
  ASSERT_EQ(a.labeled_markers.size(), b.labeled_markers.size());
  for (size_t i = 0; i < a.labeled_markers.size(); ++i) {
    const LabeledMarker &x = a.labeled_markers[i], &y = b.labeled_markers[i];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.position_m, y.position_m);
    EXPECT_EQ(x.size_m, y.size_m);
    EXPECT_EQ(x.flags, y.flags);
    EXPECT_EQ(x.residual_m, y.residual_m);
  }
  auto same_devices = [](const std::vector<AnalogDevice>& x, const std::vector<AnalogDevice>& y) {
    ASSERT_EQ(x.size(), y.size());
    for (size_t i = 0; i < x.size(); ++i) {
      EXPECT_EQ(x[i].id, y[i].id);
      EXPECT_EQ(x[i].channels, y[i].channels);
      EXPECT_EQ(x[i].frames, y[i].frames);
    }
  };
  same_devices(a.force_plates, b.force_plates);
  same_devices(a.devices, b.devices);
  EXPECT_EQ(a.software_latency_s, b.software_latency_s);
  EXPECT_EQ(a.timecode, b.timecode);
  EXPECT_EQ(a.timecode_subframe, b.timecode_subframe);
  EXPECT_EQ(a.timestamp_s, b.timestamp_s);
  EXPECT_EQ(a.mid_exposure_ticks, b.mid_exposure_ticks);
  EXPECT_EQ(a.data_received_ticks, b.data_received_ticks);
  EXPECT_EQ(a.transmit_ticks, b.transmit_ticks);
  EXPECT_EQ(a.precision_timestamp_s, b.precision_timestamp_s);
  EXPECT_EQ(a.precision_timestamp_fraction, b.precision_timestamp_fraction);
  EXPECT_EQ(a.params, b.params);
}

ModelDefinitions FullModels(const Version& v) {
  ModelDefinitions models;
  models.marker_sets = {
      {"RaceQuad", {"Marker1", "Marker2"}}, {"all", {"RaceQuad_1", "RaceQuad_2"}}, {"empty", {}}};
  RigidBodyDescription body;
  body.name = "RaceQuad";
  body.id = 2;
  body.parent_id = -1;
  body.offset_m = {0.01f, 0.02f, 0.03f};
  if (v.AtLeast(3, 0)) {
    body.marker_offsets_m = {{0.16f, 0.035f, -0.032f}, {-0.03f, 0.04f, -0.022f}};
    body.marker_required_labels = {0, 7};
  }
  if (v.AtLeast(4, 0)) body.marker_names = {"Marker1", "Marker2"};
  models.rigid_bodies = {body};
  SkeletonDescription skeleton;
  skeleton.name = "Skeleton 002";
  skeleton.id = 3;
  for (int i = 1; i <= 3; ++i) {
    RigidBodyDescription bone;
    bone.name = "Skeleton 002_Bone" + std::to_string(i);
    bone.id = i;
    bone.parent_id = i - 1;
    bone.offset_m = {0.0f, 0.1f * float(i), 0.0f};
    skeleton.bones.push_back(bone);
  }
  models.skeletons = {skeleton};
  return models;
}

class NatNetLayouts : public ::testing::TestWithParam<Version> {};

TEST_P(NatNetLayouts, FrameOfDataRoundTrips) {
  const Version v = GetParam();
  const FrameOfData original = FullFrame(v);
  std::vector<uint8_t> encoded, reencoded;
  ASSERT_TRUE(EncodeFrameOfData(original, v, &encoded).ok());
  FrameOfData decoded;
  const Status status = DecodeFrameOfData(Payload(encoded, MessageId::kFrameOfData), v, &decoded);
  ASSERT_TRUE(status.ok()) << status.ToString();
  ExpectSameFrame(decoded, original);
  ASSERT_TRUE(EncodeFrameOfData(decoded, v, &reencoded).ok());
  EXPECT_EQ(reencoded, encoded);
}

TEST_P(NatNetLayouts, ModelDefinitionsRoundTrip) {
  const Version v = GetParam();
  const ModelDefinitions original = FullModels(v);
  std::vector<uint8_t> encoded, reencoded;
  ASSERT_TRUE(EncodeModelDefinitions(original, v, &encoded).ok());
  ModelDefinitions decoded;
  const Status status = DecodeModelDefinitions(Payload(encoded, MessageId::kModelDef), v, &decoded);
  ASSERT_TRUE(status.ok()) << status.ToString();
  ASSERT_EQ(decoded.marker_sets.size(), original.marker_sets.size());
  for (size_t i = 0; i < original.marker_sets.size(); ++i) {
    EXPECT_EQ(decoded.marker_sets[i].name, original.marker_sets[i].name);
    EXPECT_EQ(decoded.marker_sets[i].marker_names, original.marker_sets[i].marker_names);
  }
  auto same_body = [](const RigidBodyDescription& a, const RigidBodyDescription& b) {
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.parent_id, b.parent_id);
    EXPECT_EQ(a.offset_m, b.offset_m);
    EXPECT_EQ(a.marker_offsets_m, b.marker_offsets_m);
    EXPECT_EQ(a.marker_required_labels, b.marker_required_labels);
    EXPECT_EQ(a.marker_names, b.marker_names);
  };
  ASSERT_EQ(decoded.rigid_bodies.size(), 1u);
  same_body(decoded.rigid_bodies[0], original.rigid_bodies[0]);
  ASSERT_EQ(decoded.skeletons.size(), 1u);
  EXPECT_EQ(decoded.skeletons[0].name, original.skeletons[0].name);
  EXPECT_EQ(decoded.skeletons[0].id, original.skeletons[0].id);
  ASSERT_EQ(decoded.skeletons[0].bones.size(), 3u);
  for (size_t j = 0; j < 3; ++j) same_body(decoded.skeletons[0].bones[j], original.skeletons[0].bones[j]);
  EXPECT_EQ(decoded.other_descriptions, 0);
  ASSERT_TRUE(EncodeModelDefinitions(decoded, v, &reencoded).ok());
  EXPECT_EQ(reencoded, encoded);
}

INSTANTIATE_TEST_SUITE_P(NatNet,
                         NatNetLayouts,
                         ::testing::Values(Version{2, 9, 0, 0},
                                           Version{3, 0, 0, 0},
                                           Version{3, 1, 0, 0},
                                           Version{4, 0, 0, 0},
                                           Version{4, 1, 0, 0}),
                         [](const ::testing::TestParamInfo<Version>& param_info) {
                           return "V" + std::to_string(param_info.param.major) + "_" +
                                  std::to_string(param_info.param.minor);
                         });

TEST(NatNetRoundTrip, ServerInfo) {
  for (const Version v : {Version{2, 9, 0, 0}, Version{3, 0, 0, 0}, Version{4, 1, 0, 0}}) {
    ServerInfo original;
    original.application = "mimic replay";
    original.application_version = {1, 2, 3, 4};
    original.natnet_version = v;
    original.clock_frequency_hz = v.AtLeast(3, 0) ? 10000000 : 0;
    original.data_port = v.AtLeast(3, 0) ? 1611 : 1511;
    original.multicast = !v.AtLeast(3, 0);
    original.multicast_group =
        v.AtLeast(3, 0) ? std::array<uint8_t, 4>{239, 1, 2, 3} : ServerInfo{}.multicast_group;
    std::vector<uint8_t> encoded;
    ASSERT_TRUE(EncodeServerInfo(original, &encoded).ok());
    EXPECT_EQ(encoded.size(), v.AtLeast(3, 0) ? 4u + 279u : 4u + 264u);
    ServerInfo decoded;
    ASSERT_TRUE(DecodeServerInfo(Payload(encoded, MessageId::kServerInfo), &decoded).ok());
    EXPECT_EQ(decoded.application, original.application);
    EXPECT_EQ(decoded.application_version, original.application_version);
    EXPECT_EQ(decoded.natnet_version, original.natnet_version);
    EXPECT_EQ(decoded.clock_frequency_hz, original.clock_frequency_hz);
    EXPECT_EQ(decoded.data_port, original.data_port);
    EXPECT_EQ(decoded.multicast, original.multicast);
    EXPECT_EQ(decoded.multicast_group, original.multicast_group);
  }
}

TEST(NatNetRoundTrip, LatenciesFromTheServerClock) {
  FrameOfData frame;
  EXPECT_EQ(frame.SystemLatencyMs(3312787), 0.0);  // no stamps
  frame.mid_exposure_ticks = 1416497730518;
  frame.data_received_ticks = 1416497745808;
  frame.transmit_ticks = 1416497748722;
  EXPECT_NEAR(frame.SystemLatencyMs(3312787), (1416497748722 - 1416497730518) * 1000.0 / 3312787, 1e-12);
  EXPECT_NEAR(frame.SoftwareLatencyMs(3312787), 0.88, 0.005);
  EXPECT_EQ(frame.SoftwareLatencyMs(0), 0.0);
}

TEST(NatNetRoundTrip, TimecodeAsTheSdkPrintsIt) {
  EXPECT_EQ(FormatTimecode(0, 0), "00:00:00:00.0");
  EXPECT_EQ(FormatTimecode(1u << 24 | 22u << 16 | 3u << 8 | 29u, 1), "01:22:03:29.1");
}

// --- Model descriptions mimic only skips. ---

Bytes RigidBodyDescriptionBytes(bool named) {
  Bytes b;
  b.Text("Tree_RB").Add(int32_t(4)).Add(int32_t(-1)).Add(0.0f).Add(0.0f).Add(0.0f);
  b.Add(int32_t(1)).Add(0.01f).Add(0.02f).Add(0.03f).Add(int32_t(0));
  if (named) b.Text("Tree_1");
  return b;
}

// A force plate, a device and a camera (3.0 layouts), then from 4.1 an asset, each with its type.
std::vector<std::pair<int32_t, Bytes>> OtherDescriptions(bool with_asset) {
  Bytes plate, device, camera, asset;
  plate.Add(int32_t(1)).Text("FP-0042").Zeros(4 + 4 + 12 + 576 + 48).Add(int32_t(2)).Add(int32_t(0));
  plate.Add(int32_t(3)).Text("Fx").Text("Fy").Text("Fz");
  device.Add(int32_t(2))
      .Text("EMG")
      .Text("SN-7")
      .Add(int32_t(1))
      .Add(int32_t(0))
      .Add(int32_t(2))
      .Text("ch1")
      .Text("ch2");
  camera.Text("Prime 13 #1").Zeros(12).Add(0.0f).Add(0.0f).Add(0.0f).Add(1.0f);
  std::vector<std::pair<int32_t, Bytes>> out = {{3, plate}, {4, device}, {5, camera}};
  if (with_asset) {
    asset.Text("Tree")
        .Add(int32_t(1))
        .Add(int32_t(9))
        .Add(int32_t(1))
        .Append(RigidBodyDescriptionBytes(true));
    asset.Add(int32_t(1)).Text("Tree_M1").Add(int32_t(9 << 16 | 1)).Zeros(12).Add(0.015f).Add(int16_t(0));
    out.push_back({6, asset});
  }
  return out;
}

Bytes ModelPayload(const std::vector<std::pair<int32_t, Bytes>>& datasets, bool byte_counts) {
  Bytes b;
  b.Add(int32_t(datasets.size()));
  for (const auto& [type, content] : datasets) {
    b.Add(type);
    if (byte_counts) b.Add(int32_t(content.data.size()));
    b.Append(content);
  }
  return b;
}

TEST(NatNetModelDefinitions, SkipsForcePlatesDevicesCamerasAndAssets) {
  auto datasets = OtherDescriptions(false);
  datasets.insert(datasets.begin(), {1, RigidBodyDescriptionBytes(false)});
  ModelDefinitions models;
  const Status v3 = DecodeModelDefinitions(ModelPayload(datasets, false).data, kV3, &models);
  ASSERT_TRUE(v3.ok()) << v3.ToString();
  ASSERT_EQ(models.rigid_bodies.size(), 1u);
  EXPECT_EQ(models.rigid_bodies[0].name, "Tree_RB");
  EXPECT_EQ(models.other_descriptions, 3);

  // 4.1: each description after its byte count, an asset among them and a type mimic does not know.
  datasets = OtherDescriptions(true);
  datasets.insert(datasets.begin(), {1, RigidBodyDescriptionBytes(true)});
  Bytes unknown;
  unknown.Add(int32_t(12345)).Text("future");
  datasets.push_back({9, unknown});
  const Version v41{4, 1, 0, 0};
  const Status v4 = DecodeModelDefinitions(ModelPayload(datasets, true).data, v41, &models);
  ASSERT_TRUE(v4.ok()) << v4.ToString();
  ASSERT_EQ(models.rigid_bodies.size(), 1u);
  EXPECT_EQ(models.rigid_bodies[0].marker_names, std::vector<std::string>{"Tree_1"});
  EXPECT_EQ(models.other_descriptions, 5);
}

TEST(NatNetModelDefinitions, WhatCannotBeSkippedIsUnsupported) {
  Bytes unknown;
  unknown.Add(int32_t(12345));
  ModelDefinitions models;
  const Status status = DecodeModelDefinitions(
      ModelPayload({{1, RigidBodyDescriptionBytes(false)}, {9, unknown}}, false).data, kV3, &models);
  EXPECT_EQ(status.code(), StatusCode::kUnsupported);
  EXPECT_EQ(
      status.message(),
      "model definitions: dataset 2 of 2: byte 60: unknown type 9 has no known layout in NatNet 3.0.0.0 "
      "and no byte count to skip it")
      << status.message();
  EXPECT_EQ(models.rigid_bodies.size(), 1u);  // what came before it

  const Status plate = DecodeModelDefinitions(
      ModelPayload(OtherDescriptions(false), false).data, Version{2, 9, 0, 0}, &models);
  EXPECT_EQ(plate.code(), StatusCode::kUnsupported);
  EXPECT_NE(plate.message().find("force plate (type 3)"), std::string::npos) << plate.message();
  EXPECT_NE(plate.message().find("byte 8"), std::string::npos) << plate.message();
}

TEST(NatNetModelDefinitions, DescriptionByteCountMustMatch) {
  const size_t bytes = RigidBodyDescriptionBytes(true).data.size();
  Bytes payload = ModelPayload({{1, RigidBodyDescriptionBytes(true)}}, true);
  PutI32(&payload.data, 8, int32_t(bytes) + 1);
  payload.Zeros(1);
  ModelDefinitions models;
  Status status = DecodeModelDefinitions(payload.data, Version{4, 1, 0, 0}, &models);
  EXPECT_EQ(status.code(), StatusCode::kDataLoss);
  EXPECT_EQ(status.message(),
            "model definitions: dataset 1 of 1: description: byte 8: byte count is " +
                std::to_string(bytes + 1) + " but the contents take " + std::to_string(bytes));

  PutI32(&payload.data, 8, int32_t(bytes) + 2);
  status = DecodeModelDefinitions(payload.data, Version{4, 1, 0, 0}, &models);
  EXPECT_EQ(status.message(),
            "model definitions: dataset 1 of 1: description: byte 8: byte count " +
                std::to_string(bytes + 2) + " runs past the payload, " + std::to_string(bytes + 1) +
                " bytes left");
}

// --- Broken input. ---

const std::regex kNamesFieldAndOffset(R"(^[a-z ]+: [^:]+(: [^:]+)*: byte [0-9]+: .+)");

TEST(NatNetBadInput, EveryTruncationOfTheGoldenFrameIsDataLoss) {
  const auto datagram = ReadBytes("mocapframe_packet_v3.bin");
  const auto payload = Payload(datagram, MessageId::kFrameOfData);
  FrameOfData frame;
  for (size_t n = 0; n < payload.size(); ++n) {
    const Status status = DecodeFrameOfData(payload.first(n), kV3, &frame);
    ASSERT_EQ(status.code(), StatusCode::kDataLoss) << n;
    EXPECT_TRUE(status.message().starts_with("frame of data: ")) << status.message();
    EXPECT_TRUE(std::regex_match(status.message(), kNamesFieldAndOffset)) << status.message();
  }
  EXPECT_EQ(DecodeFrameOfData(payload.first(0), kV3, &frame).message(),
            "frame of data: frame number: byte 0: needs 4 bytes, 0 left");
  // A list's count is checked against what its records need before any is read.
  EXPECT_EQ(DecodeFrameOfData(payload.first(212), kV3, &frame).message(),
            "frame of data: labeled markers: byte 118: count 6 needs at least 156 bytes, 90 left");
  EXPECT_EQ(DecodeFrameOfData(payload.first(330), kV3, &frame).message(),
            "frame of data: end-of-data tag: byte 328: needs 4 bytes, 2 left");
}

TEST(NatNetBadInput, EveryTruncationOfTheOtherGoldenMessagesIsDataLoss) {
  const auto models_datagram = ReadBytes("modeldef_packet_v3.bin");
  const auto models_payload = Payload(models_datagram, MessageId::kModelDef);
  ModelDefinitions models;
  for (size_t n = 0; n < models_payload.size(); ++n) {
    const Status status = DecodeModelDefinitions(models_payload.first(n), kV3, &models);
    ASSERT_EQ(status.code(), StatusCode::kDataLoss) << n;
    EXPECT_TRUE(std::regex_match(status.message(), kNamesFieldAndOffset)) << status.message();
  }
  const auto info_datagram = ReadBytes("serverinfo_packet_v3.bin");
  const auto info_payload = Payload(info_datagram, MessageId::kServerInfo);
  ServerInfo info;
  for (size_t n = 0; n < info_payload.size(); ++n) {
    const Status status = DecodeServerInfo(info_payload.first(n), &info);
    ASSERT_EQ(status.code(), StatusCode::kDataLoss) << n;
    EXPECT_TRUE(std::regex_match(status.message(), kNamesFieldAndOffset)) << status.message();
  }
}

TEST(NatNetBadInput, HugeCountsFailBeforeAllocating) {
  const auto datagram = ReadBytes("mocapframe_packet_v3.bin");
  FrameOfData frame;
  // Offsets in the payload: marker set count 4, other markers 8, labeled markers 118.
  for (const auto& [offset, expected] : std::vector<std::pair<size_t, std::string>>{
           {4,
            "frame of data: marker sets: byte 4: count 2147483647 needs at least 10737418235 bytes, 324 "
            "left"},
           {8,
            "frame of data: other markers: byte 8: count 2147483647 needs at least 25769803764 bytes, 320 "
            "left"},
           {118,
            "frame of data: labeled markers: byte 118: count 2147483647 needs at least 55834574822 bytes, "
            "210 left"},
       }) {
    std::vector<uint8_t> payload(datagram.begin() + 4, datagram.end());
    PutI32(&payload, offset, 0x7fffffff);
    const Status status = DecodeFrameOfData(payload, kV3, &frame);
    EXPECT_EQ(status.code(), StatusCode::kDataLoss);
    EXPECT_EQ(status.message(), expected);
    PutI32(&payload, offset, -1);
    EXPECT_NE(DecodeFrameOfData(payload, kV3, &frame).message().find("count -1 is negative"),
              std::string::npos);
  }
  EXPECT_LT(frame.labeled_markers.capacity(), 1000u);
}

TEST(NatNetBadInput, SectionByteCountThatLies) {
  const Version v41{4, 1, 0, 0};
  FrameOfData original;
  original.labeled_markers.resize(3);
  original.force_plates = {{1, 1, 1}};
  std::vector<uint8_t> datagram;
  ASSERT_TRUE(EncodeFrameOfData(original, v41, &datagram).ok());
  std::vector<uint8_t> payload(datagram.begin() + 4, datagram.end());
  // Frame number, then marker sets, other markers, rigid bodies, skeletons and assets, each an empty
  // count and a zero byte count; the labeled markers' count is at 44 and their byte count at 48.
  constexpr size_t kByteCount = 48;
  ASSERT_EQ(payload[44], 3);
  ASSERT_EQ(payload[kByteCount], 3 * 26);
  FrameOfData frame;
  ASSERT_TRUE(DecodeFrameOfData(payload, v41, &frame).ok());

  PutI32(&payload, kByteCount, 5000);
  Status status = DecodeFrameOfData(payload, v41, &frame);
  EXPECT_EQ(status.code(), StatusCode::kDataLoss);
  EXPECT_EQ(status.message(),
            "frame of data: labeled markers: byte 48: byte count 5000 runs past the payload, " +
                std::to_string(payload.size() - 52) + " bytes left");

  PutI32(&payload, kByteCount, 3 * 26 - 1);
  status = DecodeFrameOfData(payload, v41, &frame);
  EXPECT_EQ(
      status.message(),
      "frame of data: labeled markers: byte 44: count 3 needs at least 78 bytes, 77 left in the section");

  PutI32(&payload, kByteCount, 3 * 26 + 4);
  status = DecodeFrameOfData(payload, v41, &frame);
  EXPECT_EQ(status.message(),
            "frame of data: labeled markers: byte 48: byte count is 82 but the contents take 78");

  PutI32(&payload, kByteCount, -4);
  EXPECT_NE(DecodeFrameOfData(payload, v41, &frame).message().find("byte count -4 runs past"),
            std::string::npos);

  // A force plate cut by its section's byte count.
  PutI32(&payload, kByteCount, 3 * 26);
  const size_t plate_bytes = 52 + 3 * 26 + 4;
  ASSERT_EQ(payload[plate_bytes], 4 + 4 + 4 + 4);
  PutI32(&payload, plate_bytes, 4 + 4 + 4);
  status = DecodeFrameOfData(payload, v41, &frame);
  EXPECT_EQ(status.message(),
            "frame of data: force plate 1 of 1: channel 1 of 1: frame count: byte " +
                std::to_string(plate_bytes + 12) + ": count 1 needs at least 4 bytes, 0 left in the section");
}

TEST(NatNetBadInput, BytesAfterTheEndOfDataTag) {
  auto datagram = ReadBytes("mocapframe_packet_v3.bin");
  std::vector<uint8_t> payload(datagram.begin() + 4, datagram.end());
  payload.insert(payload.end(), {1, 2, 3});
  FrameOfData frame;
  EXPECT_EQ(DecodeFrameOfData(payload, kV3, &frame).message(),
            "frame of data: byte 332: 3 bytes follow the end-of-data tag (another NatNet version?)");
  // The same frame read as 2.9 has no stamps where 3.0 has them and runs out elsewhere.
  EXPECT_EQ(DecodeFrameOfData(payload, Version{2, 9, 0, 0}, &frame).code(), StatusCode::kDataLoss);
}

TEST(NatNetBadInput, HeaderCountingMoreThanTheDatagram) {
  const auto datagram = ReadBytes("mocapframe_packet_v3.bin");
  const auto cut = DecodeHeader(std::span<const uint8_t>(datagram).first(datagram.size() - 1));
  EXPECT_EQ(cut.status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(cut.status().message(),
            "header: byte 2: payload count 332 exceeds the 331 bytes after the header");
  const auto tiny = DecodeHeader(std::span<const uint8_t>(datagram).first(3));
  EXPECT_EQ(tiny.status().message(), "header: datagram is 3 bytes, shorter than the 4-byte NatNet header");
  // Bytes past the counted payload (Ethernet padding, say) are not the header's concern.
  std::vector<uint8_t> padded = datagram;
  padded.resize(400);
  ASSERT_TRUE(DecodeHeader(padded).ok());
  EXPECT_EQ(DecodeHeader(padded)->payload_bytes, 332);
}

TEST(NatNetBadInput, Versions) {
  for (const char* text : {"2.9", "3.0", "3.1", "4.0", "4.1", "3.1.0.0", "2.0", "4.3.1"}) {
    const auto v = ParseVersion(text);
    EXPECT_TRUE(v.ok()) << text << ": " << v.status().ToString();
  }
  EXPECT_EQ(ParseVersion("3.1.0.0").value(), (Version{3, 1, 0, 0}));
  EXPECT_EQ(ParseVersion("4.1").value(), (Version{4, 1, 0, 0}));
  for (const char* text : {"5.0", "1.4", "2.12", "3.2", "0.0"}) {
    EXPECT_EQ(ParseVersion(text).status().code(), StatusCode::kUnsupported) << text;
  }
  for (const char* text :
       {"", "abc", "3", "3.", "3..0", ".3", "3.0.0.0.0", "3.256", "3.0x", " 3.0", "-3.0", "1234.0"}) {
    EXPECT_EQ(ParseVersion(text).status().code(), StatusCode::kInvalidArgument) << text;
  }
  EXPECT_EQ(ParseVersion("5.0").status().message(),
            "NatNet version 5.0: mimic decodes 2.0 to 2.11, 3.0, 3.1 and 4.x");

  FrameOfData frame;
  std::vector<uint8_t> out;
  EXPECT_EQ(DecodeFrameOfData({}, Version{5, 0, 0, 0}, &frame).code(), StatusCode::kUnsupported);
  EXPECT_EQ(EncodeFrameOfData(frame, Version{1, 4, 0, 0}, &out).code(), StatusCode::kUnsupported);
}

TEST(NatNetBadInput, EncodersRefuseWhatAHeaderCannotCount) {
  FrameOfData frame;
  frame.other_markers_m.resize(6000);  // 72,000 bytes
  std::vector<uint8_t> out;
  const Status status = EncodeFrameOfData(frame, kV3, &out);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("more than the 65535"), std::string::npos) << status.message();
  frame.other_markers_m.clear();
  frame.devices = {{1, 1000000, 1000000}};
  EXPECT_EQ(EncodeFrameOfData(frame, kV3, &out).code(), StatusCode::kInvalidArgument);
}

// --- Steady state. ---

struct Capacities {
  size_t marker_sets, set_markers, set_name, other_markers, rigid_bodies, labeled_markers;
  const void* labeled_data;
  friend bool operator==(const Capacities&, const Capacities&) = default;
};

Capacities CapacitiesOf(const FrameOfData& frame) {
  Capacities c{frame.marker_sets.capacity(),
               0,
               0,
               frame.other_markers_m.capacity(),
               frame.rigid_bodies.capacity(),
               frame.labeled_markers.capacity(),
               frame.labeled_markers.data()};
  for (const MarkerSet& set : frame.marker_sets) {
    c.set_markers += set.markers_m.capacity();
    c.set_name += set.name.capacity();
  }
  return c;
}

TEST(NatNetSteadyState, ReusedFrameKeepsItsCapacities) {
  for (const char* name : {"mocapframe_packet_v3.bin", "mocapframe_packet_occluded_v3.bin"}) {
    const auto datagram = ReadBytes(name);
    const auto payload = Payload(datagram, MessageId::kFrameOfData);
    FrameOfData frame;
    ASSERT_TRUE(DecodeFrameOfData(payload, kV3, &frame).ok());
    const Capacities first = CapacitiesOf(frame);
    std::vector<uint8_t> encoded;
    ASSERT_TRUE(EncodeFrameOfData(frame, kV3, &encoded).ok());
    const size_t encoded_capacity = encoded.capacity();
    const uint8_t* encoded_data = encoded.data();
    for (int i = 0; i < 100; ++i) {
      ASSERT_TRUE(DecodeFrameOfData(payload, kV3, &frame).ok());
      ASSERT_TRUE(EncodeFrameOfData(frame, kV3, &encoded).ok());
    }
    EXPECT_TRUE(CapacitiesOf(frame) == first) << name;
    EXPECT_EQ(encoded.capacity(), encoded_capacity);
    EXPECT_EQ(encoded.data(), encoded_data);
  }
}

}  // namespace
}  // namespace mimic::capture::natnet
