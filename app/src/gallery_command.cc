// `mimic gallery --out DIR`: the neutral face and each muscle and the jaw activated alone (both
// sides where paired), muscles drawn over the skin with the active ones in yellow, and a contact
// sheet of them all: the counterpart of the report's Figures 2.3 and 2.4.
#include <CLI/CLI.hpp>
#include <iostream>

#include "commands.h"
#include "face_render.h"

namespace mimic::app {

void AddGalleryCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand(
      "gallery", "Render the neutral face and every muscle activated alone, with a contact sheet");
  static std::string out, view_name = "front", size = "480x480";
  static int columns = 5;
  cmd->add_option("--out", out, "Folder to write the PNGs to (created)")->required();
  cmd->add_option("--view", view_name, "front, side or three-quarter");
  cmd->add_option("--size", size, "Size of each image, WIDTHxHEIGHT");
  cmd->add_option("--columns", columns, "Images per row of the contact sheet")->check(CLI::Range(1, 20));
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic gallery", exit_code);
    auto inputs = PrepareFaceCommand(view_name, size);
    if (!inputs.ok()) return fail(inputs.status());
    const face::FaceRig& rig = *inputs->face.rig;
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) return fail(IoError(out + ": cannot create the folder: " + ec.message()));
    auto renderer = FaceImageRenderer::Create(rig, inputs->view, inputs->width, inputs->height);
    if (!renderer.ok()) return fail(renderer.status());

    // One entry per muscle, its two sides together: neutral, then the rig's order.
    std::vector<std::pair<std::string, std::vector<uint32_t>>> entries{{"neutral", {}}};
    for (uint32_t m = 0; m < rig.muscles().size(); ++m) {
      std::string name = rig.muscles()[m].name;
      if (rig.muscles()[m].side != face::MuscleSide::kCentre) name.resize(name.size() - 2);
      if (entries.back().first == name) {
        entries.back().second.push_back(m);
      } else {
        entries.push_back({name, {m}});
      }
    }
    std::vector<viewer::Image> tiles;
    face::RigState state;
    for (size_t i = 0; i < entries.size(); ++i) {
      const auto& [name, muscles] = entries[i];
      face::RigPose pose = rig.NeutralPose();
      std::vector<bool> highlighted(rig.muscles().size(), false);
      for (uint32_t m : muscles) {
        pose.muscles[m].contraction = 1.0f;
        highlighted[m] = true;
      }
      rig.Evaluate(pose, &state);
      const viewer::Image& image = (*renderer)->Render(state, highlighted);
      const auto path = std::filesystem::path(out) / (name + ".png");
      if (Status s = viewer::WritePng(path, image); !s.ok()) return fail(s);
      tiles.push_back(image);
      std::cerr << "gallery: " << (i + 1) << "/" << entries.size() << " " << path.string() << "\n";
    }
    auto sheet = viewer::ContactSheet(tiles, columns, {4, {24, 24, 28, 255}});
    if (!sheet.ok()) return fail(sheet.status());
    const auto sheet_path = std::filesystem::path(out) / "contact_sheet.png";
    if (Status s = viewer::WritePng(sheet_path, sheet.value()); !s.ok()) return fail(s);
    std::cout << "wrote " << entries.size() << " images and " << sheet_path.string() << "\n";
  });
}

}  // namespace mimic::app
