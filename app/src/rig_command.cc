// `mimic rig fit --targets DIR --out RIG.json`: tunes the rig file's numbers towards the artist
// targets its "fit_targets" list names, and reports how far each target is from its goal.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "commands.h"
#include "mimic/core/text_file.h"
#include "mimic/face/rig_fit.h"

namespace mimic::app {

void AddRigCommand(CLI::App& cli, int* exit_code) {
  auto* rig_cmd = cli.add_subcommand("rig", "Work on the face rig file");
  rig_cmd->require_subcommand(1);
  auto* cmd = rig_cmd->add_subcommand(
      "fit", "Tune the rig file's numbers towards its fit_targets (coordinate descent)");
  static std::string targets_dir, rig_path, out;
  static int rounds = 2;
  cmd->add_option("--targets", targets_dir, "Folder holding the target OBJs the rig file names")->required();
  cmd->add_option("--rig", rig_path, "Rig file to start from (default: the shipped face/ict/rig.json)");
  cmd->add_option("--out", out, "Where to write the tuned rig file (not the input)")->required();
  cmd->add_option("--rounds", rounds, "Rounds of coordinate descent; each halves the steps")
      ->check(CLI::Range(1, 6));
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic rig fit", exit_code);
    const std::filesystem::path input =
        rig_path.empty() ? AssetDir() / "face" / "ict" / "rig.json" : std::filesystem::path(rig_path);
    std::error_code ec;
    if (std::filesystem::equivalent(input, out, ec)) {
      return fail(InvalidArgument(out + ": is the input rig file; write the tuned rig elsewhere"));
    }
    std::ifstream in(input, std::ios::binary);
    if (!in) return fail(NotFound(input.string() + ": cannot open the rig file"));
    std::stringstream text;
    text << in.rdbuf();
    auto definition = face::ParseRigDefinition(text.str(), input.string());
    if (!definition.ok()) return fail(definition.status());
    auto neutral = face::LoadFaceMesh(
        input.parent_path() / definition->mesh, face::IctFaceParts(), definition->unit_to_mm);
    if (!neutral.ok()) return fail(neutral.status());
    auto targets = face::ReadFitTargets(
        text.str(), input.string(), targets_dir, neutral.value(), definition->unit_to_mm);
    if (!targets.ok()) return fail(targets.status());
    face::TuningOptions options;
    options.rounds = rounds;
    options.progress = [](const std::string& line) { std::cerr << "rig fit: " << line << "\n"; };
    std::cerr << "rig fit: " << targets->size() << " targets, " << rounds
              << " rounds; each step rebuilds the rig (about half a second)\n";
    auto report = face::TuneRig(text.str(), input.string(), neutral.value(), targets.value(), options);
    if (!report.ok()) return fail(report.status());
    if (Status written = WriteTextFile(out, report->rig_json); !written.ok()) return fail(written);
    for (size_t t = 0; t < targets->size(); ++t) {
      const auto& fit = report->fits[t];
      std::printf("%-16s residual %.3f at activation %.2f (goal %.2f)%s\n",
                  (*targets)[t].name.c_str(),
                  fit.residual,
                  fit.activation,
                  (*targets)[t].goal,
                  fit.residual <= (*targets)[t].goal ? "" : "  NOT MET");
    }
    std::printf("wrote %s after building the rig %d times\n", out.c_str(), report->rigs_built);
  });
}

}  // namespace mimic::app
