// `mimic simulate --out DIR [--seconds S] [--seed N] [--faults none|default|heavy]`: a simulated
// facial capture on the shipped rig, written as the raw take a capture system would export and
// the truth it came from (DIR/raw.c3d, truth.c3d, template.csv, head.csv).
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>

#include "commands.h"
#include "face_render.h"
#include "mimic/app/simulation.h"
#include "mimic/capture/c3d_writer.h"

namespace mimic::app {

void AddSimulateCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand(
      "simulate", "Simulate a facial capture with faults: raw and truth C3D, template and head motion");
  static std::string out, faults = "default";
  static double seconds = 30.0;
  static uint64_t seed = 1;
  cmd->add_option("--out", out, "Folder for raw.c3d, truth.c3d, template.csv and head.csv")->required();
  cmd->add_option("--seconds", seconds, "Length of the take (s)");
  cmd->add_option("--seed", seed, "Random seed; the same seed gives the same take");
  cmd->add_option("--faults", faults, "none, default (the report's rates) or heavy");
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic simulate", exit_code);
    SimulationOptions options;
    options.seconds = seconds;
    options.seed = seed;
    auto level = ParseFaultLevel(faults);
    if (!level.ok()) return fail(level.status());
    options.faults = level.value();
    if (Status s = options.Validate(); !s.ok()) return fail(s);
    const auto started = std::chrono::steady_clock::now();
    auto face = LoadShippedFace();
    if (!face.ok()) return fail(face.status());
    auto layout = ReadMarkerLayoutCsv(AssetDir() / "face" / "ict" / "markers.csv",
                                      face->mesh->rest_positions_mm.size());
    if (!layout.ok()) return fail(layout.status());
    options.progress = [rate = options.rate_hz](int64_t done, int64_t total) {
      // One line per five simulated seconds, and the last.
      if (done % int64_t(5 * rate) == 0 || done == total)
        std::cerr << "simulate: " << done / int64_t(rate) << " s of " << total / int64_t(rate) << " s\n";
    };
    auto capture = SimulateCapture(*face->rig, layout.value(), options);
    if (!capture.ok()) return fail(capture.status());

    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) return fail(IoError(out + ": cannot create the folder: " + ec.message()));
    const std::filesystem::path dir(out);
    capture::C3dWriteOptions write;
    write.software = "mimic simulate";
    write.sync_each_flush = false;  // a generated take: one sync at close is enough
    write.overwrite = true;         // the folder holds a simulator's output, remade at will
    if (Status s = capture::WriteC3d(dir / "raw.c3d", capture->raw, write); !s.ok()) return fail(s);
    if (Status s = capture::WriteC3d(dir / "truth.c3d", capture->truth, write); !s.ok()) return fail(s);
    if (Status s = tracking::WriteTemplateCsv(dir / "template.csv", capture->marker_template); !s.ok())
      return fail(s);
    if (Status s = tracking::WriteHeadCsv(dir / "head.csv", capture->head); !s.ok()) return fail(s);

    const FaultCounts& c = capture->counts;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    std::printf("simulated %.1f s at %.0f Hz (%lld frames), %zu markers, faults %s, seed %llu, in %.1f s\n",
                options.seconds,
                options.rate_hz,
                static_cast<long long>(capture->truth.frame_count()),
                capture->truth.marker_count(),
                FaultLevelName(options.faults),
                static_cast<unsigned long long>(options.seed),
                elapsed);
    std::printf("raw trajectories   %lld (markers %lld, overlap duplicates %lld, ghosts %lld)\n",
                static_cast<long long>(c.raw_trajectories),
                static_cast<long long>(c.marker_trajectories),
                static_cast<long long>(c.duplicate_trajectories),
                static_cast<long long>(c.ghost_trajectories));
    std::printf("occlusions         %lld (%lld samples hidden), breaks without a gap %lld\n",
                static_cast<long long>(c.occlusions),
                static_cast<long long>(c.occluded_samples),
                static_cast<long long>(c.zero_gap_breaks));
    std::printf("swaps %lld, jitter spikes %lld, frames with under 3 headband markers %lld\n",
                static_cast<long long>(c.swaps),
                static_cast<long long>(c.jitter_spikes),
                static_cast<long long>(c.head_hidden_frames));
    std::printf("wrote %s/{raw.c3d,truth.c3d,template.csv,head.csv}\n", out.c_str());
  });
}

}  // namespace mimic::app
