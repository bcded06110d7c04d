#include "mimic/tracking/marker_template.h"

#include <cstdio>
#include <fstream>
#include <sstream>
#include <unordered_set>

#include "mimic/core/text_file.h"

namespace mimic::tracking {

const char* MarkerRoleName(MarkerRole role) {
  switch (role) {
    case MarkerRole::kHead: return "head";
    case MarkerRole::kFace: return "face";
    case MarkerRole::kUnknown: break;
  }
  return "";
}

std::vector<size_t> MarkerTemplate::IndicesWithRole(MarkerRole role) const {
  std::vector<size_t> indices;
  for (size_t i = 0; i < markers.size(); ++i) {
    if (markers[i].role == role) indices.push_back(i);
  }
  return indices;
}

std::vector<std::string> MarkerTemplate::Labels() const {
  std::vector<std::string> labels;
  labels.reserve(markers.size());
  for (const TemplateMarker& m : markers) labels.push_back(m.label);
  return labels;
}

Result<MarkerTemplate> ParseTemplateCsv(std::string_view text, std::string_view source_name) {
  static constexpr std::string_view kColumns[] = {"label", "x", "y", "z", "role"};
  CsvLines lines(text, source_name);
  std::vector<std::string_view> fields;
  if (!lines.Next(&fields))
    return DataLoss(std::string(source_name) + ": empty, expected the header label,x,y,z,role");
  bool header_ok = fields.size() == 5;
  for (size_t c = 0; header_ok && c < 5; ++c) header_ok = fields[c] == kColumns[c];
  if (!header_ok) return lines.Error("the header must be label,x,y,z,role");

  MarkerTemplate result;
  std::unordered_set<std::string> seen;
  while (lines.Next(&fields)) {
    // A row may leave the role off entirely as well as empty.
    if (fields.size() != 5 && fields.size() != 4) {
      return lines.Error("expected 5 fields (label,x,y,z,role), found " + std::to_string(fields.size()));
    }
    TemplateMarker marker;
    marker.label = std::string(fields[0]);
    if (marker.label.empty()) return lines.FieldError(0, "label", "empty");
    if (!seen.insert(marker.label).second)
      return lines.FieldError(0, "label", "'" + marker.label + "' appears twice");
    for (int axis = 0; axis < 3; ++axis) {
      MIMIC_RETURN_IF_ERROR(
          lines.Number(fields[1 + axis], 1 + axis, kColumns[1 + axis], &marker.position_mm[axis]));
    }
    const std::string_view role = fields.size() == 5 ? fields[4] : std::string_view();
    if (role == "head") {
      marker.role = MarkerRole::kHead;
    } else if (role == "face") {
      marker.role = MarkerRole::kFace;
    } else if (!role.empty()) {
      return lines.FieldError(
          4, "role", "'" + std::string(role.substr(0, 40)) + "' is not head, face or empty");
    }
    result.markers.push_back(std::move(marker));
  }
  if (result.markers.empty()) return DataLoss(std::string(source_name) + ": no markers after the header");
  return result;
}

Result<MarkerTemplate> ReadTemplateCsv(const std::filesystem::path& path) {
  return ParseTextFile(path, &ParseTemplateCsv);
}

Status WriteTemplateCsv(const std::filesystem::path& path, const MarkerTemplate& marker_template) {
  std::string text = "label,x,y,z,role\n";
  char row[160];
  for (const TemplateMarker& m : marker_template.markers) {
    std::snprintf(
        row, sizeof row, ",%.4f,%.4f,%.4f,", m.position_mm.x(), m.position_mm.y(), m.position_mm.z());
    text += m.label + row + MarkerRoleName(m.role) + "\n";
  }
  return WriteTextFile(path, text);
}

Result<TemplateFromTake> MakeTemplateFromFrame(const Session& session, int64_t frame) {
  if (frame < 0 || frame >= session.frame_count()) {
    return InvalidArgument("reference frame " + std::to_string(frame) + " is outside the take's 0.." +
                           std::to_string(session.frame_count() - 1));
  }
  TemplateFromTake result;
  for (size_t i = 0; i < session.marker_count(); ++i) {
    const MarkerPoint& p = session.At(frame, i);
    if (!p.valid) {
      result.missing_labels.push_back(session.labels[i]);
      continue;
    }
    result.marker_template.markers.push_back({session.labels[i], p.position_mm, MarkerRole::kUnknown});
  }
  if (result.marker_template.markers.empty()) {
    return InvalidArgument("no marker has data at frame " + std::to_string(frame));
  }
  return result;
}

}  // namespace mimic::tracking
