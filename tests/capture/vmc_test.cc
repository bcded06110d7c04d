// OSC 1.0 against the specification's own example bytes, round trips, every truncation and broken
// packets; the head's conversion to Unity's convention; the VMC sender over loopback, decoded by
// mimic's decoder and, for conformance, by liblo's oscdump (an independent OSC implementation).
#include "mimic/capture/vmc.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "mimic/capture/osc.h"
#include "mimic/capture/udp.h"
#include "support/test_data.h"
#include "support/vmc_names.h"

extern char** environ;

namespace mimic::capture {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;
using Bytes = std::vector<uint8_t>;

// --- OSC encoding: the examples of the OSC 1.0 specification, byte for byte. ---

TEST(OscWriter, SpecExampleOscillatorFrequency) {
  Bytes out;
  osc::Writer w(&out);
  w.BeginMessage("/oscillator/4/frequency", "f");
  EXPECT_EQ(w.Float32(440.0f), 28u);
  w.EndMessage();
  const Bytes expected = {0x2f, 0x6f, 0x73, 0x63, 0x69, 0x6c, 0x6c, 0x61, 0x74, 0x6f, 0x72,
                          0x2f, 0x34, 0x2f, 0x66, 0x72, 0x65, 0x71, 0x75, 0x65, 0x6e, 0x63,
                          0x79, 0x00, 0x2c, 0x66, 0x00, 0x00, 0x43, 0xdc, 0x00, 0x00};
  EXPECT_EQ(out, expected);
}

TEST(OscWriter, SpecExampleFooWithFiveArguments) {
  Bytes out;
  osc::Writer w(&out);
  w.BeginMessage("/foo", "iisff");
  w.Int32(1000);
  w.Int32(-1);
  EXPECT_EQ(w.String("hello"), 24u);
  w.Float32(1.234f);
  w.Float32(5.678f);
  w.EndMessage();
  const Bytes expected = {0x2f, 0x66, 0x6f, 0x6f, 0x00, 0x00, 0x00, 0x00, 0x2c, 0x69, 0x69, 0x73, 0x66, 0x66,
                          0x00, 0x00, 0x00, 0x00, 0x03, 0xe8, 0xff, 0xff, 0xff, 0xff, 0x68, 0x65, 0x6c, 0x6c,
                          0x6f, 0x00, 0x00, 0x00, 0x3f, 0x9d, 0xf3, 0xb6, 0x40, 0xb5, 0xb2, 0x2d};
  EXPECT_EQ(out, expected);
}

TEST(OscWriter, StringsTakeANulAndPadToFour) {
  // The specification's "OSC" (4 bytes) and "data" (8 bytes).
  EXPECT_EQ(osc::StringBytes("OSC"), 4u);
  EXPECT_EQ(osc::StringBytes("data"), 8u);
  EXPECT_EQ(osc::StringBytes(""), 4u);
  EXPECT_EQ(osc::StringBytes(std::string_view("ab\0cdefgh", 9)), 4u);  // ends at the NUL
  for (size_t length = 0; length <= 9; ++length) {
    Bytes out;
    osc::Writer w(&out);
    w.BeginMessage("/s", "s");
    const size_t at = w.String(std::string(length, 'x'));
    w.EndMessage();
    ASSERT_EQ(out.size(), 8 + osc::StringBytes(std::string(length, 'x'))) << length;
    EXPECT_EQ(out.size() % 4, 0u);
    EXPECT_EQ(std::string(out.begin() + long(at), out.begin() + long(at + length)), std::string(length, 'x'));
    for (size_t i = at + length; i < out.size(); ++i) EXPECT_EQ(out[i], 0) << length;
  }
  // Type tags pad the same way, counting their ','.
  for (const char* tags : {"", "i", "ii", "iii", "iiii"}) {
    Bytes out;
    osc::Writer w(&out);
    w.BeginMessage("/t", tags);
    for (const char* t = tags; *t != '\0'; ++t) w.Int32(0);
    w.EndMessage();
    EXPECT_EQ(out.size(), 4 + osc::StringBytes("," + std::string(tags)) + 4 * std::strlen(tags)) << tags;
  }
}

TEST(OscWriter, BundlesCountTheirElements) {
  Bytes out;
  osc::Writer w(&out);
  w.BeginBundle(0x0102030405060708u);
  w.BeginMessage("/a", "i");
  w.Int32(7);
  w.EndMessage();
  w.BeginBundle();
  w.BeginMessage("/b", "");
  w.EndMessage();
  w.EndBundle();
  w.EndBundle();
  const Bytes expected = {'#', 'b', 'u', 'n', 'd', 'l', 'e', 0, 1, 2, 3, 4, 5, 6, 7, 8,  // header, time tag
                          0,   0,   0,   12,                                 // first element's byte count
                          '/', 'a', 0,   0,   ',', 'i', 0,   0, 0, 0, 0, 7,  //
                          0,   0,   0,   28,                                 // the nested bundle's
                          '#', 'b', 'u', 'n', 'd', 'l', 'e', 0, 0, 0, 0, 0, 0, 0, 0, 1,  // "immediately"
                          0,   0,   0,   8,                                              //
                          '/', 'b', 0,   0,   ',', 0,   0,   0};
  EXPECT_EQ(out, expected);
}

TEST(OscWriter, PatchesValuesInPlace) {
  Bytes out;
  osc::Writer w(&out);
  w.BeginBundle();
  w.BeginMessage("/p", "if");
  const size_t i_at = w.Int32(0);
  const size_t f_at = w.Float32(0.0f);
  w.EndMessage();
  w.EndBundle();
  osc::StoreInt32(out.data() + i_at, -123456);
  osc::StoreFloat32(out.data() + f_at, -2.5f);
  std::vector<osc::Message> messages;
  ASSERT_TRUE(osc::DecodePacket(out, &messages).ok());
  ASSERT_EQ(messages.size(), 1u);
  EXPECT_EQ(std::get<int32_t>(messages[0].arguments[0]), -123456);
  EXPECT_EQ(std::get<float>(messages[0].arguments[1]), -2.5f);
}

// --- OSC decoding. ---

TEST(OscDecoder, SpecExamples) {
  const Bytes frequency = {0x2f, 0x6f, 0x73, 0x63, 0x69, 0x6c, 0x6c, 0x61, 0x74, 0x6f, 0x72,
                           0x2f, 0x34, 0x2f, 0x66, 0x72, 0x65, 0x71, 0x75, 0x65, 0x6e, 0x63,
                           0x79, 0x00, 0x2c, 0x66, 0x00, 0x00, 0x43, 0xdc, 0x00, 0x00};
  std::vector<osc::Message> messages;
  ASSERT_TRUE(osc::DecodePacket(frequency, &messages).ok());
  ASSERT_EQ(messages.size(), 1u);
  EXPECT_EQ(messages[0].address, "/oscillator/4/frequency");
  EXPECT_EQ(messages[0].type_tags, "f");
  EXPECT_EQ(messages[0].time_tag, osc::kImmediately);
  ASSERT_EQ(messages[0].arguments.size(), 1u);
  EXPECT_EQ(std::get<float>(messages[0].arguments[0]), 440.0f);

  const Bytes foo = {0x2f, 0x66, 0x6f, 0x6f, 0x00, 0x00, 0x00, 0x00, 0x2c, 0x69, 0x69, 0x73, 0x66, 0x66,
                     0x00, 0x00, 0x00, 0x00, 0x03, 0xe8, 0xff, 0xff, 0xff, 0xff, 0x68, 0x65, 0x6c, 0x6c,
                     0x6f, 0x00, 0x00, 0x00, 0x3f, 0x9d, 0xf3, 0xb6, 0x40, 0xb5, 0xb2, 0x2d};
  ASSERT_TRUE(osc::DecodePacket(foo, &messages).ok());
  ASSERT_EQ(messages.size(), 1u);
  const auto& args = messages[0].arguments;
  ASSERT_EQ(args.size(), 5u);
  EXPECT_EQ(std::get<int32_t>(args[0]), 1000);
  EXPECT_EQ(std::get<int32_t>(args[1]), -1);
  EXPECT_EQ(std::get<std::string_view>(args[2]), "hello");
  EXPECT_EQ(std::get<float>(args[3]), 1.234f);
  EXPECT_EQ(std::get<float>(args[4]), 5.678f);
}

// A bundle holding messages of every written type and a nested bundle with its own time tag.
Bytes NestedPacket() {
  Bytes out;
  osc::Writer w(&out);
  w.BeginBundle(0x8000000000000001u);
  w.BeginMessage("/first", "ifs");
  w.Int32(-2147483647 - 1);
  w.Float32(-0.0f);
  w.String("a name");
  w.EndMessage();
  w.BeginBundle(42);
  w.BeginMessage("/inner/one", "f");
  w.Float32(std::numeric_limits<float>::infinity());
  w.EndMessage();
  w.BeginMessage("/inner/two", "");
  w.EndMessage();
  w.EndBundle();
  w.BeginMessage("/last", "sif");
  w.String("");
  w.Int32(2147483647);
  w.Float32(1e-38f);
  w.EndMessage();
  w.EndBundle();
  return out;
}

TEST(OscDecoder, RoundTripsNestedBundles) {
  const Bytes packet = NestedPacket();
  std::vector<osc::Message> m;
  const Status status = osc::DecodePacket(packet, &m);
  ASSERT_TRUE(status.ok()) << status.ToString();
  ASSERT_EQ(m.size(), 4u);
  EXPECT_EQ(m[0].address, "/first");
  EXPECT_EQ(m[0].type_tags, "ifs");
  EXPECT_EQ(m[0].time_tag, 0x8000000000000001u);
  EXPECT_EQ(std::get<int32_t>(m[0].arguments[0]), std::numeric_limits<int32_t>::min());
  EXPECT_TRUE(std::signbit(std::get<float>(m[0].arguments[1])));
  EXPECT_EQ(std::get<std::string_view>(m[0].arguments[2]), "a name");
  EXPECT_EQ(m[1].address, "/inner/one");
  EXPECT_EQ(m[1].time_tag, 42u);
  EXPECT_EQ(std::get<float>(m[1].arguments[0]), std::numeric_limits<float>::infinity());
  EXPECT_EQ(m[2].address, "/inner/two");
  EXPECT_EQ(m[2].type_tags, "");
  EXPECT_TRUE(m[2].arguments.empty());
  EXPECT_EQ(m[2].time_tag, 42u);
  EXPECT_EQ(m[3].address, "/last");
  EXPECT_EQ(m[3].time_tag, 0x8000000000000001u);
  EXPECT_EQ(std::get<std::string_view>(m[3].arguments[0]), "");
  EXPECT_EQ(std::get<int32_t>(m[3].arguments[1]), std::numeric_limits<int32_t>::max());
  EXPECT_EQ(std::get<float>(m[3].arguments[2]), 1e-38f);
}

TEST(OscDecoder, ReusesTheMessagesStorage) {
  const Bytes packet = NestedPacket();
  std::vector<osc::Message> m;
  ASSERT_TRUE(osc::DecodePacket(packet, &m).ok());
  const osc::Message* first = m.data();
  const osc::Argument* first_arguments = m[0].arguments.data();
  ASSERT_TRUE(osc::DecodePacket(packet, &m).ok());
  EXPECT_EQ(m.data(), first);
  EXPECT_EQ(m[0].arguments.data(), first_arguments);
}

TEST(OscDecoder, Blobs) {
  const Bytes blob = {'/', 'b', 0, 0, ',', 'b', 'i', 0, 0, 0, 0, 3, 'x', 'y', 'z', 0, 0, 0, 0, 9};
  std::vector<osc::Message> m;
  ASSERT_TRUE(osc::DecodePacket(blob, &m).ok());
  ASSERT_EQ(m.size(), 1u);
  const osc::Blob bytes = std::get<osc::Blob>(m[0].arguments[0]);
  EXPECT_EQ(std::string(bytes.begin(), bytes.end()), "xyz");
  EXPECT_EQ(std::get<int32_t>(m[0].arguments[1]), 9);
}

// Ends of the top-level bundle's elements: where a cut packet is still a whole, shorter bundle.
std::vector<size_t> TopLevelElementEnds(const Bytes& bundle) {
  std::vector<size_t> ends = {16};
  for (size_t pos = 16; pos < bundle.size();) {
    const size_t bytes = size_t(bundle[pos]) << 24 | size_t(bundle[pos + 1]) << 16 |
                         size_t(bundle[pos + 2]) << 8 | size_t(bundle[pos + 3]);
    pos += 4 + bytes;
    ends.push_back(pos);
  }
  return ends;
}

TEST(OscDecoder, EveryTruncationIsAnError) {
  const Bytes packet = NestedPacket();
  const std::vector<size_t> ends = TopLevelElementEnds(packet);
  ASSERT_EQ(ends.size(), 4u);  // the header, then three elements
  std::vector<osc::Message> m;
  for (size_t length = 0; length < packet.size(); ++length) {
    SCOPED_TRACE("first " + std::to_string(length) + " bytes");
    // A copy of exactly that length, so that a read past it is a heap overflow ASan reports.
    const Bytes cut(packet.begin(), packet.begin() + long(length));
    const Status status = osc::DecodePacket(cut, &m);
    const auto element_end = std::find(ends.begin(), ends.end(), length);
    if (element_end != ends.end()) {
      // Nothing in OSC says a bundle has more elements: these are valid, and hold the first ones.
      EXPECT_TRUE(status.ok()) << status.ToString();
      const size_t expected_messages[] = {0, 1, 3};
      EXPECT_EQ(m.size(), expected_messages[element_end - ends.begin()]);
      continue;
    }
    ASSERT_FALSE(status.ok());
    EXPECT_EQ(status.code(), StatusCode::kDataLoss);
    EXPECT_THAT(status.message(), StartsWith("osc"));
    EXPECT_THAT(status.message(), HasSubstr("byte "));
  }

  // A lone message promises its arguments in its type tags: every cut is an error.
  Bytes message;
  osc::Writer w(&message);
  w.BeginMessage("/VMC/Ext/Bone/Pos", "sfffffff");
  w.String("Head");
  for (int i = 0; i < 7; ++i) w.Float32(float(i));
  w.EndMessage();
  for (size_t length = 0; length < message.size(); ++length) {
    const Bytes cut(message.begin(), message.begin() + long(length));
    EXPECT_FALSE(osc::DecodePacket(cut, &m).ok()) << length;
  }
}

Bytes Concat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& part : parts) out.insert(out.end(), part.begin(), part.end());
  return out;
}

const Bytes kBundleHeader = {'#', 'b', 'u', 'n', 'd', 'l', 'e', 0, 0, 0, 0, 0, 0, 0, 0, 1};

Bytes Count(int32_t value) {
  const uint32_t bits = uint32_t(value);
  return {uint8_t(bits >> 24), uint8_t(bits >> 16), uint8_t(bits >> 8), uint8_t(bits)};
}

Bytes NestedBundles(int depth) {
  Bytes packet = Concat({kBundleHeader, Count(8), {'/', 'x', 0, 0, ',', 0, 0, 0}});
  for (int i = 1; i < depth; ++i) packet = Concat({kBundleHeader, Count(int32_t(packet.size())), packet});
  return packet;
}

TEST(OscDecoder, BrokenPacketsNameTheElementFieldAndByte) {
  struct Case {
    const char* what;
    Bytes packet;
    StatusCode code;
    const char* message;
  };
  const Bytes time_message = {'/', 'V', 'M', 'C', '/', 'E', 'x', 't', '/', 'T', 0, 0, ',', 'f', 0, 0};
  const Case cases[] = {
      {"empty", {}, StatusCode::kDataLoss, "osc: byte 0: the packet is empty"},
      {"length",
       {'/', 'a', 0, 0, 0},
       StatusCode::kDataLoss,
       "osc: byte 0: the packet's 5 bytes are not a multiple of 4"},
      {"neither",
       {'x', 'y', 0, 0},
       StatusCode::kDataLoss,
       "osc: byte 0: neither a message (which starts with '/') nor a bundle ('#bundle')"},
      {"not #bundle",
       {'#', 'b', 'u', 'n', 'd', 'l', 'X', 0, 0, 0, 0, 0, 0, 0, 0, 1},
       StatusCode::kDataLoss,
       "osc: byte 0: starts with '#' but not with \"#bundle\" and a NUL"},
      {"short header",
       {'#', 'b', 'u', 'n', 'd', 'l', 'e', 0},
       StatusCode::kDataLoss,
       "osc: bundle header: byte 0: needs 16 bytes, 8 left"},
      {"no NUL",
       {'/', 'a', 'b', 'c'},
       StatusCode::kDataLoss,
       "osc: address: byte 0: no NUL ends the string in the 4 bytes left"},
      {"padding", {'/', 'a', 0, 'x'}, StatusCode::kDataLoss, "osc: address: byte 3: padding byte is not NUL"},
      {"no type tags",
       {'/', 'o', 'l', 'd', 0, 0, 0, 0},
       StatusCode::kDataLoss,
       "osc: message '/old': type tags: byte 8: missing (a message cut short, or from before OSC 1.0)"},
      {"type tags",
       {'/', 'a', 0, 0, 'f', 0, 0, 0},
       StatusCode::kDataLoss,
       "osc: message '/a': type tags: byte 4: do not start with ','"},
      {"missing float",
       time_message,
       StatusCode::kDataLoss,
       "osc: message '/VMC/Ext/T': argument 1 'f': byte 16: needs 4 bytes, 0 left"},
      {"missing string",
       {'/', 'a', 0, 0, ',', 's', 0, 0, 'a', 'b', 'c', 'd'},
       StatusCode::kDataLoss,
       "osc: message '/a': argument 1 's': byte 8: no NUL ends the string in the 4 bytes left"},
      {"trailing",
       {'/', 'a', 0, 0, ',', 0, 0, 0, 1, 2, 3, 4},
       StatusCode::kDataLoss,
       "osc: message '/a': byte 8: 4 bytes follow the last argument"},
      {"unknown tag",
       {'/', 'a', 0, 0, ',', 'd', 0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
       StatusCode::kUnsupported,
       "osc: message '/a': argument 1 'd': byte 8: type tag 'd' is not decoded (only i, f, s and b)"},
      {"blob size",
       {'/', 'a', 0, 0, ',', 'b', 0, 0, 0, 0, 0, 5, 'x', 'y', 'z', 0},
       StatusCode::kDataLoss,
       "osc: message '/a': argument 1 'b': blob size: byte 8: 5 runs past the message, 4 bytes left"},
      {"blob padding",
       {'/', 'a', 0, 0, ',', 'b', 0, 0, 0, 0, 0, 1, 'x', 'y', 0, 0},
       StatusCode::kDataLoss,
       "osc: message '/a': argument 1 'b': blob: byte 13: padding byte is not NUL"},
      {"element count past the end",
       Concat({kBundleHeader, Count(12), {'/', 'a', 0, 0, ',', 0, 0, 0}}),
       StatusCode::kDataLoss,
       "osc: bundle element 1: byte count: byte 16: 12 is not a positive multiple of 4 up to the 8 bytes "
       "left in the bundle"},
      {"element count odd",
       Concat({kBundleHeader, Count(6), {'/', 'a', 0, 0, ',', 0, 0, 0}}),
       StatusCode::kDataLoss,
       "osc: bundle element 1: byte count: byte 16: 6 is not"},
      {"element count negative",
       Concat({kBundleHeader, Count(-4), {'/', 'a', 0, 0}}),
       StatusCode::kDataLoss,
       "osc: bundle element 1: byte count: byte 16: -4 is not"},
      {"second element",
       Concat({kBundleHeader, Count(8), {'/', 'a', 0, 0, ',', 0, 0, 0}, Count(16), time_message}),
       StatusCode::kDataLoss,
       "osc: bundle element 2: message '/VMC/Ext/T': argument 1 'f': byte 48: needs 4 bytes, 0 left"},
      {"nested",
       Concat({kBundleHeader, Count(24), kBundleHeader, Count(4), {'?', 0, 0, 0}}),
       StatusCode::kDataLoss,
       "osc: bundle element 1: bundle element 1: byte 40: neither a message"},
      {"unprintable address",
       {'/', 0x01, 0xff, 0, ',', 'f', 0, 0},
       StatusCode::kDataLoss,
       "osc: message '/?"
       "?': argument 1 'f': byte 8: needs 4 bytes, 0 left"},
      {"too deep",
       NestedBundles(osc::kMaxBundleDepth + 1),
       StatusCode::kUnsupported,
       "bundles nested deeper than 8 are not decoded"},
  };
  std::vector<osc::Message> m;
  for (const Case& c : cases) {
    const Status status = osc::DecodePacket(c.packet, &m);
    EXPECT_FALSE(status.ok()) << c.what;
    EXPECT_EQ(status.code(), c.code) << c.what << ": " << status.ToString();
    EXPECT_THAT(status.message(), HasSubstr(c.message)) << c.what;
  }
  EXPECT_TRUE(osc::DecodePacket(NestedBundles(osc::kMaxBundleDepth), &m).ok());
  EXPECT_EQ(m.size(), 1u);

  // What decoded before the error stays, whole: the first message, not the broken second.
  const Bytes second_broken =
      Concat({kBundleHeader, Count(8), {'/', 'a', 0, 0, ',', 0, 0, 0}, Count(16), time_message});
  EXPECT_FALSE(osc::DecodePacket(second_broken, &m).ok());
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].address, "/a");
}

TEST(OscDecoder, GarbageNeverDecodesOutOfBounds) {
  std::mt19937 rng(11);
  const Bytes seed = NestedPacket();
  std::vector<osc::Message> m;
  int decoded = 0;
  for (int round = 0; round < 20000; ++round) {
    // Mostly the valid packet with bytes changed, sometimes random bytes of any length.
    Bytes packet;
    if (round % 4 == 0) {
      packet.resize(rng() % 64);
      for (uint8_t& b : packet) b = uint8_t(rng());
    } else {
      packet = seed;
      for (int flips = 1 + int(rng() % 4); flips > 0; --flips) packet[rng() % packet.size()] = uint8_t(rng());
    }
    const Status status = osc::DecodePacket(packet, &m);
    if (status.ok()) {
      ++decoded;
      continue;
    }
    ASSERT_TRUE(status.code() == StatusCode::kDataLoss || status.code() == StatusCode::kUnsupported)
        << status.ToString();
    ASSERT_THAT(status.message(), StartsWith("osc")) << status.ToString();
  }
  EXPECT_GT(decoded, 0);  // changed floats and characters still decode
}

// --- The head in Unity's convention. ---

constexpr double kDeg = std::numbers::pi / 180.0;

// The mirror that takes mimic's model frame to Unity's.
const Eigen::Matrix3d kMirrorX = Eigen::Vector3d(-1, 1, 1).asDiagonal();

TEST(VmcHeadPose, IdentityStaysIdentity) {
  const UnityPose pose = ToUnity({});
  EXPECT_EQ(pose.position_m, Eigen::Vector3d::Zero());
  EXPECT_TRUE(pose.rotation.isApprox(Eigen::Quaterniond::Identity()));
}

TEST(VmcHeadPose, TranslationMirrorsXAndBecomesMetres) {
  VmcHeadPose head;
  head.translation_mm = {10.0, 20.0, -30.0};  // to the subject's left, up, back
  const UnityPose pose = ToUnity(head);
  EXPECT_TRUE(pose.position_m.isApprox(Eigen::Vector3d(-0.010, 0.020, -0.030)));  // the avatar's left is -X
}

TEST(VmcHeadPose, YawToTheSubjectsLeftTurnsTheAvatarToItsLeft) {
  VmcHeadPose head;
  head.rotation = Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitY());
  // In mimic's frame the face (+Z) turns toward the subject's left (+X).
  EXPECT_GT((head.rotation * Eigen::Vector3d::UnitZ()).x(), 0.4);
  const UnityPose pose = ToUnity(head);
  // Unity's yaw of -30 degrees: the avatar's face (+Z) turns toward its left (-X).
  EXPECT_TRUE(
      pose.rotation.isApprox(Eigen::Quaterniond(Eigen::AngleAxisd(-30 * kDeg, Eigen::Vector3d::UnitY()))));
  const Eigen::Vector3d face = pose.rotation * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(face.x(), -0.5, 1e-12);
  EXPECT_NEAR(face.z(), std::cos(30 * kDeg), 1e-12);
}

TEST(VmcHeadPose, PitchChinDownStaysChinDown) {
  VmcHeadPose head;
  head.rotation = Eigen::AngleAxisd(20 * kDeg, Eigen::Vector3d::UnitX());
  EXPECT_LT((head.rotation * Eigen::Vector3d::UnitZ()).y(), -0.3);  // the face tips down
  const UnityPose pose = ToUnity(head);
  // Unity's pitch of +20 degrees about its X (the avatar's right) also tips the face down.
  EXPECT_TRUE(
      pose.rotation.isApprox(Eigen::Quaterniond(Eigen::AngleAxisd(20 * kDeg, Eigen::Vector3d::UnitX()))));
  EXPECT_NEAR((pose.rotation * Eigen::Vector3d::UnitZ()).y(), -std::sin(20 * kDeg), 1e-12);
}

TEST(VmcHeadPose, AnyPoseIsTheSameMotionSeenInTheMirror) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 100; ++i) {
    VmcHeadPose head;
    head.rotation = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
    head.translation_mm = {50 * n(rng), 50 * n(rng), 50 * n(rng)};
    const UnityPose pose = ToUnity(head);
    EXPECT_TRUE(
        pose.rotation.toRotationMatrix().isApprox(kMirrorX * head.rotation.toRotationMatrix() * kMirrorX));
    // A point on the head, moved in mimic's frame, lands where the Unity pose moves its mirror image.
    const Eigen::Vector3d point_mm(n(rng) * 80, n(rng) * 80, n(rng) * 80);
    const Eigen::Vector3d moved_m = kMirrorX * (head.rotation * point_mm + head.translation_mm) / 1000.0;
    EXPECT_TRUE((pose.rotation * (kMirrorX * point_mm / 1000.0) + pose.position_m).isApprox(moved_m, 1e-12));
  }
}

// --- The sender over loopback, decoded by mimic's decoder. ---

std::vector<Bytes> ReceiveDatagrams(UdpSocket& socket, size_t count) {
  std::vector<Bytes> out;
  Bytes buffer(65536);
  while (out.size() < count) {
    bool truncated = false;
    auto n = socket.Receive(buffer, 2000, nullptr, &truncated);
    if (!n.ok() || *n == 0) {
      ADD_FAILURE() << "received " << out.size() << " of " << count << " datagrams";
      break;
    }
    EXPECT_FALSE(truncated);
    out.emplace_back(buffer.begin(), buffer.begin() + long(*n));
  }
  return out;
}

struct Frame {
  double time_s = 0.0;
  std::vector<float> values;
  VmcHeadPose head;
};

Frame TestFrame(int k, size_t names) {
  Frame f;
  f.time_s = 100.0 + k / 120.0;
  for (size_t i = 0; i < names; ++i) f.values.push_back(float(std::fmod(0.37 * double(i) + 0.11 * k, 1.0)));
  f.head.rotation = Eigen::AngleAxisd(0.05 * k, Eigen::Vector3d(1, 2, 3).normalized());
  f.head.translation_mm = {1.5 * k, -2.0 * k, 3.25 * k};
  return f;
}

// Checks one frame's messages, in order; returns how many of `messages` from `first` it took.
size_t ExpectFrame(const std::vector<osc::Message>& messages,
                   size_t first,
                   const Frame& f,
                   const std::vector<std::string>& names) {
  const size_t count = 3 + names.size() + 1;
  EXPECT_GE(messages.size(), first + count);
  if (messages.size() < first + count) return messages.size() - first;
  const osc::Message* m = &messages[first];

  EXPECT_EQ(m[0].address, "/VMC/Ext/Bone/Pos");
  EXPECT_EQ(m[0].type_tags, "sfffffff");
  EXPECT_EQ(std::get<std::string_view>(m[0].arguments[0]), "Head");
  const std::array<float, 7> expected_head = HeadBoneValues(f.head);
  for (size_t i = 0; i < 7; ++i) EXPECT_EQ(std::get<float>(m[0].arguments[i + 1]), expected_head[i]) << i;

  EXPECT_EQ(m[1].address, "/VMC/Ext/OK");
  EXPECT_EQ(m[1].type_tags, "iiii");
  const int32_t available[] = {1, 3, 0, 1};
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(std::get<int32_t>(m[1].arguments[i]), available[i]);

  EXPECT_EQ(m[2].address, "/VMC/Ext/T");
  EXPECT_EQ(m[2].type_tags, "f");
  EXPECT_EQ(std::get<float>(m[2].arguments[0]), float(f.time_s));

  for (size_t i = 0; i < names.size(); ++i) {
    const osc::Message& val = m[3 + i];
    EXPECT_EQ(val.address, "/VMC/Ext/Blend/Val");
    EXPECT_EQ(val.type_tags, "sf");
    EXPECT_EQ(std::get<std::string_view>(val.arguments[0]), names[i]);
    EXPECT_EQ(std::get<float>(val.arguments[1]), f.values[i]) << names[i];
  }
  EXPECT_EQ(m[count - 1].address, "/VMC/Ext/Blend/Apply");
  EXPECT_EQ(m[count - 1].type_tags, "");
  return count;
}

std::string Destination(uint16_t port) { return "udp://127.0.0.1:" + std::to_string(port); }

TEST(VmcSender, SendsEveryNameInOrderWithApplyLast) {
  auto receiver = UdpSocket::Bind("127.0.0.1", 0);
  ASSERT_TRUE(receiver.ok());
  const std::vector<std::string> names = mimic::testing::ArkitAndVrm0Names();
  ASSERT_EQ(names.size(), 69u);
  auto sender = VmcSender::Create(Destination(receiver->local_port()), names);
  ASSERT_TRUE(sender.ok()) << sender.status().ToString();
  EXPECT_EQ((*sender)->blend_names(), names);
  EXPECT_EQ((*sender)->destination(), Destination(receiver->local_port()));

  // How many datagrams one frame takes: the first frame, read until its Apply.
  const Frame first = TestFrame(0, names.size());
  (*sender)->Send(first.time_s, first.values, first.head);
  // The messages point into their datagrams, which must stay.
  std::vector<Bytes> first_datagrams;
  std::vector<osc::Message> messages, all;
  while (all.empty() || all.back().address != "/VMC/Ext/Blend/Apply") {
    auto datagram = ReceiveDatagrams(*receiver, 1);
    ASSERT_EQ(datagram.size(), 1u);
    first_datagrams.push_back(std::move(datagram[0]));
    ASSERT_TRUE(osc::DecodePacket(first_datagrams.back(), &messages).ok());
    all.insert(all.end(), messages.begin(), messages.end());
  }
  const size_t per_frame = first_datagrams.size();
  EXPECT_EQ(ExpectFrame(all, 0, first, names), all.size());
  EXPECT_EQ(per_frame, 3u);  // 69 names take about 3.4 kB

  constexpr int kFrames = 5;
  for (int k = 1; k <= kFrames; ++k) {
    const Frame f = TestFrame(k, names.size());
    (*sender)->Send(f.time_s, f.values, f.head);
  }
  const std::vector<Bytes> datagrams = ReceiveDatagrams(*receiver, per_frame * kFrames);
  ASSERT_EQ(datagrams.size(), per_frame * kFrames);
  for (int k = 1; k <= kFrames; ++k) {
    SCOPED_TRACE("frame " + std::to_string(k));
    all.clear();
    for (size_t d = 0; d < per_frame; ++d) {
      const Bytes& datagram = datagrams[size_t(k - 1) * per_frame + d];
      EXPECT_LE(datagram.size(), VmcSender::kMaxDatagramBytes);
      // Each a bundle to apply at once, Apply only at the end of the last.
      ASSERT_GE(datagram.size(), 16u);
      EXPECT_EQ(std::string(datagram.begin(), datagram.begin() + 8), std::string("#bundle\0", 8));
      const Status status = osc::DecodePacket(datagram, &messages);
      ASSERT_TRUE(status.ok()) << status.ToString();
      for (const osc::Message& m : messages) {
        EXPECT_EQ(m.time_tag, osc::kImmediately);
        EXPECT_TRUE(m.address != "/VMC/Ext/Blend/Apply" || (d + 1 == per_frame && &m == &messages.back()));
      }
      all.insert(all.end(), messages.begin(), messages.end());
    }
    EXPECT_EQ(ExpectFrame(all, 0, TestFrame(k, names.size()), names), all.size());
  }
  EXPECT_EQ((*sender)->frames_sent(), uint64_t(kFrames) + 1);
  EXPECT_EQ((*sender)->send_failures(), 0u);
}

TEST(VmcSender, FrameMatchesGoldenBytes) {
  // Also the seed of osc_fuzz. MIMIC_UPDATE_GOLDEN=1 writes it anew (review the diff).
  const std::filesystem::path golden = mimic::testing::TestDataDir() / "osc" / "vmc_frame.osc";
  auto receiver = UdpSocket::Bind("127.0.0.1", 0);
  ASSERT_TRUE(receiver.ok());
  auto sender = VmcSender::Create(Destination(receiver->local_port()), {"jawOpen", "Blink_L"});
  ASSERT_TRUE(sender.ok()) << sender.status().ToString();
  VmcHeadPose head;
  head.rotation = Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitY());
  head.translation_mm = {10.0, 20.0, 30.0};
  const float values[] = {0.5f, 1.0f};
  (*sender)->Send(1.25, values, head);
  const auto datagrams = ReceiveDatagrams(*receiver, 1);
  ASSERT_EQ(datagrams.size(), 1u);
  const char* update = std::getenv("MIMIC_UPDATE_GOLDEN");
  if (update != nullptr && std::string(update) == "1") {
    std::filesystem::create_directories(golden.parent_path());
    std::ofstream(golden, std::ios::binary)
        .write(reinterpret_cast<const char*>(datagrams[0].data()), std::streamsize(datagrams[0].size()));
  }
  std::ifstream in(golden, std::ios::binary);
  ASSERT_TRUE(in) << golden;
  const Bytes expected{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  EXPECT_EQ(datagrams[0], expected);
  std::vector<osc::Message> messages;
  ASSERT_TRUE(osc::DecodePacket(expected, &messages).ok());
  ASSERT_EQ(messages.size(), 6u);
  EXPECT_EQ(std::get<std::string_view>(messages[4].arguments[0]), "Blink_L");
  EXPECT_EQ(std::get<float>(messages[0].arguments[1]), -0.01f);  // the head 10 mm to the left
}

TEST(VmcSender, DestinationForms) {
  auto receiver = UdpSocket::Bind("127.0.0.1", 0);
  ASSERT_TRUE(receiver.ok());
  const std::string port = std::to_string(receiver->local_port());
  struct Case {
    std::string given, destination;
  };
  const Case good[] = {
      {"udp://127.0.0.1", "udp://127.0.0.1:39539"},
      {"127.0.0.1", "udp://127.0.0.1:39539"},
      {"127.0.0.1:5000", "udp://127.0.0.1:5000"},
      {"udp://localhost:" + port, "udp://localhost:" + port},
  };
  for (const Case& c : good) {
    auto sender = VmcSender::Create(c.given, {"A"});
    ASSERT_TRUE(sender.ok()) << c.given << ": " << sender.status().ToString();
    EXPECT_EQ((*sender)->destination(), c.destination);
  }
  // A host name resolves to where the frame arrives.
  auto sender = VmcSender::Create("udp://localhost:" + port, {"A"});
  ASSERT_TRUE(sender.ok());
  const float value = 0.75f;
  (*sender)->Send(0.0, std::span(&value, 1), {});
  const auto datagrams = ReceiveDatagrams(*receiver, 1);
  ASSERT_EQ(datagrams.size(), 1u);
  std::vector<osc::Message> messages;
  ASSERT_TRUE(osc::DecodePacket(datagrams[0], &messages).ok());
  EXPECT_EQ(std::get<float>(messages.at(3).arguments.at(1)), 0.75f);

  for (const char* bad :
       {"", "udp://", "udp://127.0.0.1:0", "udp://:5000", "udp://127.0.0.1:port", "udp://h:70000"}) {
    auto refused = VmcSender::Create(bad, {"A"});
    ASSERT_FALSE(refused.ok()) << bad;
    EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_THAT(refused.status().message(), StartsWith("vmc: ")) << bad;
  }
}

TEST(VmcSender, UnresolvableHostIsAnErrorNamingIt) {
  // .invalid never resolves (RFC 6761).
  auto sender = VmcSender::Create("udp://no-such-host.invalid:39539", {"A"});
  ASSERT_FALSE(sender.ok());
  EXPECT_EQ(sender.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(sender.status().message(), StartsWith("vmc: udp://no-such-host.invalid:39539: "));
  EXPECT_THAT(sender.status().message(), HasSubstr("cannot resolve host 'no-such-host.invalid'"));
}

TEST(VmcSender, RejectsNamesItCannotSend) {
  struct Case {
    std::vector<std::string> names;
    const char* message;
  };
  const Case cases[] = {
      {{"A", ""}, "vmc: blend name 2 of 2 is empty"},
      {{std::string("a\0b", 3)}, "vmc: blend name 1 of 1 contains a NUL"},
      {{"jawOpen", "A", "jawOpen"}, "vmc: blend name 3 of 3 ('jawOpen') repeats name 1"},
      {{"A", std::string(1400, 'x')},
       "vmc: blend name 2 (1400 characters) makes a message longer than a datagram"},
  };
  for (const Case& c : cases) {
    auto sender = VmcSender::Create("udp://127.0.0.1:39539", c.names);
    ASSERT_FALSE(sender.ok()) << c.message;
    EXPECT_EQ(sender.status().code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(sender.status().message(), HasSubstr(c.message));
  }
  // Case matters to VMC receivers: these are two names.
  EXPECT_TRUE(VmcSender::Create("udp://127.0.0.1:39539", {"Blink_L", "blink_l"}).ok());
  // The longest name that fits goes alone in a datagram of exactly the limit.
  EXPECT_TRUE(VmcSender::Create("udp://127.0.0.1:39539", {"A", std::string(1351, 'x'), "B"}).ok());
}

TEST(VmcSender, WrongValueCountIsCountedAndSendsNothing) {
  auto receiver = UdpSocket::Bind("127.0.0.1", 0);
  ASSERT_TRUE(receiver.ok());
  auto sender = VmcSender::Create(Destination(receiver->local_port()), {"A", "I"});
  ASSERT_TRUE(sender.ok());
  const float values[] = {0.1f, 0.2f, 0.3f};
  (*sender)->Send(0.0, std::span(values, 3), {});
  (*sender)->Send(0.0, std::span(values, 1), {});
  EXPECT_EQ((*sender)->frames_sent(), 0u);
  EXPECT_EQ((*sender)->send_failures(), 2u);
  Bytes buffer(2048);
  auto n = receiver->Receive(buffer, 100, nullptr);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(*n, 0u);
}

TEST(VmcSender, VanishedReceiverIsCountedAndNeverBlocks) {
  const std::vector<std::string> names = mimic::testing::ArkitAndVrm0Names();
  const std::vector<float> values(names.size(), 0.5f);
  std::optional<UdpSocket> receiver(UdpSocket::Bind("127.0.0.1", 0).value());
  auto sender = VmcSender::Create(Destination(receiver->local_port()), names);
  ASSERT_TRUE(sender.ok());
  (*sender)->Send(0.0, values, {});
  EXPECT_EQ(ReceiveDatagrams(*receiver, 3).size(), 3u);
  EXPECT_EQ((*sender)->frames_sent(), 1u);

  receiver.reset();  // the port closes: the kernel answers each datagram with ICMP port unreachable
  constexpr int kFrames = 200;
  using Clock = std::chrono::steady_clock;
  Clock::duration slowest{};
  for (int k = 0; k < kFrames; ++k) {
    const auto start = Clock::now();
    (*sender)->Send(k / 120.0, values, {});
    slowest = std::max(slowest, Clock::now() - start);
  }
  EXPECT_GT((*sender)->send_failures(), uint64_t(kFrames / 2));  // ECONNREFUSED, from the ICMP
  EXPECT_EQ((*sender)->frames_sent() + (*sender)->send_failures(), uint64_t(kFrames) + 1);
  // Generous for sanitizer builds: a blocking send would wait for ever.
  const double slowest_ms = std::chrono::duration<double, std::milli>(slowest).count();
  EXPECT_LT(slowest_ms, 50.0);
}

// --- Conformance: liblo's oscdump decodes what the sender sends. ---

std::string FindOnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const std::string candidate = dir + "/" + program;
    if (!dir.empty() && ::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return {};
}

// A child process whose standard output the test reads line by line.
class Child {
 public:
  Child(const std::string& program, std::vector<std::string> args) {
    int fds[2];
    if (::pipe(fds) != 0) return;
    read_fd_ = fds[0];
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    posix_spawn_file_actions_addclose(&actions, fds[1]);
    args.insert(args.begin(), program);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, program.c_str(), &actions, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[1]);
  }
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::waitpid(pid_, nullptr, 0);
    }
    if (read_fd_ >= 0) ::close(read_fd_);
  }
  bool running() const { return pid_ > 0; }

  // The next whole line, or nullopt after `timeout_ms` without one.
  std::optional<std::string> ReadLine(int timeout_ms) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (true) {
      const size_t newline = buffer_.find('\n');
      if (newline != std::string::npos) {
        std::string line = buffer_.substr(0, newline);
        buffer_.erase(0, newline + 1);
        return line;
      }
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      pollfd waiting{read_fd_, POLLIN, 0};
      if (::poll(&waiting, 1, int(left.count())) <= 0) continue;
      char chunk[4096];
      const ssize_t n = ::read(read_fd_, chunk, sizeof chunk);
      if (n <= 0) return std::nullopt;  // the child exited
      buffer_.append(chunk, size_t(n));
    }
  }

 private:
  pid_t pid_ = -1;
  int read_fd_ = -1;
  std::string buffer_;
};

// oscdump's line: time tag, address, type tags, then the arguments ("%d", "%f", quoted strings).
struct DumpedMessage {
  std::string address, types;
  std::vector<std::string> arguments;
};

DumpedMessage ParseDumpLine(const std::string& line) {
  std::istringstream in(line);
  std::string time_tag;
  DumpedMessage m;
  in >> time_tag >> m.address >> m.types;
  for (std::string argument; in >> argument;) m.arguments.push_back(argument);
  return m;
}

void SendMarker(UdpSocket& socket, const sockaddr_in& to, const char* address) {
  Bytes packet;
  osc::Writer w(&packet);
  w.BeginMessage(address, "");
  w.EndMessage();
  ASSERT_TRUE(socket.SendTo(packet, to).ok());
}

// Each printed float against the value sent: "%f" prints six decimals, so they agree to half the
// last one.
void ExpectPrinted(const std::string& printed, double value, const std::string& what) {
  char* end = nullptr;
  const double parsed = std::strtod(printed.c_str(), &end);
  EXPECT_EQ(*end, '\0') << what << ": '" << printed << "'";
  EXPECT_NEAR(parsed, value, 5.000001e-7) << what;
}

TEST(VmcOscdump, DecodesEveryMessageInOrder) {
  const std::string oscdump = FindOnPath("oscdump");
  if (oscdump.empty()) {
    const char* ci = std::getenv("CI");
    if (ci != nullptr && *ci != '\0') FAIL() << "oscdump (Debian liblo-tools) is missing: scripts/setup-deps";
    GTEST_SKIP() << "oscdump not found: install liblo-tools (scripts/setup-deps) for the conformance test";
  }
  uint16_t port = 0;
  {
    auto probe = UdpSocket::Bind("127.0.0.1", 0);
    ASSERT_TRUE(probe.ok());
    port = probe->local_port();
  }
  // -L: line-buffered although stdout is a pipe.
  Child dump(oscdump, {"-L", std::to_string(port)});
  ASSERT_TRUE(dump.running());
  auto marker_socket = UdpSocket::Bind("127.0.0.1", 0);
  ASSERT_TRUE(marker_socket.ok());
  const sockaddr_in to = ResolveEndpoint({"127.0.0.1", port}).value();

  // Until oscdump has bound its port nothing reaches it: probe until one comes back.
  bool ready = false;
  for (int attempt = 0; attempt < 100 && !ready; ++attempt) {
    SendMarker(*marker_socket, to, "/mimic/probe");
    while (auto line = dump.ReadLine(50)) ready |= line->find("/mimic/probe") != std::string::npos;
  }
  ASSERT_TRUE(ready) << "oscdump printed nothing for 5 s";

  const std::vector<std::string> names = mimic::testing::ArkitAndVrm0Names();
  auto sender = VmcSender::Create(Destination(port), names);
  ASSERT_TRUE(sender.ok());
  constexpr int kFrames = 10;
  for (int k = 0; k < kFrames; ++k) {
    const Frame f = TestFrame(k, names.size());
    (*sender)->Send(f.time_s, f.values, f.head);
  }
  SendMarker(*marker_socket, to, "/mimic/end");
  std::vector<DumpedMessage> dumped;
  while (true) {
    auto line = dump.ReadLine(5000);
    ASSERT_TRUE(line) << "oscdump stopped after " << dumped.size() << " messages";
    const DumpedMessage m = ParseDumpLine(*line);
    if (m.address == "/mimic/end") break;
    if (m.address != "/mimic/probe") dumped.push_back(m);
  }
  EXPECT_EQ((*sender)->frames_sent(), uint64_t(kFrames));

  const size_t per_frame = 3 + names.size() + 1;
  ASSERT_EQ(dumped.size(), per_frame * kFrames);
  for (int k = 0; k < kFrames; ++k) {
    SCOPED_TRACE("frame " + std::to_string(k));
    const Frame f = TestFrame(k, names.size());
    const DumpedMessage* m = &dumped[size_t(k) * per_frame];
    EXPECT_EQ(m[0].address, "/VMC/Ext/Bone/Pos");
    EXPECT_EQ(m[0].types, "sfffffff");
    ASSERT_EQ(m[0].arguments.size(), 8u);
    EXPECT_EQ(m[0].arguments[0], "\"Head\"");
    const std::array<float, 7> head = HeadBoneValues(f.head);
    for (size_t i = 0; i < 7; ++i) ExpectPrinted(m[0].arguments[i + 1], head[i], "head " + std::to_string(i));

    EXPECT_EQ(m[1].address, "/VMC/Ext/OK");
    EXPECT_EQ(m[1].types, "iiii");
    EXPECT_EQ(m[1].arguments, (std::vector<std::string>{"1", "3", "0", "1"}));

    EXPECT_EQ(m[2].address, "/VMC/Ext/T");
    EXPECT_EQ(m[2].types, "f");
    ASSERT_EQ(m[2].arguments.size(), 1u);
    ExpectPrinted(m[2].arguments[0], float(f.time_s), "time");

    for (size_t i = 0; i < names.size(); ++i) {
      const DumpedMessage& val = m[3 + i];
      EXPECT_EQ(val.address, "/VMC/Ext/Blend/Val");
      EXPECT_EQ(val.types, "sf");
      ASSERT_EQ(val.arguments.size(), 2u);
      EXPECT_EQ(val.arguments[0], "\"" + names[i] + "\"");
      ExpectPrinted(val.arguments[1], f.values[i], names[i]);
    }
    EXPECT_EQ(m[per_frame - 1].address, "/VMC/Ext/Blend/Apply");
    EXPECT_EQ(m[per_frame - 1].types, "");
    EXPECT_TRUE(m[per_frame - 1].arguments.empty());
  }
}

}  // namespace
}  // namespace mimic::capture
