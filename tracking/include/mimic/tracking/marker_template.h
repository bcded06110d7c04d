// The marker template: one row per physical marker with its position at the reference frame and
// its role. It names the labels a cleaned take carries and seeds labeling. On disk it is
// `template.csv` with the header `label,x,y,z,role` (mm; role `head`, `face` or empty).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/session.h"
#include "mimic/core/status.h"

namespace mimic::tracking {

enum class MarkerRole { kUnknown, kHead, kFace };

const char* MarkerRoleName(MarkerRole role);  // "head", "face" or ""

struct TemplateMarker {
  std::string label;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  MarkerRole role = MarkerRole::kUnknown;
};

struct MarkerTemplate {
  std::vector<TemplateMarker> markers;

  size_t size() const { return markers.size(); }
  std::vector<size_t> IndicesWithRole(MarkerRole role) const;
  std::vector<std::string> Labels() const;
};

// Errors name the source, the line and the column at fault; labels must be unique and non-empty.
Result<MarkerTemplate> ParseTemplateCsv(std::string_view text, std::string_view source_name);
Result<MarkerTemplate> ReadTemplateCsv(const std::filesystem::path& path);
Status WriteTemplateCsv(const std::filesystem::path& path, const MarkerTemplate& marker_template);

// The valid markers of a labeled take at `frame`, roles unknown: how a user makes a template from
// a take labeled elsewhere. Markers without data at that frame are left out and counted.
struct TemplateFromTake {
  MarkerTemplate marker_template;
  std::vector<std::string> missing_labels;
};
Result<TemplateFromTake> MakeTemplateFromFrame(const Session& session, int64_t frame);

}  // namespace mimic::tracking
