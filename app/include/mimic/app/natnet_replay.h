// A recorded take streamed as a NatNet server would stream it: every point of a frame as an
// unlabeled point-cloud marker (and in the legacy unlabeled list), paced at the take's rate. The
// stand-in for a capture system in tests, CI and demos (`mimic replay`, `mimic demo`). It can also
// damage the stream the way networks and servers do, to test what receives it.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>

#include "mimic/capture/natnet.h"
#include "mimic/capture/natnet_server.h"
#include "mimic/core/status.h"

namespace mimic::app {

namespace natnet = capture::natnet;

// Damage done to the stream, each with its own seeded chance per frame.
struct StreamFaults {
  double loss = 0.0;       // the frame is not sent
  double duplicate = 0.0;  // sent twice
  double reorder = 0.0;    // held back and sent after the next frame
  double truncate = 0.0;   // cut short at a random length
  double garbage = 0.0;    // a datagram of random bytes is sent as well
  // The sender restarts after this many frames, numbering from 1 again (0: never).
  int64_t restart_after_frames = 0;
  // Sending stops for `pause_s` after `pause_after_frames` frames (0: never).
  int64_t pause_after_frames = 0;
  double pause_s = 0.0;
  uint64_t seed = 1;

  Status Validate() const;
};

struct NatNetReplayOptions {
  capture::NatNetServerOptions server;
  double speed = 1.0;  // 1 real time; 0 as fast as the socket takes them
  bool loop = false;
  StreamFaults faults;
};

struct NatNetReplayCounts {
  int64_t frames = 0;     // frames of the take played
  int64_t datagrams = 0;  // sent, duplicates and garbage included
  // reordered: frames that went out after a later frame had gone out intact.
  int64_t lost = 0, duplicated = 0, reordered = 0, truncated = 0, garbage = 0, restarts = 0;
  int64_t send_errors = 0;
};

// Streams `take` until its end (or `stop`, when looping). `on_frame` is called after each frame is
// sent, for progress.
Result<NatNetReplayCounts> ReplayToNatNet(
    const std::filesystem::path& take,
    const NatNetReplayOptions& options,
    const std::atomic<bool>& stop,
    const std::function<void(const NatNetReplayCounts&)>& on_frame = {});

}  // namespace mimic::app
