// Point-to-triangle and line-to-triangle queries the rig builds its attachments with, and a uniform
// grid over a triangle set so closest-point queries on the 18k-triangle skin stay cheap.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <unordered_map>
#include <vector>

namespace mimic::face {

struct SurfacePoint {
  uint32_t triangle = 0;
  Eigen::Vector3f barycentric = Eigen::Vector3f::Zero();
  float distance = std::numeric_limits<float>::infinity();
  bool found() const { return distance < std::numeric_limits<float>::infinity(); }
};

// Barycentric coordinates of the point of triangle (a, b, c) closest to p.
Eigen::Vector3f ClosestPointBarycentric(const Eigen::Vector3f& p,
                                        const Eigen::Vector3f& a,
                                        const Eigen::Vector3f& b,
                                        const Eigen::Vector3f& c);

// Where the line p + s * dir (s of either sign) crosses triangle (a, b, c): the barycentric
// coordinates and s, or false when it misses or runs parallel.
bool LineTriangle(const Eigen::Vector3f& p,
                  const Eigen::Vector3f& dir,
                  const Eigen::Vector3f& a,
                  const Eigen::Vector3f& b,
                  const Eigen::Vector3f& c,
                  Eigen::Vector3f* barycentric,
                  float* s);

class TriangleGrid {
 public:
  TriangleGrid(std::span<const Eigen::Vector3f> positions,
               std::span<const std::array<uint32_t, 3>> triangles,
               float cell_mm);

  // The closest point on any triangle; not found when there are no triangles.
  SurfacePoint Closest(const Eigen::Vector3f& p) const;

 private:
  using Cell = Eigen::Vector3i;
  Cell CellOf(const Eigen::Vector3f& p) const;
  static uint64_t Key(const Cell& c);

  std::span<const Eigen::Vector3f> positions_;
  std::span<const std::array<uint32_t, 3>> triangles_;
  float cell_mm_;
  Cell min_cell_, max_cell_;
  std::unordered_map<uint64_t, std::vector<uint32_t>> cells_;
};

}  // namespace mimic::face
