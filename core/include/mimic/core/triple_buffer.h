// Latest-wins hand-over of a large value (a driven face) from one producer thread to one consumer
// thread, without locks, copies or allocation: the producer fills its back buffer and publishes
// it; the consumer takes the newest published buffer when it wants one. A published buffer the
// consumer never took is replaced, and counted, rather than queued.
#pragma once

#include <atomic>
#include <cstdint>

namespace mimic {

template <typename T>
class TripleBuffer {
 public:
  // Every buffer starts as a copy of `prototype`, so sized storage is in place from the start.
  explicit TripleBuffer(const T& prototype = T()) : buffers_{prototype, prototype, prototype} {}

  // Producer side: the buffer to fill next. Stays the producer's until Publish().
  T& back() { return buffers_[back_]; }

  // Producer side: makes back() the newest value and hands the producer another buffer to fill.
  void Publish() {
    const uint8_t previous = middle_.exchange(uint8_t(back_ | kFresh), std::memory_order_acq_rel);
    if (previous & kFresh) replaced_.fetch_add(1, std::memory_order_relaxed);
    back_ = previous & kIndex;
  }

  // Consumer side: if a value was published since the last call, makes it front() and returns
  // true; otherwise front() keeps the previous value.
  bool Update() {
    if (!(middle_.load(std::memory_order_relaxed) & kFresh)) return false;
    const uint8_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = previous & kIndex;
    return true;
  }
  const T& front() const { return buffers_[front_]; }

  // Published values replaced before the consumer took them.
  int64_t replaced() const { return replaced_.load(std::memory_order_relaxed); }

 private:
  static constexpr uint8_t kIndex = 0x3;
  static constexpr uint8_t kFresh = 0x4;

  T buffers_[3];
  uint8_t back_ = 0;  // producer's
  alignas(64) std::atomic<uint8_t> middle_{1};
  alignas(64) uint8_t front_ = 2;  // consumer's
  std::atomic<int64_t> replaced_{0};
};

}  // namespace mimic
