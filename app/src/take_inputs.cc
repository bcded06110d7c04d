#include "take_inputs.h"

#include <iostream>

#include "commands.h"

namespace mimic::app {

Result<TakeInputs> LoadTakeInputs(const std::string& command,
                                  const std::string& take_path,
                                  const std::string& template_path,
                                  const std::string& markerset_path) {
  auto face = LoadShippedFace();
  if (!face.ok()) return face.status();
  auto marker_template = tracking::ReadTemplateCsv(template_path);
  if (!marker_template.ok()) return marker_template.status();
  const std::filesystem::path set_path = markerset_path.empty()
                                             ? AssetDir() / "face" / "ict" / "markerset.json"
                                             : std::filesystem::path(markerset_path);
  auto marker_set = retarget::ReadMarkerSetJson(set_path, *face->mesh);
  if (!marker_set.ok()) return marker_set.status();
  auto take = capture::ReadC3d(take_path);
  if (!take.ok()) return take.status();
  for (const auto& w : take->info.warnings) std::cerr << command << ": warning: " << w << "\n";
  return TakeInputs{std::move(*face), std::move(*marker_template), std::move(*marker_set), std::move(*take)};
}

}  // namespace mimic::app
