#include "mimic/core/triple_buffer.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

namespace mimic {
namespace {

TEST(TripleBuffer, TheNewestPublishedValueWinsAndReplacedOnesAreCounted) {
  TripleBuffer<int> buffer(0);
  EXPECT_FALSE(buffer.Update());
  buffer.back() = 1;
  buffer.Publish();
  buffer.back() = 2;
  buffer.Publish();  // 1 was never taken
  EXPECT_EQ(buffer.replaced(), 1);
  ASSERT_TRUE(buffer.Update());
  EXPECT_EQ(buffer.front(), 2);
  EXPECT_FALSE(buffer.Update());
  EXPECT_EQ(buffer.front(), 2);  // kept until something newer comes
  buffer.back() = 3;
  buffer.Publish();
  ASSERT_TRUE(buffer.Update());
  EXPECT_EQ(buffer.front(), 3);
  EXPECT_EQ(buffer.replaced(), 1);
}

// A producer writing whole frames of one value while the consumer reads: the consumer never sees
// a torn frame, values only go forward, and every value is either taken or counted as replaced.
TEST(TripleBuffer, ConsumerNeverSeesATornFrame) {
  constexpr int kFrames = 20000;
  TripleBuffer<std::vector<int>> buffer(std::vector<int>(256, 0));
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (int v = 1; v <= kFrames; ++v) {
      std::fill(buffer.back().begin(), buffer.back().end(), v);
      buffer.Publish();
    }
    done = true;
  });
  int last = 0, taken = 0;
  while (true) {
    const bool finished = done.load();  // read first: a value published before it is taken below
    if (!buffer.Update()) {
      if (finished) break;
      continue;
    }
    const std::vector<int>& frame = buffer.front();
    for (int x : frame) ASSERT_EQ(x, frame[0]);
    ASSERT_GT(frame[0], last);
    last = frame[0];
    ++taken;
  }
  producer.join();
  EXPECT_EQ(last, kFrames);
  EXPECT_EQ(taken + buffer.replaced(), kFrames);
}

}  // namespace
}  // namespace mimic
