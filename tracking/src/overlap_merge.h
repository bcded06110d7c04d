// Overlap markers: points of one frame closer than the merge distance are one physical marker
// reconstructed twice; they are replaced by their mean.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <numeric>
#include <span>
#include <vector>

#include "point_grid.h"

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
      grid_.Build(points, 2.0 * merge_mm);
      for (uint32_t i = 0; i < n; ++i) {
        grid_.ForEachWithin(points[i], merge_mm, [&](uint32_t j, double) {
          if (j <= i) return;
          const uint32_t a = Find(i), b = Find(j);
          if (a != b) parent_[std::max(a, b)] = std::min(a, b);
        });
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

  PointGrid grid_;
  std::vector<uint32_t> parent_, index_of_root_, counts_;
};

}  // namespace mimic::tracking
