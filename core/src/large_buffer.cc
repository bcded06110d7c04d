#include "mimic/core/large_buffer.h"

#include <sys/mman.h>

#include <mutex>
#include <vector>

namespace mimic {
namespace {

// Under ASan and TSan every block comes from the instrumented heap, so the sanitizers see them.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr size_t kMapThreshold = ~size_t(0);
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr size_t kMapThreshold = ~size_t(0);
#else
constexpr size_t kMapThreshold = size_t(8) << 20;
#endif
#else
constexpr size_t kMapThreshold = size_t(8) << 20;
#endif
constexpr size_t kHugePage = size_t(2) << 20;
// Freed blocks kept for reuse: a tool that loads take after take (cleaning a folder, replaying in
// a loop) then pays for fresh pages once, as glibc's dynamic mmap threshold does for its heap.
constexpr size_t kMaxCachedBytes = size_t(1) << 30;
constexpr size_t kMaxCachedBlocks = 4;

size_t MappedLength(size_t bytes) { return (bytes + kHugePage - 1) / kHugePage * kHugePage; }

struct Block {
  void* p;
  size_t length;
};

struct Cache {
  std::mutex mutex;
  std::vector<Block> blocks;
  size_t bytes = 0;
};

Cache& TheCache() {
  static Cache* cache = new Cache;  // never destroyed: buffers may be freed during exit
  return *cache;
}

}  // namespace

void* AllocateLargeBuffer(size_t bytes) {
  if (bytes < kMapThreshold) return ::operator new(bytes);
  const size_t length = MappedLength(bytes);
  {
    Cache& cache = TheCache();
    std::lock_guard lock(cache.mutex);
    for (size_t i = 0; i < cache.blocks.size(); ++i) {
      const Block b = cache.blocks[i];
      if (b.length < length || b.length > 2 * length) continue;
      cache.blocks.erase(cache.blocks.begin() + long(i));
      cache.bytes -= b.length;
      if (b.length > length) ::munmap(static_cast<char*>(b.p) + length, b.length - length);
      return b.p;
    }
  }
  void* p = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
  // Advice only: where huge pages are unavailable the mapping works with normal pages.
  (void)::madvise(p, length, MADV_HUGEPAGE);
  return p;
}

void FreeLargeBuffer(void* p, size_t bytes) {
  if (p == nullptr) return;
  if (bytes < kMapThreshold) {
    ::operator delete(p);
    return;
  }
  const size_t length = MappedLength(bytes);
  Cache& cache = TheCache();
  {
    std::lock_guard lock(cache.mutex);
    if (cache.blocks.size() < kMaxCachedBlocks && cache.bytes + length <= kMaxCachedBytes) {
      cache.blocks.push_back({p, length});
      cache.bytes += length;
      return;
    }
  }
  ::munmap(p, length);
}

void ReleaseCachedLargeBuffers() {
  Cache& cache = TheCache();
  std::lock_guard lock(cache.mutex);
  for (const Block& b : cache.blocks) ::munmap(b.p, b.length);
  cache.blocks.clear();
  cache.bytes = 0;
}

}  // namespace mimic
