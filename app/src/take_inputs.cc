#include "take_inputs.h"

#include <CLI/CLI.hpp>
#include <iostream>

#include "commands.h"

namespace mimic::app {

void AddTakeOptions(CLI::App* cmd, TakeArgs* args) {
  cmd->add_option("take", args->take, "Cleaned, labeled C3D (mimic clean)")->required();
  cmd->add_option("--template",
                  args->template_path,
                  "template.csv of the take (roles: head markers give the head pose)")
      ->required();
  cmd->add_option(
      "--markerset", args->markerset, "Marker set (markerset.json); default: the shipped layout's");
}

Result<TakeInputs> LoadTakeInputs(const std::string& command, const TakeArgs& args) {
  auto face = LoadShippedFace();
  if (!face.ok()) return face.status();
  auto marker_template = tracking::ReadTemplateCsv(args.template_path);
  if (!marker_template.ok()) return marker_template.status();
  const std::filesystem::path set_path = args.markerset.empty()
                                             ? AssetDir() / "face" / "ict" / "markerset.json"
                                             : std::filesystem::path(args.markerset);
  auto marker_set = retarget::ReadMarkerSetJson(set_path, *face->mesh);
  if (!marker_set.ok()) return marker_set.status();
  auto take = capture::ReadC3d(args.take);
  if (!take.ok()) return take.status();
  for (const auto& w : take->info.warnings) std::cerr << command << ": warning: " << w << "\n";
  return TakeInputs{std::move(*face), std::move(*marker_template), std::move(*marker_set), std::move(*take)};
}

}  // namespace mimic::app
