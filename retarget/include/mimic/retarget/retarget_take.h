// A whole take through a Retargeter: the take's labels matched to the template's, every frame
// driven in order, what degraded counted.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "mimic/core/session.h"
#include "mimic/core/status.h"
#include "mimic/retarget/retargeter.h"

namespace mimic::retarget {

struct RetargetCounts {
  int64_t frames = 0;
  int64_t held_frames = 0;       // too few markers: the last good face kept
  int64_t head_held_frames = 0;  // too few head markers: the last head pose kept
  int64_t filled_samples = 0;    // driving markers missing in a frame, filled from their neighbours
  int64_t degenerate_triangle_samples = 0;
  std::vector<std::string> absent_labels;  // template labels the take does not have

  std::string ToText() const;
};

// Called after each frame with the frame's markers in template order and what Drive made of them;
// an error stops the take.
using DrivenFrameSink = std::function<Status(int64_t frame,
                                             std::span<const Eigen::Vector3d> captured_mm,
                                             std::span<const uint8_t> valid,
                                             const DrivenFrame& driven)>;
using RetargetProgress = std::function<void(int64_t frames_done, int64_t frames_total)>;

Result<RetargetCounts> RetargetTake(const Session& take,
                                    Retargeter& retargeter,
                                    const DrivenFrameSink& sink,
                                    const RetargetProgress& progress = {});

}  // namespace mimic::retarget
