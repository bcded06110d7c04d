// Storage for the big per-take arrays (marker samples, analog). First touches of fresh memory are
// the dominant cost of loading a take on virtual machines (a 4 KiB page fault costs microseconds),
// so blocks of 8 MiB and more are mapped directly and asked for transparent huge pages, which cuts
// the faults 512-fold, and freed blocks are kept (up to 1 GiB) for the next take. Smaller blocks
// use the normal heap. Thread-safe.
#pragma once

#include <cstddef>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace mimic {

void* AllocateLargeBuffer(size_t bytes);
void FreeLargeBuffer(void* p, size_t bytes);
// Returns the kept blocks to the system.
void ReleaseCachedLargeBuffers();

// kLeaveUnset: resize() leaves new elements unset, so loaders that overwrite every element skip a
// pass over fresh memory. Only for private storage whose owner fills what it promises to fill,
// and only for implicit-lifetime types, for which that is well defined.
template <typename T, bool kLeaveUnset = false>
struct LargeBufferAllocator {
  using value_type = T;
  template <typename U>
  struct rebind {
    using other = LargeBufferAllocator<U, kLeaveUnset>;
  };
  LargeBufferAllocator() = default;
  template <typename U>
  LargeBufferAllocator(const LargeBufferAllocator<U, kLeaveUnset>&) {}  // NOLINT: rebinding

  T* allocate(size_t n) { return static_cast<T*>(AllocateLargeBuffer(n * sizeof(T))); }
  void deallocate(T* p, size_t n) { FreeLargeBuffer(p, n * sizeof(T)); }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    if constexpr (kLeaveUnset && sizeof...(Args) == 0) {
      static_assert(std::is_trivially_destructible_v<U> && std::is_aggregate_v<U>);
    } else {
      ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
  }
  template <typename U>
  bool operator==(const LargeBufferAllocator<U, kLeaveUnset>&) const {
    return true;
  }
};

template <typename T>
using LargeVector = std::vector<T, LargeBufferAllocator<T>>;

}  // namespace mimic
