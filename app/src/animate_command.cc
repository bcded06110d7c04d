// `mimic animate --keys KEYS.json --out DIR|FILE.mp4 [--fps 30]`: keyed muscles, procedural eyes
// and the tongue moving between viseme poses, rendered as PNG frames or an MP4 through ffmpeg.
#include <CLI/CLI.hpp>
#include <cmath>
#include <iostream>

#include "commands.h"
#include "face_render.h"
#include "mimic/face/animation.h"
#include "video_sink.h"

namespace mimic::app {

void AddAnimateCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("animate",
                                 "Render keyed muscle animation with procedural eyes to PNG frames or MP4");
  static std::string keys_path, out, view_name = "front", size = "640x480";
  static int fps = 30;
  static bool muscles = false;
  cmd->add_option("--keys", keys_path, "KEYS.json: muscle, bulge and tongue keys")->required();
  cmd->add_option("--out", out, "A folder for PNG frames, or FILE.mp4")->required();
  cmd->add_option("--fps", fps, "Frames per second")->check(CLI::Range(1, 120));
  cmd->add_option("--view", view_name, "front, side or three-quarter");
  cmd->add_option("--size", size, "Frame size WIDTHxHEIGHT (even numbers for MP4)");
  cmd->add_flag("--muscles", muscles, "Draw the muscles over the skin, the active ones in yellow");
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic animate", exit_code);
    auto inputs = PrepareFaceCommand(view_name, size);
    if (!inputs.ok()) return fail(inputs.status());
    if (std::filesystem::path(out).extension() == ".mp4" &&
        (inputs->width % 2 != 0 || inputs->height % 2 != 0)) {
      return fail(InvalidArgument("size " + size + ": MP4 (H.264, 4:2:0) needs an even width and height"));
    }
    const face::FaceRig& rig = *inputs->face.rig;
    auto keys = face::ReadKeyedAnimation(keys_path, rig);
    if (!keys.ok()) return fail(keys.status());
    auto renderer = FaceImageRenderer::Create(rig, inputs->view, inputs->width, inputs->height);
    if (!renderer.ok()) return fail(renderer.status());
    auto sink = VideoSink::Open(out, inputs->width, inputs->height, fps);
    if (!sink.ok()) return fail(sink.status());

    face::EyeMotion eyes(keys->eye_seed);
    face::TongueMotion tongue(rig.definition().tongue);
    const int frames = int(std::ceil(keys->duration_s * fps)) + 1;
    face::RigState state;
    size_t tongue_key = 0;
    const face::TonguePose rest_tongue;
    for (int frame = 0; frame < frames; ++frame) {
      const double t = double(frame) / fps;
      face::RigPose pose = rig.NeutralPose();
      keys->SampleMuscles(t, &pose);
      if (keys->procedural_eyes) {
        const auto eye = eyes.At(t);
        if (!keys->keyed_blinks()) pose.blink_l = pose.blink_r = eye.blink;
        pose.gaze_target_mm = face::EyeMotion::GazeTarget(eye);
      }
      while (tongue_key < keys->tongue.size() && keys->tongue[tongue_key].time_s <= t) ++tongue_key;
      const face::TonguePose& target =
          tongue_key == 0 ? rest_tongue
                          : rig.definition().tongue.visemes.at(keys->tongue[tongue_key - 1].viseme);
      pose.tongue = tongue.Step(target, frame == 0 ? 0.0f : 1.0f / float(fps));
      rig.Evaluate(pose, &state);
      std::vector<bool> highlighted;
      if (muscles) {
        for (const auto& a : pose.muscles) highlighted.push_back(a.contraction > 0.01f || a.bulge > 0.01f);
      }
      if (Status s = (*sink)->Write((*renderer)->Render(state, highlighted)); !s.ok()) return fail(s);
      if ((frame + 1) % fps == 0 || frame + 1 == frames) {
        std::cerr << "animate: frame " << (frame + 1) << "/" << frames << "\n";
      }
    }
    if (Status s = (*sink)->Close(); !s.ok()) return fail(s);
    std::cout << "wrote " << out << ": " << frames << " frames at " << fps << " fps\n";
  });
}

}  // namespace mimic::app
