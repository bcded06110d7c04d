// Recording the cameras' images and playing them back: byte-identical sets and the same markers as
// the live source gave, every Nth set, a full queue that leaves sets out without holding up
// capture, a disk that fills, damaged and cut-off files, and files that are no camera recording.
#include "mimic/capture/camera_recording.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <fstream>

#include "mimic/capture/camera_markers.h"
#include "mimic/capture/synthetic_cameras.h"
#include "support/marker_cloud.h"
#include "support/temp_dir.h"
#include "support/test_data.h"

namespace mimic::capture {
namespace {

using mimic::testing::TempDir;

// Markers spread through the middle of the 1 m cube, at least 80 mm apart.
std::vector<Eigen::Vector3d> SpreadMarkers(int count) {
  return mimic::testing::MarkerCloud(count, 5, 400.0, 80.0);
}

// Four cameras around drifting markers, with noise and dropped images, so the sets carry invalid
// images and sequence gaps as real ones do.
SyntheticRigOptions MovingRig(int64_t sets, int width = 320, int height = 240) {
  SyntheticRigOptions o;
  o.cameras = StandardCameraRing(4, width, height).value();
  o.sets = sets;
  o.image.noise_sigma_dn = 2.0;
  o.image.marker_diameter_mm = 25.0;  // a few pixels across at this size
  o.drop_probability = 0.1;
  const std::vector<Eigen::Vector3d> rest = SpreadMarkers(12);
  o.markers = [rest](int64_t time_ns, std::vector<Eigen::Vector3d>* out) {
    for (const Eigen::Vector3d& p : rest)
      out->push_back(p + Eigen::Vector3d(60.0 * double(time_ns) * 1e-9, 0, 0));
  };
  return o;
}

std::unique_ptr<SyntheticCameraRig> MakeRig(const SyntheticRigOptions& options) {
  auto rig = SyntheticCameraRig::Create(options);
  EXPECT_TRUE(rig.ok()) << rig.status().ToString();
  return rig.ok() ? std::move(rig.value()) : nullptr;
}

// Sets given up front, for exact control of what is recorded.
class ListedSource final : public CameraFrameSource {
 public:
  ListedSource(std::vector<CameraInfo> cameras, std::vector<CameraFrameSet> sets)
      : cameras_(std::move(cameras)), sets_(std::move(sets)) {}
  const std::vector<CameraInfo>& cameras() const override { return cameras_; }
  Result<bool> Next(CameraFrameSet* out, int) override {
    if (next_ >= sets_.size()) return false;
    *out = sets_[next_++];
    return true;
  }
  CameraSourceHealth Health() const override { return {}; }

 private:
  std::vector<CameraInfo> cameras_;
  std::vector<CameraFrameSet> sets_;
  size_t next_ = 0;
};

CameraInfo Camera(std::string id, int width, int height) {
  CameraInfo info;
  info.id = std::move(id);
  info.label = "listed";
  info.width = width;
  info.height = height;
  info.frames_per_second = 120.0;
  info.pixel_format = "GREY";
  return info;
}

// Set `n` of two small cameras: a pattern that differs per pixel, camera and set.
CameraFrameSet PatternSet(int64_t n, int width = 16, int height = 12) {
  CameraFrameSet set;
  set.number = n;
  set.exposure_ns = 1'000'000'000 + n * 8'333'333;
  set.images.resize(2);
  for (int c = 0; c < 2; ++c) {
    CameraImage& image = set.images[size_t(c)];
    image.width = image.stride = width;
    image.height = height;
    image.sequence = 100 * c + n;
    image.exposure_ns = set.exposure_ns + c * 1000;
    image.valid = true;
    image.pixels.resize(size_t(width * height));
    for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = uint8_t(i + 50 * c + 7 * n);
  }
  return set;
}

std::unique_ptr<CameraFrameSource> PatternSource(int64_t sets) {
  std::vector<CameraFrameSet> list;
  for (int64_t n = 0; n < sets; ++n) list.push_back(PatternSet(n));
  return std::make_unique<ListedSource>(
      std::vector<CameraInfo>{Camera("cam-a", 16, 12), Camera("cam-b", 16, 12)}, std::move(list));
}

// What a reader sees of a set: images stride-free, invalid ones without size or pixels.
void ExpectSameSet(const CameraFrameSet& recorded, const CameraFrameSet& original) {
  EXPECT_EQ(recorded.number, original.number);
  EXPECT_EQ(recorded.exposure_ns, original.exposure_ns);
  ASSERT_EQ(recorded.images.size(), original.images.size());
  for (size_t c = 0; c < original.images.size(); ++c) {
    const CameraImage& a = recorded.images[c];
    const CameraImage& b = original.images[c];
    EXPECT_EQ(a.valid, b.valid) << "set " << original.number << " camera " << c;
    EXPECT_EQ(a.sequence, b.sequence);
    EXPECT_EQ(a.exposure_ns, b.exposure_ns);
    if (!b.valid) continue;
    ASSERT_EQ(a.width, b.width);
    ASSERT_EQ(a.height, b.height);
    EXPECT_EQ(a.stride, a.width);
    for (int y = 0; y < b.height; ++y) {
      ASSERT_TRUE(std::equal(a.row(y), a.row(y) + a.width, b.row(y)))
          << "set " << original.number << " row " << y;
    }
  }
}

std::vector<CameraFrameSet> ReplayAll(RecordedCameraSource* source) {
  std::vector<CameraFrameSet> sets;
  CameraFrameSet set;
  while (true) {
    auto got = source->Next(&set, 1000);
    EXPECT_TRUE(got.ok()) << got.status().ToString();
    if (!got.ok() || !*got) break;
    sets.push_back(set);
  }
  return sets;
}

std::string Joined(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  return text;
}

// The live run: the rig through the recorder into the marker source, as `mimic live --record-images`
// wires it; then the recording replayed through a marker source of its own.
TEST(CameraRecording, ReplaysByteIdenticalSetsAndTheSameMarkers) {
  TempDir dir;
  const auto path = dir / "session" / "cameras.journal";
  const SyntheticRigOptions rig = MovingRig(40);
  auto recorder = RecordingCameraSource::Create(MakeRig(rig), path);
  ASSERT_TRUE(recorder.ok()) << recorder.status().ToString();
  RecordingCameraSource* recording = recorder->get();
  auto live = CameraMarkerSource::Create(std::move(recorder.value()), rig.cameras);
  ASSERT_TRUE(live.ok()) << live.status().ToString();
  std::vector<MarkerFrame> live_frames;
  MarkerFrame frame;
  while ((*live)->Next(&frame, 0).value()) live_frames.push_back(frame);
  ASSERT_EQ(live_frames.size(), 40u);
  ASSERT_TRUE(recording->Close().ok());
  const CameraRecordingHealth health = recording->RecordingHealth();
  EXPECT_EQ(health.sets_recorded, 40);
  EXPECT_EQ(health.sets_left_out, 0);
  EXPECT_TRUE(health.error.empty()) << health.error;
  EXPECT_EQ(health.bytes, std::filesystem::file_size(path));

  // The same rig again gives the originals to compare with.
  auto originals = MakeRig(rig);
  auto replay = RecordedCameraSource::Open(path);
  ASSERT_TRUE(replay.ok()) << replay.status().ToString();
  const std::vector<CameraInfo>& infos = (*replay)->cameras();
  ASSERT_EQ(infos.size(), originals->cameras().size());
  for (size_t c = 0; c < infos.size(); ++c) {
    const CameraInfo& a = infos[c];
    const CameraInfo& b = originals->cameras()[c];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.label, b.label);
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    EXPECT_EQ(a.frames_per_second, b.frames_per_second);
    EXPECT_EQ(a.pixel_format, b.pixel_format);
    EXPECT_EQ(a.timestamp_end_of_frame, b.timestamp_end_of_frame);
  }
  const std::vector<CameraFrameSet> replayed = ReplayAll(replay->get());
  ASSERT_EQ(replayed.size(), 40u);
  int invalid = 0;
  CameraFrameSet original;
  for (const CameraFrameSet& set : replayed) {
    ASSERT_TRUE(originals->Next(&original, 0).value());
    ExpectSameSet(set, original);
    for (const CameraImage& image : set.images) invalid += !image.valid;
  }
  EXPECT_GT(invalid, 0);  // the dropped images came through as dropped
  EXPECT_TRUE((*replay)->finished());
  EXPECT_TRUE((*replay)->warnings().empty()) << Joined((*replay)->warnings());
  const CameraSourceHealth replay_health = (*replay)->Health();
  EXPECT_EQ(replay_health.sets, 40);
  int64_t dropped = 0;
  for (const auto& camera : replay_health.cameras) dropped += camera.dropped;
  EXPECT_GT(dropped, 0);

  auto again = RecordedCameraSource::Open(path);
  ASSERT_TRUE(again.ok());
  auto replayed_markers = CameraMarkerSource::Create(std::move(again.value()), rig.cameras);
  ASSERT_TRUE(replayed_markers.ok()) << replayed_markers.status().ToString();
  size_t points = 0;
  for (const MarkerFrame& expected : live_frames) {
    ASSERT_TRUE((*replayed_markers)->Next(&frame, 0).value());
    EXPECT_EQ(frame.frame_number, expected.frame_number);
    EXPECT_EQ(frame.capture_time_ns, expected.capture_time_ns);
    ASSERT_EQ(frame.points.size(), expected.points.size()) << "frame " << expected.frame_number;
    for (size_t i = 0; i < frame.points.size(); ++i) {
      EXPECT_EQ(frame.points[i].position_mm, expected.points[i].position_mm);
      EXPECT_EQ(frame.points[i].residual_mm, expected.points[i].residual_mm);
    }
    points += frame.points.size();
  }
  EXPECT_GT(points, 40u * 8u);
  EXPECT_FALSE((*replayed_markers)->Next(&frame, 0).value());
}

TEST(CameraRecording, RecordsEveryNthSetWithItsNumber) {
  TempDir dir;
  CameraRecordingOptions options;
  options.every_n = 3;
  auto recorder = RecordingCameraSource::Create(PatternSource(10), dir / "cameras.journal", options);
  ASSERT_TRUE(recorder.ok()) << recorder.status().ToString();
  CameraFrameSet set;
  int passed = 0;
  while ((*recorder)->Next(&set, 0).value()) ++passed;
  EXPECT_EQ(passed, 10);
  ASSERT_TRUE((*recorder)->Close().ok());
  EXPECT_EQ((*recorder)->RecordingHealth().sets_recorded, 4);
  auto replay = RecordedCameraSource::Open(dir / "cameras.journal");
  ASSERT_TRUE(replay.ok()) << replay.status().ToString();
  EXPECT_EQ((*replay)->every_n(), 3);
  const std::vector<CameraFrameSet> sets = ReplayAll(replay->get());
  ASSERT_EQ(sets.size(), 4u);
  for (size_t i = 0; i < sets.size(); ++i) ExpectSameSet(sets[i], PatternSet(int64_t(3 * i)));
}

// Paced by the recorded exposures, the replay still delivers every set, in order.
TEST(CameraRecording, RealTimeReplayDeliversEverySet) {
  TempDir dir;
  auto recorder = RecordingCameraSource::Create(PatternSource(12), dir / "cameras.journal");
  ASSERT_TRUE(recorder.ok());
  CameraFrameSet set;
  while ((*recorder)->Next(&set, 0).value()) {
  }
  ASSERT_TRUE((*recorder)->Close().ok());
  RecordedCameraOptions paced;
  paced.real_time = true;
  auto replay = RecordedCameraSource::Open(dir / "cameras.journal", paced);
  ASSERT_TRUE(replay.ok());
  const std::vector<CameraFrameSet> sets = ReplayAll(replay->get());
  ASSERT_EQ(sets.size(), 12u);
  for (size_t i = 0; i < sets.size(); ++i) ExpectSameSet(sets[i], PatternSet(int64_t(i)));
}

// Without a writer draining it, the queue fills: the sets go on to the caller, the ones with no
// room are left out of the recording and counted, and those queued are all written at the end.
TEST(CameraRecording, AFullQueueLeavesSetsOutWithoutHoldingUpCapture) {
  TempDir dir;
  CameraRecordingOptions options;
  options.queue_sets = 4;
  options.writer_thread = false;
  options.journal.sync_interval_s = 0.0;  // each set durable once written
  auto recorder = RecordingCameraSource::Create(PatternSource(13), dir / "cameras.journal", options);
  ASSERT_TRUE(recorder.ok()) << recorder.status().ToString();
  CameraFrameSet set;
  for (int64_t n = 0; n < 10; ++n) {
    ASSERT_TRUE((*recorder)->Next(&set, 0).value());
    EXPECT_EQ(set.number, n);
  }
  EXPECT_EQ((*recorder)->RecordingHealth().sets_left_out, 6);
  EXPECT_EQ((*recorder)->RecordingHealth().sets_recorded, 0);
  ASSERT_TRUE((*recorder)->WriteQueued().ok());
  EXPECT_EQ((*recorder)->RecordingHealth().sets_recorded, 4);
  for (int64_t n = 10; n < 13; ++n) ASSERT_TRUE((*recorder)->Next(&set, 0).value());
  ASSERT_TRUE((*recorder)->Close().ok());
  const CameraRecordingHealth health = (*recorder)->RecordingHealth();
  EXPECT_EQ(health.sets_recorded, 7);
  EXPECT_EQ(health.sets_left_out, 6);
  auto replay = RecordedCameraSource::Open(dir / "cameras.journal");
  ASSERT_TRUE(replay.ok());
  const std::vector<CameraFrameSet> sets = ReplayAll(replay->get());
  ASSERT_EQ(sets.size(), 7u);
  const int64_t numbers[] = {0, 1, 2, 3, 10, 11, 12};
  for (size_t i = 0; i < sets.size(); ++i) ExpectSameSet(sets[i], PatternSet(numbers[i]));
}

// A disk that fills (RLIMIT_FSIZE in a child): recording stops with an error naming the file,
// while every set still comes through to the caller.
TEST(CameraRecording, AWriteErrorStopsTheRecordingNotTheCameras) {
  TempDir dir;
  const auto path = dir / "cameras.journal";
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::signal(SIGXFSZ, SIG_IGN);  // writes past the limit fail with EFBIG instead of killing
    const rlimit limit{65536, 65536};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    std::vector<CameraFrameSet> list;
    for (int64_t n = 0; n < 200; ++n) list.push_back(PatternSet(n, 64, 48));
    CameraRecordingOptions options;
    options.journal.sync_interval_s = 0.0;  // each set durable once written, until the disk is full
    auto recorder = RecordingCameraSource::Create(
        std::make_unique<ListedSource>(
            std::vector<CameraInfo>{Camera("cam-a", 64, 48), Camera("cam-b", 64, 48)}, std::move(list)),
        path,
        options);
    if (!recorder.ok()) ::_exit(2);
    CameraFrameSet set;
    int passed = 0;
    while ((*recorder)->Next(&set, 0).value()) {
      if (set.number != passed++) ::_exit(3);
    }
    if (passed != 200) ::_exit(4);
    const Status closed = (*recorder)->Close();
    if (closed.ok() || closed.message().find(path.string()) != 0) ::_exit(5);
    const CameraRecordingHealth health = (*recorder)->RecordingHealth();
    if (health.error.find(path.string()) == std::string::npos) ::_exit(6);
    if (health.sets_recorded <= 0 || health.sets_recorded >= 200) ::_exit(7);
    ::_exit(0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  // What reached the disk replays.
  auto replay = RecordedCameraSource::Open(path);
  ASSERT_TRUE(replay.ok()) << replay.status().ToString();
  const std::vector<CameraFrameSet> sets = ReplayAll(replay->get());
  ASSERT_GT(sets.size(), 0u);
  for (size_t i = 0; i < sets.size(); ++i) ExpectSameSet(sets[i], PatternSet(int64_t(i), 64, 48));
}

std::vector<uint8_t> ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void WriteBytes(const std::filesystem::path& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), long(bytes.size()));
}

// Writes the ten pattern sets and returns where each record starts (and, last, the file's end).
std::vector<uint64_t> RecordPattern(const std::filesystem::path& path) {
  CameraRecordingOptions options;
  options.writer_thread = false;
  options.journal.sync_interval_s = 0.0;  // each set durable once written
  auto recorder = RecordingCameraSource::Create(PatternSource(10), path, options);
  EXPECT_TRUE(recorder.ok());
  std::vector<uint64_t> starts{(*recorder)->RecordingHealth().bytes};
  CameraFrameSet set;
  while ((*recorder)->Next(&set, 0).value()) {
    EXPECT_TRUE((*recorder)->WriteQueued().ok());
    starts.push_back((*recorder)->RecordingHealth().bytes);
  }
  EXPECT_TRUE((*recorder)->Close().ok());
  return starts;
}

TEST(CameraRecording, ACutOffFileReplaysItsCompleteSetsAndSaysWhere) {
  TempDir dir;
  const auto path = dir / "cameras.journal";
  const std::vector<uint64_t> starts = RecordPattern(path);
  ASSERT_EQ(starts.size(), 11u);
  std::vector<uint8_t> bytes = ReadBytes(path);
  ASSERT_EQ(bytes.size(), starts.back());
  bytes.resize(size_t(starts[9] + 100));  // inside the last set's pixels
  WriteBytes(path, bytes);
  auto replay = RecordedCameraSource::Open(path);
  ASSERT_TRUE(replay.ok()) << replay.status().ToString();
  const std::vector<CameraFrameSet> sets = ReplayAll(replay->get());
  ASSERT_EQ(sets.size(), 9u);
  for (size_t i = 0; i < sets.size(); ++i) ExpectSameSet(sets[i], PatternSet(int64_t(i)));
  const std::string warnings = Joined((*replay)->warnings());
  EXPECT_NE(warnings.find(path.string() + ": byte " + std::to_string(starts[9]) + ": torn tail"),
            std::string::npos)
      << warnings;
}

TEST(CameraRecording, ADamagedSetIsSkippedAndTheRestReplays) {
  TempDir dir;
  const auto path = dir / "cameras.journal";
  const std::vector<uint64_t> starts = RecordPattern(path);
  std::vector<uint8_t> bytes = ReadBytes(path);
  bytes[size_t(starts[4] + 200)] ^= 0xFF;  // a pixel of set 4
  WriteBytes(path, bytes);
  auto replay = RecordedCameraSource::Open(path);
  ASSERT_TRUE(replay.ok());
  const std::vector<CameraFrameSet> sets = ReplayAll(replay->get());
  ASSERT_EQ(sets.size(), 9u);
  for (size_t i = 0; i < sets.size(); ++i) ExpectSameSet(sets[i], PatternSet(int64_t(i < 4 ? i : i + 1)));
  const std::string warnings = Joined((*replay)->warnings());
  EXPECT_NE(warnings.find(path.string() + ": byte " + std::to_string(starts[4]) + ": damaged record"),
            std::string::npos)
      << warnings;
}

TEST(CameraRecording, RefusesWhatIsNoCameraRecording) {
  TempDir dir;
  auto raw = JournalWriter::Create(dir / "raw.journal", "natnet-raw", {});
  ASSERT_TRUE(raw.ok());
  ASSERT_TRUE(raw->Close().ok());
  auto network = RecordedCameraSource::Open(dir / "raw.journal");
  ASSERT_FALSE(network.ok());
  EXPECT_NE(network.status().message().find((dir / "raw.journal").string() + ": not a camera recording"),
            std::string::npos)
      << network.status().ToString();

  WriteBytes(dir / "take.c3d", std::vector<uint8_t>(512, 0x50));
  auto garbage = RecordedCameraSource::Open(dir / "take.c3d");
  ASSERT_FALSE(garbage.ok());
  EXPECT_EQ(garbage.status().message().find((dir / "take.c3d").string()), 0u) << garbage.status().ToString();

  auto missing = RecordedCameraSource::Open(dir / "none.journal");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("none.journal"), std::string::npos);

  // A camera journal whose metadata is not a camera list.
  auto odd = JournalWriter::Create(dir / "odd.journal", kCameraJournalKind, std::vector<uint8_t>{'{', '}'});
  ASSERT_TRUE(odd.ok());
  ASSERT_TRUE(odd->Close().ok());
  auto unlisted = RecordedCameraSource::Open(dir / "odd.journal");
  ASSERT_FALSE(unlisted.ok());
  EXPECT_NE(unlisted.status().message().find((dir / "odd.journal").string() + ": camera recording metadata"),
            std::string::npos)
      << unlisted.status().ToString();
}

TEST(CameraRecording, CreateNamesTheFileItCannotRecordInto) {
  TempDir dir;
  auto first = RecordingCameraSource::Create(PatternSource(1), dir / "cameras.journal");
  ASSERT_TRUE(first.ok());
  ASSERT_TRUE((*first)->Close().ok());
  auto again = RecordingCameraSource::Create(PatternSource(1), dir / "cameras.journal");
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.status().message().find((dir / "cameras.journal").string()), std::string::npos);
  // Five 2048x2048 cameras make a set larger than a journal record.
  std::vector<CameraInfo> big;
  for (int c = 0; c < 5; ++c) big.push_back(Camera("big-" + std::to_string(c), 2048, 2048));
  auto huge = RecordingCameraSource::Create(
      std::make_unique<ListedSource>(big, std::vector<CameraFrameSet>{}), dir / "huge.journal");
  ASSERT_FALSE(huge.ok());
  EXPECT_NE(huge.status().message().find("huge.journal"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "huge.journal"));
  CameraRecordingOptions zero;
  zero.every_n = 0;
  EXPECT_FALSE(RecordingCameraSource::Create(PatternSource(1), dir / "zero.journal", zero).ok());
}

// Three sets of two 8x6 cameras, the second camera's image of set 1 lost.
std::vector<CameraFrameSet> SampleSets() {
  std::vector<CameraFrameSet> sets;
  for (int64_t n = 0; n < 3; ++n) sets.push_back(PatternSet(n, 8, 6));
  sets[1].images[1].valid = false;
  return sets;
}

// The committed sample (the fuzzer's seed) still reads: the format does not drift unnoticed.
// MIMIC_UPDATE_GOLDEN=1 writes it anew (the journal's id is random, so every byte after it moves).
TEST(CameraRecording, ReadsTheCommittedSample) {
  const auto path = mimic::testing::TestDataDir() / "journal" / "camera-images.journal";
  const char* update = std::getenv("MIMIC_UPDATE_GOLDEN");
  if (update != nullptr && std::string(update) == "1") {
    CameraRecordingOptions options;
    options.journal.overwrite = true;
    auto recorder = RecordingCameraSource::Create(
        std::make_unique<ListedSource>(std::vector<CameraInfo>{Camera("cam-a", 8, 6), Camera("cam-b", 8, 6)},
                                       SampleSets()),
        path,
        options);
    ASSERT_TRUE(recorder.ok()) << recorder.status().ToString();
    CameraFrameSet set;
    while ((*recorder)->Next(&set, 0).value()) {
    }
    ASSERT_TRUE((*recorder)->Close().ok());
  }
  auto replay = RecordedCameraSource::Open(path);
  ASSERT_TRUE(replay.ok()) << replay.status().ToString();
  ASSERT_EQ((*replay)->cameras().size(), 2u);
  EXPECT_EQ((*replay)->cameras()[1].id, "cam-b");
  const std::vector<CameraFrameSet> sets = ReplayAll(replay->get());
  ASSERT_EQ(sets.size(), 3u);
  const std::vector<CameraFrameSet> expected = SampleSets();
  for (size_t i = 0; i < sets.size(); ++i) ExpectSameSet(sets[i], expected[i]);
  EXPECT_TRUE((*replay)->warnings().empty()) << Joined((*replay)->warnings());
}

}  // namespace
}  // namespace mimic::capture
