#include "mimic/app/latency_histogram.h"

#include <algorithm>
#include <cmath>

namespace mimic::app {

void LatencyHistogram::Add(int64_t latency_ns) {
  latency_ns = std::max<int64_t>(latency_ns, 0);
  const size_t bin = std::min<size_t>(size_t(latency_ns / kBinNs), kBins);
  bins_[bin].fetch_add(1, std::memory_order_relaxed);
  count_.fetch_add(1, std::memory_order_relaxed);
  if (latency_ns > max_ns_.load(std::memory_order_relaxed))
    max_ns_.store(latency_ns, std::memory_order_relaxed);
}

double LatencyHistogram::QuantileMs(double q) const {
  const int64_t n = count();
  if (n == 0) return 0.0;
  const int64_t rank = std::clamp<int64_t>(int64_t(std::ceil(q * double(n))), 1, n);
  int64_t seen = 0;
  for (size_t bin = 0; bin < kBins; ++bin) {
    seen += bins_[bin].load(std::memory_order_relaxed);
    if (seen >= rank) return std::min(double((bin + 1) * kBinNs) * 1e-6, MaxMs());
  }
  return MaxMs();
}

StageLatency Summarize(const LatencyHistogram& histogram) {
  return {histogram.count(),
          histogram.QuantileMs(0.5),
          histogram.QuantileMs(0.9),
          histogram.QuantileMs(0.99),
          histogram.MaxMs()};
}

}  // namespace mimic::app
