// libFuzzer target for the OSC decoder. Any packet must decode or fail with a DataLoss or
// Unsupported error that names OSC and a byte offset, reading nothing outside the packet (ASan
// watches); what decodes must encode again, through osc::Writer, to a packet that decodes to the
// same messages. scripts/fuzz seeds it with a VMC frame (tests/data/osc) and the examples of the
// OSC 1.0 specification.
#include <bit>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "mimic/capture/osc.h"

namespace {

using mimic::Status;
using mimic::StatusCode;
namespace osc = mimic::capture::osc;

void Check(bool condition, const char* what) {
  if (!condition) {
    std::cerr << "broken promise: " << what << "\n";
    std::abort();
  }
}

// The encoder writes only i, f and s, so only messages of those are re-encoded.
bool Writable(const osc::Message& m) {
  return m.type_tags.find_first_not_of("ifs") == std::string_view::npos;
}

// One bundle per message, each with the message's time tag, inside an outer bundle: two levels,
// within the decoder's limit whatever the input's nesting was.
void Encode(const std::vector<osc::Message>& messages, std::vector<uint8_t>* out) {
  out->clear();
  osc::Writer w(out);
  w.BeginBundle();
  for (const osc::Message& m : messages) {
    w.BeginBundle(m.time_tag);
    w.BeginMessage(m.address, m.type_tags);
    for (const osc::Argument& a : m.arguments) {
      if (const auto* i = std::get_if<int32_t>(&a)) w.Int32(*i);
      if (const auto* f = std::get_if<float>(&a)) w.Float32(*f);
      if (const auto* s = std::get_if<std::string_view>(&a)) w.String(*s);
    }
    w.EndMessage();
    w.EndBundle();
  }
  w.EndBundle();
}

bool SameBits(const osc::Argument& a, const osc::Argument& b) {
  if (a.index() != b.index()) return false;
  if (const auto* f = std::get_if<float>(&a)) {
    return std::bit_cast<uint32_t>(*f) == std::bit_cast<uint32_t>(std::get<float>(b));  // NaNs too
  }
  if (const auto* i = std::get_if<int32_t>(&a)) return *i == std::get<int32_t>(b);
  return std::get<std::string_view>(a) == std::get<std::string_view>(b);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // A copy of exactly the input's size, so that a read past it is a heap overflow.
  const std::vector<uint8_t> packet(data, data + size);
  static std::vector<osc::Message> messages, again;
  static std::vector<uint8_t> encoded;
  const Status status = osc::DecodePacket(packet, &messages);
  if (!status.ok()) {
    Check(status.code() == StatusCode::kDataLoss || status.code() == StatusCode::kUnsupported,
          "a decode error is DataLoss or Unsupported");
    Check(status.message().starts_with("osc") && status.message().find(": byte ") != std::string::npos,
          "a decode error names OSC and a byte offset");
    return 0;
  }
  for (const osc::Message& m : messages) {
    Check(m.address.starts_with('/'), "a decoded address starts with '/'");
    Check(m.arguments.size() == m.type_tags.size(), "one argument per type tag");
    if (!Writable(m)) return 0;
  }
  Encode(messages, &encoded);
  Check(osc::DecodePacket(encoded, &again).ok(), "a re-encoded packet decodes");
  Check(again.size() == messages.size(), "a re-encoded packet holds as many messages");
  for (size_t i = 0; i < messages.size(); ++i) {
    const osc::Message &a = messages[i], &b = again[i];
    Check(a.address == b.address && a.type_tags == b.type_tags && a.time_tag == b.time_tag,
          "a re-encoded message keeps its address, type tags and time tag");
    for (size_t j = 0; j < a.arguments.size(); ++j) {
      Check(SameBits(a.arguments[j], b.arguments[j]), "a re-encoded argument keeps its value");
    }
  }
  return 0;
}
