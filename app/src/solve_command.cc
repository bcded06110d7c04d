// `mimic solve CLEAN.c3d --template T.csv --out KEYS.json`: the muscle activations behind a cleaned
// take, frame by frame, as keys `mimic animate --keys` plays; with the fit of the re-animated face
// against the captured markers next to the direct geometric retarget's.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "displacement_report.h"
#include "mimic/face/animation.h"
#include "mimic/retarget/activation_solver.h"
#include "mimic/retarget/blendshape_mapping.h"
#include "mimic/retarget/retarget_take.h"
#include "take_inputs.h"

namespace mimic::app {
namespace {

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  const size_t k = std::min(values.size() - 1, size_t(q * double(values.size())));
  std::nth_element(values.begin(), values.begin() + long(k), values.end());
  return values[k];
}

}  // namespace

void AddSolveCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("solve", "Solve a cleaned take's muscle activations into editable keys");
  static TakeArgs take_args;
  static std::string out_path, report_path, blendshapes_path, mapping_path;
  static float key_tolerance = 0.005f;
  static bool no_morph = false, no_bulges = false;
  static retarget::ActivationSolveOptions options;
  AddTakeOptions(cmd, &take_args);
  cmd->add_option("--out", out_path, "KEYS.json for mimic animate --keys")->required();
  cmd->add_option("--report", report_path, "The fit and the solve's figures as JSON");
  cmd->add_option("--blendshapes-out", blendshapes_path, "ARKit and VRM blendshape weights per frame, CSV");
  cmd->add_option(
      "--mapping", mapping_path, "Blendshape mapping; default: the shipped face/arkit-mapping.json");
  cmd->add_option("--key-tolerance", key_tolerance, "Largest activation error the key reduction allows")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.2));
  cmd->add_option("--smoothness", options.smoothness_mm2, "Pull towards the previous frame (mm^2 per unit^2)")
      ->capture_default_str();
  cmd->add_option("--ridge", options.ridge_mm2, "Pull towards rest (mm^2 per unit^2)")->capture_default_str();
  cmd->add_flag("--no-morph", no_morph, "Solve on the model as it is, without morphing it to the actor");
  cmd->add_flag("--no-bulges", no_bulges, "Solve contractions, the jaw and blinks only");
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic solve", exit_code);
    auto inputs = LoadTakeInputs("mimic solve", take_args);
    if (!inputs.ok()) return fail(inputs.status());
    const Session& take = inputs->take.session;
    if (take.frame_count() == 0) return fail(InvalidArgument(take_args.take + ": the take has no frames"));
    retarget::RetargetOptions retarget_options;
    retarget_options.morph = !no_morph;
    auto created = retarget::Retargeter::Create(
        *inputs->face.rig, inputs->marker_set, inputs->marker_template, retarget_options);
    if (!created.ok()) return fail(created.status());
    retarget::Retargeter& retargeter = **created;
    options.bulges = !no_bulges;
    auto solver_or = retarget::ActivationSolver::Create(retargeter, options);
    if (!solver_or.ok()) return fail(solver_or.status());
    retarget::ActivationSolver& solver = **solver_or;
    const auto& parameters = solver.parameters();
    auto mapping =
        retarget::BlendshapeMapping::Read(mapping_path.empty() ? AssetDir() / "face" / "arkit-mapping.json"
                                                               : std::filesystem::path(mapping_path),
                                          parameters);
    if (!mapping.ok()) return fail(mapping.status());
    std::ofstream blendshapes;
    if (!blendshapes_path.empty()) {
      blendshapes.open(blendshapes_path, std::ios::binary);
      if (!blendshapes) return fail(IoError(blendshapes_path + ": cannot create"));
      blendshapes << "frame,time_s";
      for (const auto& name : mapping->names()) blendshapes << ',' << name;
      blendshapes << '\n';
    }

    const double rate = take.point_rate_hz > 0.0 ? take.point_rate_hz : 120.0;
    std::vector<std::vector<face::Key>> dense(parameters.size());
    std::vector<double> solve_us, fit_rms;
    std::vector<float> weights(mapping->names().size());
    int64_t iterations = 0, max_iterations = 0, held = 0;
    retarget::DisplacementScorer direct(retargeter, retargeter.setup().driving);
    retarget::StabilizedFrame stabilized;
    retarget::ActivationFrame solved;
    auto solve = [&](int64_t f,
                     std::span<const Eigen::Vector3d> captured,
                     std::span<const uint8_t> valid,
                     const retarget::DrivenFrame& driven) -> Status {
      direct.Add(captured, valid, driven);
      retargeter.Stabilize(captured, valid, &stabilized);
      const auto start = std::chrono::steady_clock::now();
      solver.Solve(stabilized, &solved);
      solve_us.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
      fit_rms.push_back(solved.rms_mm);
      iterations += solved.iterations;
      max_iterations = std::max<int64_t>(max_iterations, solved.iterations);
      held += solved.held ? 1 : 0;
      const double t = double(f) / rate;
      for (size_t k = 0; k < parameters.size(); ++k) dense[k].push_back({t, float(solved.values[k])});
      if (blendshapes.is_open()) {
        mapping->Evaluate(solved.values, weights);
        blendshapes << (take.first_frame_number + f) << ',' << t;
        for (float w : weights) blendshapes << ',' << w;
        blendshapes << '\n';
      }
      return Status::Ok();
    };
    auto progress = [](const char* what) {
      return [what](int64_t done, int64_t total) {
        if (done % 1200 == 0 || done == total)
          std::cerr << "mimic solve: " << what << " " << done << " / " << total << " frames\n";
      };
    };
    auto counts = retarget::RetargetTake(take, retargeter, solve, progress("solving"));
    if (!counts.ok())
      return fail(Status(counts.status().code(), take_args.take + ": " + counts.status().message()));
    if (blendshapes.is_open()) {
      blendshapes.close();
      if (!blendshapes) return fail(IoError(blendshapes_path + ": cannot write"));
    }

    // Editable keys: each value's dense per-frame samples reduced to the keys that keep it within
    // the tolerance.
    face::KeyedAnimation keys;
    keys.duration_s = std::max(1.0 / rate, double(take.frame_count() - 1) / rate);
    size_t key_count = 0;
    for (size_t k = 0; k < parameters.size(); ++k) {
      std::vector<face::Key> reduced = face::ReduceKeys(dense[k], key_tolerance);
      key_count += reduced.size();
      using Kind = retarget::ActivationParameter::Kind;
      switch (parameters[k].kind) {
        case Kind::kContraction:
        case Kind::kBulge:
          keys.tracks.push_back(
              {parameters[k].muscle, parameters[k].kind == Kind::kBulge, std::move(reduced)});
          break;
        case Kind::kBlinkLeft: keys.blink_l = std::move(reduced); break;
        case Kind::kBlinkRight: keys.blink_r = std::move(reduced); break;
      }
    }
    if (Status s = face::WriteKeyedAnimation(out_path, keys, retargeter.rig()); !s.ok()) return fail(s);

    // The face the keys play, against the captured markers.
    retarget::DisplacementScorer keyed(retargeter, retargeter.setup().driving);
    retarget::DrivenFrame replayed;
    face::RigPose pose = retargeter.rig().NeutralPose();
    auto replay = [&](int64_t f,
                      std::span<const Eigen::Vector3d> captured,
                      std::span<const uint8_t> valid,
                      const retarget::DrivenFrame& driven) -> Status {
      keys.SampleMuscles(double(f) / rate, &pose);
      retargeter.Pose(pose, driven.head, &replayed);
      keyed.Add(captured, valid, replayed);
      return Status::Ok();
    };
    auto replayed_counts = retarget::RetargetTake(take, retargeter, replay, progress("re-animating"));
    if (!replayed_counts.ok()) return fail(replayed_counts.status());

    const auto keyed_errors = keyed.Errors(), direct_errors = direct.Errors();
    const double frames = double(counts->frames);
    std::cout << "solved " << counts->frames << " frames, " << parameters.size()
              << " values a frame (the jaw, contractions" << (options.bulges ? ", bulges" : "")
              << ", blinks); " << held << " frames held for too few markers\n";
    std::cout << "Gauss-Newton iterations a frame: mean " << double(iterations) / frames << ", max "
              << max_iterations << "; solve time p50 " << Percentile(solve_us, 0.5) << " us, p99 "
              << Percentile(solve_us, 0.99)
              << " us (one core); the solve's own fit, rms a frame over its markers (model frame): p50 "
              << Percentile(fit_rms, 0.5) << " mm, p95 " << Percentile(fit_rms, 0.95) << " mm\n";
    std::cout << "keys: " << key_count << " over " << parameters.size() << " tracks (from "
              << counts->frames * int64_t(parameters.size()) << " samples, tolerance " << key_tolerance
              << "), written to " << out_path << "\n";
    std::cout << "driving markers, face re-animated from the keys vs captured: " << ErrorsText(keyed_errors)
              << "\n";
    std::cout << "driving markers, direct geometric retarget vs captured: " << ErrorsText(direct_errors)
              << "\n";
    if (!report_path.empty()) {
      nlohmann::json names = nlohmann::json::array();
      for (const auto& p : parameters) names.push_back(p.name);
      const nlohmann::json report = {{"frames", counts->frames},
                                     {"values", names},
                                     {"held_frames", held},
                                     {"iterations_mean", double(iterations) / frames},
                                     {"iterations_max", max_iterations},
                                     {"solve_us_p50", Percentile(solve_us, 0.5)},
                                     {"solve_us_p99", Percentile(solve_us, 0.99)},
                                     {"fit_rms_mm_p50", Percentile(fit_rms, 0.5)},
                                     {"fit_rms_mm_p95", Percentile(fit_rms, 0.95)},
                                     {"keys", key_count},
                                     {"key_tolerance", key_tolerance},
                                     {"reanimated", ErrorsJson(keyed_errors)},
                                     {"direct", ErrorsJson(direct_errors)}};
      std::ofstream out(report_path, std::ios::binary);
      out << report.dump(1) << "\n";
      if (!out) return fail(IoError(report_path + ": cannot write"));
    }
  });
}

}  // namespace mimic::app
