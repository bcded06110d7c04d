#include "mimic/retarget/marker_set.h"

#include <Eigen/Geometry>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "mimic/core/json_text.h"
#include "mimic/core/text_file.h"

namespace mimic::retarget {
namespace {

using nlohmann::json;

// Reads one marker object; a message naming `where` and the field on failure.
Status ReadMarker(const json& item, const std::string& where, size_t triangle_count, VirtualMarker* marker) {
  auto fail = [&](const std::string& field, const std::string& what) {
    return DataLoss(where + "." + field + ": " + what);
  };
  if (!item.is_object()) return DataLoss(where + ": must be an object");
  const auto label = item.find("label");
  if (label == item.end() || !label->is_string() || label->get_ref<const std::string&>().empty()) {
    return fail("label", "must be a non-empty string");
  }
  marker->label = label->get<std::string>();
  const auto triangle = item.find("triangle");
  if (triangle == item.end() || !triangle->is_number_integer()) return fail("triangle", "must be an integer");
  const auto t = triangle->get<int64_t>();
  if (t < 0 || uint64_t(t) >= triangle_count) {
    return fail(
        "triangle",
        std::to_string(t) + " is not below the mesh's " + std::to_string(triangle_count) + " triangles");
  }
  marker->triangle = uint32_t(t);
  const auto bc = item.find("barycentric");
  if (bc == item.end() || !bc->is_array() || bc->size() != 3) {
    return fail("barycentric", "must be an array of three numbers");
  }
  double sum = 0.0;
  for (int k = 0; k < 3; ++k) {
    const json& v = (*bc)[size_t(k)];
    if (!v.is_number()) return fail("barycentric", "must be an array of three numbers");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < -0.001 || x > 1.001)
      return fail("barycentric", "each must lie within [0, 1]");
    marker->barycentric[k] = float(x);
    sum += x;
  }
  if (std::abs(sum - 1.0) > 0.001) return fail("barycentric", "must sum to 1");
  marker->barycentric = marker->barycentric.cwiseMax(0.0f);
  marker->barycentric /= marker->barycentric.sum();
  marker->offset_mm = 0.0f;
  if (const auto offset = item.find("offset_mm"); offset != item.end()) {
    if (!offset->is_number() || !std::isfinite(offset->get<double>()) ||
        std::abs(offset->get<double>()) > 50.0) {
      return fail("offset_mm", "must be a number of millimetres within +-50");
    }
    marker->offset_mm = float(offset->get<double>());
  }
  return Status::Ok();
}

}  // namespace

const VirtualMarker* MarkerSet::Find(std::string_view label) const {
  for (const VirtualMarker& m : markers) {
    if (m.label == label) return &m;
  }
  return nullptr;
}

Result<MarkerSet> ParseMarkerSetJson(std::string_view text, std::string_view source, size_t triangle_count) {
  const std::string where(source);
  auto parsed = ParseJsonText(text, source, StatusCode::kDataLoss);
  if (!parsed.ok()) return parsed.status();
  json doc = std::move(*parsed);
  if (!doc.is_object()) return DataLoss(where + ": must be a JSON object");
  const auto format = doc.find("format");
  if (format == doc.end() || *format != "mimic-markerset") {
    return DataLoss(where + ".format: must be \"mimic-markerset\"");
  }
  MarkerSet set;
  if (const auto mesh = doc.find("mesh"); mesh != doc.end()) {
    if (!mesh->is_string()) return DataLoss(where + ".mesh: must be a string");
    set.mesh = mesh->get<std::string>();
  }
  const auto count = doc.find("mesh_vertex_count");
  if (count == doc.end() || !count->is_number_unsigned() || count->get<uint64_t>() > UINT32_MAX) {
    return DataLoss(where + ".mesh_vertex_count: must be a non-negative integer");
  }
  set.mesh_vertex_count = uint32_t(count->get<uint64_t>());
  const auto markers = doc.find("markers");
  if (markers == doc.end() || !markers->is_array() || markers->empty()) {
    return DataLoss(where + ".markers: must be a non-empty array");
  }
  std::set<std::string> seen;
  for (size_t i = 0; i < markers->size(); ++i) {
    const std::string item_where = where + ".markers[" + std::to_string(i) + "]";
    VirtualMarker marker;
    MIMIC_RETURN_IF_ERROR(ReadMarker((*markers)[i], item_where, triangle_count, &marker));
    if (!seen.insert(marker.label).second) {
      return DataLoss(item_where + ".label: \"" + marker.label + "\" appears twice");
    }
    set.markers.push_back(std::move(marker));
  }
  return set;
}

Result<MarkerSet> ReadMarkerSetJson(const std::filesystem::path& path, const face::FaceMesh& mesh) {
  Result<std::string> text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  auto set = ParseMarkerSetJson(*text, path.string(), mesh.triangles.size());
  if (!set.ok()) return set.status();
  if (set->mesh_vertex_count != mesh.rest_positions_mm.size()) {
    return InvalidArgument(path.string() + ": made for a mesh of " + std::to_string(set->mesh_vertex_count) +
                           " vertices, the rig's has " + std::to_string(mesh.rest_positions_mm.size()));
  }
  return set;
}

Status WriteMarkerSetJson(const std::filesystem::path& path, const MarkerSet& marker_set) {
  std::ostringstream out;
  out << "{\n  \"format\": \"mimic-markerset\",\n  \"mesh\": " << json(marker_set.mesh).dump()
      << ",\n  \"mesh_vertex_count\": " << marker_set.mesh_vertex_count << ",\n  \"markers\": [\n";
  out.precision(7);
  for (size_t i = 0; i < marker_set.markers.size(); ++i) {
    const VirtualMarker& m = marker_set.markers[i];
    out << "    {\"label\": " << json(m.label).dump() << ", \"triangle\": " << m.triangle
        << ", \"barycentric\": [" << m.barycentric[0] << ", " << m.barycentric[1] << ", " << m.barycentric[2]
        << "], \"offset_mm\": " << m.offset_mm << "}" << (i + 1 < marker_set.markers.size() ? "," : "")
        << "\n";
  }
  out << "  ]\n}\n";
  return WriteTextFile(path, out.str());
}

VirtualMarkerEvaluator::VirtualMarkerEvaluator(const face::FaceMesh& mesh,
                                               std::span<const VirtualMarker> markers)
    : markers_(markers.begin(), markers.end()) {
  std::vector<std::vector<uint32_t>> rings(mesh.rest_positions_mm.size());
  std::set<uint32_t> needed;
  for (const VirtualMarker& m : markers_) {
    const auto& tri = mesh.triangles[m.triangle];
    corners_.push_back(tri);
    needed.insert(tri.begin(), tri.end());
  }
  for (uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    for (uint32_t v : mesh.triangles[t]) {
      if (needed.count(v)) rings[v].push_back(t);
    }
  }
  for (const auto& tri : corners_) {
    for (uint32_t v : tri) {
      std::vector<std::array<uint32_t, 3>> ring;
      for (uint32_t t : rings[v]) ring.push_back(mesh.triangles[t]);
      corner_rings_.push_back(std::move(ring));
    }
  }
}

void VirtualMarkerEvaluator::Evaluate(std::span<const Eigen::Vector3f> positions,
                                      std::span<Eigen::Vector3f> out) const {
  for (size_t m = 0; m < markers_.size(); ++m) {
    Eigen::Vector3f point = Eigen::Vector3f::Zero(), normal = Eigen::Vector3f::Zero();
    for (int k = 0; k < 3; ++k) {
      const float w = markers_[m].barycentric[k];
      point += w * positions[corners_[m][size_t(k)]];
      Eigen::Vector3f vertex_normal = Eigen::Vector3f::Zero();
      for (const auto& tri : corner_rings_[3 * m + size_t(k)]) {
        vertex_normal += (positions[tri[1]] - positions[tri[0]]).cross(positions[tri[2]] - positions[tri[0]]);
      }
      const float length = vertex_normal.norm();
      if (length > 0.0f) normal += w * vertex_normal / length;
    }
    const float length = normal.norm();
    out[m] = length > 0.0f ? point + markers_[m].offset_mm * normal / length : point;
  }
}

}  // namespace mimic::retarget
