// Where a spoken viseme peaks: where its segment's influence on the face is greatest, the middle
// of the stretch within 1 % of that greatest share (a long segment holds its pose over its middle).
#pragma once

#include <algorithm>
#include <cmath>

#include "mimic/face/speech_animation.h"

namespace mimic::testing {

inline double VisemePeakTime(const face::SpeechAnimation& animation,
                             const face::VisemeSegment& segment,
                             size_t index) {
  float best = 0.0f;
  for (double t = segment.start_s - 0.1; t <= segment.end_s + 0.1; t += 0.001)
    best = std::max(best, animation.Influence(index, t));
  double first = INFINITY, last = -INFINITY;
  for (double t = segment.start_s - 0.1; t <= segment.end_s + 0.1; t += 0.001) {
    if (animation.Influence(index, t) >= best - 0.01f) first = std::min(first, t), last = std::max(last, t);
  }
  return 0.5 * (first + last);
}

}  // namespace mimic::testing
