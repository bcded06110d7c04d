// libFuzzer target for the sync box protocol's parsers: any bytes are tried as a GET_INFO reply and
// as a pulse packet. Each must parse or fail with a DataLoss error that names the sync box, reading
// nothing outside the bytes (ASan watches); what parses must encode to bytes that parse the same.
// scripts/fuzz seeds it with a version 1 info block and a pulse.
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <span>
#include <vector>

#include "mimic/capture/sync_box_protocol.h"

namespace {

using mimic::Status;
using mimic::StatusCode;
namespace capture = mimic::capture;

void Check(bool condition, const char* what) {
  if (!condition) {
    std::cerr << "broken promise: " << what << "\n";
    std::abort();
  }
}

void CheckError(const Status& status) {
  Check(status.code() == StatusCode::kDataLoss, "a parse error is DataLoss");
  Check(status.message().starts_with("sync box "), "a parse error names the sync box");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // A copy of exactly the input's size, so that a read past it is a heap overflow.
  const std::vector<uint8_t> bytes(data, data + size);

  auto info = capture::ParseSyncBoxInfo(bytes);
  if (!info.ok()) {
    CheckError(info.status());
  } else if (info->protocol_version == capture::kSyncBoxProtocolVersion) {
    Check(info->clock_hz >= 1000 && info->min_rate_mhz <= info->max_rate_mhz && info->max_rate_mhz > 0,
          "a parsed block has a usable clock and rate range");
    Check(info->firmware.size() <= capture::kSyncBoxFirmwareBytes, "the firmware name fits its field");
    for (char c : info->firmware) Check(c >= 0x20 && c < 0x7f, "the firmware name is printable");
    auto again = capture::ParseSyncBoxInfo(capture::EncodeSyncBoxInfo(*info));
    Check(again.ok(), "a re-encoded block parses");
    Check(again->clock_hz == info->clock_hz && again->min_rate_mhz == info->min_rate_mhz &&
              again->max_rate_mhz == info->max_rate_mhz &&
              again->max_pulse_width_us == info->max_pulse_width_us && again->firmware == info->firmware,
          "a re-encoded block keeps its fields");
  }

  auto pulse = capture::ParseSyncBoxPulse(bytes);
  Check(pulse.ok() == (size >= capture::kSyncBoxPulseBytes), "a pulse parses exactly when it is long enough");
  if (!pulse.ok()) {
    CheckError(pulse.status());
    return 0;
  }
  auto back = capture::ParseSyncBoxPulse(capture::EncodeSyncBoxPulse(*pulse));
  Check(back.ok() && back->number == pulse->number && back->device_ticks == pulse->device_ticks,
        "a re-encoded pulse keeps its number and time");
  return 0;
}
