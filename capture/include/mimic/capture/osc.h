// Open Sound Control 1.0 (opensoundcontrol.org, "The Open Sound Control 1.0 Specification"):
// writing messages and bundles, and decoding packets back into messages. Big-endian on the wire;
// every field fills a multiple of 4 bytes. Built for a sender that encodes its packets once and
// then only patches values in place (vmc.h): Writer returns each value's offset for StoreFloat32.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <variant>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::capture::osc {

// The bundle time tag (NTP format) that means "at once".
constexpr uint64_t kImmediately = 1;
// Bundles nested deeper than this are refused: the decoder recurses once per level.
constexpr int kMaxBundleDepth = 8;

// Bytes an OSC-string takes: the text up to its first NUL, a NUL, then NULs to a multiple of 4.
size_t StringBytes(std::string_view text);

// Big-endian stores into an encoded packet, at an offset a Writer returned.
void StoreInt32(uint8_t* at, int32_t value);
void StoreFloat32(uint8_t* at, float value);

// Appends messages and bundles to a byte vector it does not own. Per message: BeginMessage, one
// value call per type tag in order, EndMessage. Bundles nest around messages and other bundles,
// each element preceded by its byte count. Strings end at their first NUL. Calls out of that order
// are a bug of the caller (asserted), not an error.
class Writer {
 public:
  explicit Writer(std::vector<uint8_t>* out) : out_(*out) {}

  void BeginBundle(uint64_t time_tag = kImmediately);
  void EndBundle();

  // `type_tags` without the leading ',': "sf" for a string then a float; only i, f and s.
  void BeginMessage(std::string_view address, std::string_view type_tags);
  // Each returns the offset of the value in the vector.
  size_t Int32(int32_t value);
  size_t Float32(float value);
  size_t String(std::string_view text);
  void EndMessage();

 private:
  void BeginElement();
  void EndElement();
  void Next(char tag);

  std::vector<uint8_t>& out_;
  std::vector<size_t> open_elements_;  // where each open bundle element's byte count goes
  size_t next_tag_ = 0;                // the type tag of the message's next value; 0 outside one
};

// A decoded argument: int32 'i', float32 'f', string 's' or blob 'b'. Strings and blobs point into
// the packet, which must outlive them.
using Blob = std::span<const uint8_t>;
using Argument = std::variant<int32_t, float, std::string_view, Blob>;

struct Message {
  std::string_view address;
  std::string_view type_tags;  // without the ','; required (a message cut short would otherwise pass)
  std::vector<Argument> arguments;
  uint64_t time_tag = kImmediately;  // of the innermost bundle that holds the message
};

// Decodes one packet, a message or a bundle, into `out` in packet order, reusing its storage (a
// client decoding every packet into the same vector stops allocating). Errors are DataLoss and name
// the element, the field and the byte offset in the packet: "osc: bundle element 3: message
// '/VMC/Ext/T': argument 1 'f': byte 48: needs 4 bytes, 0 left"; type tags other than i, f, s and
// b are Unsupported. Nothing is read outside `packet`. On an error `out` holds the messages decoded
// before it.
Status DecodePacket(std::span<const uint8_t> packet, std::vector<Message>* out);

}  // namespace mimic::capture::osc
