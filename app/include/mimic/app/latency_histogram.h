// Latency percentiles without allocation: a fixed histogram of 10 us bins up to 100 ms (beyond
// that, one overflow bin and the exact maximum). One writer thread; readers take a snapshot.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <string>

namespace mimic::app {

class LatencyHistogram {
 public:
  static constexpr int64_t kBinNs = 10'000;
  static constexpr size_t kBins = 10'000;

  void Add(int64_t latency_ns);
  int64_t count() const { return count_.load(std::memory_order_relaxed); }
  // The q-quantile in milliseconds (upper edge of its bin; the maximum for the overflow bin).
  double QuantileMs(double q) const;
  double MaxMs() const { return double(max_ns_.load(std::memory_order_relaxed)) * 1e-6; }

 private:
  std::array<std::atomic<int64_t>, kBins + 1> bins_{};
  std::atomic<int64_t> count_{0};
  std::atomic<int64_t> max_ns_{0};
};

struct StageLatency {
  int64_t count = 0;
  double p50_ms = 0, p90_ms = 0, p99_ms = 0, max_ms = 0;
};

// From arrival of a frame's datagram to each stage.
struct LatencySummary {
  StageLatency tracked, ready, shown;
  StageLatency vmc;  // the VMC frame handed to the kernel
};

StageLatency Summarize(const LatencyHistogram& histogram);

}  // namespace mimic::app
