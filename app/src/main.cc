// mimic: live facial motion capture and retargeting. See README.md for the commands.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "commands.h"
#include "mimic/core/version.h"

int main(int argc, char** argv) {
  CLI::App cli{"mimic: facial motion capture, cleaning and retargeting onto a muscle-based face"};
  cli.set_version_flag("--version", mimic::kMimicVersion);
  cli.require_subcommand(1);
  int exit_code = 0;
  mimic::app::AddInfoCommand(cli, &exit_code);
  mimic::app::AddConvertCommand(cli, &exit_code);
  mimic::app::AddDemoCommand(cli, &exit_code);
  mimic::app::AddPoseCommand(cli, &exit_code);
  mimic::app::AddGalleryCommand(cli, &exit_code);
  mimic::app::AddAnimateCommand(cli, &exit_code);
  mimic::app::AddRigCommand(cli, &exit_code);
  mimic::app::AddSimulateCommand(cli, &exit_code);
  mimic::app::AddCleanCommand(cli, &exit_code);
  mimic::app::AddScoreCommand(cli, &exit_code);
  mimic::app::AddTemplateCommand(cli, &exit_code);
  mimic::app::AddMarkerSetCommand(cli, &exit_code);
  mimic::app::AddRetargetCommand(cli, &exit_code);
  mimic::app::AddExportCommand(cli, &exit_code);
  mimic::app::AddSolveCommand(cli, &exit_code);
  mimic::app::AddPosesCommand(cli, &exit_code);
  mimic::app::AddLiveCommand(cli, &exit_code);
  mimic::app::AddReplayCommand(cli, &exit_code);
  mimic::app::AddRecoverCommand(cli, &exit_code);
  mimic::app::AddCalibCommand(cli, &exit_code);
  mimic::app::AddSpeakCommand(cli, &exit_code);
  mimic::app::AddFeedbackCommand(cli, &exit_code);
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return cli.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "mimic: " << e.what() << "\n";
    return 1;
  }
  return exit_code;
}
