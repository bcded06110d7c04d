// `mimic demo`: a session streamed as NatNet over loopback into the live appliance, as a capture
// system would feed it: tracking from the template, retargeting onto the face, recording. The
// default session is the capture simulator's seeded take on the shipped face and marker layout
// (106 markers at 120 Hz, with ghosts, overlap duplicates, swaps and occlusions), made at start.
// A window when there is a display; otherwise `demo.mp4` and the stats.
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <ctime>
#include <iostream>
#include <string>
#include <thread>

#include "commands.h"
#include "face_render.h"
#include "live_command.h"
#include "mimic/app/natnet_replay.h"
#include "mimic/app/simulation.h"
#include "mimic/capture/c3d_writer.h"
#include "mimic/capture/udp.h"

namespace mimic::app {
namespace {

struct DemoArgs {
  std::string take;
  std::string template_path;
  std::string markerset_path;
  double seconds = 20.0;
  std::string out = "mimic-demo";
  double speed = 1.0;
  bool headless = false;
  bool no_video = false;
};

std::string SessionName() {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  char name[64];
  std::strftime(name, sizeof name, "session-%Y%m%d-%H%M%S", &local);
  return name;
}

// The demo session: the simulator's take at seed 1 with the usual faults, its raw unlabeled points
// and the template, written into `dir`.
Status SimulateDemoTake(const std::filesystem::path& dir, double seconds) {
  auto face = LoadShippedFace();
  if (!face.ok()) return face.status();
  auto layout =
      ReadMarkerLayoutCsv(AssetDir() / "face" / "ict" / "markers.csv", face->mesh->rest_positions_mm.size());
  if (!layout.ok()) return layout.status();
  SimulationOptions options;
  options.seconds = seconds;
  options.seed = 1;
  options.faults = FaultLevel::kDefault;
  MIMIC_RETURN_IF_ERROR(options.Validate());
  auto simulated = SimulateCapture(*face->rig, *layout, options);
  if (!simulated.ok()) return simulated.status();
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IoError(dir.string() + ": cannot create: " + ec.message());
  capture::C3dWriteOptions write;
  write.software = "mimic demo";
  write.sync_each_flush = false;
  write.overwrite = true;  // the demo's own scratch take, remade every run
  MIMIC_RETURN_IF_ERROR(capture::WriteC3d(dir / "raw.c3d", simulated->raw, write));
  return tracking::WriteTemplateCsv(dir / "template.csv", simulated->marker_template);
}

// A port nothing listens on now, for the loopback stream.
Result<uint16_t> FreePort() {
  auto probe = capture::UdpSocket::Bind("127.0.0.1", 0);
  if (!probe.ok()) return probe.status();
  return probe->local_port();
}

int RunDemo(const DemoArgs& args) {
  const auto fail = [](const Status& status) {
    std::cerr << "mimic demo: " << status.ToString() << "\n";
    return 1;
  };
  const std::filesystem::path out(args.out);
  std::filesystem::path take = args.take;
  std::string template_path = args.template_path;
  std::string markerset_path = args.markerset_path;
  if (take.empty()) {
    std::cout << "mimic demo: simulating the demo session (" << args.seconds
              << " s, 99 face and 7 headband markers at 120 Hz, seed 1, default faults)\n";
    if (Status made = SimulateDemoTake(out / "take", args.seconds); !made.ok()) return fail(made);
    take = out / "take" / "raw.c3d";
    template_path = (out / "take" / "template.csv").string();
    markerset_path = (AssetDir() / "face" / "ict" / "markerset.json").string();
  }
  auto data_port = FreePort();
  if (!data_port.ok()) return fail(data_port.status());
  auto command_port = FreePort();
  if (!command_port.ok()) return fail(command_port.status());

  LiveArgs live;
  live.natnet = "udp://127.0.0.1:" + std::to_string(*data_port);
  live.command_port = *command_port;
  live.template_path = template_path;
  live.markerset_path = markerset_path;
  live.record_dir = (out / SessionName()).string();
  live.stats_path = (out / "stats.json").string();
  live.headless = args.headless || std::getenv("DISPLAY") == nullptr;
  if (live.headless && !args.no_video) live.video = (out / "demo.mp4").string();
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) return fail(IoError(out.string() + ": cannot create: " + ec.message()));
  std::filesystem::remove(out / "demo.mp4", ec);

  std::cout << "mimic demo: " << take.string() << " streamed as NatNet over loopback (" << live.natnet
            << ")\n";
  NatNetReplayOptions replay;
  replay.server.destination = {"127.0.0.1", *data_port};
  replay.server.local_ip = "127.0.0.1";
  replay.server.command_port = *command_port;
  replay.speed = args.speed;
  std::atomic<bool> replay_done{false}, stop_replay{false};
  Status replay_status;
  NatNetReplayCounts replayed;
  std::jthread replay_thread;
  std::chrono::steady_clock::time_point done_at;
  // The replay starts once the pipeline listens, and the session ends shortly after it finishes,
  // when the last frames have gone through.
  auto finished = [&] {
    if (!replay_thread.joinable()) {
      replay_thread = std::jthread([&] {
        auto counts = ReplayToNatNet(take, replay, stop_replay);
        if (counts.ok()) {
          replayed = *counts;
        } else {
          replay_status = counts.status();
        }
        replay_done = true;
      });
    }
    if (!replay_done.load()) return false;
    if (done_at == std::chrono::steady_clock::time_point{}) done_at = std::chrono::steady_clock::now();
    return std::chrono::steady_clock::now() - done_at > std::chrono::milliseconds(300);
  };
  const int code = RunLive(live, finished);
  stop_replay = true;
  if (replay_thread.joinable()) replay_thread.join();
  if (!replay_status.ok()) return fail(replay_status);
  std::cout << "replayed " << replayed.frames << " frames; session in " << live.record_dir << ", stats in "
            << live.stats_path << "\n";
  return code;
}

}  // namespace

void AddDemoCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand(
      "demo", "Stream a session as NatNet into the live appliance: the face driven, shown and recorded");
  static DemoArgs args;
  cmd->add_option("--take", args.take, "C3D take to stream instead of the simulated session");
  cmd->add_option(
      "--template", args.template_path, "Template of that take (without one only points are shown)");
  cmd->add_option(
      "--markerset", args.markerset_path, "Marker set of that take (fitted from the template if left out)");
  cmd->add_option("--seconds", args.seconds, "Length of the simulated session")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 600.0));
  cmd->add_option("--speed", args.speed, "Playback speed: 1 real time")->check(CLI::PositiveNumber);
  cmd->add_option("--out", args.out, "Folder for the session, demo.mp4 and stats.json")
      ->capture_default_str();
  cmd->add_flag("--headless", args.headless, "No window even with a display: write demo.mp4");
  cmd->add_flag("--no-video", args.no_video, "Headless without demo.mp4 (the stats only)");
  cmd->callback([exit_code] { *exit_code = RunDemo(args); });
}

}  // namespace mimic::app
