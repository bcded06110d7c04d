#include "mimic/core/spsc_ring.h"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "mimic/core/marker_frame.h"

namespace mimic {
namespace {

TEST(SpscRing, RoundsCapacityAndRefusesWhenFull) {
  SpscRing<int> ring(5);
  EXPECT_EQ(ring.capacity(), 8u);
  for (int i = 0; i < 8; ++i) EXPECT_TRUE(ring.TryPush(i));
  EXPECT_FALSE(ring.TryPush(99));
  int v = -1;
  ASSERT_TRUE(ring.TryPop(&v));
  EXPECT_EQ(v, 0);
  EXPECT_TRUE(ring.TryPush(8));
  for (int i = 1; i <= 8; ++i) {
    ASSERT_TRUE(ring.TryPop(&v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(ring.TryPop(&v));
}

TEST(SpscRing, SlotsStartWithThePrototypesStorage) {
  MarkerFrame prototype;
  prototype.points.resize(10);
  SpscRing<MarkerFrame> ring(4, prototype);
  MarkerFrame small;
  small.points.resize(3);
  ASSERT_TRUE(ring.TryPush(small));
  MarkerFrame out;
  ASSERT_TRUE(ring.TryPop(&out));
  EXPECT_EQ(out.points.size(), 3u);
  // The copy went into the slot's preallocated storage, which the pop handed over.
  EXPECT_GE(out.points.capacity(), 10u);
}

// Run under TSan in CI: every frame arrives once, in order, across two threads.
TEST(SpscRing, DeliversInOrderAcrossThreads) {
  SpscRing<MarkerFrame> ring(64);
  constexpr int64_t kFrames = 20000;
  std::thread producer([&] {
    MarkerFrame f;
    f.points.resize(10);
    for (int64_t i = 0; i < kFrames; ++i) {
      f.frame_number = i;
      f.points[3].position_mm.x() = double(i);
      while (!ring.TryPush(f)) std::this_thread::yield();
    }
  });
  MarkerFrame got;
  int64_t expected = 0;
  while (expected < kFrames) {
    if (!ring.TryPop(&got)) {
      std::this_thread::yield();
      continue;
    }
    ASSERT_EQ(got.frame_number, expected);
    ASSERT_EQ(got.points.size(), 10u);
    ASSERT_EQ(got.points[3].position_mm.x(), double(expected));
    ++expected;
  }
  producer.join();
  EXPECT_EQ(ring.size(), 0u);
}

}  // namespace
}  // namespace mimic
