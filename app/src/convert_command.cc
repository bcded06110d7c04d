// `mimic convert IN.c3d OUT.{c3d,trc,csv}`.
#include <CLI/CLI.hpp>
#include <iostream>
#include <string>

#include "commands.h"
#include "mimic/capture/c3d_reader.h"
#include "mimic/capture/c3d_writer.h"
#include "mimic/capture/text_export.h"

namespace mimic::app {

void AddConvertCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("convert", "Convert a C3D take to C3D (Intel float), TRC (OpenSim) or CSV");
  static std::string in_path, out_path;
  cmd->add_option("in", in_path, "C3D file to read")->required();
  cmd->add_option("out", out_path, "Output file; the extension (.c3d, .trc, .csv) picks the format")
      ->required();
  cmd->callback([exit_code] {
    auto take = capture::ReadC3d(in_path);
    if (!take.ok()) {
      std::cerr << "mimic convert: " << take.status().ToString() << "\n";
      *exit_code = 1;
      return;
    }
    for (const auto& w : take->info.warnings) std::cerr << "mimic convert: warning: " << w << "\n";
    const std::string ext = std::filesystem::path(out_path).extension().string();
    Status status;
    if (ext == ".c3d" || ext == ".C3D") {
      capture::C3dWriteOptions options;
      options.point_scale = std::fabs(take->info.point_scale);
      options.carry_parameters = &take->info.parameters;
      status = capture::WriteC3d(out_path, take->session, options);
    } else if (ext == ".trc" || ext == ".TRC") {
      status = capture::WriteTrc(out_path, take->session);
    } else if (ext == ".csv" || ext == ".CSV") {
      status = capture::WriteCsv(out_path, take->session);
    } else {
      status = InvalidArgument(out_path + ": unknown output format '" + ext + "'; use .c3d, .trc or .csv");
    }
    if (!status.ok()) {
      std::cerr << "mimic convert: " << status.ToString() << "\n";
      *exit_code = 1;
      return;
    }
    std::cout << "wrote " << out_path << ": " << take->session.frame_count() << " frames, "
              << take->session.marker_count() << " markers\n";
  });
}

}  // namespace mimic::app
