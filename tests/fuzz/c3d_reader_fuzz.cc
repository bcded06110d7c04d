// libFuzzer entry for the C3D reader. Any bytes must give a consistent take or an error naming the
// source; anything else aborts so the fuzzer keeps the input. scripts/fuzz-c3d seeds it with the
// real sample files.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string>

#include "mimic/capture/c3d_reader.h"

namespace {

constexpr const char* kName = "fuzz.c3d";

void Check(bool condition) {
  if (!condition) std::abort();
}

// What a caller does with a take: parameters by name, every value decoded, a frame copied out.
void UseTake(const mimic::capture::C3dTake& take, size_t size) {
  const mimic::capture::C3dFileInfo& info = take.info;
  const mimic::Session& session = take.session;
  Check(session.frame_count() == info.frame_count);
  Check(info.frame_count >= 0 && info.frame_count <= info.frames_present);
  Check(info.frame_bytes == 0 || uint64_t(info.frames_present) * info.frame_bytes <= size);
  Check(session.labels.size() == size_t(info.points_used));
  Check(session.analog.raw.size() == size_t(info.frame_count) * session.analog.SamplesPerFrameAllChannels());

  Check(mimic::capture::C3dProcessorName(info.processor) != nullptr);
  for (const auto& group : info.parameters.groups) {
    for (const auto& parameter : group.parameters) {
      Check(parameter.Numbers().size() * parameter.element_size() <= parameter.data.size());
      for (const auto& s : parameter.Strings()) Check(s.size() <= parameter.data.size());
      static_cast<void>(parameter.Count(1));
    }
  }
  static_cast<void>(info.parameters.ConcatenatedNumbers("ANALOG", "SCALE"));
  static_cast<void>(session.Validate());
  if (session.frame_count() == 0) return;

  const int64_t last = session.frame_count() - 1;
  const mimic::LabeledFrame frame = session.CopyFrame(last);
  Check(frame.markers.size() == session.marker_count());
  for (const auto& m : frame.markers) Check(!m.valid || m.position_mm.allFinite());
  static_cast<void>(session.CaptureTimeNs(last));
  const mimic::AnalogData& analog = session.analog;
  if (!analog.channels.empty()) {
    static_cast<void>(analog.Value(last, analog.samples_per_frame - 1, analog.channels.size() - 1));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto take = mimic::capture::ReadC3dBytes(std::span<const uint8_t>(data, size), kName);
  if (take.ok()) {
    UseTake(take.value(), size);
  } else {
    Check(take.status().message().starts_with(std::string(kName) + ": "));
  }
  return 0;
}
