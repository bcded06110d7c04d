#include "mimic/retarget/marker_mesh.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <opencv2/imgproc.hpp>

#include "cylinder.h"

namespace mimic::retarget {
namespace {

using Vec2 = Eigen::Vector2d;

double Cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

bool SegmentsCross(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double d1 = Cross(b - a, c - a), d2 = Cross(b - a, d - a);
  const double d3 = Cross(d - c, a - c), d4 = Cross(d - c, b - c);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0));
}

bool InsideTriangle(const Vec2& p, const Vec2& a, const Vec2& b, const Vec2& c) {
  const double s1 = Cross(b - a, p - a), s2 = Cross(c - b, p - b), s3 = Cross(a - c, p - c);
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

bool TriangleMeetsPolyline(const std::array<Vec2, 3>& t, const std::vector<Vec2>& line) {
  for (const Vec2& p : line) {
    if (InsideTriangle(p, t[0], t[1], t[2])) return true;
  }
  for (size_t i = 0; i + 1 < line.size(); ++i) {
    for (int e = 0; e < 3; ++e) {
      if (SegmentsCross(t[size_t(e)], t[size_t((e + 1) % 3)], line[i], line[i + 1])) return true;
    }
  }
  return false;
}

double MinAngleDeg(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c) {
  auto angle = [](const Eigen::Vector3f& p, const Eigen::Vector3f& q, const Eigen::Vector3f& r) {
    const Eigen::Vector3f u = (q - p).normalized(), v = (r - p).normalized();
    return std::acos(std::clamp(double(u.dot(v)), -1.0, 1.0)) * 180.0 / std::numbers::pi;
  };
  return std::min({angle(a, b, c), angle(b, c, a), angle(c, a, b)});
}

uint64_t EdgeKey(uint32_t a, uint32_t b) {
  if (a > b) std::swap(a, b);
  return (uint64_t(a) << 32) | b;
}

}  // namespace

Status MarkerMeshOptions::Validate() const {
  if (!(max_outline_edge_factor > 1.0))
    return InvalidArgument("marker mesh: max_outline_edge_factor must exceed 1");
  if (!(min_outline_angle_deg >= 0.0 && min_outline_angle_deg < 60.0)) {
    return InvalidArgument("marker mesh: min_outline_angle_deg must lie within [0, 60)");
  }
  return Status::Ok();
}

std::vector<std::vector<Eigen::Vector3f>> FaceOpenings(const face::FaceRig& rig) {
  std::vector<std::vector<Eigen::Vector3f>> openings;
  const face::RigDefinition& def = rig.definition();
  const face::FaceMesh& mesh = rig.mesh();
  const auto& line = def.lips.line_xy_mm;
  if (line.size() >= 2) {
    // The lip line lies in (x, y); its depth is the front of the lips there.
    const face::MeshPart* skin = mesh.FindPart("face");
    std::vector<Eigen::Vector3f> lips;
    const float first = line.front().x() + 1.5f, last = line.back().x() - 1.5f;
    for (float x = first; x <= last + 1e-3f; x += 2.0f) {
      const float y = rig.LipLineY(x);
      float z = -std::numeric_limits<float>::infinity();
      if (skin != nullptr) {
        for (uint32_t v = skin->first_vertex; v < skin->first_vertex + skin->vertex_count; ++v) {
          const Eigen::Vector3f& p = mesh.rest_positions_mm[v];
          if (std::abs(p.x() - x) < 2.0f && std::abs(p.y() - y) < 3.0f) z = std::max(z, p.z());
        }
      }
      if (std::isfinite(z)) lips.emplace_back(x, y, z);
    }
    if (lips.size() >= 2) openings.push_back(std::move(lips));
  }
  const face::EyesDefinition& eyes = def.eyes;
  for (const face::MuscleSide side : {face::MuscleSide::kLeft, face::MuscleSide::kRight}) {
    const face::Eyeball& eye = rig.eyeball(side);
    if (!(eye.radius_mm > 0.0f)) continue;
    const Eigen::Vector3f forward = eye.rest_gaze.normalized();
    const Eigen::Vector3f up = (Eigen::Vector3f::UnitY() - forward.y() * forward).normalized();
    // Towards the subject's outside: +X for the left eye, -X for the right.
    Eigen::Vector3f outward = Eigen::Vector3f::UnitX() - forward.x() * forward - up.x() * up;
    outward = (side == face::MuscleSide::kLeft ? 1.0f : -1.0f) * outward.normalized();
    const float radius = eye.radius_mm + 2.0f;
    auto on_eye = [&](float azimuth_deg, float elevation_deg) -> Eigen::Vector3f {
      const float az = azimuth_deg * std::numbers::pi_v<float> / 180.0f;
      const float el = elevation_deg * std::numbers::pi_v<float> / 180.0f;
      return eye.centre_mm +
             radius * (std::cos(el) * (std::cos(az) * forward + std::sin(az) * outward) + std::sin(el) * up);
    };
    const float inner = eyes.upper.inner_corner_deg + 10.0f, outer = eyes.upper.outer_corner_deg - 10.0f;
    const float top = eyes.upper.margin_deg - 2.0f, bottom = eyes.lower.margin_deg + 2.0f;
    std::vector<Eigen::Vector3f> across, down;
    for (int k = 0; k <= 12; ++k)
      across.push_back(on_eye(inner + (outer - inner) * float(k) / 12.0f, 0.5f * (top + bottom)));
    for (int k = 0; k <= 6; ++k) down.push_back(on_eye(0.0f, bottom + (top - bottom) * float(k) / 6.0f));
    openings.push_back(std::move(across));
    openings.push_back(std::move(down));
  }
  return openings;
}

Result<MarkerMesh> TriangulateMarkers(std::span<const Eigen::Vector3f> points_mm,
                                      std::span<const uint8_t> use,
                                      std::span<const std::string> labels,
                                      const face::FaceRig& rig,
                                      const MarkerMeshOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (use.size() != points_mm.size() || labels.size() != points_mm.size()) {
    return InvalidArgument("marker mesh: points, flags and labels differ in count");
  }
  const Cylinder cylinder = Cylinder::Of(rig, points_mm, use);
  std::vector<uint32_t> used;
  std::vector<Vec2> flat(points_mm.size(), Vec2::Zero());
  for (uint32_t i = 0; i < points_mm.size(); ++i) {
    if (!use[i]) continue;
    if (!points_mm[i].allFinite())
      return InvalidArgument("marker mesh: " + labels[i] + " is not a finite point");
    flat[i] = cylinder.Unroll(points_mm[i]);
    for (uint32_t j : used) {
      if ((flat[i] - flat[j]).norm() < 0.3) {
        return InvalidArgument(
            "marker mesh: " + labels[j] + " and " + labels[i] +
            " sit at the same place on the face; a triangle between them would be degenerate");
      }
    }
    used.push_back(i);
  }
  if (used.size() < 3) return InvalidArgument("marker mesh: fewer than three markers to triangulate");

  Eigen::AlignedBox2d box;
  for (uint32_t i : used) box.extend(flat[i]);
  const double margin = 10.0 + box.diagonal().norm();
  cv::Subdiv2D subdiv(cv::Rect(int(std::floor(box.min().x() - margin)),
                               int(std::floor(box.min().y() - margin)),
                               int(std::ceil(box.sizes().x() + 2 * margin)),
                               int(std::ceil(box.sizes().y() + 2 * margin))));
  std::map<std::pair<float, float>, uint32_t> by_place;
  for (uint32_t i : used) {
    const cv::Point2f p(float(flat[i].x()), float(flat[i].y()));
    subdiv.insert(p);
    by_place[{p.x, p.y}] = i;
  }
  std::vector<cv::Vec6f> list;
  subdiv.getTriangleList(list);

  std::vector<std::vector<Vec2>> openings;
  for (const auto& opening : FaceOpenings(rig)) {
    std::vector<Vec2> line;
    for (const Eigen::Vector3f& p : opening) line.push_back(cylinder.Unroll(p));
    openings.push_back(std::move(line));
  }
  const size_t lip_openings = rig.definition().lips.line_xy_mm.size() >= 2 ? 1 : 0;

  MarkerMesh mesh;
  for (const cv::Vec6f& t : list) {
    std::array<uint32_t, 3> tri{};
    bool known = true;
    for (int k = 0; k < 3; ++k) {
      const auto it = by_place.find({t[2 * k], t[2 * k + 1]});
      if (it == by_place.end()) {
        known = false;  // a corner of Subdiv2D's enclosing triangle
        break;
      }
      tri[size_t(k)] = it->second;
    }
    if (!known) continue;
    const std::array<Vec2, 3> corners{flat[tri[0]], flat[tri[1]], flat[tri[2]]};
    if (std::abs(Cross(corners[1] - corners[0], corners[2] - corners[0])) < 1e-6) continue;
    // Counter-clockwise in the unrolled plane, which faces outwards on the face.
    if (Cross(corners[1] - corners[0], corners[2] - corners[0]) < 0) std::swap(tri[1], tri[2]);
    bool blocked = false;
    for (size_t o = 0; o < openings.size() && !blocked; ++o) {
      if (TriangleMeetsPolyline(corners, openings[o])) {
        blocked = true;
        ++(o < lip_openings ? mesh.removed_at_lips : mesh.removed_at_eyes);
      }
    }
    if (!blocked) mesh.triangles.push_back(tri);
  }

  // Peel the outline: Delaunay fills the convex hull, so long thin triangles bridge the concave
  // parts of the marker layout (around the nose, under the chin, past the temples).
  std::vector<double> lengths;
  std::map<uint64_t, int> edge_use;
  for (const auto& tri : mesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = tri[size_t(e)], b = tri[size_t((e + 1) % 3)];
      if (edge_use[EdgeKey(a, b)]++ == 0) lengths.push_back((points_mm[a] - points_mm[b]).norm());
    }
  }
  if (lengths.empty()) return InvalidArgument("marker mesh: the markers do not span any triangle");
  std::nth_element(lengths.begin(), lengths.begin() + long(lengths.size() / 2), lengths.end());
  const double max_outline_edge = options.max_outline_edge_factor * lengths[lengths.size() / 2];
  std::vector<uint8_t> alive(mesh.triangles.size(), 1);
  // A marker's last triangle stays, so every marker keeps driving the face.
  std::vector<int> triangles_of(points_mm.size(), 0);
  for (const auto& tri : mesh.triangles) {
    for (uint32_t i : tri) ++triangles_of[i];
  }
  for (bool changed = true; changed;) {
    changed = false;
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
      if (!alive[t]) continue;
      const auto& tri = mesh.triangles[t];
      bool peel = false;
      bool on_outline = false;
      for (int e = 0; e < 3; ++e) {
        const uint32_t a = tri[size_t(e)], b = tri[size_t((e + 1) % 3)];
        if (edge_use[EdgeKey(a, b)] != 1) continue;
        on_outline = true;
        if ((points_mm[a] - points_mm[b]).norm() > max_outline_edge) peel = true;
      }
      if (on_outline && MinAngleDeg(points_mm[tri[0]], points_mm[tri[1]], points_mm[tri[2]]) <
                            options.min_outline_angle_deg) {
        peel = true;
      }
      if (!peel || triangles_of[tri[0]] == 1 || triangles_of[tri[1]] == 1 || triangles_of[tri[2]] == 1)
        continue;
      alive[t] = 0;
      for (uint32_t i : tri) --triangles_of[i];
      ++mesh.removed_at_outline;
      for (int e = 0; e < 3; ++e) --edge_use[EdgeKey(tri[size_t(e)], tri[size_t((e + 1) % 3)])];
      changed = true;
    }
  }
  std::vector<std::array<uint32_t, 3>> kept;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (alive[t]) kept.push_back(mesh.triangles[t]);
  }
  mesh.triangles = std::move(kept);
  if (mesh.triangles.empty())
    return InvalidArgument("marker mesh: no triangle is left after removing the openings");
  return mesh;
}

}  // namespace mimic::retarget
