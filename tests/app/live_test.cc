// The live appliance end to end over loopback UDP: a NatNet server replaying the bundled take
// (damaged as networks and servers damage streams) into the pipeline, its counters, the labeling,
// the recorded session, and recovery after the process is killed.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "mimic/app/frame_sequence.h"
#include "mimic/app/live_pipeline.h"
#include "mimic/app/natnet_replay.h"
#include "mimic/app/session_recording.h"
#include "mimic/capture/c3d_reader.h"
#include "mimic/capture/camera_markers.h"
#include "mimic/capture/natnet_client.h"
#include "mimic/capture/natnet_server.h"
#include "mimic/capture/osc.h"
#include "mimic/capture/replay_source.h"
#include "mimic/capture/synthetic_cameras.h"
#include "support/face_camera_rig.h"
#include "support/ict_rig.h"
#include "support/simulated_takes.h"
#include "support/temp_dir.h"

namespace mimic::app {
namespace {

const std::filesystem::path kAssets = MIMIC_ASSET_DIR;
// Under the sanitizers the pipeline runs several times slower than real time and drops frames to
// keep up, so what depends on processing every frame is checked in the plain build only.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
const std::filesystem::path kTake = kAssets / "takes" / "facial-sing.c3d";
constexpr int64_t kTakeFrames = 3000;

uint16_t FreePort() {
  auto probe = capture::UdpSocket::Bind("127.0.0.1", 0);
  EXPECT_TRUE(probe.ok());
  return probe.ok() ? probe->local_port() : 0;
}

TEST(FrameSequence, CountsGapsLateFramesDuplicatesAndRestarts) {
  FrameSequence s;
  EXPECT_EQ(s.Classify(1000), FrameSequence::Kind::kFirst);
  EXPECT_EQ(s.Classify(1001), FrameSequence::Kind::kInOrder);
  EXPECT_EQ(s.Classify(1004), FrameSequence::Kind::kInOrder);  // 1002, 1003 missing
  EXPECT_EQ(s.counts().missing, 2);
  EXPECT_EQ(s.Classify(1002), FrameSequence::Kind::kOutOfOrder);  // a late one fills its hole
  EXPECT_EQ(s.counts().missing, 1);
  EXPECT_EQ(s.Classify(1002), FrameSequence::Kind::kDuplicate);
  EXPECT_EQ(s.Classify(1004), FrameSequence::Kind::kDuplicate);
  EXPECT_EQ(s.Classify(999), FrameSequence::Kind::kOutOfOrder);  // before the run's first frame
  // More than kMaxLateFrames behind the newest: the sender started over.
  EXPECT_EQ(s.Classify(5), FrameSequence::Kind::kRestart);
  EXPECT_EQ(s.first_of_run(), 5);
  EXPECT_EQ(s.Classify(6), FrameSequence::Kind::kInOrder);
  const FrameSequenceCounts& c = s.counts();
  EXPECT_EQ(c.received, 9);
  EXPECT_EQ(c.duplicates, 2);
  EXPECT_EQ(c.out_of_order, 2);
  EXPECT_EQ(c.restarts, 1);
  EXPECT_EQ(c.missing, 1);
}

TEST(NatNetClientServer, ConnectLearnsTheVersionAndUnicastGetsFrames) {
  const uint16_t data_port = FreePort(), command_port = FreePort();
  capture::NatNetServerOptions server_options;
  server_options.destination = {"127.0.0.1", data_port};
  server_options.command_port = command_port;
  server_options.local_ip = "127.0.0.1";
  server_options.version = {4, 1, 0, 0};
  natnet::ModelDefinitions models;
  models.marker_sets.push_back({"face", {"a", "b"}});
  auto server = capture::NatNetServer::Open(server_options, models);
  ASSERT_TRUE(server.ok()) << server.status().ToString();

  capture::NatNetClientOptions client_options;
  client_options.server = {"127.0.0.1", data_port};
  client_options.command_port = command_port;
  client_options.unicast = true;  // frames come to the command socket, kept alive
  client_options.keep_alive_s = 0.05;
  auto client = capture::NatNetClient::Open(client_options);
  ASSERT_TRUE(client.ok()) << client.status().ToString();
  EXPECT_FALSE((*client)->version_confirmed());

  natnet::FrameOfData sent, received;
  sent.labeled_markers.push_back(
      {int32_t(50001), Eigen::Vector3f(0.1f, 0.2f, 0.3f), 0.01f, natnet::kUnlabeled, 0.0002f});
  capture::NatNetDatagram datagram;
  int frames = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (frames < 3 && std::chrono::steady_clock::now() < deadline) {
    sent.frame_number += 1;
    ASSERT_TRUE((*server)->Send(&sent).ok());
    for (int i = 0; i < 5; ++i) {
      auto got = (*client)->Receive(&datagram, 20);
      ASSERT_TRUE(got.ok()) << got.status().ToString();
      if (!*got) continue;
      Status error;
      if ((*client)->Handle(datagram, &received, &error) == capture::NatNetClient::Kind::kFrame &&
          datagram.on_command_socket) {
        ++frames;
        EXPECT_EQ(received.labeled_markers.size(), 1u);
        EXPECT_FLOAT_EQ(received.labeled_markers[0].position_m.y(), 0.2f);
      }
    }
  }
  EXPECT_EQ(frames, 3) << "unicast frames did not arrive";
  ASSERT_TRUE((*client)->version_confirmed());
  EXPECT_EQ((*client)->version(), (natnet::Version{4, 1, 0, 0}));
  ASSERT_EQ((*client)->model_definitions().marker_sets.size(), 1u);
  EXPECT_EQ((*client)->model_definitions().marker_sets[0].marker_names[1], "b");
  EXPECT_GT((*client)->counters().keep_alives_sent, 0);
}

TEST(NatNetClient, SaysWhatToCheckWhenNothingArrives) {
  capture::NatNetClientOptions options;
  options.server = {"127.0.0.1", FreePort()};
  options.multicast_group = "239.255.42.99";
  auto client = capture::NatNetClient::Open(options);
  if (!client.ok()) GTEST_SKIP() << "no multicast here: " << client.status().ToString();
  const std::vector<std::string> lines = (*client)->Diagnose(4.2);
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  EXPECT_NE(text.find("no frames for 4.2 s"), std::string::npos) << text;
  EXPECT_NE(text.find("nothing at all has arrived"), std::string::npos) << text;
  EXPECT_NE(text.find("--interface"), std::string::npos) << text;
  EXPECT_NE(text.find("has not answered"), std::string::npos) << text;
}

struct LiveRun {
  NatNetReplayCounts sent;
  std::unique_ptr<LivePipeline> pipeline;
};

// Streams the bundled take (`speed` times real time) into a live pipeline with the take's
// template (or none: points only), recording into `record_dir` when given.
// Frames of a take in which at least one marker has data.
int64_t FramesWithPoints(const Session& session) {
  int64_t frames = 0;
  for (int64_t f = 0; f < session.frame_count(); ++f) {
    const auto markers = session.Frame(f);
    frames += std::any_of(markers.begin(), markers.end(), [](const MarkerPoint& m) { return m.valid; });
  }
  return frames;
}

// `configure` may change the options; `during` runs every 100 frames sent.
LiveRun RunTake(const StreamFaults& faults,
                double speed,
                bool with_template,
                const std::filesystem::path& record_dir = {},
                const std::function<void(LiveOptions*)>& configure = {},
                const std::function<void(LivePipeline&)>& during = {}) {
  LiveRun run;
  const uint16_t data_port = FreePort(), command_port = FreePort();
  LiveOptions options;
  options.natnet.server = {"127.0.0.1", data_port};
  options.natnet.command_port = command_port;
  options.record_dir = record_dir;
  if (with_template) {
    auto marker_template = tracking::ReadTemplateCsv(kAssets / "takes" / "facial-sing.template.csv");
    EXPECT_TRUE(marker_template.ok()) << marker_template.status().ToString();
    options.marker_template = *marker_template;
    options.rig = &testing::ShippedIctRig();
  }
  if (configure) configure(&options);
  auto pipeline = LivePipeline::Create(std::move(options));
  EXPECT_TRUE(pipeline.ok()) << pipeline.status().ToString();
  if (!pipeline.ok()) return run;
  run.pipeline = std::move(pipeline.value());
  EXPECT_TRUE(run.pipeline->Start().ok());
  NatNetReplayOptions replay;
  replay.server.destination = {"127.0.0.1", data_port};
  replay.server.command_port = command_port;
  replay.server.local_ip = "127.0.0.1";
  replay.speed = speed;
  replay.faults = faults;
  std::atomic<bool> stop{false};
  auto sent = ReplayToNatNet(kTake, replay, stop, [&](const NatNetReplayCounts& c) {
    if (during && c.frames % 100 == 0) during(*run.pipeline);
  });
  EXPECT_TRUE(sent.ok()) << sent.status().ToString();
  if (sent.ok()) run.sent = *sent;
  // Everything sent has arrived once the counters stop moving.
  int64_t last = -1;
  while (run.pipeline->counters().datagrams.load() != last) {
    last = run.pipeline->counters().datagrams.load();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  EXPECT_TRUE(run.pipeline->Stop().ok());
  return run;
}

// The damage all at once: every counter is exact, labeling holds, and the record keeps
// every frame that arrived, in its place.
TEST(LivePipeline, DamagedStreamCountsExactlyAndRecordsEveryFrameThatArrived) {
  mimic::testing::TempDir dir;
  StreamFaults faults;
  faults.loss = 0.05;
  faults.duplicate = 0.02;
  faults.reorder = 0.02;
  faults.truncate = 0.01;
  faults.garbage = 0.01;
  faults.seed = 7;
  const LiveRun run = RunTake(faults, 5.0, true, dir / "session");
  ASSERT_NE(run.pipeline, nullptr);
  const NatNetReplayCounts& sent = run.sent;
  const LiveCounters& c = run.pipeline->counters();
  EXPECT_EQ(sent.frames, kTakeFrames);
  EXPECT_GT(sent.lost, 100);
  EXPECT_GT(sent.duplicated, 20);
  EXPECT_GT(sent.reordered, 20);
  // Two commands answered (server info, model definitions) besides the stream.
  EXPECT_EQ(c.datagrams.load(), sent.datagrams + 2);
  EXPECT_EQ(c.decode_errors.load(), sent.truncated + sent.garbage);
  EXPECT_EQ(c.frames.load(), kTakeFrames - sent.lost - sent.truncated + sent.duplicated);
  EXPECT_EQ(c.duplicates.load(), sent.duplicated);
  EXPECT_EQ(c.out_of_order.load(), sent.reordered);
  EXPECT_EQ(c.missing.load(), sent.lost + sent.truncated);
  EXPECT_EQ(c.restarts.load(), 0);
  EXPECT_EQ(c.recorded_datagrams.load(), c.datagrams.load());
  EXPECT_EQ(c.record_dropped.load(), 0);
  EXPECT_TRUE(c.acquired.load());
  // Found once, and never lost, when every frame was processed.
  if (c.dropped.load() == 0) {
    EXPECT_EQ(c.acquisitions.load(), 1);
  }
  // Tracked frames = received, less duplicates and late ones, less what the pipeline dropped.
  EXPECT_EQ(c.processed.load() + c.dropped.load(), c.frames.load() - sent.duplicated - sent.reordered);

  auto raw = capture::ReadC3d(dir / "session" / kRawC3dName);
  ASSERT_TRUE(raw.ok()) << raw.status().ToString();
  EXPECT_EQ(raw->session.frame_count(), kTakeFrames);
  EXPECT_EQ(raw->session.first_frame_number, 1);
  // Every frame number that arrived intact, the late ones in their place.
  EXPECT_EQ(FramesWithPoints(raw->session), kTakeFrames - sent.lost - sent.truncated);
  auto labeled = capture::ReadC3d(dir / "session" / kLabeledC3dName);
  ASSERT_TRUE(labeled.ok()) << labeled.status().ToString();
  EXPECT_EQ(labeled->session.labels.size(), 37u);
  // Every tracked frame, in its place; the file ends with the last one tracked.
  EXPECT_EQ(c.recorded_frames.load(), c.processed.load());
  EXPECT_GE(labeled->session.frame_count(), c.processed.load());
  EXPECT_LE(labeled->session.frame_count(), raw->session.frame_count());
}

// A sender that restarts with lower frame numbers, then pauses for 10 s: the pipeline counts the
// restart, picks the stream up again after the silence and keeps labeling.
TEST(LivePipeline, SenderRestartAndTenSecondPauseAreRecoveredFrom) {
  mimic::testing::TempDir dir;
  StreamFaults faults;
  faults.restart_after_frames = 1000;
  faults.pause_after_frames = 1500;
  faults.pause_s = 10.0;
  const LiveRun run = RunTake(faults, 5.0, true, dir / "session");
  ASSERT_NE(run.pipeline, nullptr);
  const LiveCounters& c = run.pipeline->counters();
  EXPECT_EQ(run.sent.restarts, 1);
  EXPECT_EQ(c.restarts.load(), 1);
  EXPECT_EQ(c.frames.load(), kTakeFrames);
  EXPECT_EQ(c.missing.load(), 0);
  EXPECT_TRUE(c.acquired.load());
  auto raw = capture::ReadC3d(dir / "session" / kRawC3dName);
  ASSERT_TRUE(raw.ok()) << raw.status().ToString();
  // The restart continues the file: all frames, in the order they came.
  EXPECT_EQ(raw->session.frame_count(), kTakeFrames);
  ASSERT_EQ(raw->session.events.size(), 1u);
  EXPECT_EQ(raw->session.events[0].label, "stream restarted");
}

// The labeled markers and the head go on as NatNet 3.0, and the face is shown --delay-ms later.
TEST(LivePipeline, RestreamsLabeledMarkersAndDelaysTheFaceShown) {
  const uint16_t restream_port = FreePort();
  auto listener = capture::UdpSocket::Bind("127.0.0.1", restream_port);
  ASSERT_TRUE(listener.ok());
  std::atomic<bool> done{false};
  std::atomic<int64_t> frames{0}, max_markers{0}, head_tracked{0};
  std::jthread receiver([&] {
    std::vector<uint8_t> buffer(65536);
    natnet::FrameOfData frame;
    while (!done.load()) {
      sockaddr_in from{};
      auto n = listener->Receive(buffer, 50, &from);
      if (!n.ok() || *n == 0) continue;
      auto header = natnet::DecodeHeader(std::span(buffer).first(*n));
      if (!header.ok() || header->id != natnet::MessageId::kFrameOfData) continue;
      if (!natnet::DecodeFrameOfData(
               std::span(buffer).subspan(4, header->payload_bytes), {3, 0, 0, 0}, &frame)
               .ok()) {
        continue;
      }
      ++frames;
      max_markers = std::max<int64_t>(max_markers, int64_t(frame.labeled_markers.size()));
      if (frame.rigid_bodies.size() == 1 && frame.rigid_bodies[0].tracked) ++head_tracked;
    }
  });
  int64_t shown_checks = 0, shown_too_early = 0;
  const LiveRun run = RunTake(
      {},
      2.0,
      true,
      {},
      [&](LiveOptions* options) {
        options->restream = capture::UdpEndpoint{"127.0.0.1", restream_port};
        options->delay_ms = 300.0;
      },
      [&](LivePipeline& pipeline) {
        if (!pipeline.UpdateShown()) return;
        ++shown_checks;
        const int64_t age_ns = capture::SteadyNowNs() - pipeline.shown().arrival_ns;
        shown_too_early += age_ns < 290'000'000;
      });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  done = true;
  receiver.join();
  ASSERT_NE(run.pipeline, nullptr);
  EXPECT_EQ(frames.load(), run.pipeline->counters().processed.load());
  EXPECT_EQ(max_markers.load(), 37);
  EXPECT_GT(head_tracked.load(), frames.load() * 9 / 10);
  EXPECT_GT(shown_checks, 10);
  EXPECT_EQ(shown_too_early, 0);
}

// VMC out: every processed frame becomes one VMC frame (the head, OK, T, every blendshape, Apply
// last) that an OSC decoder reads; a receiver that is not there costs failures, never frames.
TEST(LivePipeline, SendsVmcEveryFrameAndAMissingReceiverNeverStallsIt) {
  const uint16_t vmc_port = FreePort();
  auto listener = capture::UdpSocket::Bind("127.0.0.1", vmc_port);
  ASSERT_TRUE(listener.ok());
  std::atomic<bool> done{false};
  std::atomic<int64_t> applies{0}, complete{0}, bad{0};
  std::atomic<float> max_jaw{0.0f};
  std::jthread receiver([&] {
    std::vector<uint8_t> buffer(65536);
    std::vector<capture::osc::Message> messages;
    std::set<std::string> names;
    bool head = false;
    while (!done.load()) {
      sockaddr_in from{};
      auto n = listener->Receive(buffer, 50, &from);
      if (!n.ok() || *n == 0) continue;
      if (!capture::osc::DecodePacket(std::span(buffer).first(*n), &messages).ok()) {
        ++bad;
        continue;
      }
      for (const auto& m : messages) {
        if (m.address == "/VMC/Ext/Bone/Pos") {
          head = std::get<std::string_view>(m.arguments[0]) == "Head";
          for (size_t a = 1; a < m.arguments.size(); ++a)
            head = head && std::isfinite(std::get<float>(m.arguments[a]));
        } else if (m.address == "/VMC/Ext/Blend/Val") {
          const std::string name(std::get<std::string_view>(m.arguments[0]));
          names.insert(name);
          const float v = std::get<float>(m.arguments[1]);
          if (!(v >= 0.0f && v <= 1.0f)) ++bad;
          if (name == "jawOpen") max_jaw = std::max(max_jaw.load(), v);
        } else if (m.address == "/VMC/Ext/Blend/Apply") {
          ++applies;
          // 52 ARKit names and 17 VRM presets, and the head, in the frame Apply closes.
          if (names.size() == 69 && names.count("mouthSmileLeft") && names.count("Blink_R") && head)
            ++complete;
          names.clear();
          head = false;
        }
      }
    }
  });
  const LiveRun run = RunTake({}, 5.0, true, {}, [&](LiveOptions* options) {
    options->vmc = "udp://127.0.0.1:" + std::to_string(vmc_port);
    options->vmc_mapping = kAssets / "face" / "arkit-mapping.json";
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  done = true;
  receiver.join();
  ASSERT_NE(run.pipeline, nullptr);
  const LiveCounters& c = run.pipeline->counters();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_GT(c.processed.load(), 0);
  EXPECT_EQ(c.vmc_frames.load(), c.processed.load());
  EXPECT_EQ(c.vmc_failures.load(), 0);
  EXPECT_EQ(applies.load(), c.processed.load());
  EXPECT_EQ(complete.load(), applies.load());
  EXPECT_GT(max_jaw.load(), 0.05f);  // the singer's jaw moves
  EXPECT_GT(run.pipeline->Latencies().vmc.count, 0);

  // Nobody on the port: the kernel refuses, the pipeline goes on.
  const uint16_t closed_port = FreePort();
  const LiveRun orphan = RunTake({}, 5.0, true, {}, [&](LiveOptions* options) {
    options->vmc = "udp://127.0.0.1:" + std::to_string(closed_port);
    options->vmc_mapping = kAssets / "face" / "arkit-mapping.json";
  });
  ASSERT_NE(orphan.pipeline, nullptr);
  const LiveCounters& o = orphan.pipeline->counters();
  EXPECT_GT(o.vmc_failures.load(), 0);
  EXPECT_EQ(o.vmc_frames.load() + o.vmc_failures.load(), o.processed.load());
  // Every frame that came was processed or, where the machine fell behind, skipped: none is
  // stuck behind a send.
  EXPECT_EQ(o.processed.load() + o.dropped.load(), o.frames.load());
  EXPECT_EQ(o.frames.load(), kTakeFrames);
}

// A full disk (here a file-size limit) stops the recording loudly; the face goes on.
TEST(LiveRecording, DiskErrorStopsTheRecordingNotTheFace) {
  mimic::testing::TempDir dir;
  const uint16_t data_port = FreePort(), command_port = FreePort();
  std::vector<std::string> args = {MIMIC_BINARY,
                                   "live",
                                   "--natnet",
                                   "udp://127.0.0.1:" + std::to_string(data_port),
                                   "--command-port",
                                   std::to_string(command_port),
                                   "--record",
                                   (dir / "session").string(),
                                   "--headless",
                                   "--duration",
                                   "4",
                                   "--stats",
                                   (dir / "stats.json").string()};
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // 200 kB of journal, a second or so of the take, then writes fail with EFBIG.
    const rlimit limit{200'000, 200'000};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    const int null_fd = ::open("/dev/null", O_WRONLY);
    ::dup2(null_fd, 1);
    ::dup2(null_fd, 2);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(MIMIC_BINARY, argv.data());
    ::_exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  NatNetReplayOptions replay;
  replay.server.destination = {"127.0.0.1", data_port};
  replay.server.command_port = command_port;
  replay.server.local_ip = "127.0.0.1";
  std::atomic<bool> stop{false};
  std::jthread sender([&] { (void)ReplayToNatNet(kTake, replay, stop); });
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  stop = true;
  sender.join();
  // The session failed (exit 1) but ran its course: the stats say how far the face got.
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  std::ifstream stats_file(dir / "stats.json");
  const auto stats = nlohmann::json::parse(stats_file, nullptr, false);
  ASSERT_FALSE(stats.is_discarded());
  EXPECT_TRUE(stats["recording_failed"].get<bool>());
  // Well past the point the disk filled (about 130 datagrams in).
  EXPECT_GT(stats["processed"].get<int64_t>(), kSanitized ? 0 : 250);
}

TEST(LivePipeline, WithoutATemplateItReceivesRecordsAndShowsThePoints) {
  mimic::testing::TempDir dir;
  const LiveRun run = RunTake({}, 10.0, false, dir / "session");
  ASSERT_NE(run.pipeline, nullptr);
  EXPECT_EQ(run.pipeline->counters().frames.load(), kTakeFrames);
  EXPECT_TRUE(run.pipeline->UpdateShown());
  EXPECT_GT(run.pipeline->shown().captured_mm.size(), 30u);
  EXPECT_TRUE(run.pipeline->shown().positions_mm.empty());
  EXPECT_TRUE(std::filesystem::exists(dir / "session" / kRawC3dName));
  EXPECT_FALSE(std::filesystem::exists(dir / "session" / kLabeledC3dName));
}

// mimic's own cameras in NatNet's place: a simulated performance rendered through four cameras in
// front of the face, blobs triangulated, then tracked, retargeted and recorded as a network
// session would be. The record holds the triangulated points, within half a millimetre of where
// the markers were.
TEST(LivePipeline, CamerasFeedThePipelineAsNatNetDoes) {
  mimic::testing::TempDir dir;
  const app::SimulatedCapture take = mimic::testing::Simulate(2.0, 5, app::FaultLevel::kNone);
  const tracking::MarkerTemplate& marker_template = take.marker_template;
  // Aim the cameras at the face: its markers lie in front of the headband's, spread least along
  // the way the face looks.
  Eigen::Vector3d face = Eigen::Vector3d::Zero(), band = Eigen::Vector3d::Zero();
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  const std::vector<size_t> face_markers = marker_template.IndicesWithRole(tracking::MarkerRole::kFace);
  const std::vector<size_t> band_markers = marker_template.IndicesWithRole(tracking::MarkerRole::kHead);
  for (size_t i : face_markers) face += marker_template.markers[i].position_mm / double(face_markers.size());
  for (size_t i : band_markers) band += marker_template.markers[i].position_mm / double(band_markers.size());
  for (size_t i : face_markers) {
    const Eigen::Vector3d d = marker_template.markers[i].position_mm - face;
    spread += d * d.transpose();
  }
  Eigen::Vector3d forward = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(spread).eigenvectors().col(0);
  if (forward.dot(face - band) < 0.0) forward = -forward;

  const Session& truth = take.truth;
  capture::SyntheticRigOptions rig;
  rig.cameras = mimic::testing::FaceCameraArc(6, face, forward);
  rig.frames_per_second = truth.point_rate_hz;
  rig.sets = truth.frame_count();
  rig.real_time = true;
  rig.image.marker_diameter_mm = 4.0;
  rig.image.noise_sigma_dn = 2.0;
  // In real time the rig's clock starts at the steady clock of the first set.
  rig.markers = [&truth, start_ns = int64_t{-1}](int64_t time_ns, std::vector<Eigen::Vector3d>* out) mutable {
    if (start_ns < 0) start_ns = time_ns;
    const int64_t f = std::clamp<int64_t>(
        std::llround(double(time_ns - start_ns) * 1e-9 * truth.point_rate_hz), 0, truth.frame_count() - 1);
    out->clear();
    for (const MarkerPoint& m : truth.Frame(f)) out->push_back(m.position_mm);
  };
  auto cameras = capture::SyntheticCameraRig::Create(rig);
  ASSERT_TRUE(cameras.ok()) << cameras.status().ToString();
  auto source = capture::CameraMarkerSource::Create(std::move(cameras.value()), rig.cameras);
  ASSERT_TRUE(source.ok()) << source.status().ToString();

  LiveOptions options;
  options.cameras = std::move(source.value());
  options.marker_template = marker_template;
  options.rig = &testing::ShippedIctRig();
  options.record_dir = dir / "session";
  auto pipeline = LivePipeline::Create(options);
  ASSERT_TRUE(pipeline.ok()) << pipeline.status().ToString();
  ASSERT_TRUE((*pipeline)->Start().ok());
  const LiveCounters& c = (*pipeline)->counters();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (c.frames.load() < truth.frame_count() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::vector<std::pair<std::string, std::string>> health = (*pipeline)->HealthLines();
  ASSERT_TRUE((*pipeline)->Stop().ok());

  EXPECT_EQ(c.frames.load(), truth.frame_count());
  EXPECT_EQ(c.missing.load(), 0);
  EXPECT_TRUE(c.acquired.load());
  EXPECT_EQ(c.recorded_datagrams.load(), truth.frame_count());
  if (!kSanitized) {
    EXPECT_GE(c.last_labeled.load(), int64_t(marker_template.size()) - 6);
  }
  const auto camera_line = std::find_if(
      health.begin(), health.end(), [](const auto& line) { return line.first == "camera face-0"; });
  ASSERT_NE(camera_line, health.end());
  EXPECT_NE(camera_line->second.find(" 0 dropped"), std::string::npos) << camera_line->second;

  auto raw = capture::ReadC3d(dir / "session" / kRawC3dName);
  ASSERT_TRUE(raw.ok()) << raw.status().ToString();
  ASSERT_EQ(raw->session.frame_count(), truth.frame_count());
  std::vector<double> errors;
  for (int64_t f = 0; f < truth.frame_count(); f += 10) {
    for (const MarkerPoint& p : raw->session.Frame(f)) {
      if (!p.valid) continue;
      double nearest = 1e300;
      for (const MarkerPoint& t : truth.Frame(f))
        nearest = std::min(nearest, (t.position_mm - p.position_mm).norm());
      errors.push_back(nearest);
    }
  }
  ASSERT_GT(errors.size(), 20u * marker_template.size() * 9 / 10);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.5);
  EXPECT_LT(errors[errors.size() * 95 / 100], 1.0);
  std::printf("camera session: %zu points, error median %.3f / p95 %.3f / p99 %.3f mm\n",
              errors.size(),
              errors[errors.size() / 2],
              errors[errors.size() * 95 / 100],
              errors[errors.size() * 99 / 100]);
}

// `mimic live --record` killed with SIGKILL mid-session: `mimic recover` rebuilds both C3D files
// with every frame that arrived until at most 1 s before the kill.
TEST(LiveRecording, RecoverAfterSigkillKeepsAllButTheLastSecond) {
  mimic::testing::TempDir dir;
  const std::filesystem::path session = dir / "session";
  const uint16_t data_port = FreePort(), command_port = FreePort();
  const std::string natnet = "udp://127.0.0.1:" + std::to_string(data_port);
  const std::string command = std::to_string(command_port);
  const std::string template_path = (kAssets / "takes" / "facial-sing.template.csv").string();
  std::vector<std::string> args = {MIMIC_BINARY,
                                   "live",
                                   "--natnet",
                                   natnet,
                                   "--command-port",
                                   command,
                                   "--template",
                                   template_path,
                                   "--record",
                                   session.string(),
                                   "--headless",
                                   "--duration",
                                   "60"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  pid_t child = 0;
  ASSERT_EQ(posix_spawn(&child, MIMIC_BINARY, &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  // The journals exist once the pipeline is set up and listening.
  const auto ready_by = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!std::filesystem::exists(session / kLabeledJournalName) &&
         std::chrono::steady_clock::now() < ready_by) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(std::filesystem::exists(session / kLabeledJournalName));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));

  NatNetReplayOptions replay;
  replay.server.destination = {"127.0.0.1", data_port};
  replay.server.command_port = command_port;
  replay.server.local_ip = "127.0.0.1";
  std::atomic<bool> stop{false};
  std::atomic<int64_t> sent{0};
  std::jthread sender([&] {
    (void)ReplayToNatNet(kTake, replay, stop, [&](const NatNetReplayCounts& c) { sent = c.frames; });
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const int64_t sent_a_second_before_the_kill = sent.load();
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  ASSERT_EQ(::kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status));
  stop = true;
  sender.join();
  ASSERT_GT(sent_a_second_before_the_kill, 50);
  EXPECT_FALSE(std::filesystem::exists(session / kRawC3dName));

  const std::string recover =
      std::string(MIMIC_BINARY) + " recover " + session.string() + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(recover.c_str()), 0);
  for (const char* name : {kRawC3dName, kLabeledC3dName}) {
    auto take = capture::ReadC3d(session / name);
    ASSERT_TRUE(take.ok()) << take.status().ToString();
    const int64_t frames_with_points = FramesWithPoints(take->session);
    // The raw record keeps every datagram; the labeled one every frame processed, which is all of
    // them unless the pipeline could not keep up.
    const bool raw = std::string(name) == kRawC3dName;
    EXPECT_GE(frames_with_points, raw || !kSanitized ? sent_a_second_before_the_kill : 1) << name;
    EXPECT_EQ(take->session.first_frame_number, 1) << name;
  }
}

}  // namespace
}  // namespace mimic::app
