// Overlap markers: points of one frame closer than the merge distance are one physical marker
// reconstructed twice; they are replaced by their mean.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <numeric>
#include <span>
#include <vector>

namespace mimic::tracking {

class OverlapMerger {
 public:
  // Fills `merged` with one point per group and `group_of` with each input's group; returns how
  // many inputs were folded into another.
  size_t Merge(std::span<const Eigen::Vector3d> points,
               double merge_mm,
               std::vector<Eigen::Vector3d>* merged,
               std::vector<uint32_t>* group_of) {
    const size_t n = points.size();
    parent_.resize(n);
    std::iota(parent_.begin(), parent_.end(), 0u);
    if (merge_mm > 0.0) {
      // Sweep along x: only points within merge_mm in x can be within merge_mm at all.
      order_.resize(n);
      std::iota(order_.begin(), order_.end(), 0u);
      std::sort(order_.begin(), order_.end(), [&](uint32_t a, uint32_t b) {
        return points[a].x() < points[b].x();
      });
      const double merge2 = merge_mm * merge_mm;
      for (size_t a = 0; a < n; ++a) {
        const Eigen::Vector3d& p = points[order_[a]];
        for (size_t b = a + 1; b < n && points[order_[b]].x() - p.x() < merge_mm; ++b) {
          if ((points[order_[b]] - p).squaredNorm() >= merge2) continue;
          const uint32_t x = Find(order_[a]), y = Find(order_[b]);
          if (x != y) parent_[std::max(x, y)] = std::min(x, y);
        }
      }
    }
    merged->clear();
    group_of->resize(n);
    counts_.clear();
    index_of_root_.assign(n, UINT32_MAX);
    for (uint32_t i = 0; i < n; ++i) {
      const uint32_t root = Find(i);
      if (index_of_root_[root] == UINT32_MAX) {
        index_of_root_[root] = uint32_t(merged->size());
        merged->push_back(Eigen::Vector3d::Zero());
        counts_.push_back(0);
      }
      const uint32_t g = index_of_root_[root];
      (*group_of)[i] = g;
      (*merged)[g] += points[i];
      ++counts_[g];
    }
    for (size_t g = 0; g < merged->size(); ++g) (*merged)[g] /= double(counts_[g]);
    return n - merged->size();
  }

 private:
  uint32_t Find(uint32_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }

  std::vector<uint32_t> parent_, order_, index_of_root_, counts_;
};

}  // namespace mimic::tracking
