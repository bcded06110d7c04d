#include "mimic/retarget/marker_set_fit.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include "mimic/core/text_file.h"
#include "mimic/face/triangle_queries.h"

namespace mimic::retarget {
namespace {

// The skin markers may sit on, with its outward triangle normals.
struct Skin {
  std::vector<std::array<uint32_t, 3>> triangles;
  std::vector<uint32_t> mesh_triangle;  // each one's index in the mesh
  std::vector<Eigen::Vector3f> normals;
};

struct Placement {
  Eigen::Vector3d target;  // the marker centre's place over the skin
  face::SurfacePoint on_skin;
};

class SkinQuery {
 public:
  SkinQuery(const face::FaceMesh& mesh, Skin skin, float offset_mm)
      : mesh_(mesh),
        skin_(std::move(skin)),
        grid_(mesh.rest_positions_mm, skin_.triangles, 8.0f),
        offset_mm_(offset_mm) {}

  const Skin& skin() const { return skin_; }

  Placement Place(const Eigen::Vector3d& p) const {
    Placement out;
    out.on_skin = grid_.Closest(p.cast<float>());
    const auto& tri = skin_.triangles[out.on_skin.triangle];
    const Eigen::Vector3f& bc = out.on_skin.barycentric;
    const Eigen::Vector3f point = bc[0] * mesh_.rest_positions_mm[tri[0]] +
                                  bc[1] * mesh_.rest_positions_mm[tri[1]] +
                                  bc[2] * mesh_.rest_positions_mm[tri[2]];
    out.target = (point + offset_mm_ * skin_.normals[out.on_skin.triangle]).cast<double>();
    return out;
  }

 private:
  const face::FaceMesh& mesh_;
  Skin skin_;
  face::TriangleGrid grid_;
  float offset_mm_;
};

struct Candidate {
  Similarity transform;  // capture -> model
  double score = std::numeric_limits<double>::infinity();
};

// Iterative closest points from `start`, the hints held to their places.
Candidate Refine(const SkinQuery& skin,
                 std::span<const Eigen::Vector3d> markers,
                 std::span<const Eigen::Vector3d> hint_capture,
                 std::span<const Eigen::Vector3d> hint_model,
                 Similarity start,
                 const MarkerSetFitOptions& options) {
  Candidate c;
  c.transform = start;
  std::vector<Eigen::Vector3d> from, to;
  std::vector<double> weights;
  std::vector<double> distance(markers.size());
  std::vector<Eigen::Vector3d> targets(markers.size());
  size_t kept = 0;
  for (int it = 0; it < options.iterations; ++it) {
    for (size_t i = 0; i < markers.size(); ++i) {
      const Eigen::Vector3d q = c.transform.Apply(markers[i]);
      targets[i] = skin.Place(q).target;
      distance[i] = (targets[i] - q).norm();
    }
    // Markers far off the skin compared with the rest (placed elsewhere on the actor, or not on
    // the face at all) do not steer the alignment; the score is a truncated square so candidates
    // compare fairly however many they leave out.
    std::vector<double> sorted = distance;
    std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
    const double limit = std::max(options.outlier_factor * sorted[sorted.size() / 2], 2.0);
    double score = 0.0;
    from.clear();
    to.clear();
    weights.clear();
    for (size_t i = 0; i < markers.size(); ++i) {
      score += std::min(distance[i] * distance[i], 100.0);
      if (distance[i] > limit) continue;
      from.push_back(markers[i]);
      to.push_back(targets[i]);
      weights.push_back(1.0);
    }
    c.score = std::sqrt(score / double(markers.size()));
    kept = from.size();
    // Hints count as much as all the other markers together.
    for (size_t h = 0; h < hint_capture.size(); ++h) {
      from.push_back(hint_capture[h]);
      to.push_back(hint_model[h]);
      weights.push_back(double(kept) / double(hint_capture.size()));
    }
    const auto next = FitSimilarity(from, to, weights);
    if (!next || next->scale < options.min_scale || next->scale > options.max_scale) break;
    const double moved = (next->Apply(markers[0]) - c.transform.Apply(markers[0])).norm();
    c.transform = *next;
    if (moved < 1e-4 && it > 2) break;
  }
  return c;
}

}  // namespace

Status MarkerSetFitOptions::Validate() const {
  if (skin_parts.empty()) return InvalidArgument("markerset fit: no skin parts");
  if (!(marker_offset_mm >= 0.0f && marker_offset_mm < 20.0f)) {
    return InvalidArgument("markerset fit: the marker offset must lie within [0, 20) mm");
  }
  if (iterations < 1) return InvalidArgument("markerset fit: iterations must be positive");
  if (!(outlier_factor > 1.0)) return InvalidArgument("markerset fit: the outlier factor must exceed 1");
  if (!(min_scale > 0.0 && max_scale > min_scale)) return InvalidArgument("markerset fit: bad scale bounds");
  return Status::Ok();
}

Result<std::vector<LandmarkHint>> ParseHintsCsv(std::string_view text,
                                                std::string_view source,
                                                const face::FaceMesh& mesh) {
  CsvLines lines(text, source);
  std::vector<std::string_view> fields;
  if (!lines.Next(&fields))
    return DataLoss(std::string(source) + ": empty, expected the header label,x,y,z or label,vertex");
  const bool by_vertex = fields.size() == 2 && fields[0] == "label" && fields[1] == "vertex";
  const bool by_point =
      fields.size() == 4 && fields[0] == "label" && fields[1] == "x" && fields[2] == "y" && fields[3] == "z";
  if (!by_vertex && !by_point) return lines.Error("expected the header label,x,y,z or label,vertex");
  std::vector<LandmarkHint> hints;
  std::map<std::string, int> seen;
  while (lines.Next(&fields)) {
    if (fields.size() != (by_vertex ? 2u : 4u)) {
      return lines.Error("expected " + std::string(by_vertex ? "2" : "4") + " fields, found " +
                         std::to_string(fields.size()));
    }
    LandmarkHint hint;
    hint.label = std::string(fields[0]);
    if (hint.label.empty()) return lines.FieldError(0, "label", "empty");
    if (seen[hint.label]++) return lines.FieldError(0, "label", "\"" + hint.label + "\" appears twice");
    if (by_vertex) {
      double v = 0.0;
      MIMIC_RETURN_IF_ERROR(lines.Number(fields[1], 1, "vertex", &v));
      if (v < 0.0 || v >= double(mesh.rest_positions_mm.size()) || v != std::floor(v)) {
        return lines.FieldError(
            1,
            "vertex",
            "not a vertex of the " + std::to_string(mesh.rest_positions_mm.size()) + "-vertex mesh");
      }
      hint.model_mm = mesh.rest_positions_mm[size_t(v)].cast<double>();
    } else {
      static constexpr std::string_view kAxes[] = {"x", "y", "z"};
      for (int k = 0; k < 3; ++k)
        MIMIC_RETURN_IF_ERROR(
            lines.Number(fields[size_t(k) + 1], size_t(k) + 1, kAxes[k], &hint.model_mm[k]));
    }
    hints.push_back(std::move(hint));
  }
  return hints;
}

Result<std::vector<LandmarkHint>> ReadHintsCsv(const std::filesystem::path& path,
                                               const face::FaceMesh& mesh) {
  Result<std::string> text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParseHintsCsv(*text, path.string(), mesh);
}

Result<MarkerSetFit> FitMarkerSet(const face::FaceMesh& mesh,
                                  const tracking::MarkerTemplate& marker_template,
                                  std::span<const LandmarkHint> hints,
                                  const MarkerSetFitOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  Skin skin;
  std::vector<const face::MeshPart*> parts;
  for (const std::string& name : options.skin_parts) {
    const face::MeshPart* part = mesh.FindPart(name);
    if (part == nullptr) return InvalidArgument("markerset fit: the mesh has no part " + name);
    parts.push_back(part);
  }
  auto on_skin = [&](uint32_t v) {
    return std::any_of(parts.begin(), parts.end(), [&](const face::MeshPart* p) { return p->Contains(v); });
  };
  for (uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    if (!on_skin(tri[0]) || !on_skin(tri[1]) || !on_skin(tri[2])) continue;
    const auto& p = mesh.rest_positions_mm;
    const Eigen::Vector3f n = (p[tri[1]] - p[tri[0]]).cross(p[tri[2]] - p[tri[0]]);
    if (!(n.norm() > 0.0f)) continue;
    skin.triangles.push_back(tri);
    skin.mesh_triangle.push_back(t);
    skin.normals.push_back(n.normalized());
  }
  if (skin.triangles.empty()) return InvalidArgument("markerset fit: the skin parts have no triangles");
  const SkinQuery query(mesh, std::move(skin), options.marker_offset_mm);

  std::vector<const tracking::TemplateMarker*> face_markers;
  std::vector<Eigen::Vector3d> points;
  for (const auto& m : marker_template.markers) {
    if (m.role == tracking::MarkerRole::kHead) continue;
    face_markers.push_back(&m);
    points.push_back(m.position_mm);
  }
  if (points.size() < 4) return InvalidArgument("markerset fit: the template has fewer than 4 face markers");

  std::vector<Eigen::Vector3d> hint_capture, hint_model;
  for (const LandmarkHint& h : hints) {
    const auto it = std::find_if(face_markers.begin(),
                                 face_markers.end(),
                                 [&](const tracking::TemplateMarker* m) { return m->label == h.label; });
    if (it == face_markers.end())
      return InvalidArgument("hints: " + h.label + " is not a face marker of the template");
    hint_capture.push_back((*it)->position_mm);
    hint_model.push_back(h.model_mm);
  }

  std::vector<Similarity> starts;
  if (hint_capture.size() >= 3) {
    const auto start = FitSimilarity(hint_capture, hint_model);
    if (!start) return InvalidArgument("hints: the hinted markers are collinear or coincident");
    starts.push_back(*start);
  } else {
    // The markers' principal axes: the least spread is the depth of the face. Try both ways of
    // facing and twelve turns about that axis, each scaled 1:1 and centred on the model's front.
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto& p : points) centre += p;
    centre /= double(points.size());
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (const auto& p : points) covariance += (p - centre) * (p - centre).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(covariance);
    const Eigen::Vector3d depth = pca.eigenvectors().col(0), widest = pca.eigenvectors().col(2);
    Eigen::Vector3d front = Eigen::Vector3d::Zero();
    float z_max = -std::numeric_limits<float>::infinity();
    const face::MeshPart* face_part = mesh.FindPart("face");
    const face::MeshPart& front_part = face_part != nullptr ? *face_part : *parts.front();
    for (uint32_t v = front_part.first_vertex; v < front_part.first_vertex + front_part.vertex_count; ++v) {
      z_max = std::max(z_max, mesh.rest_positions_mm[v].z());
    }
    int count = 0;
    for (uint32_t v = front_part.first_vertex; v < front_part.first_vertex + front_part.vertex_count; ++v) {
      if (mesh.rest_positions_mm[v].z() < z_max - 60.0f) continue;
      front += mesh.rest_positions_mm[v].cast<double>();
      ++count;
    }
    front /= double(std::max(1, count));
    for (const double facing : {1.0, -1.0}) {
      const Eigen::Vector3d forward = facing * depth;
      for (int turn = 0; turn < 12; ++turn) {
        const Eigen::Vector3d up = Eigen::AngleAxisd(turn * std::numbers::pi / 6.0, forward) * widest;
        Similarity s;
        s.rotation.row(0) = up.cross(forward).transpose();
        s.rotation.row(1) = up.transpose();
        s.rotation.row(2) = forward.transpose();
        s.translation = front - s.rotation * centre;
        starts.push_back(s);
      }
    }
  }
  Candidate best;
  MarkerSetFit fit;
  for (const Similarity& start : starts) {
    const Candidate c = Refine(query, points, hint_capture, hint_model, start, options);
    ++fit.candidates_tried;
    if (c.score < best.score) best = c;
  }
  if (!std::isfinite(best.score))
    return InvalidArgument("markerset fit: no alignment of the markers to the skin converged");

  fit.capture_to_model = best.transform;
  fit.marker_set.mesh = options.mesh_name;
  fit.marker_set.mesh_vertex_count = uint32_t(mesh.rest_positions_mm.size());
  double sum = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d q = best.transform.Apply(points[i]);
    const Placement place = query.Place(q);
    VirtualMarker vm;
    vm.label = face_markers[i]->label;
    vm.triangle = query.skin().mesh_triangle[place.on_skin.triangle];
    vm.barycentric = place.on_skin.barycentric;
    vm.offset_mm = options.marker_offset_mm;
    fit.marker_set.markers.push_back(std::move(vm));
    const double d = (place.target - q).norm();
    fit.distance_mm.push_back(d);
    sum += d * d;
    if (d > 8.0) fit.far_off.push_back(face_markers[i]->label);
  }
  fit.rms_mm = std::sqrt(sum / double(points.size()));
  return fit;
}

}  // namespace mimic::retarget
