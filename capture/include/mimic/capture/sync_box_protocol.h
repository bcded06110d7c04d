// mimic's sync box protocol (docs/sync-box.md): the vendor control requests and the layouts of
// the GET_INFO block and the pulse packets, all little-endian. Parsers take the bytes as the
// device sent them; they are outside input and never trusted.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::capture {

inline constexpr uint16_t kSyncBoxProtocolVersion = 1;

// Vendor requests to the box's interface (bmRequestType 0xC1 IN, 0x41 OUT; wIndex: the interface).
enum class SyncBoxRequest : uint8_t {
  kGetInfo = 0x01,        // IN: the info block
  kSetRate = 0x02,        // OUT: uint32 pulse rate in millihertz
  kSetPulseWidth = 0x03,  // OUT: uint32 pulse width in microseconds
  kStart = 0x04,          // OUT, no data: pulses from number 0
  kStop = 0x05,           // OUT, no data
};

inline constexpr size_t kSyncBoxInfoBytes = 56;   // GET_INFO; a longer reply's tail is ignored
inline constexpr size_t kSyncBoxPulseBytes = 12;  // a pulse packet; likewise
inline constexpr size_t kSyncBoxFirmwareBytes = 32;

struct SyncBoxInfo {
  uint16_t protocol_version = 0;
  uint32_t clock_hz = 0;  // ticks per second of the pulse timestamps (1000000: microseconds)
  uint32_t min_rate_mhz = 0, max_rate_mhz = 0;  // pulse rates it can make, millihertz
  uint32_t max_pulse_width_us = 0;
  std::string firmware;  // printable ASCII; anything else shows as '?'
};

struct SyncBoxPulsePacket {
  uint32_t number = 0;        // counts pulses from 0 at START; wraps
  uint64_t device_ticks = 0;  // the box's clock at the pulse's rising edge, clock_hz ticks
};

// Errors are DataLoss naming the block and the byte: a reply too short, a magic that is not a
// sync box's, a clock or rate range that cannot be. A protocol version other than mimic's parses
// (the caller says which versions it speaks).
Result<SyncBoxInfo> ParseSyncBoxInfo(std::span<const uint8_t> bytes);
Result<SyncBoxPulsePacket> ParseSyncBoxPulse(std::span<const uint8_t> bytes);

// The device's side, for tests and firmware authors: the bytes it sends. Firmware past 32 bytes
// is cut.
std::vector<uint8_t> EncodeSyncBoxInfo(const SyncBoxInfo& info);
std::vector<uint8_t> EncodeSyncBoxPulse(const SyncBoxPulsePacket& pulse);

}  // namespace mimic::capture
