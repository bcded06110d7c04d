// A uniform hash grid over one frame's points, rebuilt every frame without allocating once warm:
// radius queries cost the same whatever the number of markers.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

namespace mimic::tracking {

class PointGrid {
 public:
  void Build(std::span<const Eigen::Vector3d> points, double cell_mm) {
    points_ = points;
    inverse_cell_ = 1.0 / cell_mm;
    size_t table_size = 16;
    while (table_size < 2 * points.size()) table_size *= 2;
    mask_ = table_size - 1;
    // Bucket the points by the hash of their cell (a counting sort): no comparisons, no probing.
    bucket_start_.assign(table_size + 1, 0);
    keys_.resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      keys_[i] = KeyOf(CellOf(points[i]));
      ++bucket_start_[(Hash(keys_[i]) & mask_) + 1];
    }
    for (size_t b = 0; b < table_size; ++b) bucket_start_[b + 1] += bucket_start_[b];
    entries_.resize(points.size());
    fill_.assign(bucket_start_.begin(), bucket_start_.end() - 1);
    for (size_t i = 0; i < points.size(); ++i) {
      entries_[fill_[Hash(keys_[i]) & mask_]++] = {keys_[i], uint32_t(i)};
    }
  }

  // Calls visit(index, squared distance) for every point within `radius_mm` of `query`. Cheapest
  // for radii up to half the cell size (at most 2x2x2 cells).
  template <typename Visit>
  void ForEachWithin(const Eigen::Vector3d& query, double radius_mm, Visit&& visit) const {
    if (entries_.empty()) return;
    int64_t low[3], high[3];
    for (int a = 0; a < 3; ++a) {
      low[a] = int64_t(std::floor((query[a] - radius_mm) * inverse_cell_));
      high[a] = int64_t(std::floor((query[a] + radius_mm) * inverse_cell_));
    }
    const double r2 = radius_mm * radius_mm;
    for (int64_t x = low[0]; x <= high[0]; ++x) {
      for (int64_t y = low[1]; y <= high[1]; ++y) {
        for (int64_t z = low[2]; z <= high[2]; ++z) {
          const uint64_t key = KeyOf({x, y, z});
          const size_t bucket = Hash(key) & mask_;
          for (uint32_t e = bucket_start_[bucket]; e < bucket_start_[bucket + 1]; ++e) {
            if (entries_[e].key != key) continue;
            const uint32_t index = entries_[e].index;
            const double d2 = (points_[index] - query).squaredNorm();
            if (d2 <= r2) visit(index, d2);
          }
        }
      }
    }
  }

 private:
  struct Entry {
    uint64_t key;
    uint32_t index;
  };
  struct Cell {
    int64_t x, y, z;
  };

  Cell CellOf(const Eigen::Vector3d& p) const {
    return {int64_t(std::floor(p.x() * inverse_cell_)),
            int64_t(std::floor(p.y() * inverse_cell_)),
            int64_t(std::floor(p.z() * inverse_cell_))};
  }
  // 21 bits an axis: +-1e6 cells, kilometres at millimetre cells.
  static uint64_t KeyOf(Cell c) {
    constexpr int64_t kBias = int64_t(1) << 20;
    constexpr uint64_t kMask = (uint64_t(1) << 21) - 1;
    return (uint64_t(c.x + kBias) & kMask) | ((uint64_t(c.y + kBias) & kMask) << 21) |
           ((uint64_t(c.z + kBias) & kMask) << 42);
  }
  static size_t Hash(uint64_t key) { return size_t((key * 0x9E3779B97F4A7C15ull) >> 17); }

  std::span<const Eigen::Vector3d> points_;
  double inverse_cell_ = 1.0;
  std::vector<uint64_t> keys_;
  std::vector<Entry> entries_;  // grouped by bucket
  std::vector<uint32_t> bucket_start_, fill_;
  size_t mask_ = 0;
};

}  // namespace mimic::tracking
