// The live appliance end to end over loopback UDP: a NatNet server replaying the bundled take
// (damaged as networks and servers damage streams) into the pipeline, its counters, the labeling,
// the recorded session with the performer's voice beside it, and recovery after the process is
// killed.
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

#include "audio_capture.h"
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
#include "mimic/speech/audio.h"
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

constexpr unsigned kAudioRate = 48000;

// A quiet 220 Hz tone with a click every 0.25 s: no two neighbouring samples are alike, so a
// sample lost, doubled or shifted shows.
speech::Audio ClickTrain(double seconds) {
  speech::Audio audio;
  audio.sample_rate = kAudioRate;
  audio.samples.resize(size_t(seconds * kAudioRate));
  for (size_t i = 0; i < audio.samples.size(); ++i) {
    audio.samples[i] =
        i % (kAudioRate / 4) == 0 ? 0.9f : float(0.1 * std::sin(2.0 * M_PI * 220.0 * double(i) / kAudioRate));
  }
  return audio;
}

// `mimic ARGS...` in the background, stdout and stderr into `log`.
pid_t SpawnMimic(std::vector<std::string> args, const std::filesystem::path& log) {
  args.insert(args.begin(), MIMIC_BINARY);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t child = 0;
  const int spawned = posix_spawn(&child, MIMIC_BINARY, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  EXPECT_EQ(spawned, 0);
  return spawned == 0 ? child : -1;
}

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

nlohmann::json ReadJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in, nullptr, false);
}

// Arrival times (steady clock) of the frames in a session's raw journal, in the order they came.
std::vector<int64_t> FrameArrivals(const std::filesystem::path& session) {
  std::vector<int64_t> arrivals;
  auto reader = capture::JournalReader::Open(session / kRawJournalName);
  EXPECT_TRUE(reader.ok()) << reader.status().ToString();
  if (!reader.ok()) return arrivals;
  capture::JournalRecord record;
  while (true) {
    auto more = reader->Next(&record);
    if (!more.ok() || !*more) break;
    auto header = natnet::DecodeHeader(record.payload);
    if (header.ok() && header->id == natnet::MessageId::kFrameOfData) arrivals.push_back(record.time_ns);
  }
  return arrivals;
}

// Waits until `path` holds more than `bytes`, or 60 s.
bool WaitForGrowth(const std::filesystem::path& path, uintmax_t bytes) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline) {
    std::error_code ec;
    if (std::filesystem::file_size(path, ec) > bytes && !ec) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

TEST(AudioCapture, AFilePlaysInRealTimeStampedOnTheSteadyClock) {
  mimic::testing::TempDir dir;
  const speech::Audio source = ClickTrain(0.205);  // 20 periods of 10 ms and a half one
  ASSERT_TRUE(speech::WriteWav(dir / "voice.wav", source, speech::SampleFormat::kFloat32).ok());
  auto capture = OpenAudioCapture("file:" + (dir / "voice.wav").string(), kAudioRate);
  ASSERT_TRUE(capture.ok()) << capture.status().ToString();
  ASSERT_EQ((*capture)->period_frames(), 480u);
  std::vector<float> period(480), played;
  std::vector<int64_t> starts;
  while (!(*capture)->finished()) {
    int64_t start_ns = 0;
    auto got = (*capture)->Read(period, &start_ns, 50);
    ASSERT_TRUE(got.ok()) << got.status().ToString();
    if (*got == 0) continue;
    // Delivered once its last sample is due, never earlier, as a device delivers.
    EXPECT_GE(capture::SteadyNowNs(), start_ns + int64_t(*got) * 1'000'000'000 / kAudioRate);
    starts.push_back(start_ns);
    played.insert(played.end(), period.begin(), period.begin() + long(*got));
  }
  EXPECT_EQ(played, source.samples);
  ASSERT_EQ(starts.size(), 21u);
  // The stamps advance with the samples, exactly.
  for (size_t k = 0; k < starts.size(); ++k) EXPECT_EQ(starts[k] - starts[0], int64_t(k) * 10'000'000) << k;
}

TEST(AudioCapture, ErrorsNameTheFileOrTheDevice) {
  mimic::testing::TempDir dir;
  const std::string missing = (dir / "no-such-voice.wav").string();
  auto absent = OpenAudioCapture("file:" + missing, kAudioRate);
  ASSERT_FALSE(absent.ok());
  EXPECT_NE(absent.status().message().find(missing), std::string::npos) << absent.status().ToString();

  speech::Audio cd = ClickTrain(0.1);
  cd.sample_rate = 44100;
  ASSERT_TRUE(speech::WriteWav(dir / "cd.wav", cd).ok());
  auto mismatched = OpenAudioCapture("file:" + (dir / "cd.wav").string(), kAudioRate);
  ASSERT_FALSE(mismatched.ok());
  EXPECT_NE(mismatched.status().message().find("--audio-rate 44100"), std::string::npos)
      << mismatched.status().ToString();

  auto device = OpenAudioCapture("hw:97,0", kAudioRate);
  ASSERT_FALSE(device.ok());
  EXPECT_NE(device.status().message().find("audio input hw:97,0"), std::string::npos)
      << device.status().ToString();
}

// ALSA's null device stands in for a card: opened, configured and read as one would be.
TEST(AudioCapture, AnAlsaDeviceDeliversStampedPeriods) {
  auto capture = OpenAudioCapture("null", kAudioRate);
  ASSERT_TRUE(capture.ok()) << capture.status().ToString();
  EXPECT_EQ((*capture)->rate_hz(), kAudioRate);
  std::vector<float> period((*capture)->period_frames());
  for (int i = 0; i < 3; ++i) {
    int64_t start_ns = 0;
    auto got = (*capture)->Read(period, &start_ns, 100);
    ASSERT_TRUE(got.ok()) << got.status().ToString();
    EXPECT_EQ(*got, period.size());
    EXPECT_LT(start_ns, capture::SteadyNowNs());
    EXPECT_EQ(std::count(period.begin(), period.end(), 0.0f), long(period.size()));  // null is silent
  }
  EXPECT_EQ((*capture)->overruns(), 0);
}

// A clapperboard: the audio input hears a clap the moment a chosen marker frame leaves the
// sender. Found in audio.wav and placed by audio.json, the clap must land on that frame among the
// frames the raw journal records, using nothing but the recording.
TEST(LiveAudio, AClapLandsOnTheMarkerFrameSentWithIt) {
  mimic::testing::TempDir dir;
  const std::filesystem::path session = dir / "session";
  constexpr int64_t kClapFrame = 240, kLastFrame = 360;  // 2 s and 3 s into the take
  std::atomic<int64_t> clap_ns{0};
  // Raised before the clap's time is read, so a period being filled meanwhile waits for it.
  std::atomic<bool> clap_pending{false};
  const uint16_t data_port = FreePort(), command_port = FreePort();
  LiveOptions options;
  options.natnet.server = {"127.0.0.1", data_port};
  options.natnet.command_port = command_port;
  options.record_dir = session;
  options.open_audio = [&clap_ns, &clap_pending]() -> Result<std::unique_ptr<AudioCapture>> {
    return std::unique_ptr<AudioCapture>(std::make_unique<PacedAudioCapture>(
        "clapperboard",
        kAudioRate,
        AudioPeriodFrames(kAudioRate),
        [&clap_ns, &clap_pending](int64_t, int64_t start_ns, std::span<float> period) {
          std::fill(period.begin(), period.end(), 0.0f);
          // Filled once the period is over, so a clap made during it is known.
          while (clap_pending.load() && clap_ns.load() == 0) std::this_thread::yield();
          const int64_t clap = clap_ns.load();
          if (clap == 0) return period.size();
          const int64_t at = std::llround(double(clap - start_ns) * 1e-9 * kAudioRate);
          if (at >= 0 && at < int64_t(period.size())) period[size_t(at)] = 1.0f;
          return period.size();
        }));
  };
  auto pipeline = LivePipeline::Create(options);
  ASSERT_TRUE(pipeline.ok()) << pipeline.status().ToString();
  ASSERT_TRUE((*pipeline)->Start().ok());
  NatNetReplayOptions replay;
  replay.server.destination = {"127.0.0.1", data_port};
  replay.server.command_port = command_port;
  replay.server.local_ip = "127.0.0.1";
  std::atomic<bool> stop{false};
  auto sent = ReplayToNatNet(kTake, replay, stop, [&](const NatNetReplayCounts& c) {
    if (c.frames == kClapFrame) {
      clap_pending = true;
      clap_ns = capture::SteadyNowNs();
    }
    if (c.frames == kLastFrame) stop = true;
  });
  ASSERT_TRUE(sent.ok()) << sent.status().ToString();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_TRUE((*pipeline)->Stop().ok());
  EXPECT_NE((*pipeline)->recording_text().find("audio.wav"), std::string::npos);

  auto audio = speech::ReadAudio(session / kAudioWavName);
  ASSERT_TRUE(audio.ok()) << audio.status().ToString();
  EXPECT_EQ(audio->sample_rate, kAudioRate);
  const auto loudest = std::max_element(audio->samples.begin(), audio->samples.end());
  ASSERT_EQ(*loudest, 1.0f);
  EXPECT_EQ(std::count(audio->samples.begin(), audio->samples.end(), 1.0f), 1);
  const auto info = ReadJson(session / kAudioInfoName);
  ASSERT_FALSE(info.is_discarded());
  ASSERT_TRUE(info["offset_s"].is_number());
  EXPECT_EQ(info["source"], "clapperboard");
  EXPECT_EQ(info["overruns"], 0);
  EXPECT_EQ(info["samples"], int64_t(audio->samples.size()));
  EXPECT_EQ(info["first_marker_frame_number"], 1);
  // The audio ran before the first frame came: it starts before it.
  EXPECT_LT(info["offset_s"].get<double>(), 0.0);

  // On the pipeline's clock the clap sits where it was made, to the sample.
  const double clap_sample = double(loudest - audio->samples.begin());
  const double clap_s = info["offset_s"].get<double>() + clap_sample / kAudioRate;
  const int64_t first_arrival_ns = info["first_marker_arrival_ns"].get<int64_t>();
  EXPECT_NEAR(clap_s, double(clap_ns.load() - first_arrival_ns) * 1e-9, 2.0 / kAudioRate);
  // Among the recorded frames, the clap falls on the one sent with it: the nearest arrival is that
  // frame's, or the next one's when loopback took it more than half a frame (4 ms) to arrive
  // (which the sanitizers' slower receive thread may stretch to a few frames).
  const std::vector<int64_t> arrivals = FrameArrivals(session);
  ASSERT_EQ(int64_t(arrivals.size()), kLastFrame);
  ASSERT_EQ(arrivals[0], first_arrival_ns);
  int64_t nearest = 0;
  for (size_t k = 0; k < arrivals.size(); ++k) {
    const double t_s = double(arrivals[k] - first_arrival_ns) * 1e-9;
    if (std::abs(t_s - clap_s) <
        std::abs(double(arrivals[size_t(nearest)] - first_arrival_ns) * 1e-9 - clap_s))
      nearest = int64_t(k);
  }
  const int64_t nearest_frame = nearest + 1;  // frame numbers start at 1
  std::printf("clap: %+.1f us from where it was made; %+.3f ms from frame %lld's arrival\n",
              (clap_s - double(clap_ns.load() - first_arrival_ns) * 1e-9) * 1e6,
              (clap_s - double(arrivals[size_t(kClapFrame - 1)] - first_arrival_ns) * 1e-9) * 1e3,
              (long long)kClapFrame);
  EXPECT_GE(nearest_frame, kClapFrame);
  // A frame takes 8.3 ms; a loaded machine may deliver the clap's datagram a few frames late.
  EXPECT_LE(nearest_frame, kClapFrame + 3);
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

// `mimic live --audio-in file:...` as a user runs it, stopped with Ctrl-C: audio.wav is the file's
// samples from its start, exactly, for as long as the session ran, and audio.json places it against
// the markers. The bounds come from the test's own stamps on the same (system-wide) clock.
TEST(LiveAudio, CtrlCLeavesTheVoiceBesideTheMarkers) {
  mimic::testing::TempDir dir;
  const std::filesystem::path session = dir / "session";
  // 16-bit, as most recordings are: what is played is the file's samples as read.
  ASSERT_TRUE(speech::WriteWav(dir / "voice.wav", ClickTrain(30.0)).ok());
  auto source = speech::ReadAudio(dir / "voice.wav");
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  const uint16_t data_port = FreePort(), command_port = FreePort();
  const int64_t launched_ns = capture::SteadyNowNs();
  const pid_t child = SpawnMimic({"live",
                                  "--natnet",
                                  "udp://127.0.0.1:" + std::to_string(data_port),
                                  "--command-port",
                                  std::to_string(command_port),
                                  "--record",
                                  session.string(),
                                  "--audio-in",
                                  "file:" + (dir / "voice.wav").string(),
                                  "--headless",
                                  "--duration",
                                  "60"},
                                 dir / "live.log");
  ASSERT_GT(child, 0);
  // Audio is being captured once its journal grows past what it first held (its header).
  ASSERT_TRUE(WaitForGrowth(session / kAudioJournalName, 0)) << ReadText(dir / "live.log");
  std::error_code size_error;
  const uintmax_t header_bytes = std::filesystem::file_size(session / kAudioJournalName, size_error);
  ASSERT_TRUE(WaitForGrowth(session / kAudioJournalName, header_bytes)) << ReadText(dir / "live.log");
  const int64_t audio_seen_ns = capture::SteadyNowNs();

  NatNetReplayOptions replay;
  replay.server.destination = {"127.0.0.1", data_port};
  replay.server.command_port = command_port;
  replay.server.local_ip = "127.0.0.1";
  replay.speed = 2.0;
  std::atomic<bool> stop{false};
  auto sent = ReplayToNatNet(kTake, replay, stop, [&](const NatNetReplayCounts& c) {
    if (c.frames == 360) stop = true;  // 1.5 s of stream
  });
  ASSERT_TRUE(sent.ok()) << sent.status().ToString();
  std::this_thread::sleep_for(std::chrono::milliseconds(1300));  // past a health line
  const int64_t interrupted_ns = capture::SteadyNowNs();
  ASSERT_EQ(::kill(child, SIGINT), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  const int64_t exited_ns = capture::SteadyNowNs();
  const std::string log = ReadText(dir / "live.log");
  ASSERT_TRUE(WIFEXITED(status)) << log;
  EXPECT_EQ(WEXITSTATUS(status), 0) << log;
  EXPECT_NE(log.find("audio: file:"), std::string::npos) << log;
  EXPECT_NE(log.find("overruns 0"), std::string::npos) << log;  // the health line
  EXPECT_TRUE(std::filesystem::exists(session / kRawC3dName));

  auto audio = speech::ReadAudio(session / kAudioWavName);
  ASSERT_TRUE(audio.ok()) << audio.status().ToString();
  EXPECT_EQ(audio->sample_rate, kAudioRate);
  ASSERT_GT(audio->samples.size(), 0u);
  ASSERT_LT(audio->samples.size(), source->samples.size());
  EXPECT_TRUE(std::equal(audio->samples.begin(), audio->samples.end(), source->samples.begin()));

  const auto info = ReadJson(session / kAudioInfoName);
  ASSERT_FALSE(info.is_discarded()) << ReadText(session / kAudioInfoName);
  EXPECT_EQ(info["sample_rate_hz"], kAudioRate);
  EXPECT_EQ(info["samples"], int64_t(audio->samples.size()));
  EXPECT_EQ(info["overruns"], 0);
  EXPECT_EQ(info["filled_samples"], 0);
  const int64_t start_ns = info["start_ns"].get<int64_t>(), end_ns = info["end_ns"].get<int64_t>();
  const int64_t first_arrival_ns = info["first_marker_arrival_ns"].get<int64_t>();
  // Captured from after launch until the interrupt: a paced source cannot run ahead of the clock,
  // so the end is before the exit; at most one 10 ms period was in flight at the interrupt, and a
  // further 90 ms is left for the audio thread being scheduled late on a loaded machine.
  EXPECT_GT(start_ns, launched_ns);
  EXPECT_LT(start_ns, audio_seen_ns);
  EXPECT_LE(end_ns, exited_ns);
  EXPECT_GT(end_ns, interrupted_ns - 100'000'000);
  // The samples fill that time exactly: the file source keeps its rate on the clock.
  EXPECT_NEAR(double(audio->samples.size()) / kAudioRate, double(end_ns - start_ns) * 1e-9, 1.0 / kAudioRate);
  // The offset is the audio start against the first marker frame; the audio ran before the stream
  // began and went on after it ended, so it covers every frame.
  const std::vector<int64_t> arrivals = FrameArrivals(session);
  ASSERT_EQ(arrivals.size(), 360u);
  EXPECT_EQ(arrivals.front(), first_arrival_ns);
  EXPECT_DOUBLE_EQ(info["offset_s"].get<double>(), double(start_ns - first_arrival_ns) * 1e-9);
  EXPECT_LT(start_ns, arrivals.front());
  EXPECT_GT(end_ns, arrivals.back());
}

// An input that cannot be opened is named, loudly, and the markers are recorded all the same;
// the session then fails (exit 1), for the audio asked for is missing.
TEST(LiveAudio, AMissingFileOrDeviceIsNamedAndTheMarkersAreStillRecorded) {
  mimic::testing::TempDir dir;
  const std::string missing = "file:" + (dir / "no-such-voice.wav").string();
  const std::vector<std::string> inputs = {missing, "hw:97,0"};
  for (size_t i = 0; i < inputs.size(); ++i) {
    const std::string& input = inputs[i];
    SCOPED_TRACE(input);
    const std::filesystem::path session = dir / ("session-" + std::to_string(i));
    const uint16_t data_port = FreePort(), command_port = FreePort();
    const pid_t child = SpawnMimic({"live",
                                    "--natnet",
                                    "udp://127.0.0.1:" + std::to_string(data_port),
                                    "--command-port",
                                    std::to_string(command_port),
                                    "--record",
                                    session.string(),
                                    "--audio-in",
                                    input,
                                    "--headless",
                                    "--duration",
                                    "60"},
                                   dir / "live.log");
    ASSERT_GT(child, 0);
    ASSERT_TRUE(WaitForGrowth(session / kRawJournalName, 0));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    NatNetReplayOptions replay;
    replay.server.destination = {"127.0.0.1", data_port};
    replay.server.command_port = command_port;
    replay.server.local_ip = "127.0.0.1";
    replay.speed = 4.0;
    std::atomic<bool> stop{false};
    auto sent = ReplayToNatNet(kTake, replay, stop, [&](const NatNetReplayCounts& c) {
      if (c.frames == 240) stop = true;
    });
    ASSERT_TRUE(sent.ok()) << sent.status().ToString();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ASSERT_EQ(::kill(child, SIGINT), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    const std::string log = ReadText(dir / "live.log");
    ASSERT_TRUE(WIFEXITED(status)) << log;
    EXPECT_EQ(WEXITSTATUS(status), 1) << log;
    EXPECT_NE(log.find("AUDIO NOT RECORDED: "), std::string::npos) << log;
    EXPECT_NE(log.find("audio input " + input), std::string::npos) << log;
    EXPECT_FALSE(std::filesystem::exists(session / kAudioWavName));
    auto raw = capture::ReadC3d(session / kRawC3dName);
    ASSERT_TRUE(raw.ok()) << raw.status().ToString() << "\n" << log;
    EXPECT_EQ(raw->session.frame_count(), 240);
  }
}

// `mimic live --record` killed with SIGKILL mid-session: `mimic recover` rebuilds both C3D files
// with every frame that arrived until at most 1 s before the kill, and audio.wav with the voice
// captured until then.
TEST(LiveRecording, RecoverAfterSigkillKeepsAllButTheLastSecond) {
  mimic::testing::TempDir dir;
  const std::filesystem::path session = dir / "session";
  const uint16_t data_port = FreePort(), command_port = FreePort();
  const std::string natnet = "udp://127.0.0.1:" + std::to_string(data_port);
  const std::string command = std::to_string(command_port);
  const std::string template_path = (kAssets / "takes" / "facial-sing.template.csv").string();
  ASSERT_TRUE(speech::WriteWav(dir / "voice.wav", ClickTrain(30.0)).ok());
  auto voice = speech::ReadAudio(dir / "voice.wav");
  ASSERT_TRUE(voice.ok()) << voice.status().ToString();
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
                                   "--audio-in",
                                   "file:" + (dir / "voice.wav").string(),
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
  const int64_t killed_ns = capture::SteadyNowNs();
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
  auto audio = speech::ReadAudio(session / kAudioWavName);
  ASSERT_TRUE(audio.ok()) << audio.status().ToString();
  ASSERT_LT(audio->samples.size(), voice->samples.size());
  EXPECT_TRUE(std::equal(audio->samples.begin(), audio->samples.end(), voice->samples.begin()));
  const auto info = ReadJson(session / kAudioInfoName);
  ASSERT_FALSE(info.is_discarded());
  EXPECT_TRUE(info["offset_s"].is_number());
  EXPECT_GT(info["end_ns"].get<int64_t>(), killed_ns - 1'000'000'000);
}

}  // namespace
}  // namespace mimic::app
