// Classifies the frame numbers of a live stream as they arrive: the next one, a jump over frames
// that never came, a duplicate, a frame overtaken by a later one, or a sender that restarted with
// lower numbers. Shared by the live pipeline (its counters) and the recorder's conversion to C3D
// (where each frame goes in the file), so both count the same way.
#pragma once

#include <bitset>
#include <cstdint>

namespace mimic::app {

struct FrameSequenceCounts {
  int64_t received = 0;      // every frame classified
  int64_t duplicates = 0;    // a frame number seen already
  int64_t out_of_order = 0;  // arrived after a later frame, but not a duplicate
  int64_t restarts = 0;      // the numbers started over lower
  // Frame numbers skipped and not (yet) come: a late frame filling a hole takes one off.
  int64_t missing = 0;
};

class FrameSequence {
 public:
  enum class Kind { kFirst, kInOrder, kDuplicate, kOutOfOrder, kRestart };

  // A frame more than this far behind the newest is taken as a restart of the sender, not as
  // reordering: networks reorder by a few datagrams, and a frame this late is of no use live.
  static constexpr int64_t kMaxLateFrames = 120;
  // Frame numbers remembered, to tell duplicates from late frames.
  static constexpr int64_t kReorderWindow = 256;

  Kind Classify(int64_t frame_number);

  const FrameSequenceCounts& counts() const { return counts_; }
  int64_t newest() const { return newest_; }
  int64_t first_of_run() const { return first_; }  // the first frame number since the last restart

 private:
  bool Seen(int64_t frame_number) const { return seen_[size_t(frame_number & (kReorderWindow - 1))]; }
  void Mark(int64_t frame_number, bool value) { seen_[size_t(frame_number & (kReorderWindow - 1))] = value; }

  FrameSequenceCounts counts_;
  std::bitset<kReorderWindow> seen_;
  int64_t newest_ = 0;
  int64_t first_ = 0;
  bool started_ = false;
};

}  // namespace mimic::app
