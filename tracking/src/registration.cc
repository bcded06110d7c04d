#include "registration.h"

#include <algorithm>
#include <array>
#include <vector>

#include "mimic/tracking/rigid_fit.h"
#include "point_grid.h"

namespace mimic::tracking {
namespace {

int CountInliers(std::span<const Eigen::Vector3d> template_points,
                 const RigidTransform& pose,
                 const PointGrid& grid,
                 double inlier_mm) {
  int inliers = 0;
  for (const Eigen::Vector3d& t : template_points) {
    bool found = false;
    grid.ForEachWithin(pose.Apply(t), inlier_mm, [&](uint32_t, double) { found = true; });
    inliers += found ? 1 : 0;
  }
  return inliers;
}

double Area(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  return 0.5 * (b - a).cross(c - a).norm();
}

// Up to `count` well-spread triangles of template markers: the largest ones, each with a
// different first vertex so that one hidden marker cannot spoil them all.
std::vector<std::array<size_t, 3>> AnchorTriangles(std::span<const Eigen::Vector3d> template_points,
                                                   std::span<const size_t> pool,
                                                   size_t count) {
  struct Scored {
    double area;
    std::array<size_t, 3> t;
  };
  std::vector<Scored> scored;
  // Bounded work: with a large pool, sample the triangle vertices on a stride.
  const size_t stride = std::max<size_t>(1, pool.size() / 24);
  for (size_t a = 0; a < pool.size(); a += stride)
    for (size_t b = a + 1; b < pool.size(); b += stride)
      for (size_t c = b + 1; c < pool.size(); c += stride) {
        scored.push_back({Area(template_points[pool[a]], template_points[pool[b]], template_points[pool[c]]),
                          {pool[a], pool[b], pool[c]}});
      }
  std::sort(scored.begin(), scored.end(), [](const Scored& x, const Scored& y) { return x.area > y.area; });
  std::vector<std::array<size_t, 3>> chosen;
  for (const Scored& s : scored) {
    if (chosen.size() >= count) break;
    const bool shares = std::any_of(chosen.begin(), chosen.end(), [&](const std::array<size_t, 3>& c) {
      int common = 0;
      for (size_t x : s.t) common += int(std::count(c.begin(), c.end(), x));
      return common >= 2;
    });
    if (!shares) chosen.push_back(s.t);
  }
  return chosen;
}

}  // namespace

std::optional<Registration> RegisterTemplate(std::span<const Eigen::Vector3d> template_points,
                                             std::span<const size_t> rigid,
                                             std::span<const Eigen::Vector3d> points,
                                             double inlier_mm) {
  if (template_points.size() < 3 || points.size() < 3) return std::nullopt;
  PointGrid grid;
  grid.Build(points, 2.0 * inlier_mm);
  Registration best;
  best.inliers = CountInliers(template_points, best.pose, grid, inlier_mm);  // the template's own pose
  if (best.inliers >= int(template_points.size() * 9 / 10)) return best;

  std::vector<size_t> pool;
  double tolerance = 1.5;  // mm: a rigid band keeps its distances to within noise
  if (rigid.size() >= 3) {
    pool.assign(rigid.begin(), rigid.end());
  } else {
    pool.resize(template_points.size());
    for (size_t i = 0; i < pool.size(); ++i) pool[i] = i;
    tolerance = 4.0;  // skin stretches between the template and this frame
  }
  const auto triangles = AnchorTriangles(template_points, pool, 8);
  std::vector<std::pair<uint32_t, uint32_t>> pairs;
  for (const auto& tri : triangles) {
    const Eigen::Vector3d &ta = template_points[tri[0]], &tb = template_points[tri[1]],
                          &tc = template_points[tri[2]];
    const double ab = (tb - ta).norm(), ac = (tc - ta).norm(), bc = (tc - tb).norm();
    pairs.clear();
    for (uint32_t p = 0; p < points.size(); ++p)
      for (uint32_t q = 0; q < points.size(); ++q) {
        if (p != q && std::abs((points[q] - points[p]).norm() - ab) < tolerance) pairs.push_back({p, q});
      }
    for (const auto& [p, q] : pairs) {
      for (uint32_t r = 0; r < points.size(); ++r) {
        if (r == p || r == q) continue;
        if (std::abs((points[r] - points[p]).norm() - ac) >= tolerance) continue;
        if (std::abs((points[r] - points[q]).norm() - bc) >= tolerance) continue;
        const std::array<Eigen::Vector3d, 3> reference{ta, tb, tc}, observed{points[p], points[q], points[r]};
        const std::optional<RigidTransform> pose = FitRigid(reference, observed);
        if (!pose) continue;
        const int inliers = CountInliers(template_points, *pose, grid, inlier_mm);
        if (inliers > best.inliers) best = {*pose, inliers};
      }
    }
  }
  if (best.inliers < 3) return std::nullopt;
  return best;
}

}  // namespace mimic::tracking
