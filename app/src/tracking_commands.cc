// `mimic clean` (offline cleaning, or the online tracker over a file), `mimic score` (a cleaned
// take against ground truth) and `mimic template` (a template from a labeled take).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "commands.h"
#include "mimic/capture/c3d_reader.h"
#include "mimic/capture/c3d_writer.h"
#include "mimic/tracking/cleaner.h"
#include "mimic/tracking/online_tracker.h"
#include "mimic/tracking/score.h"

namespace mimic::app {
namespace {

// Progress on stderr, a line per tenth of each stage.
tracking::CleanProgress ProgressPrinter(std::string command) {
  return [command, last_stage = std::string(), last_tenth = -1](std::string_view stage,
                                                                double fraction) mutable {
    const int tenth = int(std::floor(fraction * 10.0));
    if (stage == last_stage && tenth == last_tenth) return;
    last_stage = std::string(stage);
    last_tenth = tenth;
    std::cerr << command << ": " << stage << " " << tenth * 10 << " %\n";
  };
}

Status WriteTake(const std::string& path, const Session& session, const std::string& input) {
  std::error_code ec;
  if (std::filesystem::equivalent(path, input, ec))
    return InvalidArgument(path + ": is the input; write elsewhere");
  capture::C3dWriteOptions options;
  options.sync_each_flush = false;
  options.overwrite = true;
  return capture::WriteC3d(path, session, options);
}

}  // namespace

void AddCleanCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("clean", "Label, track and clean a raw take against a marker template");
  static std::string raw_path, template_path, out_path, head_out, stabilized_out, head_method = "lsq";
  static tracking::CleanOptions options;
  static bool online = false;
  cmd->add_option("raw", raw_path, "Raw C3D take (unlabeled trajectories)")->required();
  cmd->add_option("--template", template_path, "template.csv: label,x,y,z,role at the reference frame")
      ->required();
  cmd->add_option("--out", out_path, "Cleaned, labeled C3D to write")->required();
  cmd->add_option("--reference-frame", options.reference_frame, "Frame (0-based) the template describes")
      ->capture_default_str();
  cmd->add_option("--head-out", head_out, "Write the head track (head.csv: frame,tx,ty,tz,qw,qx,qy,qz)");
  cmd->add_option("--stabilized", stabilized_out, "Write the markers with head motion removed (C3D)");
  cmd->add_option("--smooth", options.smooth_frames, "Centred average over N frames; 0 turns it off")
      ->capture_default_str();
  cmd->add_option(
         "--max-gap", options.max_gap_frames, "Longest gap (frames) filled; longer ones stay invalid")
      ->capture_default_str();
  cmd->add_option("--merge-mm", options.merge_mm, "Points closer than this in a frame are one marker")
      ->capture_default_str();
  cmd->add_option(
         "--head-method", head_method, "Head tracking: lsq (every head marker) or triangle (the report's)")
      ->check(CLI::IsMember({"lsq", "triangle"}))
      ->capture_default_str();
  cmd->add_flag("--online", online, "Run the causal live tracker over the file instead, to score it offline");
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic clean", exit_code);
    auto marker_template = tracking::ReadTemplateCsv(template_path);
    if (!marker_template.ok()) return fail(marker_template.status());
    auto take = capture::ReadC3d(raw_path);
    if (!take.ok()) return fail(take.status());
    for (const auto& w : take->info.warnings) std::cerr << "mimic clean: warning: " << w << "\n";
    options.labeler.head_method =
        head_method == "triangle" ? tracking::HeadMethod::kTriangle : tracking::HeadMethod::kLeastSquares;
    Result<tracking::CleanResult> result = Status(InvalidArgument("not run"));
    if (online) {
      tracking::OnlineOptions online_options;
      online_options.merge_mm = options.merge_mm;
      online_options.labeler = options.labeler;
      result = tracking::TrackSessionOnline(
          take->session, *marker_template, online_options, ProgressPrinter("mimic clean"));
    } else {
      result =
          tracking::CleanSession(take->session, *marker_template, options, ProgressPrinter("mimic clean"));
    }
    if (!result.ok())
      return fail(Status(result.status().code(), raw_path + ": " + result.status().message()));
    if (Status s = WriteTake(out_path, result->cleaned, raw_path); !s.ok()) return fail(s);
    if (!stabilized_out.empty()) {
      if (Status s = WriteTake(stabilized_out, result->stabilized, raw_path); !s.ok()) return fail(s);
    }
    if (!head_out.empty()) {
      if (Status s = tracking::WriteHeadCsv(head_out, result->head); !s.ok()) return fail(s);
    }
    std::cout << result->summary.ToText() << "wrote " << out_path << ": " << result->cleaned.frame_count()
              << " frames, " << result->cleaned.marker_count() << " markers\n";
  });
}

void AddScoreCommand(CLI::App& cli, int* exit_code) {
  auto* cmd =
      cli.add_subcommand("score", "Score a cleaned take against ground truth (labels, gaps, head pose)");
  static std::string cleaned_path, truth_path, head_path, truth_head_path;
  static tracking::ScoreOptions options;
  cmd->add_option("cleaned", cleaned_path, "Cleaned C3D")->required();
  cmd->add_option("--truth", truth_path, "Ground-truth C3D (hidden samples have residual 0)")->required();
  cmd->add_option("--head", head_path, "Head track of the cleaned take (head.csv)");
  cmd->add_option("--truth-head", truth_head_path, "Ground-truth head track (head.csv)");
  cmd->add_option("--max-gap", options.max_gap_frames, "Gaps up to this long count as fillable")
      ->capture_default_str();
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic score", exit_code);
    auto cleaned = capture::ReadC3d(cleaned_path);
    if (!cleaned.ok()) return fail(cleaned.status());
    auto truth = capture::ReadC3d(truth_path);
    if (!truth.ok()) return fail(truth.status());
    std::optional<tracking::HeadTrack> head, truth_head;
    if (head_path.empty() != truth_head_path.empty()) {
      return fail(InvalidArgument("--head and --truth-head go together"));
    }
    if (!head_path.empty()) {
      auto h = tracking::ReadHeadCsv(head_path);
      if (!h.ok()) return fail(h.status());
      auto t = tracking::ReadHeadCsv(truth_head_path);
      if (!t.ok()) return fail(t.status());
      head = std::move(*h);
      truth_head = std::move(*t);
    }
    auto score = tracking::ScoreTake(cleaned->session,
                                     truth->session,
                                     options,
                                     head ? &*head : nullptr,
                                     truth_head ? &*truth_head : nullptr);
    if (!score.ok()) return fail(score.status());
    std::cout << score->ToText(options);
  });
}

void AddTemplateCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("template", "Write template.csv from a labeled take at one frame");
  static std::string take_path, out_path;
  static int64_t frame = 0;
  cmd->add_option("take", take_path, "Labeled C3D")->required();
  cmd->add_option("--frame", frame, "Frame (0-based) to take positions from")->capture_default_str();
  cmd->add_option("--out", out_path, "template.csv to write")->required();
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic template", exit_code);
    auto take = capture::ReadC3d(take_path);
    if (!take.ok()) return fail(take.status());
    auto made = tracking::MakeTemplateFromFrame(take->session, frame);
    if (!made.ok()) return fail(Status(made.status().code(), take_path + ": " + made.status().message()));
    if (Status s = tracking::WriteTemplateCsv(out_path, made->marker_template); !s.ok()) return fail(s);
    std::cout << "wrote " << out_path << ": " << made->marker_template.size() << " markers";
    if (!made->missing_labels.empty())
      std::cout << " (" << made->missing_labels.size() << " without data at frame " << frame << ", left out)";
    std::cout << "; roles are empty: the headband is found by its rigid motion\n";
  });
}

}  // namespace mimic::app
