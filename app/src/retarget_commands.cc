// `mimic retarget` (a cleaned take onto the face: morph, per-frame drive, outputs) and
// `mimic markerset fit|layout` (the correspondence of marker labels to points on the face).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.h"
#include "displacement_report.h"
#include "face_render.h"
#include "mimic/app/simulation.h"
#include "mimic/capture/c3d_reader.h"
#include "mimic/capture/c3d_writer.h"
#include "mimic/core/text_file.h"
#include "mimic/retarget/evaluation.h"
#include "mimic/retarget/marker_set_fit.h"
#include "mimic/retarget/retarget_take.h"
#include "mimic/retarget/retargeter.h"
#include "retarget_render.h"
#include "take_inputs.h"
#include "video_sink.h"

namespace mimic::app {
namespace {

std::vector<std::string> SplitLabels(const std::string& text) {
  std::vector<std::string> labels;
  std::stringstream in(text);
  for (std::string label; std::getline(in, label, ',');) {
    if (!label.empty()) labels.push_back(label);
  }
  return labels;
}

}  // namespace

void AddRetargetCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("retarget",
                                 "Drive the face from a cleaned take: morph to the actor, then every frame");
  static TakeArgs take_args;
  static std::string out_dir, holdout, markers_out, video, obj_dir;
  static retarget::RetargetOptions options;
  static bool no_morph = false, no_skin_fit = false;
  static int video_fps = 30;
  static double holdout_share = 0.0;
  static std::string video_size = "1280x480";
  AddTakeOptions(cmd, &take_args);
  cmd->add_option("--out", out_dir, "Folder for summary.txt, stats.json, frames.csv and figure.png")
      ->required();
  cmd->add_option("--holdout", holdout, "Labels kept from driving the face, to measure it: L1,L2,...");
  cmd->add_option(
         "--holdout-share", holdout_share, "Or hold out this share of the face markers, spread over the face")
      ->check(CLI::Range(0.0, 0.5));
  cmd->add_option(
      "--markers-out", markers_out, "C3D of every label's virtual marker on the driven skin (capture frame)");
  cmd->add_option(
      "--video", video, "MP4 (or a folder of PNG frames): front and side views, captured markers over");
  cmd->add_option("--video-fps", video_fps, "Frame rate of the video; frames are taken at this rate")
      ->capture_default_str();
  cmd->add_option("--video-size", video_size, "Size of the video, both views side by side")
      ->capture_default_str();
  cmd->add_option(
      "--obj-dir", obj_dir, "Folder for the head per frame as OBJ (frame_00000.obj, capture frame, mm)");
  cmd->add_flag("--no-morph", no_morph, "Drive the model as it is, without morphing it to the actor");
  cmd->add_flag(
      "--no-skin-fit", no_skin_fit, "Muscles follow the marker mesh alone (the report's projection)");
  cmd->add_option(
         "--fade-mm", options.fade_mm, "Unprojected parts stop following the markers at this distance")
      ->capture_default_str();
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic retarget", exit_code);
    auto inputs = LoadTakeInputs("mimic retarget", take_args);
    if (!inputs.ok()) return fail(inputs.status());
    const ShippedFace& face = inputs->face;
    const tracking::MarkerTemplate& marker_template = inputs->marker_template;
    const retarget::MarkerSet& marker_set = inputs->marker_set;
    const capture::C3dTake& take = inputs->take;
    options.holdout = SplitLabels(holdout);
    if (holdout_share > 0.0) {
      if (!options.holdout.empty())
        return fail(InvalidArgument("--holdout and --holdout-share exclude each other"));
      options.holdout = retarget::SpreadHoldout(marker_template, marker_set, holdout_share);
    }
    options.morph = !no_morph;
    options.fit_skin_to_markers = !no_skin_fit;
    auto created = retarget::Retargeter::Create(*face.rig, marker_set, marker_template, options);
    if (!created.ok()) return fail(created.status());
    retarget::Retargeter& retargeter = **created;
    std::cout << retargeter.setup().ToText();

    std::error_code ec;
    std::filesystem::create_directories(out_dir, ec);
    if (ec) return fail(IoError(out_dir + ": cannot create: " + ec.message()));
    if (!obj_dir.empty()) {
      std::filesystem::create_directories(obj_dir, ec);
      if (ec) return fail(IoError(obj_dir + ": cannot create: " + ec.message()));
    }

    const auto& markers = retargeter.marker_template().markers;
    retarget::DisplacementScorer held_out(retargeter, options.holdout);
    retarget::DisplacementScorer driving(retargeter, retargeter.setup().driving);
    retarget::DisplacementScorer lids(retargeter, retargeter.setup().lid);
    Session driven_take;
    if (!markers_out.empty()) {
      driven_take.point_rate_hz = take.session.point_rate_hz;
      driven_take.first_frame_number = take.session.first_frame_number;
      driven_take.labels = retargeter.marker_template().Labels();
      for (const auto& m : markers) driven_take.descriptions.push_back(tracking::MarkerRoleName(m.role));
      driven_take.ResizeFrames(take.session.frame_count());
    }
    std::unique_ptr<RetargetVideoRenderer> video_renderer;
    std::unique_ptr<VideoSink> video_sink;
    const double rate = take.session.point_rate_hz > 0.0 ? take.session.point_rate_hz : 120.0;
    if (!video.empty()) {
      auto size = ParseImageSize(video_size);
      if (!size.ok()) return fail(size.status());
      if (size->first % 2 != 0)
        return fail(InvalidArgument("--video-size: the width must be even (two views side by side)"));
      if (video_fps < 1 || video_fps > 240)
        return fail(InvalidArgument("--video-fps must lie within 1..240"));
      auto renderer = RetargetVideoRenderer::Create(retargeter, size->first, size->second);
      if (!renderer.ok()) return fail(renderer.status());
      video_renderer = std::move(*renderer);
      auto sink = VideoSink::Open(video, size->first, size->second, video_fps);
      if (!sink.ok()) return fail(sink.status());
      video_sink = std::move(*sink);
    }
    std::vector<Eigen::Vector3f> captured_model(markers.size());
    std::vector<Eigen::Vector3f> world(retargeter.mesh().rest_positions_mm.size());
    // The frame the figure shows: where the face is furthest from its neutral.
    double figure_motion = -1.0;
    retarget::DrivenFrame figure_frame;
    std::vector<Eigen::Vector3f> figure_captured;
    std::ostringstream frames_csv;
    frames_csv << "frame,jaw_deg,blink_l,blink_r,held,head_held,filled,degenerate_triangles\n";
    int64_t next_video_frame = 0;
    auto sink = [&](int64_t f,
                    std::span<const Eigen::Vector3d> captured,
                    std::span<const uint8_t> valid,
                    const retarget::DrivenFrame& driven) -> Status {
      held_out.Add(captured, valid, driven);
      driving.Add(captured, valid, driven);
      lids.Add(captured, valid, driven);
      CapturedToModel(retargeter, driven, captured, valid, &captured_model);
      double motion = 0.0;
      for (size_t i = 0; i < markers.size(); ++i) {
        if (markers[i].role != tracking::MarkerRole::kHead && captured_model[i].allFinite()) {
          motion += (captured_model[i] - retargeter.neutral_markers_mm()[i]).norm();
        }
      }
      if (motion > figure_motion) {
        figure_motion = motion;
        figure_frame = driven;
        figure_captured = captured_model;
      }
      frames_csv << (take.session.first_frame_number + f) << ',' << driven.jaw_opening_deg << ','
                 << driven.blink_l << ',' << driven.blink_r << ',' << int(driven.held) << ','
                 << int(driven.head_held) << ',' << driven.filled_markers << ','
                 << driven.degenerate_triangles << '\n';
      if (!markers_out.empty()) {
        for (size_t i = 0; i < markers.size(); ++i) {
          const Eigen::Vector3d p = markers[i].role == tracking::MarkerRole::kHead
                                        ? driven.head.Apply(markers[i].position_mm)
                                        : driven.virtual_markers_capture_mm[i];
          if (p.allFinite()) driven_take.At(f, i) = MarkerPoint::Measured(p);
        }
      }
      if (!obj_dir.empty()) {
        const auto& positions = driven.state.positions_mm;
        for (size_t v = 0; v < positions.size(); ++v)
          world[v] = retargeter.ToCapture(positions[v], driven.head).cast<float>();
        char name[32];
        std::snprintf(name, sizeof(name), "frame_%05lld.obj", static_cast<long long>(f));
        MIMIC_RETURN_IF_ERROR(
            face::WriteFaceObj(std::filesystem::path(obj_dir) / name, retargeter.mesh(), world));
      }
      if (video_sink && double(f) * double(video_fps) >= double(next_video_frame) * rate) {
        ++next_video_frame;
        MIMIC_RETURN_IF_ERROR(video_sink->Write(video_renderer->Render(driven, captured_model)));
      }
      return Status::Ok();
    };
    auto progress = [](int64_t done, int64_t total) {
      if (done % 1200 == 0 || done == total)
        std::cerr << "mimic retarget: " << done << " / " << total << " frames\n";
    };
    auto counts = retarget::RetargetTake(take.session, retargeter, sink, progress);
    if (!counts.ok())
      return fail(Status(counts.status().code(), take_args.take + ": " + counts.status().message()));
    if (video_sink) {
      if (Status s = video_sink->Close(); !s.ok()) return fail(s);
    }
    if (!markers_out.empty()) {
      capture::C3dWriteOptions write;
      write.sync_each_flush = false;
      write.overwrite = true;
      if (Status s = capture::WriteC3d(markers_out, driven_take, write); !s.ok()) return fail(s);
    }

    std::ostringstream summary;
    summary << retargeter.setup().ToText() << counts->ToText();
    summary << "driving markers, driven skin vs captured motion: " << ErrorsText(driving.Errors()) << "\n";
    if (!options.holdout.empty()) summary << "held-out markers: " << ErrorsText(held_out.Errors()) << "\n";
    if (!retargeter.setup().lid.empty()) summary << "lid markers: " << ErrorsText(lids.Errors()) << "\n";
    std::cout << counts->ToText();
    std::cout << "driving markers: " << ErrorsText(driving.Errors()) << "\n";
    if (!options.holdout.empty()) std::cout << "held-out markers: " << ErrorsText(held_out.Errors()) << "\n";
    const retarget::RetargetSetup& setup = retargeter.setup();
    const nlohmann::json stats = {{"frames", counts->frames},
                                  {"held_frames", counts->held_frames},
                                  {"head_held_frames", counts->head_held_frames},
                                  {"filled_samples", counts->filled_samples},
                                  {"degenerate_triangle_samples", counts->degenerate_triangle_samples},
                                  {"scale", setup.face_to_capture.scale},
                                  {"alignment_rms_mm", setup.alignment_rms_mm},
                                  {"morph_rms_mm", setup.morph_rms_mm},
                                  {"marker_triangles", setup.marker_mesh.triangles.size()},
                                  {"driving", setup.driving},
                                  {"held_out", setup.held_out},
                                  {"lid", setup.lid},
                                  {"jaw", setup.jaw},
                                  {"driving_errors", ErrorsJson(driving.Errors())},
                                  {"held_out_errors", ErrorsJson(held_out.Errors())},
                                  {"lid_errors", ErrorsJson(lids.Errors())}};
    const std::filesystem::path dir(out_dir);
    for (const auto& [name, text] : {std::pair<std::string, std::string>{"summary.txt", summary.str()},
                                     {"stats.json", stats.dump(2) + "\n"},
                                     {"frames.csv", frames_csv.str()}}) {
      if (Status s = WriteTextFile(dir / name, text); !s.ok()) return fail(s);
    }
    if (figure_motion >= 0.0) {
      auto figure = RenderRetargetFigure(retargeter, figure_frame, figure_captured, 400);
      if (!figure.ok()) {
        std::cerr << "mimic retarget: no figure.png: " << figure.status().ToString() << "\n";
      } else if (Status s = viewer::WritePng(dir / "figure.png", *figure); !s.ok()) {
        return fail(s);
      }
    }
    std::cout << "wrote " << out_dir << (markers_out.empty() ? "" : ", " + markers_out)
              << (video.empty() ? "" : ", " + video) << (obj_dir.empty() ? "" : ", " + obj_dir) << "\n";
  });
}

void AddMarkerSetCommand(CLI::App& cli, int* exit_code) {
  auto* cmd =
      cli.add_subcommand("markerset", "Make a marker set: which point of the face each marker label is");
  cmd->require_subcommand(1);
  auto* fit = cmd->add_subcommand("fit", "Fit a marker set to an actor's neutral markers (template.csv)");
  static std::string template_path, out_path, hints_path;
  static retarget::MarkerSetFitOptions options;
  fit->add_option("--template", template_path, "template.csv: the actor's neutral markers")->required();
  fit->add_option("--out", out_path, "markerset.json to write")->required();
  fit->add_option("--hints", hints_path, "hints.csv: label,x,y,z (model frame, mm) or label,vertex");
  fit->add_option("--marker-offset-mm", options.marker_offset_mm, "Marker centre over the skin")
      ->capture_default_str();
  fit->callback([exit_code] {
    const auto fail = FailureReporter("mimic markerset fit", exit_code);
    auto face = LoadShippedFace();
    if (!face.ok()) return fail(face.status());
    auto marker_template = tracking::ReadTemplateCsv(template_path);
    if (!marker_template.ok()) return fail(marker_template.status());
    std::vector<retarget::LandmarkHint> hints;
    if (!hints_path.empty()) {
      auto read = retarget::ReadHintsCsv(hints_path, *face->mesh);
      if (!read.ok()) return fail(read.status());
      hints = std::move(*read);
    }
    options.mesh_name = face->rig->definition().mesh;
    auto result = retarget::FitMarkerSet(*face->mesh, *marker_template, hints, options);
    if (!result.ok()) return fail(result.status());
    if (Status s = retarget::WriteMarkerSetJson(out_path, result->marker_set); !s.ok()) return fail(s);
    std::cout << "fitted " << result->marker_set.markers.size() << " markers (" << result->candidates_tried
              << " starting alignments), scale " << result->capture_to_model.scale << ", rms "
              << result->rms_mm << " mm off the skin\n";
    if (!result->far_off.empty()) {
      std::cout << "more than 8 mm off the skin (check where they sit):";
      for (const auto& label : result->far_off) std::cout << " " << label;
      std::cout << "\n";
    }
    std::cout << "wrote " << out_path << "\n";
  });
  auto* layout = cmd->add_subcommand("layout", "The marker set of a simulator layout (markers.csv)");
  static std::string layout_path, layout_out;
  layout->add_option("--layout", layout_path, "markers.csv: label,vertex,offset_mm,role")->required();
  layout->add_option("--out", layout_out, "markerset.json to write")->required();
  layout->callback([exit_code] {
    const auto fail = FailureReporter("mimic markerset layout", exit_code);
    auto face = LoadShippedFace();
    if (!face.ok()) return fail(face.status());
    auto read = ReadMarkerLayoutCsv(layout_path, face->mesh->rest_positions_mm.size());
    if (!read.ok()) return fail(read.status());
    const retarget::MarkerSet set = MarkerSetFromLayout(*face->mesh, face->rig->definition().mesh, *read);
    if (Status s = retarget::WriteMarkerSetJson(layout_out, set); !s.ok()) return fail(s);
    std::cout << "wrote " << layout_out << ": " << set.markers.size() << " markers\n";
  });
}

}  // namespace mimic::app
