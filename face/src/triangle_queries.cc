#include "mimic/face/triangle_queries.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace mimic::face {

Eigen::Vector3f ClosestPointBarycentric(const Eigen::Vector3f& p,
                                        const Eigen::Vector3f& a,
                                        const Eigen::Vector3f& b,
                                        const Eigen::Vector3f& c) {
  // Classify p against the triangle's vertex, edge and face regions (Voronoi regions).
  const Eigen::Vector3f ab = b - a, ac = c - a, ap = p - a;
  const float d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0f && d2 <= 0.0f) return {1, 0, 0};
  const Eigen::Vector3f bp = p - b;
  const float d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0f && d4 <= d3) return {0, 1, 0};
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0f && d1 >= 0.0f && d3 <= 0.0f) {
    const float v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Eigen::Vector3f cp = p - c;
  const float d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0f && d5 <= d6) return {0, 0, 1};
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0f && d2 >= 0.0f && d6 <= 0.0f) {
    const float w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0.0f && (d4 - d3) >= 0.0f && (d5 - d6) >= 0.0f) {
    const float w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const float denom = va + vb + vc;
  if (!(std::abs(denom) > 0.0f)) return {1, 0, 0};  // degenerate: fall back to a corner
  const float v = vb / denom, w = vc / denom;
  return {1 - v - w, v, w};
}

bool LineTriangle(const Eigen::Vector3f& p,
                  const Eigen::Vector3f& dir,
                  const Eigen::Vector3f& a,
                  const Eigen::Vector3f& b,
                  const Eigen::Vector3f& c,
                  Eigen::Vector3f* barycentric,
                  float* s) {
  const Eigen::Vector3f e1 = b - a, e2 = c - a;
  const Eigen::Vector3f h = dir.cross(e2);
  const float det = e1.dot(h);
  if (std::abs(det) < 1e-9f) return false;
  const float inv = 1.0f / det;
  const Eigen::Vector3f t = p - a;
  const float u = t.dot(h) * inv;
  if (u < 0.0f || u > 1.0f) return false;
  const Eigen::Vector3f q = t.cross(e1);
  const float v = dir.dot(q) * inv;
  if (v < 0.0f || u + v > 1.0f) return false;
  *s = e2.dot(q) * inv;
  *barycentric = {1.0f - u - v, u, v};
  return true;
}

TriangleGrid::TriangleGrid(std::span<const Eigen::Vector3f> positions,
                           std::span<const std::array<uint32_t, 3>> triangles,
                           float cell_mm)
    : positions_(positions), triangles_(triangles), cell_mm_(cell_mm) {
  min_cell_ = Cell::Constant(std::numeric_limits<int>::max());
  max_cell_ = Cell::Constant(std::numeric_limits<int>::min());
  for (uint32_t t = 0; t < triangles.size(); ++t) {
    Eigen::AlignedBox3f box;
    for (uint32_t v : triangles[t]) box.extend(positions[v]);
    const Cell lo = CellOf(box.min()), hi = CellOf(box.max());
    min_cell_ = min_cell_.cwiseMin(lo);
    max_cell_ = max_cell_.cwiseMax(hi);
    for (int x = lo.x(); x <= hi.x(); ++x) {
      for (int y = lo.y(); y <= hi.y(); ++y) {
        for (int z = lo.z(); z <= hi.z(); ++z) cells_[Key({x, y, z})].push_back(t);
      }
    }
  }
}

TriangleGrid::Cell TriangleGrid::CellOf(const Eigen::Vector3f& p) const {
  return (p / cell_mm_).array().floor().cast<int>();
}

uint64_t TriangleGrid::Key(const Cell& c) {
  return (uint64_t(uint32_t(c.x()) & 0x1FFFFF) << 42) | (uint64_t(uint32_t(c.y()) & 0x1FFFFF) << 21) |
         uint64_t(uint32_t(c.z()) & 0x1FFFFF);
}

SurfacePoint TriangleGrid::Closest(const Eigen::Vector3f& p) const {
  SurfacePoint best;
  if (triangles_.empty()) return best;
  const Cell centre = CellOf(p);
  const int max_shell = (max_cell_ - min_cell_).maxCoeff() + (centre - min_cell_).cwiseAbs().maxCoeff() + 1;
  // Grow shells of cells until no unvisited cell can hold anything closer than the best so far.
  for (int shell = 0; shell <= max_shell; ++shell) {
    if (best.found() && best.distance < float(shell - 1) * cell_mm_) break;
    for (int x = -shell; x <= shell; ++x) {
      for (int y = -shell; y <= shell; ++y) {
        for (int z = -shell; z <= shell; ++z) {
          if (std::max({std::abs(x), std::abs(y), std::abs(z)}) != shell) continue;
          auto it = cells_.find(Key(centre + Cell(x, y, z)));
          if (it == cells_.end()) continue;
          for (uint32_t t : it->second) {
            const auto& tri = triangles_[t];
            const Eigen::Vector3f& a = positions_[tri[0]];
            const Eigen::Vector3f& b = positions_[tri[1]];
            const Eigen::Vector3f& c = positions_[tri[2]];
            const Eigen::Vector3f bc = ClosestPointBarycentric(p, a, b, c);
            const float d = (bc.x() * a + bc.y() * b + bc.z() * c - p).norm();
            if (d < best.distance) best = {t, bc, d};
          }
        }
      }
    }
  }
  return best;
}

}  // namespace mimic::face
