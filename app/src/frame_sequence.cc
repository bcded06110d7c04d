#include "mimic/app/frame_sequence.h"

#include <algorithm>

namespace mimic::app {

FrameSequence::Kind FrameSequence::Classify(int64_t frame_number) {
  ++counts_.received;
  if (!started_ || frame_number < newest_ - kMaxLateFrames) {
    const bool restart = started_;
    started_ = true;
    seen_.reset();
    newest_ = first_ = frame_number;
    Mark(frame_number, true);
    if (!restart) return Kind::kFirst;
    ++counts_.restarts;
    return Kind::kRestart;
  }
  if (frame_number > newest_) {
    // Slots the window moves over are forgotten: frames that old count as a restart now.
    const int64_t step = frame_number - newest_;
    if (step >= kReorderWindow) {
      seen_.reset();
    } else {
      for (int64_t f = newest_ + 1; f < frame_number; ++f) Mark(f, false);
    }
    counts_.missing += step - 1;
    newest_ = frame_number;
    Mark(frame_number, true);
    return Kind::kInOrder;
  }
  if (frame_number >= first_ && Seen(frame_number)) {
    ++counts_.duplicates;
    return Kind::kDuplicate;
  }
  ++counts_.out_of_order;
  // Older than the run's first frame, it fills no hole: the run (and its file) starts after it.
  if (frame_number < first_) return Kind::kOutOfOrder;
  Mark(frame_number, true);
  counts_.missing = std::max<int64_t>(0, counts_.missing - 1);
  return Kind::kOutOfOrder;
}

}  // namespace mimic::app
