#include "mimic/capture/sync_box_protocol.h"

#include <algorithm>

#include "little_endian.h"

namespace mimic::capture {
namespace {

constexpr uint8_t kMagic[4] = {'M', 'S', 'Y', 'N'};
// Offsets in the version 1 info block.
constexpr size_t kVersionAt = 4, kClockAt = 8, kMinRateAt = 12, kMaxRateAt = 16, kMaxWidthAt = 20,
                 kFirmwareAt = 24;
constexpr uint32_t kMinClockHz = 1000;  // coarser ticks could not place a pulse within a frame

Status InfoError(size_t at, const std::string& what) {
  return DataLoss("sync box GET_INFO: byte " + std::to_string(at) + ": " + what);
}

}  // namespace

Result<SyncBoxInfo> ParseSyncBoxInfo(std::span<const uint8_t> bytes) {
  if (bytes.size() < kVersionAt + 2) {
    return DataLoss("sync box GET_INFO: " + std::to_string(bytes.size()) +
                    " bytes, too short to hold a version");
  }
  if (!std::equal(std::begin(kMagic), std::end(kMagic), bytes.begin())) {
    return InfoError(0, "no \"MSYN\": not a mimic sync box");
  }
  SyncBoxInfo info;
  info.protocol_version = LoadLittleEndian<uint16_t>(&bytes[kVersionAt]);
  // Another version's layout is its own: the caller refuses it by the version alone.
  if (info.protocol_version != kSyncBoxProtocolVersion) return info;
  if (bytes.size() < kSyncBoxInfoBytes) {
    return DataLoss("sync box GET_INFO: " + std::to_string(bytes.size()) + " bytes; a version 1 block has " +
                    std::to_string(kSyncBoxInfoBytes));
  }
  info.clock_hz = LoadLittleEndian<uint32_t>(&bytes[kClockAt]);
  info.min_rate_mhz = LoadLittleEndian<uint32_t>(&bytes[kMinRateAt]);
  info.max_rate_mhz = LoadLittleEndian<uint32_t>(&bytes[kMaxRateAt]);
  info.max_pulse_width_us = LoadLittleEndian<uint32_t>(&bytes[kMaxWidthAt]);
  if (info.clock_hz < kMinClockHz) {
    return InfoError(kClockAt,
                     "a clock of " + std::to_string(info.clock_hz) + " Hz; at least 1000 are needed");
  }
  if (info.max_rate_mhz == 0 || info.min_rate_mhz > info.max_rate_mhz) {
    return InfoError(kMinRateAt,
                     "pulse rates " + std::to_string(info.min_rate_mhz) + ".." +
                         std::to_string(info.max_rate_mhz) + " mHz are no range");
  }
  for (size_t i = kFirmwareAt; i < kFirmwareAt + kSyncBoxFirmwareBytes && bytes[i] != 0; ++i) {
    info.firmware += bytes[i] >= 0x20 && bytes[i] < 0x7f ? char(bytes[i]) : '?';
  }
  return info;
}

Result<SyncBoxPulsePacket> ParseSyncBoxPulse(std::span<const uint8_t> bytes) {
  if (bytes.size() < kSyncBoxPulseBytes) {
    return DataLoss("sync box pulse packet: " + std::to_string(bytes.size()) + " bytes; a pulse has " +
                    std::to_string(kSyncBoxPulseBytes));
  }
  SyncBoxPulsePacket pulse;
  pulse.number = LoadLittleEndian<uint32_t>(&bytes[0]);
  pulse.device_ticks = LoadLittleEndian<uint64_t>(&bytes[4]);
  return pulse;
}

std::vector<uint8_t> EncodeSyncBoxInfo(const SyncBoxInfo& info) {
  std::vector<uint8_t> bytes(kSyncBoxInfoBytes, 0);
  std::copy(std::begin(kMagic), std::end(kMagic), bytes.begin());
  StoreLittleEndian<uint16_t>(&bytes[kVersionAt], info.protocol_version);
  StoreLittleEndian<uint32_t>(&bytes[kClockAt], info.clock_hz);
  StoreLittleEndian<uint32_t>(&bytes[kMinRateAt], info.min_rate_mhz);
  StoreLittleEndian<uint32_t>(&bytes[kMaxRateAt], info.max_rate_mhz);
  StoreLittleEndian<uint32_t>(&bytes[kMaxWidthAt], info.max_pulse_width_us);
  const size_t length = std::min(info.firmware.size(), kSyncBoxFirmwareBytes);
  std::copy_n(info.firmware.begin(), length, bytes.begin() + kFirmwareAt);
  return bytes;
}

std::vector<uint8_t> EncodeSyncBoxPulse(const SyncBoxPulsePacket& pulse) {
  std::vector<uint8_t> bytes(kSyncBoxPulseBytes);
  StoreLittleEndian<uint32_t>(&bytes[0], pulse.number);
  StoreLittleEndian<uint64_t>(&bytes[4], pulse.device_ticks);
  return bytes;
}

}  // namespace mimic::capture
