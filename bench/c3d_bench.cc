// C3D throughput on a facial session of the size mimic records: 106 markers at 120 fps for
// 10 minutes (MIMIC_BENCH_SECONDS overrides the length), Intel float. Reading is compared side by
// side with the floor any reader sits on: `cat FILE > /dev/null` from the page cache, and the same
// read() loop in process.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "mimic/capture/c3d_reader.h"
#include "mimic/capture/c3d_writer.h"

extern char** environ;

namespace mimic::capture {
namespace {

constexpr size_t kMarkers = 106;
constexpr double kRateHz = 120.0;

double SessionSeconds() {
  const char* s = std::getenv("MIMIC_BENCH_SECONDS");
  return s != nullptr ? std::max(1.0, std::atof(s)) : 600.0;
}

// Markers drift smoothly about a head-sized volume, with a few percent of gaps.
Session MakeSession() {
  Session s;
  s.point_rate_hz = kRateHz;
  for (size_t i = 0; i < kMarkers; ++i) {
    std::string label = std::to_string(i);
    label.insert(0, 1, 'F');
    s.labels.push_back(std::move(label));
  }
  const int64_t frames = std::llround(SessionSeconds() * kRateHz);
  s.ResizeFrames(frames);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-100.0, 100.0);
  std::vector<Eigen::Vector3d> base(kMarkers);
  for (auto& b : base) b = Eigen::Vector3d(u(rng), u(rng), 1600.0 + u(rng));
  for (int64_t f = 0; f < frames; ++f) {
    const double t = double(f) / kRateHz;
    for (size_t i = 0; i < kMarkers; ++i) {
      if ((f / 37 + int64_t(i)) % 29 == 0) continue;  // gap
      const Eigen::Vector3d wobble(std::sin(t + double(i)), std::cos(1.3 * t + double(i)), std::sin(0.7 * t));
      s.At(f, i) = MarkerPoint::Measured(base[i] + 5.0 * wobble, 0.4);
    }
  }
  return s;
}

struct Fixture {
  std::filesystem::path dir;
  std::filesystem::path take;
  uint64_t bytes = 0;
  int64_t frames = 0;
  Session session;

  Fixture() {
    dir = std::filesystem::temp_directory_path() / ("mimic-bench-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    take = dir / "session.c3d";
    session = MakeSession();
    frames = session.frame_count();
    C3dWriteOptions options;
    options.point_scale = 0.05;
    if (!WriteC3d(take, session, options).ok()) std::abort();
    bytes = std::filesystem::file_size(take);
  }
  ~Fixture() { std::filesystem::remove_all(dir); }
};

Fixture& Shared() {
  static Fixture fixture;
  return fixture;
}

void Report(benchmark::State& state, uint64_t bytes, int64_t frames) {
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(bytes));
  state.counters["frames/s"] =
      benchmark::Counter(double(state.iterations()) * double(frames), benchmark::Counter::kIsRate);
}

void BM_CatToDevNull(benchmark::State& state) {
  Fixture& fx = Shared();
  for (auto _ : state) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    std::string file = fx.take.string();
    char cat[] = "cat";
    char* argv[] = {cat, file.data(), nullptr};
    pid_t pid = 0;
    if (posix_spawnp(&pid, "cat", &actions, nullptr, argv, environ) != 0) {
      state.SkipWithError("cannot run cat");
      break;
    }
    int status = 0;
    waitpid(pid, &status, 0);
    posix_spawn_file_actions_destroy(&actions);
  }
  Report(state, fx.bytes, fx.frames);
}

void BM_ReadLoopInProcess(benchmark::State& state) {
  Fixture& fx = Shared();
  std::vector<char> buffer(128 * 1024);
  for (auto _ : state) {
    const int fd = ::open(fx.take.c_str(), O_RDONLY);
    while (::read(fd, buffer.data(), buffer.size()) > 0) {
    }
    ::close(fd);
    benchmark::DoNotOptimize(buffer.data());
  }
  Report(state, fx.bytes, fx.frames);
}

// Argument 1: a process's first read, storage fresh from the kernel, which zeroes every page.
// Argument 0: take after take, as batch tools read, storage reused.
void BM_ReadC3dSession(benchmark::State& state) {
  Fixture& fx = Shared();
  const bool fresh_memory = state.range(0) != 0;
  for (auto _ : state) {
    if (fresh_memory) {
      state.PauseTiming();
      ReleaseCachedLargeBuffers();
      state.ResumeTiming();
    }
    auto take = ReadC3d(fx.take);
    if (!take.ok() || take->session.frame_count() != fx.frames) {
      state.SkipWithError("read failed");
      break;
    }
    benchmark::DoNotOptimize(take->session.At(fx.frames - 1, 0));
  }
  Report(state, fx.bytes, fx.frames);
}

void BM_ReplayFrameByFrame(benchmark::State& state) {
  Fixture& fx = Shared();
  LabeledFrame frame;
  for (auto _ : state) {
    auto reader = C3dFrameReader::Open(fx.take);
    if (!reader.ok()) {
      state.SkipWithError("open failed");
      break;
    }
    for (int64_t f = 0; f < fx.frames; ++f) {
      if (!reader->Read(f, &frame).ok()) std::abort();
    }
    benchmark::DoNotOptimize(frame.markers.data());
  }
  Report(state, fx.bytes, fx.frames);
}

void BM_WriteC3dSession(benchmark::State& state) {
  Fixture& fx = Shared();
  C3dWriteOptions options;
  options.point_scale = 0.05;
  for (auto _ : state) {
    if (!WriteC3d(fx.dir / "written.c3d", fx.session, options).ok()) {
      state.SkipWithError("write failed");
      break;
    }
  }
  Report(state, fx.bytes, fx.frames);
}

// The recorder's path: one frame at a time, fdatasync every second of capture.
void BM_RecordStreamDurable(benchmark::State& state) {
  Fixture& fx = Shared();
  const Session layout = fx.session.WithoutFrames();
  for (auto _ : state) {
    std::filesystem::remove(fx.dir / "recorded.c3d");
    C3dWriteOptions options;
    options.point_scale = 0.05;
    auto writer = C3dStreamWriter::Create(fx.dir / "recorded.c3d", layout, options);
    if (!writer.ok()) {
      state.SkipWithError(writer.status().ToString().c_str());
      break;
    }
    for (int64_t f = 0; f < fx.frames; ++f) {
      if (!writer->AppendMarkers(fx.session.Frame(f)).ok()) std::abort();
    }
    if (!writer->Close().ok()) std::abort();
  }
  Report(state, fx.bytes, fx.frames);
}

// The recorder over a long take of 200 markers, frames made on the fly so only the writer's own
// memory counts: six times MIMIC_BENCH_SECONDS (an hour by default). Reports the process's peak
// resident size, which must stay flat whatever the length.
void BM_RecordLongTake200Markers(benchmark::State& state) {
  const std::filesystem::path take =
      std::filesystem::temp_directory_path() / ("mimic-bench-long-" + std::to_string(::getpid()) + ".c3d");
  Session layout;
  layout.point_rate_hz = kRateHz;
  for (int i = 0; i < 200; ++i) {
    std::string label = std::to_string(i);
    label.insert(0, 1, 'M');
    layout.labels.push_back(std::move(label));
  }
  const int64_t frames = std::llround(6.0 * SessionSeconds() * kRateHz);
  LabeledFrame frame;
  frame.markers.resize(200);
  uint64_t bytes = 0;
  for (auto _ : state) {
    std::filesystem::remove(take);
    auto writer = C3dStreamWriter::Create(take, layout);
    if (!writer.ok()) {
      state.SkipWithError(writer.status().ToString().c_str());
      break;
    }
    for (int64_t f = 0; f < frames; ++f) {
      frame.frame_number = f + 1;
      for (int i = 0; i < 200; ++i) {
        frame.markers[size_t(i)] = MarkerPoint::Measured({double(f % 1000), double(i), 1500.0}, 0.3);
      }
      if (!writer->Append(frame).ok()) std::abort();
    }
    if (!writer->Close().ok()) std::abort();
    bytes = std::filesystem::file_size(take);
    std::filesystem::remove(take);
  }
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  state.counters["take_minutes"] = double(frames) / kRateHz / 60.0;
  state.counters["peak_rss_MB"] = double(usage.ru_maxrss) / 1024.0;
  Report(state, bytes, frames);
}

// First, before any benchmark builds the shared in-memory session, so the peak resident size is
// the recorder's alone.
BENCHMARK(BM_RecordLongTake200Markers)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_CatToDevNull)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReadLoopInProcess)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReadC3dSession)
    ->ArgName("fresh_memory")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_ReplayFrameByFrame)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_WriteC3dSession)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RecordStreamDurable)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace mimic::capture

BENCHMARK_MAIN();
