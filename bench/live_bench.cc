// The live pipeline's figures end to end, over loopback UDP with the shipped layout (99 face and 7
// headband markers) driving the full head: the bare UDP floor, the latencies at 120 fps, the highest
// input rate taken without a drop, and (MIMIC_BENCH_LONG_SECONDS) the memory of a long recorded
// session. Not Google Benchmark: the pipeline runs its own threads and is measured as a whole. Prints
// Markdown tables.
//
//   MIMIC_BENCH_SECONDS       the floor and the 120 fps run (default 20)
//   MIMIC_BENCH_LONG_SECONDS  the recorded session (default 0: skipped; 600 for the 10-minute check)
//   --quick                   the rate ramp up to 1000 fps only, 1 s a step (for CI)
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "commands.h"
#include "face_render.h"
#include "mimic/app/live_pipeline.h"
#include "mimic/app/simulation.h"
#include "mimic/capture/natnet.h"
#include "mimic/capture/natnet_server.h"
#include "mimic/capture/osc.h"
#include "mimic/capture/replay_source.h"
#include "mimic/capture/udp.h"
#include "mimic/retarget/marker_set.h"

namespace mimic::app {
namespace {

namespace natnet = capture::natnet;
using Clock = std::chrono::steady_clock;

constexpr double kTakeSeconds = 20.0;
constexpr double kTakeRateHz = 120.0;
constexpr double kLiveRateHz = 120.0;
// Motive numbers point-cloud markers from here up (as `mimic replay` does).
constexpr int32_t kFirstPointCloudId = 50000;
// Above 1 kHz the timer's slack (about 50 us) is a tenth of the period: the last stretch is spun.
constexpr double kSpinAboveHz = 1000.0;
constexpr auto kSpin = std::chrono::microseconds(60);
constexpr double kMemorySampleSeconds = 10.0;

double EnvSeconds(const char* name, double fallback) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return fallback;
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  return (*end == '\0' && value >= 0.0) ? value : fallback;
}

double ResidentMib() {
  std::ifstream statm("/proc/self/statm");
  long pages = 0, resident = 0;
  statm >> pages >> resident;
  return double(resident) * double(sysconf(_SC_PAGESIZE)) / double(1 << 20);
}

std::string LoadAverage() {
  std::ifstream loadavg("/proc/loadavg");
  double one = 0, five = 0, fifteen = 0;
  loadavg >> one >> five >> fifteen;
  char text[64];
  std::snprintf(text, sizeof text, "%.2f %.2f %.2f", one, five, fifteen);
  return text;
}

// A port nothing listens on now.
Result<uint16_t> FreePort() {
  auto probe = capture::UdpSocket::Bind("127.0.0.1", 0);
  if (!probe.ok()) return probe.status();
  return probe->local_port();
}

// Waits for the due time of frame `i` at `rate_hz` from `start`: against the start, so a late
// wake-up is caught up rather than stretching the run.
void WaitForFrame(Clock::time_point start, double rate_hz, int64_t i) {
  const auto due = start + std::chrono::nanoseconds(int64_t(double(i) * 1e9 / rate_hz));
  if (rate_hz <= kSpinAboveHz) {
    std::this_thread::sleep_until(due);
    return;
  }
  std::this_thread::sleep_until(due - kSpin);
  while (Clock::now() < due) {
  }
}

// The simulated take as a capture system streams it: each frame's points as unlabeled point-cloud
// markers. Played forwards then backwards, so a stream of any length moves continuously and the
// tracker never sees a jump back to the first frame.
struct StreamTake {
  std::vector<std::vector<natnet::LabeledMarker>> frames;
  tracking::MarkerTemplate marker_template;
  double mean_points = 0.0;

  const std::vector<natnet::LabeledMarker>& Frame(int64_t i) const {
    const int64_t n = int64_t(frames.size()), period = 2 * (n - 1);
    const int64_t k = i % period;
    return frames[size_t(k < n ? k : period - k)];
  }
};

natnet::LabeledMarker PointCloudMarker(int32_t id, const Eigen::Vector3d& position_mm, double residual_mm) {
  natnet::LabeledMarker m;
  m.id = id;
  m.position_m = (position_mm * 1e-3).cast<float>();
  m.size_m = 0.003f;
  m.flags = natnet::kPointCloudSolved | natnet::kUnlabeled;
  m.residual_m = float(std::max(residual_mm, 0.0) * 1e-3);
  return m;
}

Result<StreamTake> MakeStreamTake(const ShippedFace& face) {
  auto layout =
      ReadMarkerLayoutCsv(AssetDir() / "face" / "ict" / "markers.csv", face.mesh->rest_positions_mm.size());
  if (!layout.ok()) return layout.status();
  SimulationOptions options;
  options.seconds = kTakeSeconds;
  options.rate_hz = kTakeRateHz;
  options.faults = FaultLevel::kDefault;
  auto capture = SimulateCapture(*face.rig, *layout, options);
  if (!capture.ok()) return capture.status();
  const Session& raw = capture->raw;
  StreamTake take;
  take.marker_template = std::move(capture->marker_template);
  take.frames.resize(size_t(raw.frame_count()));
  int64_t points = 0;
  for (int64_t f = 0; f < raw.frame_count(); ++f) {
    for (size_t s = 0; s < raw.marker_count(); ++s) {
      const MarkerPoint& p = raw.At(f, s);
      if (!p.valid) continue;
      take.frames[size_t(f)].push_back(
          PointCloudMarker(kFirstPointCloudId + int32_t(s) + 1, p.position_mm, p.residual_mm));
    }
    points += int64_t(take.frames[size_t(f)].size());
  }
  take.mean_points = double(points) / double(raw.frame_count());
  return take;
}

// The datagram a frame of the template's markers makes, as `mimic replay` encodes it.
Result<size_t> TemplateFrameBytes(const tracking::MarkerTemplate& marker_template) {
  natnet::FrameOfData frame;
  for (size_t i = 0; i < marker_template.size(); ++i) {
    frame.labeled_markers.push_back(
        PointCloudMarker(kFirstPointCloudId + int32_t(i) + 1, marker_template.markers[i].position_mm, 0.1));
    frame.other_markers_m.push_back(frame.labeled_markers.back().position_m);
  }
  std::vector<uint8_t> datagram;
  MIMIC_RETURN_IF_ERROR(natnet::EncodeFrameOfData(frame, natnet::Version{3, 0, 0, 0}, &datagram));
  return datagram.size();
}

struct Quantiles {
  int64_t count = 0;
  double p50_ms = 0, p90_ms = 0, p99_ms = 0, max_ms = 0;
};

Quantiles QuantilesOf(std::vector<int64_t> ns) {
  if (ns.empty()) return {};
  std::sort(ns.begin(), ns.end());
  auto at = [&](double q) {
    return double(ns[std::min(ns.size() - 1, size_t(q * double(ns.size())))]) * 1e-6;
  };
  return {int64_t(ns.size()), at(0.5), at(0.9), at(0.99), double(ns.back()) * 1e-6};
}

// Send to receive of bare datagrams: one socket sends, stamping the send time into the datagram;
// another is read by a thread waiting in poll, as the pipeline's receive thread does, stamping
// after the read as the pipeline does.
Result<Quantiles> MeasureUdpFloor(size_t bytes, double rate_hz, int64_t count) {
  auto receiver = capture::UdpSocket::Bind("127.0.0.1", 0);
  if (!receiver.ok()) return receiver.status();
  auto sender = capture::UdpSocket::Bind("127.0.0.1", 0);
  if (!sender.ok()) return sender.status();
  auto to = capture::ResolveEndpoint({"127.0.0.1", receiver->local_port()});
  if (!to.ok()) return to.status();
  std::vector<int64_t> latencies_ns;
  latencies_ns.reserve(size_t(count));
  std::atomic<bool> sent_all{false};
  std::jthread receive([&] {
    std::vector<uint8_t> buffer(65536);
    sockaddr_in from{};
    int idle_waits = 0;
    while (int64_t(latencies_ns.size()) < count && idle_waits < 10) {
      auto got = receiver->Receive(buffer, 50, &from);
      const int64_t now = capture::SteadyNowNs();
      if (!got.ok() || *got < sizeof(int64_t)) {
        if (sent_all.load()) ++idle_waits;
        continue;
      }
      int64_t sent_ns = 0;
      std::memcpy(&sent_ns, buffer.data(), sizeof sent_ns);
      latencies_ns.push_back(now - sent_ns);
    }
  });
  std::vector<uint8_t> datagram(bytes, 0);
  const auto start = Clock::now();
  for (int64_t i = 0; i < count; ++i) {
    WaitForFrame(start, rate_hz, i);
    const int64_t now = capture::SteadyNowNs();
    std::memcpy(datagram.data(), &now, sizeof now);
    MIMIC_RETURN_IF_ERROR(sender->SendTo(datagram, *to));
  }
  sent_all = true;
  receive.join();
  return QuantilesOf(std::move(latencies_ns));
}

// What one stream of frames did, counted from its start.
struct Step {
  int64_t sent = 0, send_errors = 0;
  double send_seconds = 0.0;  // first send to last
  int64_t frames = 0, processed = 0, dropped = 0, missing = 0, decode_errors = 0;
  double drain_ms = 0.0;  // from the last send until the pipeline had taken everything

  double sent_hz() const { return sent > 1 ? double(sent - 1) / send_seconds : 0.0; }
  bool Sustained() const { return dropped == 0 && send_errors == 0 && processed == sent; }
};

// A NatNet server on loopback streaming to `data_port` and answering on `command_port`.
Result<std::unique_ptr<capture::NatNetServer>> OpenLoopbackServer(uint16_t data_port, uint16_t command_port) {
  capture::NatNetServerOptions options;
  options.destination = {"127.0.0.1", data_port};
  options.local_ip = "127.0.0.1";
  options.command_port = command_port;
  return capture::NatNetServer::Open(options);
}

// Frame `i` of the take as the server sends it.
void FillFrame(const StreamTake& take, int64_t i, double timestamp_s, natnet::FrameOfData* frame) {
  frame->labeled_markers = take.Frame(i);
  frame->other_markers_m.clear();
  for (const auto& m : frame->labeled_markers) frame->other_markers_m.push_back(m.position_m);
  frame->frame_number = int32_t(i + 1);
  frame->timestamp_s = timestamp_s;
}

// A live pipeline (the take's template, the shipped rig and marker set) fed frames of the take by a
// NatNet server over loopback. One thread streams; the pipeline's own threads receive and process.
class Feed {
 public:
  static Result<std::unique_ptr<Feed>> Open(const ShippedFace& face,
                                            const retarget::MarkerSet& marker_set,
                                            const StreamTake& take,
                                            const std::filesystem::path& record_dir = {}) {
    auto data_port = FreePort();
    if (!data_port.ok()) return data_port.status();
    auto command_port = FreePort();
    if (!command_port.ok()) return command_port.status();
    std::unique_ptr<Feed> feed(new Feed(take));
    const auto setup_start = Clock::now();
    LiveOptions options;
    options.natnet.server = {"127.0.0.1", *data_port};
    options.natnet.command_port = *command_port;
    options.marker_template = take.marker_template;
    options.marker_set = marker_set;
    options.rig = face.rig.get();
    options.record_dir = record_dir;
    auto pipeline = LivePipeline::Create(std::move(options));
    if (!pipeline.ok()) return pipeline.status();
    feed->pipeline_ = std::move(pipeline.value());
    feed->setup_seconds_ = std::chrono::duration<double>(Clock::now() - setup_start).count();
    auto server = OpenLoopbackServer(*data_port, *command_port);
    if (!server.ok()) return server.status();
    feed->server_ = std::move(server.value());
    MIMIC_RETURN_IF_ERROR(feed->pipeline_->Start());
    return feed;
  }

  // Sends the next `count` frames at `rate_hz`, then waits until the pipeline has processed or
  // dropped all that arrived. `after_frame` runs on this thread after each send.
  Step Stream(double rate_hz, int64_t count, const std::function<void(int64_t sent)>& after_frame = {}) {
    const LiveCounters& c = pipeline_->counters();
    const int64_t frames0 = c.frames.load(), processed0 = c.processed.load(), dropped0 = c.dropped.load();
    const int64_t missing0 = c.missing.load(), errors0 = c.decode_errors.load();
    Step step;
    const auto start = Clock::now();
    for (int64_t i = 0; i < count; ++i) {
      FillFrame(take_, next_, timestamp_s_, &frame_);
      ++next_;
      timestamp_s_ += 1.0 / rate_hz;
      WaitForFrame(start, rate_hz, i);
      if (!server_->Send(&frame_).ok()) ++step.send_errors;
      if (after_frame) after_frame(i + 1);
    }
    const auto last_sent = Clock::now();
    step.send_seconds = std::chrono::duration<double>(last_sent - start).count();
    step.sent = count - step.send_errors;
    // A frame lost on the way would never arrive, hence the bound.
    const auto give_up = last_sent + std::chrono::seconds(5);
    auto drained = [&] {
      const int64_t frames = c.frames.load() - frames0;
      return frames >= step.sent && c.processed.load() - processed0 + c.dropped.load() - dropped0 >= frames;
    };
    while (!drained() && Clock::now() < give_up) std::this_thread::sleep_for(std::chrono::microseconds(100));
    step.drain_ms = std::chrono::duration<double, std::milli>(Clock::now() - last_sent).count();
    step.frames = c.frames.load() - frames0;
    step.processed = c.processed.load() - processed0;
    step.dropped = c.dropped.load() - dropped0;
    step.missing = c.missing.load() - missing0;
    step.decode_errors = c.decode_errors.load() - errors0;
    return step;
  }

  LivePipeline& pipeline() { return *pipeline_; }
  double setup_seconds() const { return setup_seconds_; }

 private:
  explicit Feed(const StreamTake& take) : take_(take) {}

  const StreamTake& take_;
  std::unique_ptr<LivePipeline> pipeline_;
  std::unique_ptr<capture::NatNetServer> server_;
  natnet::FrameOfData frame_;
  int64_t next_ = 0;  // frames sent so far: numbers and timestamps run on across streams
  double timestamp_s_ = 0.0;
  double setup_seconds_ = 0.0;
};

// NatNet in, VMC out, measured from outside: `mimic live --vmc` runs as its own process; this one
// is both its NatNet server and its VMC receiver and stamps the moment each frame's datagram is
// handed to the kernel and the moment the VMC bundle closing that frame (its Apply) is read back.
// Frames are matched by /VMC/Ext/T, the stream's timestamp the VMC frame carries.
Result<Quantiles> MeasureVmcEndToEnd(const StreamTake& take,
                                     const retarget::MarkerSet& marker_set,
                                     double seconds,
                                     int64_t* vmc_frames) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("mimic-vmc-bench-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  MIMIC_RETURN_IF_ERROR(tracking::WriteTemplateCsv(dir / "template.csv", take.marker_template));
  MIMIC_RETURN_IF_ERROR(retarget::WriteMarkerSetJson(dir / "markerset.json", marker_set));
  auto data_port = FreePort();
  if (!data_port.ok()) return data_port.status();
  auto command_port = FreePort();
  if (!command_port.ok()) return command_port.status();
  auto vmc_socket = capture::UdpSocket::Bind("127.0.0.1", 0);
  if (!vmc_socket.ok()) return vmc_socket.status();
  auto server = OpenLoopbackServer(*data_port, *command_port);
  if (!server.ok()) return server.status();

  const std::string natnet = "udp://127.0.0.1:" + std::to_string(*data_port);
  const std::string vmc = "udp://127.0.0.1:" + std::to_string(vmc_socket->local_port());
  const std::string commands = std::to_string(*command_port), run_for = std::to_string(seconds + 30.0);
  const std::string template_path = (dir / "template.csv").string(),
                    set_path = (dir / "markerset.json").string();
  std::vector<const char*> argv = {MIMIC_BINARY,
                                   "live",
                                   "--natnet",
                                   natnet.c_str(),
                                   "--command-port",
                                   commands.c_str(),
                                   "--template",
                                   template_path.c_str(),
                                   "--markerset",
                                   set_path.c_str(),
                                   "--vmc",
                                   vmc.c_str(),
                                   "--headless",
                                   "--duration",
                                   run_for.c_str(),
                                   nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(
      &actions, 2, (dir / "live.log").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t child = 0;
  const int spawned =
      posix_spawn(&child, MIMIC_BINARY, &actions, nullptr, const_cast<char* const*>(argv.data()), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0)
    return IoError(std::string("cannot start ") + MIMIC_BINARY + ": " + std::strerror(spawned));

  // Frame i carries timestamp i / 120 s; the receiver turns T back into i.
  const int64_t count = int64_t(seconds * kLiveRateHz);
  const int64_t warm_up = int64_t(kLiveRateHz);  // tracking acquires and the caches warm
  std::vector<std::atomic<int64_t>> sent_ns(static_cast<size_t>(count)),
      applied_ns(static_cast<size_t>(count));
  std::atomic<bool> done{false}, first_seen{false};
  std::atomic<int64_t> applies{0};
  std::thread receiver([&] {
    std::vector<uint8_t> buffer(65536);
    std::vector<capture::osc::Message> messages;
    int64_t frame = -1;
    while (!done.load()) {
      sockaddr_in from{};
      auto n = vmc_socket->Receive(buffer, 20, &from);
      if (!n.ok() || *n == 0) continue;
      const int64_t now = capture::SteadyNowNs();
      if (!capture::osc::DecodePacket(std::span(buffer).first(*n), &messages).ok()) continue;
      for (const auto& m : messages) {
        if (m.address == "/VMC/Ext/T" && !m.arguments.empty()) {
          frame = std::llround(double(std::get<float>(m.arguments[0])) * kLiveRateHz);
        } else if (m.address == "/VMC/Ext/Blend/Apply") {
          ++applies;
          first_seen = true;
          if (frame >= 0 && frame < count) applied_ns[size_t(frame)] = now;
        }
      }
    }
  });
  // Until the child is up (rig built, tracking acquired), frames go out unmeasured; then the
  // measured run restarts the numbering.
  natnet::FrameOfData frame;
  auto send = [&](int64_t i) {
    FillFrame(take, i, double(i) / kLiveRateHz, &frame);
    const int64_t at = capture::SteadyNowNs();
    (void)server.value()->Send(&frame);
    return at;
  };
  const auto wait_start = Clock::now();
  for (int64_t i = 0; !first_seen.load(); ++i) {
    if (Clock::now() - wait_start > std::chrono::seconds(60)) break;
    send(i % 600);
    std::this_thread::sleep_for(std::chrono::microseconds(8333));
  }
  Status status = Status::Ok();
  if (!first_seen.load()) {
    status =
        FailedPrecondition("mimic live sent no VMC frame within 60 s; see " + (dir / "live.log").string());
  } else {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const auto start = Clock::now();
    for (int64_t i = 0; i < count; ++i) {
      WaitForFrame(start, kLiveRateHz, i);
      sent_ns[size_t(i)] = send(i);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  done = true;
  receiver.join();
  ::kill(child, SIGINT);
  int wait_status = 0;
  ::waitpid(child, &wait_status, 0);
  std::error_code ec;
  if (status.ok()) std::filesystem::remove_all(dir, ec);
  if (!status.ok()) return status;
  std::vector<int64_t> latencies;
  for (int64_t i = warm_up; i < count; ++i) {
    if (applied_ns[size_t(i)] > 0 && sent_ns[size_t(i)] > 0)
      latencies.push_back(applied_ns[size_t(i)] - sent_ns[size_t(i)]);
  }
  *vmc_frames = int64_t(latencies.size());
  if (latencies.empty()) return FailedPrecondition("no VMC frame matched a sent frame");
  return QuantilesOf(std::move(latencies));
}

void PrintStageRow(const char* stage, const StageLatency& s) {
  std::printf("| %s | %lld | %.3f | %.3f | %.3f | %.3f |\n",
              stage,
              static_cast<long long>(s.count),
              s.p50_ms,
              s.p90_ms,
              s.p99_ms,
              s.max_ms);
}

int Fail(const Status& status) {
  std::fprintf(stderr, "mimic_live_bench: %s\n", status.ToString().c_str());
  return 1;
}

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

int Run(bool quick) {
  const double seconds = EnvSeconds("MIMIC_BENCH_SECONDS", 20.0);
  const double long_seconds = EnvSeconds("MIMIC_BENCH_LONG_SECONDS", 0.0);
  std::printf("# mimic_live_bench\n\n");
  std::printf("%u cores (std::thread::hardware_concurrency), load average %s at start\n",
              std::thread::hardware_concurrency(),
              LoadAverage().c_str());

  auto setup_start = Clock::now();
  auto face = LoadShippedFace();
  if (!face.ok()) return Fail(face.status());
  auto marker_set = retarget::ReadMarkerSetJson(AssetDir() / "face" / "ict" / "markerset.json", *face->mesh);
  if (!marker_set.ok()) return Fail(marker_set.status());
  const double rig_seconds = SecondsSince(setup_start);
  setup_start = Clock::now();
  auto take = MakeStreamTake(*face);
  if (!take.ok()) return Fail(take.status());
  const double take_seconds = SecondsSince(setup_start);
  const tracking::MarkerTemplate& t = take->marker_template;
  auto frame_bytes = TemplateFrameBytes(t);
  if (!frame_bytes.ok()) return Fail(frame_bytes.status());
  std::printf(
      "%zu markers (%zu face, %zu headband) driving the %zu-vertex head (shipped rig and markerset.json)\n",
      t.size(),
      t.IndicesWithRole(tracking::MarkerRole::kFace).size(),
      t.IndicesWithRole(tracking::MarkerRole::kHead).size(),
      face->mesh->rest_positions_mm.size());
  std::printf(
      "take: simulated %.0f s at %.0f Hz, default faults, %.1f points a frame on average, streamed forwards "
      "and "
      "back\n",
      kTakeSeconds,
      kTakeRateHz,
      take->mean_points);
  std::printf("a %zu-marker NatNet 3.0 frame: %zu bytes; set-up: rig %.2f s, take %.2f s\n",
              t.size(),
              *frame_bytes,
              rig_seconds,
              take_seconds);
  std::printf("pipeline latencies are its 10 us histogram bins' upper edges; the floor's are exact\n");

  const int64_t floor_count = std::max<int64_t>(int64_t(seconds * kLiveRateHz), 100);
  auto floor = MeasureUdpFloor(*frame_bytes, kLiveRateHz, floor_count);
  if (!floor.ok()) return Fail(floor.status());
  std::printf(
      "\n## Loopback UDP floor: a bare %zu-byte datagram, send to read (the reader waits in poll)\n\n",
      *frame_bytes);
  std::printf("| datagrams at %.0f Hz | p50 ms | p90 ms | p99 ms | max ms |\n", kLiveRateHz);
  std::printf("| ---: | ---: | ---: | ---: | ---: |\n");
  std::printf("| %lld | %.3f | %.3f | %.3f | %.3f |\n",
              static_cast<long long>(floor->count),
              floor->p50_ms,
              floor->p90_ms,
              floor->p99_ms,
              floor->max_ms);
  std::fflush(stdout);

  {
    auto feed = Feed::Open(*face, *marker_set, *take);
    if (!feed.ok()) return Fail(feed.status());
    const Step live = (*feed)->Stream(kLiveRateHz, int64_t(seconds * kLiveRateHz));
    const LatencySummary latency = (*feed)->pipeline().Latencies();
    std::printf(
        "\n## Pipeline at %.0f fps for %.0f s, from the datagram read (add the floor for the wire)\n\n",
        kLiveRateHz,
        seconds);
    std::printf("| stage | frames | p50 ms | p90 ms | p99 ms | max ms |\n");
    std::printf("| --- | ---: | ---: | ---: | ---: | ---: |\n");
    PrintStageRow("receive to tracked", latency.tracked);
    PrintStageRow("receive to retargeted (skin ready)", latency.ready);
    std::printf(
        "\nsent %lld, received %lld, processed %lld, dropped %lld, missing %lld, undecodable %lld; pipeline "
        "set-up "
        "%.2f s\n",
        static_cast<long long>(live.sent),
        static_cast<long long>(live.frames),
        static_cast<long long>(live.processed),
        static_cast<long long>(live.dropped),
        static_cast<long long>(live.missing),
        static_cast<long long>(live.decode_errors),
        (*feed)->setup_seconds());
    std::fflush(stdout);
  }

  {
    int64_t matched = 0;
    auto vmc = MeasureVmcEndToEnd(*take, *marker_set, seconds, &matched);
    if (!vmc.ok()) return Fail(vmc.status());
    std::printf(
        "\n## NatNet datagram sent to VMC Apply received, `mimic live --vmc` in its own process, at %.0f fps "
        "for %.0f s (the first second left out)\n\n",
        kLiveRateHz,
        seconds);
    std::printf("| frames matched | p50 ms | p90 ms | p99 ms | max ms |\n");
    std::printf("| ---: | ---: | ---: | ---: | ---: |\n");
    std::printf("| %lld | %.3f | %.3f | %.3f | %.3f |\n",
                static_cast<long long>(matched),
                vmc->p50_ms,
                vmc->p90_ms,
                vmc->p99_ms,
                vmc->max_ms);
    std::fflush(stdout);
  }

  // One pipeline for the whole ramp, its counters taken per step: the steps measure the steady
  // state, not a start-up. Its first step is slow enough for the queue to absorb the acquisition.
  const double step_seconds = quick ? 1.0 : 3.0;
  const double max_rate_hz = quick ? 1000.0 : 2000.0;
  std::printf("\n## Input rate taken without drops (one pipeline, %.0f s a step)\n\n", step_seconds);
  std::printf(
      "| fps asked | fps sent | sent | received | processed | dropped | missing | drained in ms | sustained "
      "|\n");
  std::printf("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |\n");
  double sustained_hz = 0.0;
  {
    auto feed = Feed::Open(*face, *marker_set, *take);
    if (!feed.ok()) return Fail(feed.status());
    for (const double rate_hz : {240.0, 500.0, 750.0, 1000.0, 1250.0, 1500.0, 2000.0}) {
      if (rate_hz > max_rate_hz) break;
      const Step step = (*feed)->Stream(rate_hz, int64_t(rate_hz * step_seconds));
      std::printf("| %.0f | %.0f | %lld | %lld | %lld | %lld | %lld | %.1f | %s |\n",
                  rate_hz,
                  step.sent_hz(),
                  static_cast<long long>(step.sent),
                  static_cast<long long>(step.frames),
                  static_cast<long long>(step.processed),
                  static_cast<long long>(step.dropped),
                  static_cast<long long>(step.missing),
                  step.drain_ms,
                  step.Sustained() ? "yes" : "no");
      std::fflush(stdout);
      if (!step.Sustained()) break;
      sustained_hz = rate_hz;
    }
  }
  std::printf("\nhighest rate sustained: %.0f fps%s\n",
              sustained_hz,
              sustained_hz == max_rate_hz ? " (the highest step tried)" : "");

  if (long_seconds > 0.0) {
    const std::filesystem::path dir =
        std::filesystem::temp_directory_path() / ("mimic-live-bench-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    auto feed = Feed::Open(*face, *marker_set, *take, dir / "session");
    if (!feed.ok()) return Fail(feed.status());
    const int64_t count = int64_t(long_seconds * kLiveRateHz);
    std::vector<std::pair<double, double>> rss;  // (s, MiB)
    rss.reserve(size_t(long_seconds / kMemorySampleSeconds) + 2);
    const auto start = Clock::now();
    rss.emplace_back(0.0, ResidentMib());
    const Step session = (*feed)->Stream(kLiveRateHz, count, [&](int64_t sent) {
      const double t_s = SecondsSince(start);
      if (t_s >= double(rss.size()) * kMemorySampleSeconds || sent == count)
        rss.emplace_back(t_s, ResidentMib());
    });
    const LiveCounters& c = (*feed)->pipeline().counters();
    const Status stopped = (*feed)->pipeline().Stop();
    const double after_stop_mib = ResidentMib();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
    if (!stopped.ok()) return Fail(stopped);
    std::printf("\n## Memory over %.0f s at %.0f fps, recording (resident set, /proc/self/statm)\n\n",
                long_seconds,
                kLiveRateHz);
    std::printf("| s | RSS MiB |\n| ---: | ---: |\n");
    for (const auto& [t_s, mib] : rss) std::printf("| %.0f | %.1f |\n", t_s, mib);
    const auto minute = std::find_if(rss.begin(), rss.end(), [](const auto& r) { return r.first >= 60.0; });
    if (minute != rss.end()) {
      std::printf(
          "\ngrowth from %.0f s to the end: %+.1f MiB\n", minute->first, rss.back().second - minute->second);
    }
    std::printf(
        "after Stop (journals converted to C3D): %.1f MiB; recorded %lld datagrams, %lld lost from the "
        "record; "
        "dropped %lld, missing %lld\n",
        after_stop_mib,
        static_cast<long long>(c.recorded_datagrams.load()),
        static_cast<long long>(c.record_dropped.load()),
        static_cast<long long>(session.dropped),
        static_cast<long long>(session.missing));
  }
  std::printf("\nload average %s at the end\n", LoadAverage().c_str());
  return 0;
}

}  // namespace
}  // namespace mimic::app

int main(int argc, char** argv) {
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      quick = true;
    } else {
      std::fprintf(
          stderr,
          "usage: [MIMIC_BENCH_SECONDS=20] [MIMIC_BENCH_LONG_SECONDS=600] mimic_live_bench [--quick]\n"
          "  --quick  the rate ramp up to 1000 fps only, 1 s a step\n");
      return 2;
    }
  }
  return mimic::app::Run(quick);
}
