// Random marker positions for the camera tests: a cloud in a cube about the origin.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

namespace mimic::testing {

// `count` markers drawn in [-half_extent_mm, half_extent_mm]^3, each at least `min_gap_mm` from
// the others.
inline std::vector<Eigen::Vector3d> MarkerCloud(int count,
                                                uint64_t seed,
                                                double half_extent_mm,
                                                double min_gap_mm) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> coordinate(-half_extent_mm, half_extent_mm);
  std::vector<Eigen::Vector3d> markers;
  while (int(markers.size()) < count) {
    const Eigen::Vector3d p(coordinate(rng), coordinate(rng), coordinate(rng));
    bool apart = true;
    for (const Eigen::Vector3d& q : markers) apart = apart && (p - q).norm() > min_gap_mm;
    if (apart) markers.push_back(p);
  }
  return markers;
}

}  // namespace mimic::testing
