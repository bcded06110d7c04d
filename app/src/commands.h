// The `mimic` subcommands. Each Add*Command registers its options on the CLI and sets `exit_code`
// when it runs.
#pragma once

#include <filesystem>
#include <iostream>
#include <string>

#include "mimic/app/asset_dir.h"
#include "mimic/core/status.h"

namespace CLI {
class App;
}

namespace mimic::app {

void AddInfoCommand(CLI::App& cli, int* exit_code);
void AddConvertCommand(CLI::App& cli, int* exit_code);
void AddDemoCommand(CLI::App& cli, int* exit_code);
void AddPoseCommand(CLI::App& cli, int* exit_code);
void AddGalleryCommand(CLI::App& cli, int* exit_code);
void AddAnimateCommand(CLI::App& cli, int* exit_code);
void AddRigCommand(CLI::App& cli, int* exit_code);
void AddSimulateCommand(CLI::App& cli, int* exit_code);
void AddCleanCommand(CLI::App& cli, int* exit_code);
void AddScoreCommand(CLI::App& cli, int* exit_code);
void AddTemplateCommand(CLI::App& cli, int* exit_code);
void AddRetargetCommand(CLI::App& cli, int* exit_code);
void AddExportCommand(CLI::App& cli, int* exit_code);
void AddSolveCommand(CLI::App& cli, int* exit_code);
void AddPosesCommand(CLI::App& cli, int* exit_code);
void AddMarkerSetCommand(CLI::App& cli, int* exit_code);
void AddLiveCommand(CLI::App& cli, int* exit_code);
void AddReplayCommand(CLI::App& cli, int* exit_code);
void AddRecoverCommand(CLI::App& cli, int* exit_code);
void AddCalibCommand(CLI::App& cli, int* exit_code);
void AddSpeakCommand(CLI::App& cli, int* exit_code);
void AddFeedbackCommand(CLI::App& cli, int* exit_code);

// A command's failure: prints "<command>: <status>" to stderr and sets the exit code to 1.
inline auto FailureReporter(std::string command, int* exit_code) {
  return [command = std::move(command), exit_code](const Status& status) {
    std::cerr << command << ": " << status.ToString() << "\n";
    *exit_code = 1;
  };
}

}  // namespace mimic::app
