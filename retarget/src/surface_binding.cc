#include "surface_binding.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "mimic/face/triangle_queries.h"

namespace mimic::retarget {

Bindings BindToMarkerMesh(std::span<const Eigen::Vector3f> points_mm,
                          std::span<const Eigen::Vector3f> marker_positions_mm,
                          const MarkerMesh& mesh,
                          const Cylinder& cylinder,
                          float fade_mm) {
  Bindings result;
  result.points.resize(points_mm.size());
  for (size_t i = 0; i < points_mm.size(); ++i) {
    const Eigen::Vector3f& p = points_mm[i];
    SurfaceBinding& binding = result.points[i];
    const Eigen::Vector3f out = cylinder.Outward(p);
    // The projection line runs from the axis through the point; of its hits the one nearest the
    // point, on the outward side of the axis.
    const float behind_axis = -std::hypot(p.x(), p.z() - cylinder.axis_z_mm);
    float best = std::numeric_limits<float>::infinity();
    if (out.squaredNorm() > 0.0f) {
      for (const auto& tri : mesh.triangles) {
        Eigen::Vector3f bc;
        float s = 0.0f;
        if (!face::LineTriangle(p,
                                out,
                                marker_positions_mm[tri[0]],
                                marker_positions_mm[tri[1]],
                                marker_positions_mm[tri[2]],
                                &bc,
                                &s) ||
            s <= behind_axis || std::abs(s) >= best) {
          continue;
        }
        best = std::abs(s);
        binding.markers = tri;
        binding.weights = bc;
      }
    }
    if (std::isfinite(best)) {
      ++result.projected;
      continue;
    }
    float nearest = std::numeric_limits<float>::infinity();
    for (const auto& tri : mesh.triangles) {
      const Eigen::Vector3f& a = marker_positions_mm[tri[0]];
      const Eigen::Vector3f& b = marker_positions_mm[tri[1]];
      const Eigen::Vector3f& c = marker_positions_mm[tri[2]];
      const Eigen::Vector3f bc = face::ClosestPointBarycentric(p, a, b, c);
      const float d = (bc[0] * a + bc[1] * b + bc[2] * c - p).norm();
      if (d >= nearest) continue;
      nearest = d;
      binding.markers = tri;
      binding.weights = bc;
    }
    const float t = std::clamp(nearest / fade_mm, 0.0f, 1.0f);
    const float fade = 1.0f - t * t * (3.0f - 2.0f * t);
    if (!(fade > 0.0f)) {
      binding.weights.setZero();
      ++result.fixed;
      continue;
    }
    binding.weights *= fade;
    ++result.faded;
  }
  return result;
}

}  // namespace mimic::retarget
