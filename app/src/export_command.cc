// `mimic export`: a retargeted take as glTF 2.0 binary: the actor's head with morph targets made
// from the take's own motion, their weights and the head's motion animated at the capture rate.
#include <CLI/CLI.hpp>
#include <chrono>
#include <filesystem>
#include <iostream>

#include "commands.h"
#include "mimic/face/gltf.h"
#include "mimic/retarget/morph_basis.h"
#include "mimic/retarget/retarget_take.h"
#include "mimic/retarget/retargeter.h"
#include "take_inputs.h"

namespace mimic::app {

void AddExportCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand(
      "export", "Export a cleaned take, retargeted, as glTF 2.0 (GLB): the head, morph targets, animation");
  static TakeArgs take_args;
  static std::string out_path;
  static retarget::MorphBasisOptions basis_options;
  static bool no_morph = false;
  AddTakeOptions(cmd, &take_args);
  cmd->add_option("--out", out_path, "GLB file to write")->required();
  cmd->add_option("--targets",
                  basis_options.targets,
                  "Exactly this many morph targets; default: the fewest that keep every frame within "
                  "0.5 mm rms")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-morph", no_morph, "Drive the model as it is, without morphing it to the actor");
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic export", exit_code);
    const auto start = std::chrono::steady_clock::now();
    auto inputs = LoadTakeInputs("mimic export", take_args);
    if (!inputs.ok()) return fail(inputs.status());
    const Session& session = inputs->take.session;
    if (session.frame_count() == 0) return fail(InvalidArgument(take_args.take + ": no frames to export"));
    if (!(session.point_rate_hz > 0.0))
      return fail(InvalidArgument(take_args.take + ": no point rate, so no times for the animation"));
    retarget::RetargetOptions options;
    options.morph = !no_morph;
    auto created =
        retarget::Retargeter::Create(*inputs->face.rig, inputs->marker_set, inputs->marker_template, options);
    if (!created.ok()) return fail(created.status());
    retarget::Retargeter& retargeter = **created;
    std::cout << retargeter.setup().ToText();

    // The actor's (morphed) rest mesh is what the file holds; each frame is its displacement from
    // it, head motion removed, and the head motion goes on the node.
    const face::FaceMesh& mesh = retargeter.mesh();
    auto builder = retarget::MorphBasisBuilder::Create(mesh.rest_positions_mm.size(), basis_options);
    if (!builder.ok()) return fail(builder.status());
    std::vector<Eigen::Vector3f> displacement(mesh.rest_positions_mm.size());
    face::GltfAnimation animation;
    auto sink = [&](int64_t f,
                    std::span<const Eigen::Vector3d>,
                    std::span<const uint8_t>,
                    const retarget::DrivenFrame& driven) -> Status {
      for (size_t v = 0; v < displacement.size(); ++v)
        displacement[v] = driven.state.positions_mm[v] - mesh.rest_positions_mm[v];
      MIMIC_RETURN_IF_ERROR(builder->AddFrame(displacement));
      animation.times_s.push_back(float(double(f) / session.point_rate_hz));
      const tracking::RigidTransform head = retargeter.ModelHead(driven.head);
      animation.translations_mm.push_back(head.translation.cast<float>());
      animation.rotations.push_back(head.rotation.cast<float>());
      return Status::Ok();
    };
    auto progress = [](int64_t done, int64_t total) {
      if (done % 1200 == 0 || done == total)
        std::cerr << "mimic export: retargeted " << done << " / " << total << " frames\n";
    };
    auto counts = retarget::RetargetTake(session, retargeter, sink, progress);
    if (!counts.ok())
      return fail(Status(counts.status().code(), take_args.take + ": " + counts.status().message()));

    auto step_start = std::chrono::steady_clock::now();
    auto basis_progress = [&step_start](std::string_view step, int64_t done, int64_t total) {
      if (done == 0) {
        step_start = std::chrono::steady_clock::now();
        return;
      }
      if (done != total) return;
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - step_start).count();
      std::cerr << "mimic export: morph basis: " << step << " " << total << " frames (" << seconds << " s)\n";
      step_start = std::chrono::steady_clock::now();
    };
    auto basis = builder->Build(basis_progress);
    if (!basis.ok())
      return fail(Status(basis.status().code(), take_args.take + ": " + basis.status().message()));

    const size_t target_count = basis->target_count();
    for (size_t k = 0; k < target_count; ++k)
      animation.target_names.push_back((k < 10 ? "pca_0" : "pca_") + std::to_string(k));
    animation.targets_mm = std::move(basis->targets_mm);
    animation.weights = std::move(basis->weights);
    if (Status s = face::WriteGlb(out_path, mesh, animation); !s.ok()) return fail(s);

    std::error_code ec;
    const uintmax_t bytes = std::filesystem::file_size(out_path, ec);
    if (ec) return fail(IoError(out_path + ": cannot read back its size: " + ec.message()));

    std::cout << counts->ToText();
    std::cout.precision(3);
    std::cout << "frames: " << basis->frames << " at " << session.point_rate_hz << " Hz ("
              << double(basis->frames) / session.point_rate_hz << " s)\n";
    std::cout << "morph targets: " << target_count;
    if (basis_options.targets > 0) {
      std::cout << " (as asked)";
    } else if (basis->met_goal) {
      std::cout << " (the fewest that keep every frame within " << basis_options.max_rms_error_mm
                << " mm rms)";
    } else {
      std::cout << " (the most allowed: not every frame is within " << basis_options.max_rms_error_mm
                << " mm rms)";
    }
    std::cout << "; " << basis->moved_vertices.size() << " of " << mesh.rest_positions_mm.size()
              << " vertices move\n"
              << "skin error: rms per frame max " << basis->max_rms_error_mm << " mm (frame "
              << session.first_frame_number + basis->worst_frame << "), max vertex error "
              << basis->max_vertex_error_mm << " mm (vertex " << basis->worst_vertex;
    for (const face::MeshPart& part : mesh.parts) {
      if (part.Contains(basis->worst_vertex)) std::cout << ", " << part.name;
    }
    std::cout << ")\n"
              << "wrote " << out_path << ": " << bytes << " bytes (" << double(bytes) / (1024.0 * 1024.0)
              << " MiB) in "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s\n";
  });
}

}  // namespace mimic::app
