// Bounded single-producer single-consumer queue for passing frames between pipeline threads.
// Slots are preallocated from a prototype and reused, so pushing a frame no larger than the
// prototype does not allocate, from the first push on. Neither side ever blocks: a full ring refuses the push
// and the producer counts the drop (live stages prefer the newest frame), an empty ring refuses the pop.
#pragma once

#include <atomic>
#include <cstddef>
#include <new>
#include <vector>

namespace mimic {

template <typename T>
class SpscRing {
 public:
  // Capacity is rounded up to a power of two. Every slot starts as a copy of `prototype`: give it
  // the largest frame expected (e.g. markers sized to the take) so its storage is in place.
  explicit SpscRing(size_t capacity, const T& prototype = T()) {
    size_t n = 1;
    while (n < capacity) n <<= 1;
    slots_.assign(n, prototype);
    mask_ = n - 1;
  }

  size_t capacity() const { return slots_.size(); }

  // Producer side. Copy-assigns into the slot so its storage is reused.
  bool TryPush(const T& value) {
    const size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ == slots_.size()) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ == slots_.size()) return false;
    }
    slots_[head & mask_] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer side. Swaps the slot's contents into `out`, handing back out's old storage to the
  // slot for reuse.
  bool TryPop(T* out) {
    const size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    using std::swap;
    swap(*out, slots_[tail & mask_]);
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Approximate when called while the other side is running. Tail is read first: head only grows
  // and never passes a later tail, so the difference cannot wrap.
  size_t size() const {
    const size_t tail = tail_.load(std::memory_order_acquire);
    return head_.load(std::memory_order_acquire) - tail;
  }

 private:
  static constexpr size_t kLine = 64;
  std::vector<T> slots_;
  size_t mask_ = 0;
  // Each index on its own cache line with the other side's cached copy of it, so producer and
  // consumer do not false-share.
  alignas(kLine) std::atomic<size_t> head_{0};
  size_t tail_cache_ = 0;  // producer's view of tail_
  alignas(kLine) std::atomic<size_t> tail_{0};
  size_t head_cache_ = 0;  // consumer's view of head_
};

}  // namespace mimic
