// `mimic pose --set zygomatic_major_l=1,jaw=0.4 --view front --out face.png`: one still of the rig.
#include <CLI/CLI.hpp>
#include <iostream>
#include <sstream>

#include "commands.h"
#include "face_render.h"

namespace mimic::app {
namespace {

Result<Eigen::Vector3f> ParsePoint(const std::string& text) {
  std::stringstream in(text);
  Eigen::Vector3f p;
  char c1 = 0, c2 = 0;
  if (in >> p.x() >> c1 >> p.y() >> c2 >> p.z() && c1 == ',' && c2 == ',' && (in >> std::ws).eof() &&
      p.allFinite()) {
    return p;
  }
  return InvalidArgument("gaze '" + text + "': expected X,Y,Z in millimetres in the face frame");
}

}  // namespace

void AddPoseCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("pose", "Render the face rig in one pose to a PNG");
  static std::string set, bulge, view_name = "front", size = "1280x720", out, gaze, viseme;
  static float blink = 0.0f;
  static bool muscles = false;
  cmd->add_option("--set", set, "Muscle contractions, e.g. zygomatic_major_l=1,jaw=0.4 (no side: both)");
  cmd->add_option("--bulge", bulge, "Muscle bulges, same form as --set");
  cmd->add_option("--blink", blink, "Both eyelids, 0 open to 1 closed")->check(CLI::Range(0.0f, 1.0f));
  cmd->add_option("--gaze", gaze, "Point the eyes look at, X,Y,Z mm (face frame: +X the subject's left)");
  cmd->add_option("--viseme", viseme, "Tongue pose of a viseme (A, D-T, L-N, Th, ...)");
  cmd->add_option("--view", view_name, "front, side or three-quarter");
  cmd->add_option("--size", size, "Image size WIDTHxHEIGHT");
  cmd->add_flag("--muscles", muscles, "Draw the muscles over the skin, the activated ones in yellow");
  cmd->add_option("--out", out, "PNG to write")->required();
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic pose", exit_code);
    auto inputs = PrepareFaceCommand(view_name, size);
    if (!inputs.ok()) return fail(inputs.status());
    const face::FaceRig& rig = *inputs->face.rig;
    face::RigPose pose = rig.NeutralPose();
    if (Status s = ApplyMuscleSettings(set, rig, false, &pose); !s.ok()) return fail(s);
    if (Status s = ApplyMuscleSettings(bulge, rig, true, &pose); !s.ok()) return fail(s);
    pose.blink_l = pose.blink_r = blink;
    if (!gaze.empty()) {
      auto target = ParsePoint(gaze);
      if (!target.ok()) return fail(target.status());
      pose.gaze_target_mm = target.value();
    }
    if (!viseme.empty()) {
      const auto& visemes = rig.definition().tongue.visemes;
      auto it = visemes.find(viseme);
      if (it == visemes.end())
        return fail(InvalidArgument("the rig has no tongue pose for viseme '" + viseme + "'"));
      pose.tongue = it->second;
    }
    if (Status s = rig.Validate(pose); !s.ok()) return fail(s);
    face::RigState state;
    rig.Evaluate(pose, &state);
    auto renderer = FaceImageRenderer::Create(rig, inputs->view, inputs->width, inputs->height);
    if (!renderer.ok()) return fail(renderer.status());
    std::vector<bool> highlighted;
    if (muscles) {
      for (const auto& a : pose.muscles) highlighted.push_back(a.contraction > 0.0f || a.bulge > 0.0f);
    }
    if (Status s = viewer::WritePng(out, (*renderer)->Render(state, highlighted)); !s.ok()) return fail(s);
    std::cout << "wrote " << out << "\n";
  });
}

}  // namespace mimic::app
