// `mimic live`: the appliance. NatNet in, the face on screen (a window, a video or nothing), the
// session recorded; `mimic recover DIR` rebuilds a session's C3D files after a crash.
#include "live_command.h"

#include <CLI/CLI.hpp>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "audio_capture.h"
#include "commands.h"
#include "face_render.h"
#include "mimic/app/live_pipeline.h"
#include "mimic/app/session_recording.h"
#include "mimic/calib/calibration.h"
#include "mimic/capture/camera_recording.h"
#include "mimic/capture/replay_source.h"
#include "mimic/capture/sync_box.h"
#include "mimic/capture/v4l2_camera.h"
#include "mimic/capture/v4l2_camera_set.h"
#include "video_sink.h"
#if MIMIC_HAS_WINDOW
#include "mimic/viewer/window.h"
#endif

namespace mimic::app {

std::atomic<bool> g_interrupted{false};

void OnInterrupt(int) { g_interrupted = true; }

namespace {

// Options from a TOML file (CLI11's own reader) or a JSON object: {"natnet": "udp://...",
// "headless": true, ...}, keys named as the long flags.
class TomlOrJsonConfig : public CLI::ConfigTOML {
 public:
  std::vector<CLI::ConfigItem> from_config(std::istream& input) const override {
    std::stringstream text;
    text << input.rdbuf();
    const std::string content = text.str();
    const size_t first = content.find_first_not_of(" \t\r\n");
    if (first == std::string::npos || content[first] != '{') {
      std::istringstream toml(content);
      return CLI::ConfigTOML::from_config(toml);
    }
    const auto json = nlohmann::json::parse(content, nullptr, false);
    if (json.is_discarded() || !json.is_object())
      throw CLI::ParseError("the config file is not a JSON object", 2);
    std::vector<CLI::ConfigItem> parsed;
    for (const auto& [key, value] : json.items()) {
      CLI::ConfigItem item;
      item.name = key;
      if (value.is_string()) {
        item.inputs = {value.get<std::string>()};
      } else if (value.is_boolean()) {
        item.inputs = {value.get<bool>() ? "true" : "false"};
      } else if (value.is_number()) {
        item.inputs = {value.dump()};
      } else {
        throw CLI::ParseError("config key '" + key + "' must be a string, number or boolean", 2);
      }
      parsed.push_back(std::move(item));
    }
    return parsed;
  }
};

// Sets every option the file names that the command line did not give.
Status ApplyConfigFile(const std::string& path, CLI::App* cmd) {
  std::ifstream file(path);
  if (!file) return NotFound(path + ": cannot open the config file");
  std::vector<CLI::ConfigItem> items;
  try {
    items = TomlOrJsonConfig().from_config(file);
  } catch (const CLI::Error& e) {
    return InvalidArgument(path + ": " + e.what());
  }
  for (const CLI::ConfigItem& item : items) {
    if (!item.parents.empty())
      return InvalidArgument(path + ": sections are not used; '" + item.name + "' is in one");
    CLI::Option* option = nullptr;
    try {
      option = cmd->get_option("--" + item.name);
    } catch (const CLI::OptionNotFound&) {
      return InvalidArgument(path + ": unknown option '" + item.name + "'");
    }
    if (option->count() > 0 || item.name == "config") continue;  // the command line wins
    try {
      option->add_result(item.inputs);
      option->run_callback();
    } catch (const CLI::Error& e) {
      return InvalidArgument(path + ": " + item.name + ": " + e.what());
    }
  }
  return Status::Ok();
}

constexpr const char* kCameraJournalName = "cameras.journal";

// --sync-box: the box that triggers the cameras, pulsing at their frame rate. The camera set times
// its sets by the pulses; the health line shows the box.
Result<std::shared_ptr<capture::SyncBox>> OpenSyncBox(const LiveArgs& args) {
  if (args.sync_box.empty()) return std::shared_ptr<capture::SyncBox>();
  if (args.cameras.empty() || !args.camera_replay.empty()) {
    return InvalidArgument("--sync-box triggers mimic's own cameras: give --cameras, and no --camera-replay");
  }
  capture::SyncBoxOptions options;
  options.device = args.sync_box;
  options.rate_hz = args.camera_fps;
  auto box = capture::SyncBox::Open(options);
  if (!box.ok()) return Status(box.status().code(), "--sync-box: " + box.status().message());
  return std::shared_ptr<capture::SyncBox>(std::move(box.value()));
}

std::string SyncBoxText(const capture::SyncBox* box) {
  if (box == nullptr) return "";
  const capture::SyncBoxHealth health = box->Health();
  if (!health.problem.empty()) return "  SYNC BOX: " + health.problem;
  char text[128];
  std::snprintf(text,
                sizeof text,
                "  sync %lld pulses, %lld missed, drift %+.1f ppm, jitter %.1f us",
                (long long)health.pulses,
                (long long)health.missed_pulses,
                health.drift_ppm,
                health.jitter_us);
  return text;
}

// mimic's own cameras as the pipeline's marker source, with what RunLive watches of them.
struct OpenedCameras {
  std::shared_ptr<capture::CameraMarkerSource> markers;
  capture::RecordingCameraSource* recording = nullptr;    // inside `markers`; with --record-images
  const capture::RecordedCameraSource* replay = nullptr;  // inside `markers`; with --camera-replay
};

// The calibrated cameras of `args.cameras`, opened by identity, or the recording of them that
// --camera-replay names, played in real time; their images recorded with --record-images. A
// calibrated camera that is not plugged in is an error naming it: a rig with a camera missing is
// calibrated again or started without it in the file. A recording's cameras must all be in the
// calibration, as plugged-in ones must.
Result<OpenedCameras> OpenCameras(const LiveArgs& args, const std::shared_ptr<capture::SyncBox>& sync_box) {
  auto calibration = calib::ReadRigCalibration(args.cameras);
  if (!calibration.ok()) return calibration.status();
  OpenedCameras opened;
  std::unique_ptr<capture::CameraFrameSource> frames;
  std::vector<calib::CameraModel> models;
  if (!args.camera_replay.empty()) {
    capture::RecordedCameraOptions replay_options;
    replay_options.real_time = true;
    auto replay = capture::RecordedCameraSource::Open(args.camera_replay, replay_options);
    if (!replay.ok()) return replay.status();
    std::vector<std::string> ids;
    for (const capture::CameraInfo& info : (*replay)->cameras()) ids.push_back(info.id);
    auto match = calib::MatchCameras(*calibration, ids, args.cameras);
    if (!match.ok()) return match.status();
    for (const size_t index : *match) models.push_back(calibration->cameras[index]);
    opened.replay = replay->get();
    frames = std::move(replay.value());
  } else {
    capture::V4l2CameraSetOptions set;
    for (const calib::CameraModel& camera : calibration->cameras) {
      capture::V4l2CameraOptions c;
      c.device = camera.id;
      c.pixel_format = args.camera_format;
      c.width = camera.intrinsics.width;
      c.height = camera.intrinsics.height;
      c.frames_per_second = args.camera_fps;
      c.exposure_us = args.exposure_us;
      c.gain = args.gain;
      c.mjpeg_decoder = capture::DecodeMjpegToGrey;
      set.cameras.push_back(c);
    }
    set.sync_box = sync_box;
    auto cameras = capture::V4l2CameraSet::Open(set);
    if (!cameras.ok())
      return Status(cameras.status().code(), args.cameras + ": " + cameras.status().message());
    frames = std::move(cameras.value());
    models = calibration->cameras;
  }
  const double fps = frames->cameras().empty() || frames->cameras()[0].frames_per_second <= 0.0
                         ? args.camera_fps
                         : frames->cameras()[0].frames_per_second;
  if (args.record_images) {
    // The session recorder refuses a folder that holds a session; refused here first, the old
    // session does not get a camera journal either.
    const std::filesystem::path dir(args.record_dir);
    if (std::filesystem::exists(dir / kRawJournalName)) {
      return FailedPrecondition(args.record_dir + " holds a session: record into a new folder");
    }
    capture::CameraRecordingOptions recording_options;
    recording_options.every_n = args.record_images_every;
    auto recording = capture::RecordingCameraSource::Create(
        std::move(frames), dir / kCameraJournalName, recording_options);
    if (!recording.ok()) return recording.status();
    opened.recording = recording->get();
    frames = std::move(recording.value());
  }
  capture::CameraMarkerOptions marker_options;
  marker_options.mask_sets = int(std::lround(args.mask_seconds * fps));
  auto source = capture::CameraMarkerSource::Create(std::move(frames), std::move(models), marker_options);
  if (!source.ok()) return source.status();
  if (marker_options.mask_sets > 0) {
    std::cout << "learning the reflection mask: keep the volume empty for " << args.mask_seconds << " s\n";
    MIMIC_RETURN_IF_ERROR((*source)->LearnReflections(2000));
  }
  opened.markers = std::move(source.value());
  return opened;
}

// `face` is the shipped face, loaded when there is a template to drive it with. `replay` is set
// to the camera recording being replayed, if any. `sync_box`: --sync-box's, or null.
Result<LiveOptions> MakeLiveOptions(const LiveArgs& args,
                                    const ShippedFace* face,
                                    const capture::RecordedCameraSource** replay,
                                    const std::shared_ptr<capture::SyncBox>& sync_box) {
  LiveOptions options;
  if (args.record_images && (args.cameras.empty() || args.record_dir.empty())) {
    return InvalidArgument(
        "--record-images records mimic's own cameras beside the session: give --cameras "
        "and --record DIR");
  }
  if (!args.camera_replay.empty() && args.cameras.empty()) {
    return InvalidArgument("--camera-replay needs the calibration of the recorded cameras: give --cameras");
  }
  if (!args.cameras.empty()) {
    auto cameras = OpenCameras(args, sync_box);
    if (!cameras.ok()) return cameras.status();
    options.cameras = std::move(cameras->markers);
    options.image_recording = cameras->recording;
    *replay = cameras->replay;
  }
  auto server = capture::UdpEndpoint::Parse(args.natnet);
  if (!server.ok()) return server.status();
  options.natnet.server = *server;
  options.natnet.multicast_group = args.multicast;
  options.natnet.interface_ip = args.interface_ip;
  options.natnet.unicast = args.unicast;
  if (args.command_port < 0 || args.command_port > 65535)
    return InvalidArgument("--command-port: 0 to 65535");
  options.natnet.command_port = uint16_t(args.command_port);
  if (!args.natnet_version.empty()) {
    auto version = natnet::ParseVersion(args.natnet_version);
    if (!version.ok()) return version.status();
    options.natnet.version = *version;
  }
  if (!args.template_path.empty()) {
    auto marker_template = tracking::ReadTemplateCsv(args.template_path);
    if (!marker_template.ok()) return marker_template.status();
    options.marker_template = std::move(marker_template.value());
    options.rig = face->rig.get();
    if (!args.markerset_path.empty()) {
      auto marker_set = retarget::ReadMarkerSetJson(args.markerset_path, *face->mesh);
      if (!marker_set.ok()) return marker_set.status();
      options.marker_set = std::move(marker_set.value());
    }
  } else if (!args.markerset_path.empty()) {
    return InvalidArgument("--markerset needs --template: the marker set names the template's labels");
  }
  options.record_dir = args.record_dir;
  if (!args.audio_in.empty()) {
    options.open_audio = [spec = args.audio_in, rate_hz = args.audio_rate_hz] {
      return OpenAudioCapture(spec, rate_hz);
    };
  }
  if (!args.restream.empty()) {
    auto restream = capture::UdpEndpoint::Parse(args.restream);
    if (!restream.ok()) return restream.status();
    options.restream = *restream;
  }
  options.vmc = args.vmc;
  options.vmc_mapping = args.vmc_mapping.empty() ? AssetDir() / "face" / "arkit-mapping.json"
                                                 : std::filesystem::path(args.vmc_mapping);
  options.delay_ms = args.delay_ms;
  return options;
}

// What the screen shows of a ShownFrame: missing markers left out.
struct FaceView {
  std::vector<Eigen::Vector3f> normals, virtual_dots, captured_dots;
  std::vector<viewer::OverlayMesh> muscles;

  viewer::FaceFrame Make(const ShownFrame& shown, const face::FaceRig* rig, bool with_muscles) {
    virtual_dots.clear();
    captured_dots.clear();
    for (const auto& p : shown.virtual_markers_mm) {
      if (p.allFinite()) virtual_dots.push_back(p);
    }
    for (const auto& p : shown.captured_mm) {
      if (p.allFinite()) captured_dots.push_back(p);
    }
    muscles.clear();
    if (with_muscles && rig != nullptr && shown.muscle_positions_mm.size() == rig->muscles().size()) {
      for (size_t m = 0; m < rig->muscles().size(); ++m) {
        muscles.push_back({shown.muscle_positions_mm[m], rig->muscles()[m].triangles, false});
      }
    }
    if (rig != nullptr && !shown.positions_mm.empty()) {
      face::ComputeVertexNormals(shown.positions_mm, rig->mesh().triangles, &normals);
    } else {
      normals.clear();
    }
    viewer::FaceFrame frame;
    frame.positions_mm = shown.positions_mm;
    frame.normals = normals;
    frame.muscles = muscles;
    frame.markers_mm = virtual_dots;
    frame.captured_markers_mm = captured_dots;
    frame.lines_mm = shown.marker_mesh_mm;
    return frame;
  }
};

std::string HealthLine(const LivePipeline& pipeline, double t_s, const capture::SyncBox* sync_box) {
  const LiveCounters& c = pipeline.counters();
  const LatencySummary latency = pipeline.Latencies();
  char audio[96] = "";
  if (c.audio_failed.load()) {
    std::snprintf(audio, sizeof audio, "  AUDIO FAILED");
  } else if (c.audio_rate_hz.load() > 0) {
    std::snprintf(audio,
                  sizeof audio,
                  "  audio %.1fs overruns %lld",
                  double(c.audio_samples.load()) / double(c.audio_rate_hz.load()),
                  (long long)c.audio_overruns.load());
  }
  char images[96] = "";
  if (c.images_failed.load()) {
    std::snprintf(images, sizeof images, "  IMAGES FAILED");
  } else if (c.recording_images.load()) {
    std::snprintf(images,
                  sizeof images,
                  "  images %lld left out %lld",
                  (long long)c.images_recorded.load(),
                  (long long)c.images_left_out.load());
  }
  char text[736];
  std::snprintf(
      text,
      sizeof text,
      "live  t=%6.1fs  fps %6.1f  frames %lld  markers %lld seen / %lld labeled  never came %lld  dropped "
      "%lld  late %lld  ready p50 %.3f p99 %.3f ms  shown p99 %.1f ms%s%s%s",
      t_s,
      pipeline.frames_per_second(),
      (long long)c.frames.load(),
      (long long)c.last_points.load(),
      (long long)c.last_labeled.load(),
      (long long)c.missing.load(),
      (long long)c.dropped.load(),
      (long long)pipeline.frames_late(),
      latency.ready.p50_ms,
      latency.ready.p99_ms,
      latency.shown.p99_ms,
      c.recording.load() ? "  REC" : (c.recording_failed.load() ? "  RECORDING FAILED" : ""),
      images,
      audio);
  return text + SyncBoxText(sync_box);
}

// The box the views frame: the driven head, or the points when there is no face.
Eigen::AlignedBox3f ShownBox(const LivePipeline& pipeline, const ShownFrame& shown) {
  if (pipeline.mesh() != nullptr) return FaceFramingBox(*pipeline.mesh());
  Eigen::AlignedBox3f box;
  for (const auto& p : shown.captured_mm) {
    if (p.allFinite()) box.extend(p);
  }
  return box;
}

}  // namespace

int RunLive(const LiveArgs& args, const std::function<bool()>& finished) {
  const auto fail = [](const Status& status) {
    std::cerr << "mimic live: " << status.ToString() << "\n";
    return 1;
  };
  std::optional<ShippedFace> face;
  if (!args.template_path.empty()) {
    auto loaded = LoadShippedFace();
    if (!loaded.ok()) return fail(loaded.status());
    face = std::move(loaded.value());
  }
  auto sync_box = OpenSyncBox(args);
  if (!sync_box.ok()) return fail(sync_box.status());
  const capture::RecordedCameraSource* replay = nullptr;
  auto options = MakeLiveOptions(args, face ? &*face : nullptr, &replay, *sync_box);
  if (!options.ok()) return fail(options.status());
  auto created = LivePipeline::Create(std::move(options.value()));
  if (!created.ok()) return fail(created.status());
  LivePipeline& pipeline = **created;
  std::cout << pipeline.setup_text();
  for (const auto& [label, value] : pipeline.HealthLines()) {
    if (label == "listening" || label == "recording" || label == "images")
      std::cout << label << ": " << value << "\n";
  }
  if (replay != nullptr) std::cout << "replaying the cameras' images of " << args.camera_replay << "\n";
  if (*sync_box) {
    std::cout << (*sync_box)->Name() << ": firmware \"" << (*sync_box)->info().firmware
              << "\", triggering at " << args.camera_fps << " Hz\n";
  }
  std::cout.flush();

  g_interrupted = false;
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  // A file-size limit then fails the recorder's write (recording stops loudly) instead of
  // killing the appliance.
  std::signal(SIGXFSZ, SIG_IGN);
  if (Status started = pipeline.Start(); !started.ok()) return fail(started);

  const auto start = std::chrono::steady_clock::now();
  auto elapsed_s = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  // A replay ends the session when it has played out, as a take's end does.
  auto done = [&] {
    return g_interrupted.load() || (args.duration_s > 0.0 && elapsed_s() >= args.duration_s) ||
           (finished && finished()) || (replay != nullptr && replay->finished());
  };
  double next_report_s = 1.0, next_problems_s = 0.0;
  size_t last_problem_count = 0;
  auto report = [&] {
    if (elapsed_s() < next_report_s) return;
    next_report_s += 1.0;
    std::cout << HealthLine(pipeline, elapsed_s(), sync_box->get()) << "\n";
    // Problems when they change, and as a reminder every 10 s while they last.
    const std::vector<std::string> problems = pipeline.Problems();
    if (problems.size() != last_problem_count || (!problems.empty() && elapsed_s() >= next_problems_s)) {
      for (const std::string& p : problems) {
        std::string indented = p;
        for (size_t at = indented.find('\n'); at != std::string::npos; at = indented.find('\n', at + 6)) {
          indented.replace(at, 1, "\n    ");
        }
        std::cout << "  ! " << indented << "\n";
      }
      last_problem_count = problems.size();
      next_problems_s = elapsed_s() + 10.0;
    }
    std::cout.flush();
  };
  const face::FaceRig* rig = pipeline.retargeter() ? &pipeline.retargeter()->rig() : nullptr;
  FaceView view;
  int exit_code = 0;

  bool windowed = false;
#if MIMIC_HAS_WINDOW
  if (!args.headless && std::getenv("DISPLAY") != nullptr) {
    static const face::FaceMesh kNoMesh;
    auto window = viewer::ViewerWindow::Create(pipeline.mesh() ? *pipeline.mesh() : kNoMesh);
    if (!window.ok()) {
      std::cerr << "mimic live: no window (" << window.status().ToString() << "); running headless\n";
    } else {
      windowed = true;
      bool framed = false;
      viewer::HudState hud;
      while (!done()) {
        const bool fresh = pipeline.UpdateShown();
        const ShownFrame& shown = pipeline.shown();
        if (!framed) {
          const Eigen::AlignedBox3f box = ShownBox(pipeline, shown);
          if (!box.isEmpty()) {
            (*window)->SetFramedBox(box);
            framed = true;
          }
        }
        hud.lines.clear();
        for (auto& [label, value] : pipeline.HealthLines()) hud.lines.push_back({label, value, false});
        hud.problems = pipeline.Problems();
        const viewer::FaceFrame frame = view.Make(shown, rig, (*window)->toggles().muscles);
        if (!(*window)->Frame(frame, &hud)) break;
        if (fresh) pipeline.MarkShown(capture::SteadyNowNs());
        report();
      }
    }
  }
#endif
  if (!windowed && !args.video.empty()) {
    auto size = ParseImageSize(args.video_size);
    if (!size.ok()) return fail(size.status());
    auto context = viewer::OffscreenContext::Create(size->first, size->second);
    if (!context.ok()) return fail(context.status());
    static const face::FaceMesh kNoMesh;
    auto renderer = viewer::FaceRenderer::Create(pipeline.mesh() ? *pipeline.mesh() : kNoMesh);
    if (!renderer.ok()) return fail(renderer.status());
    auto sink = VideoSink::Open(args.video, size->first, size->second, args.video_fps);
    if (!sink.ok()) return fail(sink.status());
    std::optional<viewer::Camera> camera;
    viewer::Image image;
    int64_t video_frames = 0;
    while (!done()) {
      // Video time follows the clock: a frame that took too long to draw is repeated, so the
      // video lasts as long as the session.
      const double due_s = double(video_frames) / double(args.video_fps);
      if (elapsed_s() < due_s) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        report();
        continue;
      }
      const bool fresh = pipeline.UpdateShown();
      const ShownFrame& shown = pipeline.shown();
      if (!camera) {
        const Eigen::AlignedBox3f box = ShownBox(pipeline, shown);
        if (!box.isEmpty()) {
          auto framing =
              viewer::Camera::Framing(box, viewer::View::kFront, float(size->first) / float(size->second));
          if (framing.ok()) camera = *framing;
        }
      }
      if (camera && (fresh || image.rgba.empty())) {
        (*renderer)->Draw(view.Make(shown, rig, false), *camera, size->first, size->second);
        (*context)->ReadPixels(&image);
        if (fresh) pipeline.MarkShown(capture::SteadyNowNs());
      }
      if (!image.rgba.empty()) {
        while (double(video_frames) / double(args.video_fps) <= elapsed_s()) {
          if (Status written = (*sink)->Write(image); !written.ok()) {
            exit_code = fail(written);
            break;
          }
          ++video_frames;
        }
      } else {
        ++video_frames;  // nothing to show yet: the video starts with the first face
      }
      if (exit_code != 0) break;
      report();
    }
    if (Status closed = (*sink)->Close(); !closed.ok()) exit_code = fail(closed);
    std::cout << "video: " << args.video << " (" << video_frames << " frames at " << args.video_fps
              << " fps)\n";
  } else if (!windowed) {
    while (!done()) {
      if (pipeline.UpdateShown()) pipeline.MarkShown(capture::SteadyNowNs());
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      report();
    }
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);

  const Status stopped = pipeline.Stop();
  std::cout << "total " << HealthLine(pipeline, elapsed_s(), sync_box->get()) << "\n";
  if (replay != nullptr) {
    for (const std::string& warning : replay->warnings()) std::cout << "camera replay: " << warning << "\n";
  }
  // What was recorded is reported even when part of it (the audio) failed.
  if (const std::string recorded = pipeline.recording_text(); !recorded.empty())
    std::cout << "recorded " << args.record_dir << ": " << recorded << "\n";
  if (!stopped.ok()) exit_code = fail(stopped);
  if (!args.stats_path.empty()) {
    std::ofstream stats(args.stats_path);
    stats << pipeline.ToJson() << "\n";
    if (!stats) exit_code = fail(IoError(args.stats_path + ": cannot write the stats"));
  }
  return exit_code;
}

void AddLiveCommand(CLI::App& cli, int* exit_code) {
  auto* cmd =
      cli.add_subcommand("live", "Receive a NatNet marker stream, track, retarget and show the face live");
  static LiveArgs args;
  static std::string config_path;
  cmd->add_option("--config",
                  config_path,
                  "Options from a TOML or JSON file (keys as the long flags); flags override it")
      ->check(CLI::ExistingFile);
  cmd->add_option("--natnet", args.natnet, "The server: udp://HOST:DATA_PORT")->capture_default_str();
  cmd->add_option(
      "--template", args.template_path, "The actor's neutral markers (template.csv) to label and drive");
  cmd->add_option("--markerset",
                  args.markerset_path,
                  "Marker set (markerset.json); fitted from the template if left out");
  cmd->add_option("--multicast", args.multicast, "Join this multicast group (Motive: 239.255.42.99)");
  cmd->add_option("--interface", args.interface_ip, "Address of the network interface to receive on")
      ->capture_default_str();
  cmd->add_option("--command-port", args.command_port, "The server's command port (0: the data port - 1)");
  cmd->add_flag("--unicast", args.unicast, "Ask the server to send to this machine (connect + keep-alive)");
  cmd->add_option("--natnet-version", args.natnet_version, "Bitstream to decode and ask for: 3.0, 4.1, ...");
  cmd->add_option("--cameras",
                  args.cameras,
                  "mimic's own cameras instead of NatNet: the calibration file (mimic calib) naming them");
  cmd->add_option("--camera-format", args.camera_format, "GREY, YUYV or MJPG (default: the best offered)");
  cmd->add_option("--camera-fps", args.camera_fps, "Frame rate asked of the cameras")->capture_default_str();
  cmd->add_option(
      "--sync-box",
      args.sync_box,
      "A USB sync box (docs/sync-box.md) that triggers the cameras at --camera-fps: VID:PID[:SERIAL] "
      "in hex; its pulses time the camera sets");
  cmd->add_option(
      "--exposure-us", args.exposure_us, "Manual exposure in microseconds (-1: the camera's own)");
  cmd->add_option("--gain", args.gain, "Manual gain in the camera's units (-1: the camera's own)");
  cmd->add_option("--mask-seconds",
                  args.mask_seconds,
                  "Learn the cameras' reflection mask from this much empty scene before starting");
  cmd->add_option("--camera-replay",
                  args.camera_replay,
                  "Play a recording of the cameras' images (--record-images) in real time instead of the "
                  "cameras, through the same blobs and triangulation; ends when it has played out");
  cmd->add_option(
      "--record", args.record_dir, "Record the session (raw stream and labeled) into this new folder");
  cmd->add_flag("--record-images",
                args.record_images,
                "With --cameras: record the cameras' images too (cameras.journal in the --record folder), to "
                "process the session again or replay it with --camera-replay");
  cmd->add_option("--record-images-every",
                  args.record_images_every,
                  "Record the images of every Nth set only (4 cameras of 640x480 at 120 Hz are 147 MB/s)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--audio-in",
                  args.audio_in,
                  "Record the performer's voice beside the markers (audio.wav in the --record folder): an "
                  "ALSA capture device (default, hw:1,0, plughw:1,0), or file:PATH.wav, a file played in "
                  "real time as a device would deliver it (for tests and machines without a microphone)");
  cmd->add_option("--audio-rate", args.audio_rate_hz, "Sample rate of --audio-in, Hz (mono)")
      ->capture_default_str()
      ->check(CLI::Range(8000u, 384000u));
  cmd->add_option(
      "--restream", args.restream, "Send the labeled markers and the head on as NatNet 3.0: udp://HOST:PORT");
  cmd->add_option(
      "--vmc",
      args.vmc,
      "Send ARKit and VRM blendshapes solved from the markers, and the head, over the VMC protocol: "
      "udp://HOST:PORT (port 39539 if left out)");
  cmd->add_option(
      "--vmc-mapping", args.vmc_mapping, "Blendshape mapping; default: the shipped face/arkit-mapping.json");
  cmd->add_flag("--headless", args.headless, "No window: render to --video, or not at all");
  cmd->add_option("--video", args.video, "With --headless: an MP4 (or a folder of PNGs) of the face");
  cmd->add_option("--video-size", args.video_size, "Size of the video")->capture_default_str();
  cmd->add_option("--video-fps", args.video_fps, "Frame rate of the video")
      ->capture_default_str()
      ->check(CLI::Range(1, 240));
  cmd->add_option("--duration", args.duration_s, "Stop after this many seconds (0: at Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option(
      "--stats", args.stats_path, "Write counters and latency percentiles to this JSON file on exit");
  cmd->add_option("--delay-ms", args.delay_ms, "Show the face this much later (delayed visual feedback)")
      ->check(CLI::Range(0.0, 10000.0));
  cmd->callback([cmd, exit_code] {
    if (!config_path.empty()) {
      Status applied = ApplyConfigFile(config_path, cmd);
      if (!applied.ok()) return FailureReporter("mimic live", exit_code)(applied);
    }
    *exit_code = RunLive(args);
  });
}

void AddRecoverCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("recover",
                                 "Rebuild a session's raw.c3d, labeled.c3d and audio.wav from its journals");
  static std::string dir;
  cmd->add_option("DIR", dir, "The session folder (mimic live --record DIR)")->required();
  cmd->callback([exit_code] {
    int last_percent = -1;
    auto report = WriteSessionC3d(dir, [&](double share) {
      const int percent = int(share * 100.0);
      if (percent / 10 != last_percent / 10) {
        std::fprintf(stderr, "recover: %d %%\n", percent);
        last_percent = percent;
      }
    });
    if (!report.ok()) return FailureReporter("mimic recover", exit_code)(report.status());
    std::cout << "recovered " << dir << ": " << report->ToText() << "\n";
    if (!std::filesystem::exists(std::filesystem::path(dir) / kAudioJournalName)) return;
    auto audio = WriteSessionAudio(dir);
    if (!audio.ok()) return FailureReporter("mimic recover", exit_code)(audio.status());
    std::cout << "recovered " << dir << ": " << audio->ToText() << "\n";
  });
}

}  // namespace mimic::app
