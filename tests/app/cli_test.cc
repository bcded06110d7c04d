// The `mimic` command line, run as a user runs it.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "face_render.h"
#include "mimic/calib/calibration.h"
#include "mimic/capture/c3d_reader.h"
#include "mimic/capture/c3d_writer.h"
#include "mimic/capture/camera_recording.h"
#include "mimic/capture/synthetic_cameras.h"
#include "mimic/face/animation.h"
#include "mimic/face/obj_mesh.h"
#include "mimic/face/pose_library.h"
#include "mimic/face/speech_animation.h"
#include "mimic/speech/audio.h"
#include "mimic/speech/phones.h"
#include "mimic/speech/textgrid.h"
#include "mimic/speech/utterance.h"
#include "mimic/viewer/image.h"
#include "support/temp_dir.h"
#include "support/test_data.h"

namespace {

struct CliRun {
  int exit_code;
  std::string output;  // stdout and stderr
};

// Single-quotes each word for the shell, so paths with spaces survive.
std::string Quote(const std::string& word) {
  std::string out = "'";
  for (char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

CliRun Mimic(const std::vector<std::string>& args) {
  std::string command = Quote(MIMIC_BINARY);
  for (const auto& a : args) command += " " + Quote(a);
  command += " 2>&1";
  CliRun run{-1, {}};
  std::FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return run;
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof buf, pipe)) run.output.append(buf, n);
  const int status = ::pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

std::string Sample(const std::string& name) {
  return (mimic::testing::TestDataDir() / "c3d" / (name + ".c3d")).string();
}

std::string Asset(const std::string& relative) {
  return (std::filesystem::path(MIMIC_ASSET_DIR) / relative).string();
}

bool OnPath(const std::string& program) {
  return std::system(("command -v " + Quote(program) + " >/dev/null 2>&1").c_str()) == 0;
}

TEST(MimicCli, InfoJsonSummarisesTheTake) {
  const CliRun run = Mimic({"info", "--json", Sample("amass_Eb015pi")});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto s = nlohmann::json::parse(run.output);
  EXPECT_EQ(s["frames"], 450);
  EXPECT_EQ(s["points"], 26);
  EXPECT_EQ(s["processor"], "Intel");
  EXPECT_EQ(s["storage"], "integer");
  EXPECT_EQ(s["analog"]["channels"], 16);
  EXPECT_EQ(s["events"].size(), 3u);
  EXPECT_EQ(s["markers"][3]["label"], "LFT1");
  EXPECT_EQ(s["markers"][3]["gaps"], 2);
}

TEST(MimicCli, InfoNamesATruncatedFile) {
  mimic::testing::TempDir dir;
  std::ifstream in(Sample("amass_Eb015pr"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  auto cut = [&](const std::string& name, size_t length) {
    std::ofstream out(dir / name, std::ios::binary);
    out.write(bytes.data(), long(length));
    return (dir / name).string();
  };
  // Inside the header: nothing to read, an error naming the file.
  const CliRun header = Mimic({"info", cut("header.c3d", 300)});
  EXPECT_NE(header.exit_code, 0);
  EXPECT_NE(header.output.find("header.c3d"), std::string::npos) << header.output;
  // Inside the data: the complete frames, and a warning saying where the file ends.
  const CliRun data = Mimic({"info", "--json", cut("data.c3d", 100000)});
  ASSERT_EQ(data.exit_code, 0) << data.output;
  const auto s = nlohmann::json::parse(data.output);
  EXPECT_EQ(s["frames_declared"], 450);
  EXPECT_LT(s["frames"].get<int>(), 450);
  EXPECT_NE(s["warnings"].dump().find("truncated"), std::string::npos) << s["warnings"].dump();
}

TEST(MimicCli, ConvertWritesEachFormat) {
  mimic::testing::TempDir dir;
  for (const char* ext : {"c3d", "trc", "csv"}) {
    const auto out = dir / (std::string("walk.") + ext);
    const CliRun run = Mimic({"convert", Sample("motionanalysis_cortex_Walk1"), out.string()});
    ASSERT_EQ(run.exit_code, 0) << run.output;
    EXPECT_GT(std::filesystem::file_size(out), 10000u) << ext;
  }
  auto back = mimic::capture::ReadC3d(dir / "walk.c3d");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->session.frame_count(), 151);
  EXPECT_EQ(back->session.events.size(), 8u);
  const CliRun bad = Mimic({"convert", Sample("motionanalysis_cortex_Walk1"), (dir / "walk.xyz").string()});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.output.find("unknown output format"), std::string::npos);
}

TEST(MimicCli, DemoStreamsTheBundledTakeThroughTheLiveAppliance) {
  mimic::testing::TempDir dir;
  const CliRun run =
      Mimic({"demo", "--seconds", "10", "--speed", "4", "--no-video", "--out", dir.path().string()});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("replayed 1200 frames"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("1200 frames received at 120 Hz"), std::string::npos) << run.output;
  std::ifstream stats_file(dir / "stats.json");
  const auto stats = nlohmann::json::parse(stats_file, nullptr, false);
  ASSERT_FALSE(stats.is_discarded()) << run.output;
  EXPECT_EQ(stats["frames"], 1200);
  EXPECT_EQ(stats["missing"], 0);
  // Found once and never lost, when every frame was processed (the sanitizers may be too slow).
  if (stats["dropped"] == 0) {
    EXPECT_EQ(stats["acquisitions"], 1);
  }
  int sessions = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    if (!entry.is_directory() || entry.path().filename() == "take") continue;
    ++sessions;
    for (const char* name : {"raw.c3d", "labeled.c3d"}) {
      auto take = mimic::capture::ReadC3d(entry.path() / name);
      ASSERT_TRUE(take.ok()) << take.status().ToString();
      // The raw record holds every frame; the labeled one runs from the first to the last frame
      // processed, all of them unless the pipeline skipped some to keep up.
      if (std::string(name) == "raw.c3d" || stats["dropped"] == 0) {
        EXPECT_EQ(take->session.frame_count(), 1200) << name;
      } else {
        EXPECT_GT(take->session.frame_count(), 0) << name;
        EXPECT_LE(take->session.frame_count(), 1200) << name;
      }
    }
  }
  EXPECT_EQ(sessions, 1);
}

// A lab's set-up in one file, TOML or JSON; the command line overrides it. With nothing
// streaming, the log says what was tried and what to check.
TEST(MimicCli, LiveTakesItsOptionsFromAConfigFileAndDiagnosesSilence) {
  mimic::testing::TempDir dir;
  {
    std::ofstream json(dir / "lab.json");
    json << R"({"natnet": "udp://127.0.0.1:47999", "command-port": 47998, "headless": true, "duration": 3.5,
                "stats": ")"
         << (dir / "stats.json").string() << R"("})";
    std::ofstream toml(dir / "lab.toml");
    toml << "natnet = \"udp://127.0.0.1:47997\"\ncommand-port = 47996\nheadless = true\nduration = 600\n";
  }
  const CliRun json = Mimic({"live", "--config", (dir / "lab.json").string()});
  ASSERT_EQ(json.exit_code, 0) << json.output;
  EXPECT_NE(json.output.find("no frames for"), std::string::npos) << json.output;
  EXPECT_NE(json.output.find("nothing at all has arrived"), std::string::npos) << json.output;
  EXPECT_NE(json.output.find("has not answered"), std::string::npos) << json.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "stats.json"));
  // The TOML file says 600 s; the flag wins.
  const CliRun toml = Mimic({"live", "--config", (dir / "lab.toml").string(), "--duration", "1"});
  ASSERT_EQ(toml.exit_code, 0) << toml.output;
  EXPECT_NE(toml.output.find("127.0.0.1:47996"), std::string::npos) << toml.output;
}

// VMC out needs a template to solve activations from, and a destination that resolves.
// A calibration whose cameras are not plugged in (there are none here) or a broken calibration
// file: the live appliance refuses to start and names the camera or the file.
TEST(MimicCli, LiveCamerasNameWhatIsMissing) {
  const std::string calibration = std::string(MIMIC_TEST_DATA_DEFAULT) + "/calib/calibration.json";
  const CliRun absent = Mimic({"live", "--cameras", calibration, "--headless", "--duration", "1"});
  EXPECT_EQ(absent.exit_code, 1);
  EXPECT_NE(absent.output.find("usb-046d_0825_A1B2C3"), std::string::npos) << absent.output;
  EXPECT_NE(absent.output.find("calibration.json"), std::string::npos) << absent.output;
  const CliRun missing = Mimic({"live", "--cameras", "no-such-rig.json", "--headless", "--duration", "1"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.output.find("no-such-rig.json"), std::string::npos) << missing.output;
}

// A recording of the cameras' images played through `mimic live` as plugged-in cameras would be:
// the session ends when the recording has played out, and records the same images again.
TEST(MimicCli, LiveReplaysARecordingOfTheCameras) {
  namespace capture = mimic::capture;
  mimic::testing::TempDir dir;
  capture::SyntheticRigOptions rig;
  rig.cameras = capture::StandardCameraRing(4, 320, 240).value();
  rig.sets = 60;
  rig.image.noise_sigma_dn = 2.0;
  rig.image.marker_diameter_mm = 25.0;
  rig.markers = [](int64_t time_ns, std::vector<Eigen::Vector3d>* out) {
    for (int i = 0; i < 8; ++i)
      out->emplace_back(-350.0 + 100.0 * i, 50.0 * (i % 3) + 1e-7 * double(time_ns), 0.0);
  };
  auto recording = capture::RecordingCameraSource::Create(capture::SyntheticCameraRig::Create(rig).value(),
                                                          dir / "take" / "cameras.journal");
  ASSERT_TRUE(recording.ok()) << recording.status().ToString();
  capture::CameraFrameSet set;
  while ((*recording)->Next(&set, 0).value()) {
  }
  ASSERT_TRUE((*recording)->Close().ok());
  mimic::calib::RigCalibration calibration;
  calibration.cameras = rig.cameras;
  calibration.quality.resize(rig.cameras.size());
  ASSERT_TRUE(mimic::calib::WriteRigCalibration(dir / "rig.json", calibration).ok());

  const CliRun run = Mimic({"live",
                            "--camera-replay",
                            (dir / "take" / "cameras.journal").string(),
                            "--cameras",
                            (dir / "rig.json").string(),
                            "--record",
                            (dir / "again").string(),
                            "--record-images",
                            "--headless",
                            "--duration",
                            "60",
                            "--stats",
                            (dir / "stats.json").string()});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("replaying the cameras' images"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("images: 60 sets in"), std::string::npos) << run.output;
  std::ifstream stats_file(dir / "stats.json");
  const auto stats = nlohmann::json::parse(stats_file, nullptr, false);
  ASSERT_FALSE(stats.is_discarded());
  EXPECT_EQ(stats["frames"], 60);
  EXPECT_EQ(stats["images_recorded"], 60);
  EXPECT_EQ(stats["images_left_out"], 0);
  EXPECT_TRUE(std::filesystem::exists(dir / "again" / "raw.c3d"));
  auto played = capture::RecordedCameraSource::Open(dir / "take" / "cameras.journal");
  auto recorded = capture::RecordedCameraSource::Open(dir / "again" / "cameras.journal");
  ASSERT_TRUE(played.ok() && recorded.ok());
  capture::CameraFrameSet a, b;
  int sets = 0;
  while ((*played)->Next(&a, 0).value()) {
    ASSERT_TRUE((*recorded)->Next(&b, 0).value());
    EXPECT_EQ(a.number, b.number);
    EXPECT_EQ(a.exposure_ns, b.exposure_ns);
    ASSERT_EQ(a.images.size(), b.images.size());
    for (size_t c = 0; c < a.images.size(); ++c) EXPECT_EQ(a.images[c].pixels, b.images[c].pixels);
    ++sets;
  }
  EXPECT_EQ(sets, 60);
  EXPECT_FALSE((*recorded)->Next(&b, 0).value());

  const CliRun info = Mimic({"info", (dir / "again" / "cameras.journal").string()});
  ASSERT_EQ(info.exit_code, 0) << info.output;
  EXPECT_NE(info.output.find("sets       60 (numbers 0..59"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("synthetic-3  320x240"), std::string::npos) << info.output;

  // A calibration of other cameras is refused, naming the recorded camera it lacks.
  calibration.cameras[2].id = "usb-0000:00:14.0-2";
  ASSERT_TRUE(mimic::calib::WriteRigCalibration(dir / "other.json", calibration).ok());
  const CliRun other = Mimic({"live",
                              "--camera-replay",
                              (dir / "take" / "cameras.journal").string(),
                              "--cameras",
                              (dir / "other.json").string(),
                              "--headless",
                              "--duration",
                              "5"});
  EXPECT_EQ(other.exit_code, 1);
  EXPECT_NE(other.output.find("synthetic-2"), std::string::npos) << other.output;
  EXPECT_NE(other.output.find("other.json"), std::string::npos) << other.output;
}

TEST(MimicCli, LiveVmcNamesWhatIsWrong) {
  const std::string take_template = std::string(MIMIC_ASSET_DIR) + "/takes/facial-sing.template.csv";
  const CliRun unresolved = Mimic({"live",
                                   "--natnet",
                                   "udp://127.0.0.1:47995",
                                   "--template",
                                   take_template,
                                   "--vmc",
                                   "udp://no-such-host.invalid:39539",
                                   "--headless",
                                   "--duration",
                                   "1"});
  EXPECT_EQ(unresolved.exit_code, 1);
  EXPECT_NE(unresolved.output.find("no-such-host.invalid"), std::string::npos) << unresolved.output;
  const CliRun untemplated = Mimic({"live",
                                    "--natnet",
                                    "udp://127.0.0.1:47995",
                                    "--vmc",
                                    "udp://127.0.0.1:39539",
                                    "--headless",
                                    "--duration",
                                    "1"});
  EXPECT_EQ(untemplated.exit_code, 1);
  EXPECT_NE(untemplated.output.find("VMC output needs a template"), std::string::npos) << untemplated.output;
}

TEST(MimicCli, HelpListsTheCommands) {
  const CliRun run = Mimic({"--help"});
  EXPECT_EQ(run.exit_code, 0);
  for (const char* cmd : {"info", "convert", "demo"}) EXPECT_NE(run.output.find(cmd), std::string::npos);
  EXPECT_NE(Mimic({"no-such-command"}).exit_code, 0);
}

// The face commands render offscreen through EGL. Without it they skip, unless MIMIC_REQUIRE_GL
// says the machine has Mesa (CI), where that is a failure. Not in the MimicCli suite, which CI also
// runs under TSan for the demo's threads: these are single-threaded and slow there.
class MimicFaceCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    mimic::testing::TempDir dir;
    const CliRun probe = Mimic({"pose", "--size", "16x16", "--out", (dir / "probe.png").string()});
    if (probe.exit_code != 0) gl_error_ = probe.output;
  }
  void SetUp() override {
    if (!gl_error_) return;
    if (std::getenv("MIMIC_REQUIRE_GL") != nullptr) FAIL() << *gl_error_;
    GTEST_SKIP() << *gl_error_;
  }
  static inline std::optional<std::string> gl_error_;
};

TEST_F(MimicFaceCli, PoseWritesAPngOfTheRequestedSize) {
  mimic::testing::TempDir dir;
  const auto out = dir / "pose.png";
  const CliRun run = Mimic({"pose",
                            "--set",
                            "zygomatic_major=1,jaw=0.3",
                            "--muscles",
                            "--size",
                            "160x120",
                            "--out",
                            out.string()});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto image = mimic::viewer::ReadPng(out);
  ASSERT_TRUE(image.ok()) << image.status().ToString();
  EXPECT_EQ(image->width, 160);
  EXPECT_EQ(image->height, 120);
  // The face fills the middle; the corner is background.
  EXPECT_NE(std::vector<uint8_t>(image->Pixel(80, 60), image->Pixel(80, 60) + 3),
            std::vector<uint8_t>(image->Pixel(0, 0), image->Pixel(0, 0) + 3));
}

// These fail before anything is rendered, so they need no GL.
TEST(MimicCli, PoseNamesAnUnknownMuscleAndListsTheRig) {
  mimic::testing::TempDir dir;
  const CliRun run = Mimic({"pose", "--set", "buccinator=1", "--out", (dir / "x.png").string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("'buccinator'"), std::string::npos) << run.output;
  for (const char* muscle : {"jaw", "zygomatic_major_l", "zygomatic_major_r", "orbicularis_oris_inner"}) {
    EXPECT_NE(run.output.find(muscle), std::string::npos) << muscle << ": " << run.output;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
}

TEST(MimicCli, PoseNamesAValueOutOfRange) {
  mimic::testing::TempDir dir;
  const CliRun run = Mimic({"pose", "--set", "jaw=2", "--out", (dir / "x.png").string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("'jaw=2'"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("[0, 1]"), std::string::npos) << run.output;
}

TEST(MimicCli, PoseListsTheViews) {
  mimic::testing::TempDir dir;
  const CliRun run = Mimic({"pose", "--view", "top", "--out", (dir / "x.png").string()});
  EXPECT_EQ(run.exit_code, 1);
  for (const char* view : {"top", "front", "side", "three-quarter"}) {
    EXPECT_NE(run.output.find(view), std::string::npos) << view << ": " << run.output;
  }
}

TEST_F(MimicFaceCli, GalleryWritesEveryMuscleAndAContactSheet) {
  // The images the rig asks for: neutral, the jaw, then each muscle, a paired one as one image.
  std::ifstream rig_file(Asset("face/ict/rig.json"));
  const auto rig = nlohmann::json::parse(rig_file);
  std::vector<std::string> names{"neutral", "jaw"};
  for (const auto& m : rig["muscles"]) names.push_back(m["name"].get<std::string>());
  ASSERT_GE(names.size(), 14u);

  mimic::testing::TempDir dir;
  const CliRun run = Mimic({"gallery", "--out", dir.path().string(), "--size", "96x96"});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  for (const auto& name : names) {
    const auto image = mimic::viewer::ReadPng(dir / (name + ".png"));
    ASSERT_TRUE(image.ok()) << image.status().ToString();
    EXPECT_EQ(image->width, 96) << name;
    EXPECT_EQ(image->height, 96) << name;
  }
  size_t pngs = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path()))
    pngs += entry.path().extension() == ".png";
  EXPECT_EQ(pngs, names.size() + 1);

  // The sheet's default layout: 5 columns and a 4-pixel gap around every tile.
  const int columns = 5, gap = 4, tiles = int(names.size());
  const int rows = (tiles + columns - 1) / columns;
  const auto sheet = mimic::viewer::ReadPng(dir / "contact_sheet.png");
  ASSERT_TRUE(sheet.ok()) << sheet.status().ToString();
  EXPECT_EQ(sheet->width, columns * 96 + (columns + 1) * gap);
  EXPECT_EQ(sheet->height, rows * 96 + (rows + 1) * gap);
}

TEST_F(MimicFaceCli, AnimateWritesAFrameForEveryStep) {
  mimic::testing::TempDir dir;
  const auto frames = dir / "frames";
  const CliRun run = Mimic({"animate",
                            "--keys",
                            Asset("keys/smile-and-speak.json"),
                            "--out",
                            frames.string(),
                            "--fps",
                            "10",
                            "--size",
                            "64x48"});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  // duration_s 4 at 10 fps: frames at 0, 0.1, ..., 4.0.
  const int expected = int(std::ceil(4.0 * 10)) + 1;
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(frames))
    count += entry.path().extension() == ".png";
  EXPECT_EQ(count, expected);
  const auto last = mimic::viewer::ReadPng(frames / "frame_00040.png");
  ASSERT_TRUE(last.ok()) << last.status().ToString();
  EXPECT_EQ(last->width, 64);
  EXPECT_EQ(last->height, 48);
  EXPECT_FALSE(std::filesystem::exists(frames / "frame_00041.png"));
}

TEST(MimicCli, RigFitNeverOverwritesItsInput) {
  const CliRun run = Mimic({"rig", "fit", "--targets", "/nonexistent", "--out", Asset("face/ict/rig.json")});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("is the input rig file"), std::string::npos) << run.output;
}

TEST(MimicCli, RigFitNamesAMissingTarget) {
  mimic::testing::TempDir dir;
  const CliRun run =
      Mimic({"rig", "fit", "--targets", dir.path().string(), "--out", (dir / "tuned.json").string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("jawOpen.obj"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "tuned.json"));
}

TEST(MimicCli, AnimateNamesTheKeysFileAndTheBadEntry) {
  mimic::testing::TempDir dir;
  const auto keys = dir / "bad-keys.json";
  std::ofstream(keys) << R"({"format": "mimic-keys", "muscles": {"buccinator_l": [[0, 0], [1, 1]]}})";
  const CliRun run = Mimic({"animate", "--keys", keys.string(), "--out", (dir / "frames").string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("bad-keys.json.muscles.buccinator_l"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("no muscle 'buccinator_l'"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "frames"));
}

TEST_F(MimicFaceCli, AnimateEncodesAnMp4WithFfmpeg) {
  if (!OnPath("ffmpeg")) GTEST_SKIP() << "ffmpeg is not on PATH";
  mimic::testing::TempDir dir;
  const auto out = dir / "take.mp4";
  const CliRun run = Mimic({"animate",
                            "--keys",
                            Asset("keys/smile-and-speak.json"),
                            "--out",
                            out.string(),
                            "--fps",
                            "10",
                            "--size",
                            "64x48"});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  ASSERT_TRUE(std::filesystem::exists(out));
  EXPECT_GT(std::filesystem::file_size(out), 0u);
  if (!OnPath("ffprobe")) return;
  std::FILE* pipe = ::popen(("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                             "stream=nb_read_frames -of csv=p=0 " +
                             Quote(out.string()))
                                .c_str(),
                            "r");
  ASSERT_NE(pipe, nullptr);
  char buf[64] = {};
  const size_t n = std::fread(buf, 1, sizeof buf - 1, pipe);
  ::pclose(pipe);
  EXPECT_EQ(std::string(buf, n), "41\n");
}

}  // namespace

// Simulate, clean and score as a user would: the files and the summaries each step promises.
TEST(MimicTrackingCli, SimulateCleanScoreAndTemplate) {
  mimic::testing::TempDir dir;
  const std::string sim = (dir / "sim").string();
  const CliRun simulate = Mimic({"simulate", "--out", sim, "--seconds", "6", "--seed", "4"});
  ASSERT_EQ(simulate.exit_code, 0) << simulate.output;
  for (const char* file : {"raw.c3d", "truth.c3d", "template.csv", "head.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(sim) / file)) << file;
  }
  const std::string clean = (dir / "clean.c3d").string(), head = (dir / "head.csv").string();
  const std::string stabilized = (dir / "stabilized.c3d").string();
  const CliRun cleaned = Mimic({"clean",
                                sim + "/raw.c3d",
                                "--template",
                                sim + "/template.csv",
                                "--out",
                                clean,
                                "--head-out",
                                head,
                                "--stabilized",
                                stabilized});
  ASSERT_EQ(cleaned.exit_code, 0) << cleaned.output;
  for (const char* line : {"overlap merged", "filled", "swaps repaired", "head markers      HeadFront"}) {
    EXPECT_NE(cleaned.output.find(line), std::string::npos) << line << "\n" << cleaned.output;
  }
  auto take = mimic::capture::ReadC3d(clean);
  ASSERT_TRUE(take.ok()) << take.status().ToString();
  EXPECT_EQ(take->session.marker_count(), 106u);
  EXPECT_EQ(take->session.frame_count(), 720);
  EXPECT_TRUE(std::filesystem::exists(stabilized));
  const CliRun score = Mimic(
      {"score", clean, "--truth", sim + "/truth.c3d", "--head", head, "--truth-head", sim + "/head.csv"});
  ASSERT_EQ(score.exit_code, 0) << score.output;
  EXPECT_NE(score.output.find("labeled within 4.0 mm"), std::string::npos) << score.output;
  EXPECT_NE(score.output.find("rotation error"), std::string::npos) << score.output;
  const CliRun online = Mimic({"clean",
                               sim + "/raw.c3d",
                               "--template",
                               sim + "/template.csv",
                               "--out",
                               (dir / "online.c3d").string(),
                               "--online"});
  EXPECT_EQ(online.exit_code, 0) << online.output;
  const CliRun made = Mimic({"template", clean, "--frame", "10", "--out", (dir / "t.csv").string()});
  EXPECT_EQ(made.exit_code, 0) << made.output;
  EXPECT_NE(made.output.find("106 markers"), std::string::npos) << made.output;
}

TEST(MimicTrackingCli, CleanNamesWhatIsWrong) {
  mimic::testing::TempDir dir;
  const std::string sim = (dir / "sim").string();
  ASSERT_EQ(Mimic({"simulate", "--out", sim, "--seconds", "1", "--faults", "none"}).exit_code, 0);
  const std::string raw = sim + "/raw.c3d", out = (dir / "out.c3d").string();
  CliRun run = Mimic({"clean", raw, "--template", (dir / "absent.csv").string(), "--out", out});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("absent.csv: cannot open"), std::string::npos) << run.output;
  run = Mimic({"clean", raw, "--template", sim + "/template.csv", "--out", out, "--reference-frame", "500"});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("reference frame 500 is outside the take's 0..119"), std::string::npos)
      << run.output;
  {
    std::ofstream bad(dir / "bad.csv");
    bad << "label,x,y,z,role\nA,1,2,3,face\nB,1,oops,3,face\n";
  }
  run = Mimic({"clean", raw, "--template", (dir / "bad.csv").string(), "--out", out});
  EXPECT_NE(run.output.find("bad.csv: line 3: column 3 (y)"), std::string::npos) << run.output;
  run = Mimic({"clean", Sample("amass_Eb015pi"), "--template", sim + "/template.csv", "--out", out});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("reference frame 0: "), std::string::npos) << run.output;
  run = Mimic({"clean", raw, "--template", sim + "/template.csv", "--out", raw});
  EXPECT_NE(run.output.find("is the input"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(MimicTrackingCli, SimulateRefusesBadArguments) {
  mimic::testing::TempDir dir;
  CliRun run = Mimic({"simulate", "--out", (dir / "a").string(), "--seconds", "0"});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("seconds"), std::string::npos) << run.output;
  run = Mimic({"simulate", "--out", (dir / "a").string(), "--faults", "bogus"});
  EXPECT_NE(run.exit_code, 0);
  EXPECT_NE(run.output.find("bogus"), std::string::npos) << run.output;
}

TEST(MimicRetargetCli, RetargetsACleanedTakeWithEveryOutput) {
  mimic::testing::TempDir dir;
  const std::string sim = (dir / "sim").string();
  ASSERT_EQ(Mimic({"simulate", "--out", sim, "--seconds", "1", "--faults", "none", "--seed", "6"}).exit_code,
            0);
  const std::string out = (dir / "out").string(), driven = (dir / "driven.c3d").string();
  const std::string objs = (dir / "obj").string(), frames = (dir / "frames").string();
  const CliRun run = Mimic({"retarget",
                            sim + "/truth.c3d",
                            "--template",
                            sim + "/template.csv",
                            "--out",
                            out,
                            "--holdout",
                            "CheekL6,JawR3",
                            "--markers-out",
                            driven,
                            "--obj-dir",
                            objs,
                            "--video",
                            frames,
                            "--video-fps",
                            "10",
                            "--video-size",
                            "320x120"});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("held-out markers: median"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("lid markers (blinks): LidUpperL"), std::string::npos) << run.output;
  for (const char* file : {"summary.txt", "stats.json", "frames.csv", "figure.png"}) {
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(out) / file)) << file;
  }
  std::ifstream stats_file(std::filesystem::path(out) / "stats.json");
  const auto stats = nlohmann::json::parse(stats_file);
  EXPECT_EQ(stats["frames"], 120);
  EXPECT_EQ(stats["held_out"].size(), 2u);
  EXPECT_LT(stats["held_out_errors"]["p95_mm"].get<double>(), 3.0);
  // Every label of the template, held-out ones included, on the driven skin.
  auto take = mimic::capture::ReadC3d(driven);
  ASSERT_TRUE(take.ok()) << take.status().ToString();
  EXPECT_EQ(take->session.marker_count(), 106u);
  EXPECT_EQ(take->session.frame_count(), 120);
  size_t valid = 0;
  for (int64_t f = 0; f < take->session.frame_count(); ++f) {
    for (const auto& p : take->session.Frame(f)) valid += p.valid ? 1 : 0;
  }
  EXPECT_EQ(valid, 106u * 120u);
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(objs) / "frame_00000.obj"));
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(objs) / "frame_00119.obj"));
  auto obj = mimic::face::ReadObj(std::filesystem::path(objs) / "frame_00119.obj");
  ASSERT_TRUE(obj.ok()) << obj.status().ToString();
  EXPECT_EQ(obj->positions.size(), 26719u);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(frames), std::filesystem::directory_iterator()),
            10);
}

// Mocap into editable keys: the solve reports its fit next to the direct retarget's, and the keys
// play back through `mimic animate`.
TEST(MimicRetargetCli, SolveWritesKeysThatAnimatePlays) {
  mimic::testing::TempDir dir;
  const std::string sim = (dir / "sim").string();
  ASSERT_EQ(Mimic({"simulate", "--out", sim, "--seconds", "2", "--faults", "none", "--seed", "8"}).exit_code,
            0);
  const std::string keys = (dir / "keys.json").string(), report = (dir / "report.json").string();
  const std::string weights = (dir / "weights.csv").string();
  const CliRun run = Mimic({"solve",
                            sim + "/truth.c3d",
                            "--template",
                            sim + "/template.csv",
                            "--out",
                            keys,
                            "--report",
                            report,
                            "--blendshapes-out",
                            weights});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("face re-animated from the keys vs captured: median"), std::string::npos)
      << run.output;
  EXPECT_NE(run.output.find("direct geometric retarget vs captured: median"), std::string::npos)
      << run.output;
  std::ifstream report_file(report);
  const auto stats = nlohmann::json::parse(report_file);
  EXPECT_EQ(stats["frames"], 240);
  EXPECT_EQ(stats["held_frames"], 0);
  EXPECT_LE(stats["iterations_max"].get<int>(), 8);
  // The simulated performer is the rig itself: its activations reproduce the markers closely.
  EXPECT_LT(stats["reanimated"]["median_mm"].get<double>(), 0.5);
  EXPECT_LT(stats["reanimated"]["p95_mm"].get<double>(), 1.5);
  EXPECT_LT(stats["keys"].get<int>(), 240 * int(stats["values"].size()));
  std::ifstream weights_file(weights);
  std::string header;
  std::getline(weights_file, header);
  EXPECT_EQ(header.rfind("frame,time_s,eyeBlinkLeft,", 0), 0u) << header;
  EXPECT_NE(header.find(",jawOpen,"), std::string::npos);
  EXPECT_NE(header.find(",Blink_R"), std::string::npos);

  const std::string frames = (dir / "frames").string();
  const CliRun animate = Mimic({"animate", "--keys", keys, "--out", frames, "--fps", "5", "--size", "64x48"});
  ASSERT_EQ(animate.exit_code, 0) << animate.output;
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(frames), std::filesystem::directory_iterator()),
            11);

  const CliRun missing =
      Mimic({"solve", sim + "/nothing.c3d", "--template", sim + "/template.csv", "--out", keys});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.output.find("nothing.c3d"), std::string::npos) << missing.output;
}

namespace {

// The bundled cleaned take cut to its first `frames` frames (the poses tests need no more), with
// `events` in place of its own.
std::string FacialSingStart(const mimic::testing::TempDir& dir,
                            const std::string& name,
                            int64_t frames,
                            std::vector<mimic::Event> events = {}) {
  auto take = mimic::capture::ReadC3d(Asset("takes/facial-sing.c3d"));
  EXPECT_TRUE(take.ok()) << take.status().ToString();
  if (!take.ok()) return {};
  take->session.ResizeFrames(std::min(frames, take->session.frame_count()));
  take->session.events = std::move(events);
  mimic::capture::C3dWriteOptions options;
  options.sync_each_flush = false;
  const auto path = dir / name;
  const mimic::Status written = mimic::capture::WriteC3d(path, take->session, options);
  EXPECT_TRUE(written.ok()) << written.ToString();
  return path.string();
}

// A TextGrid of one tier per entry, each a run of labelled intervals from 0 s, given as (label,
// end time); an empty label is a gap.
using Intervals = std::vector<std::pair<std::string, double>>;
std::string WriteSegments(const mimic::testing::TempDir& dir,
                          const std::string& name,
                          const std::vector<std::pair<std::string, Intervals>>& tiers) {
  mimic::speech::TextGrid grid;
  for (const auto& [tier_name, intervals] : tiers) {
    mimic::speech::TextGridTier tier;
    tier.name = tier_name;
    for (const auto& [label, end_s] : intervals) {
      tier.intervals.push_back({tier.xmax, end_s, label});
      tier.xmax = end_s;
    }
    grid.xmax = std::max(grid.xmax, tier.xmax);
    grid.tiers.push_back(std::move(tier));
  }
  const auto path = dir / name;
  const mimic::Status written = mimic::speech::WriteTextGrid(path, grid);
  EXPECT_TRUE(written.ok()) << written.ToString();
  return path.string();
}

// The bundled take's marker set (NaturalPoint's layout), fitted to its template.
std::string FacialSingMarkerSet(const mimic::testing::TempDir& dir) {
  const std::string path = (dir / "markerset.json").string();
  const CliRun run =
      Mimic({"markerset", "fit", "--template", Asset("takes/facial-sing.template.csv"), "--out", path});
  EXPECT_EQ(run.exit_code, 0) << run.output;
  return path;
}

std::vector<std::string> FacialSingTakeArgs(const std::string& take, const std::string& markerset) {
  return {take, "--template", Asset("takes/facial-sing.template.csv"), "--markerset", markerset};
}

std::vector<std::string> ExtractArgs(const std::string& take,
                                     const std::string& markerset,
                                     const std::string& segments,
                                     const std::string& out,
                                     std::vector<std::string> more = {}) {
  std::vector<std::string> args = {"poses", "extract"};
  for (const auto& a : FacialSingTakeArgs(take, markerset)) args.push_back(a);
  args.insert(args.end(), {"--segments", segments, "--out", out});
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

// The bundled take's first 4 s: each marked segment becomes a pose taken at a frame inside it,
// the very activations `mimic solve` finds at that frame, from a TextGrid's tier or the C3D's
// events alike.
TEST(MimicPosesCli, ExtractSolvesEachSegmentAsSolveDoes) {
  mimic::testing::TempDir dir;
  const std::string take = FacialSingStart(dir, "sing.c3d", 400), markerset = FacialSingMarkerSet(dir);
  const std::string grid = WriteSegments(dir,
                                         "sing.TextGrid",
                                         {{"words", {{"sing", 4.0}}},
                                          {"visemes",
                                           {{"", 0.5},
                                            {"Ah", 1.5},
                                            {"Ooh-Q", 2.3},
                                            {"B-M-P", 3.0},
                                            {"", 3.0001},
                                            {"blip", 3.0009},
                                            {"", 4.0}}}});
  const std::string poses = (dir / "poses.json").string();
  const CliRun run =
      Mimic(ExtractArgs(take, markerset, grid, poses, {"--tier", "visemes", "--emotion", "happiness"}));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("segment 3 / 4 'B-M-P' (2.300 s to 3.000 s) solved"), std::string::npos)
      << run.output;
  // Between two frames (100 Hz): nothing to solve, said and skipped.
  EXPECT_NE(run.output.find("warning: segment 'blip' (3.000 s to 3.001 s) holds no frame; skipped"),
            std::string::npos)
      << run.output;

  auto face = mimic::app::LoadShippedFace();
  ASSERT_TRUE(face.ok()) << face.status().ToString();
  const mimic::face::FaceRig& rig = *face->rig;
  auto library = mimic::face::ReadPoseLibrary(poses, rig);
  ASSERT_TRUE(library.ok()) << library.status().ToString();
  ASSERT_EQ(library->poses.size(), 3u);
  const std::vector<std::tuple<std::string, double, double>> spans = {
      {"Ah", 0.5, 1.5}, {"Ooh-Q", 1.5, 2.3}, {"B-M-P", 2.3, 3.0}};
  for (const auto& [name, start_s, end_s] : spans) {
    const mimic::face::FacePose* pose = library->Find(name, "happiness");
    ASSERT_NE(pose, nullptr) << name;
    EXPECT_NEAR(pose->start_s, start_s, 1e-6) << name;
    EXPECT_NEAR(pose->end_s, end_s, 1e-6) << name;
    EXPECT_GE(pose->frame / 100.0, start_s - 1e-9) << name;
    EXPECT_LT(pose->frame / 100.0, end_s) << name;
    EXPECT_GT(pose->fit_rms_mm, 0.0f) << name;
    EXPECT_LT(pose->fit_rms_mm, 15.0f) << name;
    EXPECT_FALSE(pose->contraction.empty()) << name;
    for (const auto* activations : {&pose->contraction, &pose->bulge}) {
      for (const auto& [muscle, value] : *activations) {
        EXPECT_GE(value, 0.0f) << name << " " << muscle;
        EXPECT_LE(value, 1.0f) << name << " " << muscle;
      }
    }
    ASSERT_TRUE(pose->head.has_value()) << name;
    EXPECT_LT(pose->head->rotation_deg.norm(), 30.0f) << name;
  }

  // `mimic solve` keys every frame at tolerance 0: each pose is its frame there.
  const std::string keys_path = (dir / "keys.json").string();
  std::vector<std::string> solve_args = {"solve"};
  for (const auto& a : FacialSingTakeArgs(take, markerset)) solve_args.push_back(a);
  solve_args.insert(solve_args.end(), {"--out", keys_path, "--key-tolerance", "0"});
  const CliRun solve = Mimic(solve_args);
  ASSERT_EQ(solve.exit_code, 0) << solve.output;
  auto keys = mimic::face::ReadKeyedAnimation(keys_path, rig);
  ASSERT_TRUE(keys.ok()) << keys.status().ToString();
  for (const auto& [name, start_s, end_s] : spans) {
    const mimic::face::FacePose* pose = library->Find(name, "happiness");
    mimic::face::RigPose from_pose = rig.NeutralPose(), from_keys = rig.NeutralPose();
    mimic::face::ApplyFacePose(rig, *pose, &from_pose);
    keys->SampleMuscles(pose->frame / 100.0, &from_keys);
    for (size_t m = 0; m < rig.muscles().size(); ++m) {
      // Values under 1e-4 are left out of the pose; both files round to 1e-6.
      EXPECT_NEAR(from_pose.muscles[m].contraction, from_keys.muscles[m].contraction, 1.1e-4)
          << name << " " << rig.muscles()[m].name;
      EXPECT_NEAR(from_pose.muscles[m].bulge, from_keys.muscles[m].bulge, 1.1e-4)
          << name << " " << rig.muscles()[m].name;
    }
  }

  // The same spans as C3D events, a plain marker and a start/end pair: the same poses.
  const std::string evented =
      FacialSingStart(dir,
                      "evented.c3d",
                      400,
                      {{"Ah", "General", "", 0.5}, {"Ooh-Q start", "", "", 1.5}, {"Ooh-Q end", "", "", 2.3}});
  const std::string event_poses = (dir / "event-poses.json").string();
  const CliRun events = Mimic(ExtractArgs(evented, markerset, "EVENTS", event_poses));
  ASSERT_EQ(events.exit_code, 0) << events.output;
  auto event_library = mimic::face::ReadPoseLibrary(event_poses, rig);
  ASSERT_TRUE(event_library.ok()) << event_library.status().ToString();
  ASSERT_EQ(event_library->poses.size(), 2u);
  for (const char* name : {"Ah", "Ooh-Q"}) {
    const mimic::face::FacePose* pose = event_library->Find(name, "neutral");
    ASSERT_NE(pose, nullptr) << name;
    EXPECT_EQ(pose->frame, library->Find(name, "happiness")->frame) << name;
    EXPECT_EQ(pose->contraction, library->Find(name, "happiness")->contraction) << name;
  }

  // A TextGrid of the recorded audio, which started 0.25 s before the first marker frame: the
  // recording's audio.json puts its segments back on the take, the same frames as above.
  const std::string audio_json = (dir / "audio.json").string();
  { std::ofstream(audio_json) << R"({"offset_s": -0.25, "sample_rate": 48000})"; }
  const std::string audio_grid =
      WriteSegments(dir,
                    "audio.TextGrid",
                    {{"visemes", {{"", 0.75}, {"Ah", 1.75}, {"Ooh-Q", 2.55}, {"B-M-P", 3.25}, {"", 4.0}}}});
  const std::string shifted = (dir / "shifted.json").string();
  const CliRun from_audio =
      Mimic(ExtractArgs(take,
                        markerset,
                        audio_grid,
                        shifted,
                        {"--tier", "visemes", "--emotion", "happiness", "--audio-offset", audio_json}));
  ASSERT_EQ(from_audio.exit_code, 0) << from_audio.output;
  auto shifted_library = mimic::face::ReadPoseLibrary(shifted, rig);
  ASSERT_TRUE(shifted_library.ok()) << shifted_library.status().ToString();
  for (const auto& [name, start_s, end_s] : spans) {
    const mimic::face::FacePose* pose = shifted_library->Find(name, "happiness");
    ASSERT_NE(pose, nullptr) << name;
    EXPECT_NEAR(pose->start_s, start_s, 1e-6) << name;
    EXPECT_EQ(pose->frame, library->Find(name, "happiness")->frame) << name;
  }
}

TEST(MimicPosesCli, ExtractNamesWhatIsWrong) {
  mimic::testing::TempDir dir;
  const std::string take = FacialSingStart(dir, "sing.c3d", 200), markerset = FacialSingMarkerSet(dir);
  const std::string out = (dir / "poses.json").string();
  const std::string grid =
      WriteSegments(dir, "late.TextGrid", {{"visemes", {{"", 0.5}, {"Ah", 1.0}, {"late", 2.5}}}});

  CliRun run = Mimic(ExtractArgs(take, markerset, grid, out, {"--tier", "phones"}));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("late.TextGrid: no tier 'phones'; its tiers: 'visemes'"), std::string::npos)
      << run.output;

  run = Mimic(ExtractArgs(take, markerset, grid, out));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(
      run.output.find("late.TextGrid: segment 'late' (1.000 s to 2.500 s) lies outside the take's 0 s to "
                      "2.000 s"),
      std::string::npos)
      << run.output;

  run = Mimic(ExtractArgs(take, markerset, "EVENTS", out));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("sing.c3d: the take has no events"), std::string::npos) << run.output;

  const std::string unmatched =
      FacialSingStart(dir, "unmatched.c3d", 200, {{"Ah start", "", "", 0.2}, {"Oh end", "", "", 0.6}});
  run = Mimic(ExtractArgs(unmatched, markerset, "EVENTS", out));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("unmatched.c3d: event 'Oh end' at 0.600 s ends segment 'Ah'"), std::string::npos)
      << run.output;

  const std::string blips =
      WriteSegments(dir, "blips.TextGrid", {{"visemes", {{"", 0.5001}, {"blip", 0.5009}, {"", 1.0}}}});
  run = Mimic(ExtractArgs(take, markerset, blips, out));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("blips.TextGrid: no segment has a frame to solve"), std::string::npos)
      << run.output;

  EXPECT_NE(Mimic(ExtractArgs(take, markerset, grid, out, {"--emotion", "glee"})).exit_code, 0);
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace

TEST(MimicRetargetCli, MarkerSetFitAndLayout) {
  mimic::testing::TempDir dir;
  const std::string sim = (dir / "sim").string();
  ASSERT_EQ(Mimic({"simulate", "--out", sim, "--seconds", "0.1", "--faults", "none"}).exit_code, 0);
  const std::string fitted = (dir / "fitted.json").string(), layout = (dir / "layout.json").string();
  CliRun run = Mimic({"markerset", "fit", "--template", sim + "/template.csv", "--out", fitted});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("fitted 99 markers"), std::string::npos) << run.output;
  run = Mimic({"markerset",
               "layout",
               "--layout",
               std::string(MIMIC_ASSET_DIR) + "/face/ict/markers.csv",
               "--out",
               layout});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  // The shipped marker set is the shipped layout's.
  std::ifstream a(layout), b(std::string(MIMIC_ASSET_DIR) + "/face/ict/markerset.json");
  std::stringstream made, shipped;
  made << a.rdbuf();
  shipped << b.rdbuf();
  EXPECT_EQ(made.str(), shipped.str());
  {
    std::ofstream hints(dir / "hints.csv");
    hints << "label,vertex\nNoseTip,4857\nChin,964\nForeheadMid,1643\nNotAMarker,1\n";
  }
  run = Mimic({"markerset",
               "fit",
               "--template",
               sim + "/template.csv",
               "--out",
               fitted,
               "--hints",
               (dir / "hints.csv").string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("NotAMarker is not a face marker"), std::string::npos) << run.output;
  run = Mimic({"retarget",
               sim + "/truth.c3d",
               "--template",
               sim + "/template.csv",
               "--out",
               (dir / "o").string(),
               "--holdout",
               "Nope"});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("holdout: label Nope is not in the template"), std::string::npos) << run.output;
}

TEST(MimicRetargetCli, ExportsAGlbOfTheTakeAndNamesATakeWithoutFrames) {
  mimic::testing::TempDir dir;
  const std::string sim = (dir / "sim").string(), clean = (dir / "clean.c3d").string();
  ASSERT_EQ(Mimic({"simulate", "--out", sim, "--seconds", "1", "--seed", "6"}).exit_code, 0);
  ASSERT_EQ(Mimic({"clean", sim + "/raw.c3d", "--template", sim + "/template.csv", "--out", clean}).exit_code,
            0);
  const std::string glb = (dir / "face.glb").string();
  auto export_args = [&](const std::string& take) {
    return std::vector<std::string>{"export",
                                    take,
                                    "--template",
                                    sim + "/template.csv",
                                    "--markerset",
                                    Asset("face/ict/markerset.json"),
                                    "--out",
                                    glb};
  };
  // The GLB's JSON chunk (its length is the word at byte 12).
  auto read_gltf = [&] {
    std::ifstream in(glb, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    EXPECT_EQ(bytes.substr(0, 4), "glTF");
    size_t length = 0;
    for (int i = 3; i >= 0 && bytes.size() > 20; --i) length = length << 8 | uint8_t(bytes[12 + size_t(i)]);
    return nlohmann::json::parse(bytes.substr(std::min<size_t>(20, bytes.size()), length), nullptr, false);
  };

  CliRun run = Mimic(export_args(clean));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  for (const std::string& line : {std::string("frames: 120 at 120 Hz (1 s)"),
                                  std::string("(the fewest that keep every frame within 0.5 mm rms)"),
                                  std::string("skin error: rms per frame max "),
                                  std::string(", max vertex error "),
                                  "wrote " + glb + ": "}) {
    EXPECT_NE(run.output.find(line), std::string::npos) << line << "\n" << run.output;
  }
  nlohmann::json gltf = read_gltf();
  ASSERT_FALSE(gltf.is_discarded());
  const size_t targets = gltf["meshes"][0]["weights"].size();
  EXPECT_GE(targets, 1u);
  EXPECT_NE(run.output.find("morph targets: " + std::to_string(targets) + " "), std::string::npos)
      << run.output;
  // One animation at the capture rate: morph weights, and the head's motion on the node.
  const auto& animation = gltf["animations"][0];
  EXPECT_EQ(animation["channels"].size(), 3u);
  const auto& times = gltf["accessors"][animation["samplers"][0]["input"].get<size_t>()];
  EXPECT_EQ(times["count"], 120);
  EXPECT_NEAR(times["max"][0].get<double>(), 119.0 / 120.0, 1e-6);

  std::vector<std::string> args = export_args(clean);
  args.insert(args.end(), {"--targets", "3"});
  run = Mimic(args);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("morph targets: 3 (as asked)"), std::string::npos) << run.output;
  gltf = read_gltf();
  ASSERT_FALSE(gltf.is_discarded());
  EXPECT_EQ(gltf["meshes"][0]["weights"].size(), 3u);

  // The same take cut where its frames begin (the header's data block, word 9): an error naming it.
  std::ifstream in(clean, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GT(bytes.size(), 18u);
  const size_t data_block = uint8_t(bytes[16]) | size_t(uint8_t(bytes[17])) << 8;
  const std::string empty = (dir / "empty.c3d").string();
  {
    std::ofstream out(empty, std::ios::binary);
    out.write(bytes.data(), long((data_block - 1) * 512));
  }
  std::filesystem::remove(glb);
  run = Mimic(export_args(empty));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find(empty + ": no frames to export"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(glb));
}

namespace {

std::string Speech(const std::string& file) {
  return (mimic::testing::TestDataDir() / "speech" / file).string();
}

// The report's example: "Do not impose so many rules on me." in anger, "rules" at emphasis 1,
// with the segmentation at its new times and the before/after picture.
TEST(MimicSpeechCli, SpeakWritesTheExpressiveAudioItsSegmentationAndAPlot) {
  mimic::testing::TempDir dir;
  const std::string wav = (dir / "anger.wav").string(), grid = (dir / "anger.TextGrid").string();
  const std::string plot = (dir / "anger.png").string();
  const CliRun run = Mimic({"speak",
                            "--wav",
                            Speech("festival_rules.wav"),
                            "--textgrid",
                            Speech("festival_rules.TextGrid"),
                            "--out",
                            wav,
                            "--textgrid-out",
                            grid,
                            "--emotion",
                            "anger",
                            "--emphasis",
                            "rules=1",
                            "--plot",
                            plot});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("word 6 \"rules\": emphasis 1.00"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("x real time"), std::string::npos) << run.output;
  const auto audio = mimic::speech::ReadAudio(wav);
  ASSERT_TRUE(audio.ok()) << audio.status().ToString();
  const auto textgrid = mimic::speech::ReadTextGrid(grid);
  ASSERT_TRUE(textgrid.ok()) << textgrid.status().ToString();
  EXPECT_NEAR(textgrid->xmax, audio->duration(), 1e-3);
  const auto utterance = mimic::speech::BuildUtterance(*textgrid, audio->duration(), grid);
  ASSERT_TRUE(utterance.ok()) << utterance.status().ToString();
  EXPECT_EQ(utterance->words.size(), 8u);
  const auto image = mimic::viewer::ReadPng(plot);
  ASSERT_TRUE(image.ok()) << image.status().ToString();
  EXPECT_EQ(image->width, 1600);
  EXPECT_GT(image->height, 600);  // two panels, each with three tiers
}

TEST(MimicSpeechCli, SpeakStuttersOnAskAndAppliesPlainGlobalChanges) {
  mimic::testing::TempDir dir;
  const std::string wav = (dir / "out.wav").string(), grid = (dir / "out.TextGrid").string();
  CliRun run = Mimic({"speak",
                      "--wav",
                      Speech("festival_bobby.wav"),
                      "--textgrid",
                      Speech("festival_bobby.TextGrid"),
                      "--out",
                      wav,
                      "--textgrid-out",
                      grid,
                      "--stutter",
                      "bobby=repeat:2,mill=prolong:0.6",
                      "--emphasis",
                      "big=0.5"});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("\"Bobby\": repeat x2"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("\"mill\": prolong 0.60 s"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("\"big\": emphasis 0.50"), std::string::npos) << run.output;
  // Plain global changes, without a segmentation.
  run = Mimic(
      {"speak", "--wav", Speech("espeak_neutral.wav"), "--out", wav, "--pitch", "1.2", "--duration", "1.3"});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto in = mimic::speech::ReadAudio(Speech("espeak_neutral.wav"));
  const auto out = mimic::speech::ReadAudio(wav);
  ASSERT_TRUE(in.ok() && out.ok());
  EXPECT_NEAR(out->duration() / in->duration(), 1.3, 1e-4);
}

TEST(MimicSpeechCli, SpeakNamesWhatIsWrong) {
  mimic::testing::TempDir dir;
  const std::string wav = (dir / "out.wav").string();
  // A segmentation longer than its audio: names the file and the tier.
  const std::string long_grid = (dir / "long.TextGrid").string();
  {
    std::ofstream f(long_grid);
    f << "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = 9\ntiers? "
         "<exists>\nsize = 1\n"
         "item []:\n    item [1]:\n        class = \"IntervalTier\"\n        name = \"phones\"\n        xmin "
         "= 0\n"
         "        xmax = 9\n        intervals: size = 1\n        intervals [1]:\n            xmin = 0\n"
         "            xmax = 9\n            text = \"aa\"\n";
  }
  CliRun run = Mimic({"speak", "--wav", Speech("festival_rules.wav"), "--textgrid", long_grid, "--out", wav});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("long.TextGrid"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("phones"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(wav));
  // An unknown emotion lists the known ones; a word not in the sentence is named.
  auto speak_rules = [&](const std::string& option, const std::string& value) {
    return Mimic({"speak",
                  "--wav",
                  Speech("festival_rules.wav"),
                  "--textgrid",
                  Speech("festival_rules.TextGrid"),
                  "--out",
                  wav,
                  option,
                  value});
  };
  run = speak_rules("--emotion", "boredom");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("surprise"), std::string::npos) << run.output;
  run = speak_rules("--stutter", "banana=repeat:2");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("\"banana\""), std::string::npos) << run.output;
  run = Mimic({"speak", "--wav", Speech("festival_rules.wav"), "--out", wav, "--stutter", "me=wobble:2"});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("wobble"), std::string::npos) << run.output;
  // Not audio at all: names the file.
  run = Mimic({"speak", "--wav", Speech("festival_rules.TextGrid"), "--out", wav});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("festival_rules.TextGrid"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(wav));
}

TEST(MimicSpeechCli, FeedbackDelaysAndShiftsARecording) {
  mimic::testing::TempDir dir;
  const std::string wav = (dir / "heard.wav").string();
  const CliRun run =
      Mimic({"feedback", Speech("festival_rules.wav"), wav, "--delay-ms", "50", "--shift-semitones", "-6"});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("latency 65.0 ms"), std::string::npos) << run.output;
  const auto in = mimic::speech::ReadAudio(Speech("festival_rules.wav"));
  const auto out = mimic::speech::ReadAudio(wav);
  ASSERT_TRUE(in.ok() && out.ok());
  // Longer by the latency, so the last words are heard too.
  EXPECT_EQ(out->samples.size(), in->samples.size() + 65 * 16);
}

// Live, through ALSA's null device (no sound card needed): opens, states its latency, runs, stops.
TEST(MimicSpeechCli, FeedbackRunsLiveAndStatesItsLatency) {
  const CliRun run =
      Mimic({"feedback", "--live", "--device", "null", "--seconds", "0.3", "--delay-ms", "50"});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("feedback live: null -> null, 48000 Hz, periods of 64 frames; latency"),
            std::string::npos)
      << run.output;
  EXPECT_NE(run.output.find("(50.0 ms feedback + "), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("stopped after"), std::string::npos) << run.output;
  const CliRun missing = Mimic({"feedback", "--live", "--device", "no-such-device", "--seconds", "0.1"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.output.find("no-such-device"), std::string::npos) << missing.output;
}

}  // namespace

// The face speaking the report's sentence to video: the audio muxed in line with the frames (the
// decoded soundtrack matches the written speech within one frame), one frame per 1/fps to the end,
// and the head per frame as OBJ.
TEST(MimicSpeechCli, SpeakRendersTheFaceToVideoWithTheAudioInSync) {
  mimic::testing::TempDir dir;
  const std::string wav = (dir / "anger.wav").string(), video = (dir / "anger.mp4").string();
  const std::string objs = (dir / "objs").string(), grid = (dir / "anger.TextGrid").string();
  const CliRun run = Mimic({"speak",
                            "--wav",
                            Speech("festival_rules.wav"),
                            "--textgrid",
                            Speech("festival_rules.TextGrid"),
                            "--out",
                            wav,
                            "--emotion",
                            "anger",
                            "--emphasis",
                            "rules=1",
                            "--video",
                            video,
                            "--fps",
                            "30",
                            "--size",
                            "160x120",
                            "--view",
                            "three-quarter",
                            "--obj-dir",
                            objs,
                            "--textgrid-out",
                            grid});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto written = mimic::speech::ReadAudio(wav);
  ASSERT_TRUE(written.ok()) << written.status().ToString();
  const int frames = int(std::floor(written->duration() * 30.0)) + 1;
  EXPECT_NE(run.output.find(std::to_string(frames) + " frames at 30 fps"), std::string::npos) << run.output;
  size_t obj_count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(objs))
    obj_count += entry.path().extension() == ".obj";
  EXPECT_EQ(obj_count, size_t(frames));

  // The picture keeps time with the sound: in the frames (k / 30 s) that fall in each bilabial of
  // the written segmentation the lips are closed, and in each full open vowel they are apart.
  auto face = mimic::app::LoadShippedFace();
  ASSERT_TRUE(face.ok()) << face.status().ToString();
  const mimic::face::FaceMeasurer measurer(*face->rig);
  const auto segmentation = mimic::speech::ReadTextGrid(grid);
  ASSERT_TRUE(segmentation.ok()) << segmentation.status().ToString();
  const auto spoken = mimic::speech::BuildUtterance(*segmentation, written->duration(), grid);
  ASSERT_TRUE(spoken.ok()) << spoken.status().ToString();
  int closures = 0, openings = 0;
  for (const auto& phone : spoken->phones) {
    const auto viseme = mimic::speech::VisemeOfPhone(phone.label, spoken->phone_set);
    ASSERT_TRUE(viseme.ok());
    const bool bilabial = *viseme == "B-M-P" && phone.end - phone.start > 0.04;
    const bool open = (*viseme == "Aah" || *viseme == "A") && !phone.info.weak_vowel;
    if (!bilabial && !open) continue;
    float narrowest = INFINITY, widest = 0.0f;
    for (int k = int(std::ceil(phone.start * 30.0)); k / 30.0 <= phone.end; ++k) {
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05d.obj", k);
      auto obj = mimic::face::ReadObj(std::filesystem::path(objs) / name);
      ASSERT_TRUE(obj.ok()) << obj.status().ToString();
      mimic::face::RigState state;
      state.positions_mm = obj->positions;
      const float gap = measurer.Measure(state).lip_gap_mm;
      narrowest = std::min(narrowest, gap), widest = std::max(widest, gap);
    }
    if (bilabial) {
      ++closures;
      EXPECT_LT(narrowest, 1.0f) << phone.label << " at " << phone.start << " s";
    } else {
      ++openings;
      EXPECT_GT(widest, 3.0f) << phone.label << " at " << phone.start << " s";
    }
  }
  EXPECT_EQ(closures, 4);
  EXPECT_GE(openings, 2);

  // Both streams start at 0, and the video holds every frame.
  std::FILE* probe =
      ::popen(("ffprobe -v error -count_frames -show_entries stream=codec_type,start_time,nb_read_frames "
               "-of csv=p=0 " +
               Quote(video))
                  .c_str(),
              "r");
  ASSERT_NE(probe, nullptr);
  std::string streams;
  char buf[256];
  while (size_t n = std::fread(buf, 1, sizeof buf, probe)) streams.append(buf, n);
  ::pclose(probe);
  std::istringstream lines(streams);
  std::string line;
  int seen = 0;
  while (std::getline(lines, line)) {
    std::istringstream fields(line);
    std::string type, start, count;
    std::getline(fields, type, ',');
    std::getline(fields, start, ',');
    std::getline(fields, count, ',');
    EXPECT_LT(std::abs(std::stod(start)), 1.0 / 30.0) << line;
    if (type == "video") {
      EXPECT_EQ(std::stoi(count), frames) << line;
    }
    seen += type == "video" || type == "audio";
  }
  EXPECT_EQ(seen, 2) << streams;

  const std::string decoded = (dir / "decoded.wav").string();
  ASSERT_EQ(std::system(("ffmpeg -hide_banner -loglevel error -y -i " + Quote(video) + " -ac 1 -ar " +
                         std::to_string(int(written->sample_rate)) + " " + Quote(decoded))
                            .c_str()),
            0);
  const auto soundtrack = mimic::speech::ReadAudio(decoded);
  ASSERT_TRUE(soundtrack.ok()) << soundtrack.status().ToString();
  // AAC pads the end up to whole 1024-sample frames.
  EXPECT_GE(soundtrack->duration(), written->duration() - 1e-3);
  EXPECT_LE(soundtrack->duration(), written->duration() + 1024.0 / written->sample_rate + 1e-3);
  // The lag that best lines the soundtrack up with the speech, searched over +-0.1 s.
  const auto& a = written->samples;
  const auto& b = soundtrack->samples;
  const int reach = int(written->sample_rate / 10.0);
  int best_lag = 0;
  double best = -INFINITY;
  for (int lag = -reach; lag <= reach; ++lag) {
    double sum = 0.0;
    for (size_t i = 0; i < a.size(); ++i) {
      const long j = long(i) + lag;
      if (j >= 0 && j < long(b.size())) sum += double(a[i]) * b[size_t(j)];
    }
    if (sum > best) best = sum, best_lag = lag;
  }
  EXPECT_LT(std::abs(double(best_lag) / written->sample_rate), 1.0 / 30.0) << best_lag;
  RecordProperty("soundtrack_lag_ms", std::to_string(1000.0 * best_lag / written->sample_rate));

  const CliRun frames_only =
      Mimic({"speak", "--wav", Speech("festival_rules.wav"), "--out", wav, "--video", video});
  EXPECT_NE(frames_only.exit_code, 0);
  EXPECT_NE(frames_only.output.find("--video and --obj-dir need --textgrid"), std::string::npos)
      << frames_only.output;
}
