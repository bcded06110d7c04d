#include "mimic/calib/calibration.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "mimic/core/text_file.h"
#include "support/test_data.h"

namespace mimic::calib {
namespace {

std::filesystem::path TempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         (std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "-" + name);
}

RigCalibration TwoCameras() {
  RigCalibration rig;
  for (int c = 0; c < 2; ++c) {
    CameraModel camera;
    camera.id = c == 0 ? "usb-046d_0825_A1B2C3" : "platform-xhci-usb-0:1.2";
    camera.intrinsics.width = 640;
    camera.intrinsics.height = 480;
    camera.intrinsics.fx = 612.345678901234 + c;
    camera.intrinsics.fy = 610.1 - c;
    camera.intrinsics.cx = 321.25;
    camera.intrinsics.cy = 238.75 + c;
    camera.intrinsics.distortion = {-0.281, 0.0912, 1e-4, -2.5e-4, -0.0137};
    camera.world_to_camera.linear() =
        Eigen::AngleAxisd(0.3 + c, Eigen::Vector3d(0.2, -1.0, 0.4).normalized()).toRotationMatrix();
    camera.world_to_camera.translation() = Eigen::Vector3d(-120.5 * c, 33.25, 1450.0 + c);
    rig.cameras.push_back(camera);
    rig.quality.push_back({0.17 + 0.01 * c, 4000 + c});
  }
  rig.wand_length_mm = 500.0;
  rig.wand_frames = 812;
  rig.wand_length_error_mean_mm = -0.04;
  rig.wand_length_error_sd_mm = 0.31;
  rig.created = "2025-02-03T10:20:30Z";
  BoardOptions board;
  board.columns = 8;
  board.first_id = 40;
  rig.board = board;
  return rig;
}

TEST(CalibrationFile, RoundTripsEveryField) {
  const RigCalibration rig = TwoCameras();
  const auto path = TempPath("rig.json");
  ASSERT_TRUE(WriteRigCalibration(path, rig).ok());
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".partial"));
  auto read = ReadRigCalibration(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_EQ(read->cameras.size(), 2u);
  for (size_t c = 0; c < 2; ++c) {
    const CameraModel& a = rig.cameras[c];
    const CameraModel& b = read->cameras[c];
    EXPECT_EQ(b.id, a.id);
    EXPECT_EQ(b.intrinsics.width, 640);
    EXPECT_EQ(b.intrinsics.height, 480);
    EXPECT_EQ(b.intrinsics.fx, a.intrinsics.fx);  // full precision
    EXPECT_EQ(b.intrinsics.fy, a.intrinsics.fy);
    EXPECT_EQ(b.intrinsics.cx, a.intrinsics.cx);
    EXPECT_EQ(b.intrinsics.cy, a.intrinsics.cy);
    EXPECT_EQ(b.intrinsics.distortion, a.intrinsics.distortion);
    EXPECT_TRUE(b.world_to_camera.matrix().isApprox(a.world_to_camera.matrix(), 1e-12));
    EXPECT_EQ(read->quality[c].reprojection_rms_px, rig.quality[c].reprojection_rms_px);
    EXPECT_EQ(read->quality[c].observations, rig.quality[c].observations);
  }
  EXPECT_EQ(read->wand_length_mm, 500.0);
  EXPECT_EQ(read->wand_frames, 812);
  EXPECT_EQ(read->wand_length_error_mean_mm, -0.04);
  EXPECT_EQ(read->wand_length_error_sd_mm, 0.31);
  EXPECT_EQ(read->created, "2025-02-03T10:20:30Z");
  ASSERT_TRUE(read->board.has_value());
  EXPECT_EQ(read->board->columns, 8);
  EXPECT_EQ(read->board->first_id, 40);

  // The layout on disk, as the documentation gives it.
  auto text = ReadTextFile(path);
  ASSERT_TRUE(text.ok());
  const nlohmann::json doc = nlohmann::json::parse(*text);
  EXPECT_EQ(doc["format"], "mimic-calibration");
  EXPECT_EQ(doc["version"], 1);
  EXPECT_EQ(doc["cameras"][0]["world_to_camera"]["rotation_wxyz"].size(), 4u);
  EXPECT_EQ(doc["cameras"][1]["world_to_camera"]["translation_mm"][0], -120.5);
  EXPECT_EQ(doc["cameras"][0]["distortion"].size(), 5u);
  EXPECT_EQ(doc["board"]["family"], "tag36h11");
  std::filesystem::remove(path);
}

// The committed example (also the fuzzer's seed) keeps reading as documented.
TEST(CalibrationFile, ReadsTheCommittedExample) {
  auto rig = ReadRigCalibration(mimic::testing::TestDataDir() / "calib" / "calibration.json");
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  ASSERT_EQ(rig->cameras.size(), 2u);
  EXPECT_EQ(rig->cameras[1].id, "platform-xhci-hcd.0-usb-0:1.2:1.0");
  EXPECT_EQ(rig->cameras[0].intrinsics.fx, 612.5);
  EXPECT_EQ(rig->cameras[0].intrinsics.distortion[4], -0.0137);
  // Camera 1 turned 60 degrees about y: its centre is at R^T (-t).
  const Eigen::Vector3d centre = rig->cameras[1].Center();
  EXPECT_TRUE(rig->cameras[1].world_to_camera.linear().isApprox(
      Eigen::AngleAxisd(-M_PI / 3.0, Eigen::Vector3d::UnitY()).toRotationMatrix(), 1e-12));
  EXPECT_TRUE(centre.isApprox(
      -(rig->cameras[1].world_to_camera.linear().transpose() * Eigen::Vector3d(612.0, 0.0, 353.3)), 1e-12));
  EXPECT_EQ(rig->quality[0].observations, 4032);
  EXPECT_EQ(rig->quality[1].reprojection_rms_px, -1.0);
  EXPECT_EQ(rig->wand_frames, 812);
  ASSERT_TRUE(rig->board.has_value());
  EXPECT_EQ(rig->board->tag_count(), 36);
}

TEST(CalibrationFile, UnknownsStayUnknown) {
  RigCalibration rig = TwoCameras();
  rig.quality.clear();
  rig.wand_length_mm = 0.0;
  rig.board.reset();
  rig.created.clear();
  const auto path = TempPath("rig.json");
  ASSERT_TRUE(WriteRigCalibration(path, rig).ok());
  auto read = ReadRigCalibration(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(read->quality[1].reprojection_rms_px, -1.0);
  EXPECT_EQ(read->quality[1].observations, 0);
  EXPECT_EQ(read->wand_length_mm, 0.0);
  EXPECT_EQ(read->wand_length_error_sd_mm, -1.0);
  EXPECT_FALSE(read->board.has_value());
  // Stamped on writing: 2025-02-03T10:20:30Z has 20 characters.
  EXPECT_EQ(read->created.size(), 20u);
  EXPECT_EQ(read->created.back(), 'Z');
  std::filesystem::remove(path);
}

// Each damage to a valid file, and the message that names the field.
TEST(CalibrationFile, BadFilesNameTheField) {
  const auto path = TempPath("rig.json");
  ASSERT_TRUE(WriteRigCalibration(path, TwoCameras()).ok());
  auto text = ReadTextFile(path);
  ASSERT_TRUE(text.ok());
  std::filesystem::remove(path);
  const nlohmann::json valid = nlohmann::json::parse(*text);
  struct Case {
    const char* pointer;  // JSON pointer of the field to change; its value set to `value`
    nlohmann::json value;
    bool erase;
    std::string message;
  };
  const Case cases[] = {
      {"/format",
       "mimic-markerset",
       false,
       "rig.json.format: must be \"mimic-calibration\" (is this a calibration file?)"},
      {"/format",
       nullptr,
       true,
       "rig.json.format: must be \"mimic-calibration\" (is this a calibration file?)"},
      {"/version", 2, false, "rig.json.version: 2 is not a version this mimic reads (1)"},
      {"/cameras", nlohmann::json::array(), false, "rig.json.cameras: must be a non-empty array"},
      {"/cameras/1/fx", nullptr, true, "rig.json.cameras[1].fx: missing"},
      {"/cameras/1/fx", -3.0, false, "rig.json.cameras[1].fx: must be a positive number"},
      {"/cameras/0/width", 0, false, "rig.json.cameras[0].width: must be an integer within 1..65535"},
      {"/cameras/0/id", "", false, "rig.json.cameras[0].id: must be a non-empty string"},
      {"/cameras/1/id",
       "usb-046d_0825_A1B2C3",
       false,
       "rig.json.cameras[1].id: \"usb-046d_0825_A1B2C3\" appears twice"},
      {"/cameras/0/distortion",
       {1, 2, 3},
       false,
       "rig.json.cameras[0].distortion: must be an array of 5 numbers"},
      {"/cameras/0/world_to_camera/rotation_wxyz",
       {1, 0, 0, 0.5},
       false,
       "rig.json.cameras[0].world_to_camera.rotation_wxyz: must be a unit quaternion (norm 1.118034)"},
      {"/cameras/1/world_to_camera/translation_mm",
       nullptr,
       true,
       "rig.json.cameras[1].world_to_camera.translation_mm: missing"},
      {"/cameras/0/quality/reprojection_rms_px",
       -0.5,
       false,
       "rig.json.cameras[0].quality.reprojection_rms_px: must be non-negative (or null: unknown)"},
      {"/wand/length_mm", "500", false, "rig.json.wand.length_mm: must be a finite number"},
      {"/board/tag_size_mm", nullptr, true, "rig.json.board.tag_size_mm: missing"},
  };
  for (const Case& c : cases) {
    nlohmann::json doc = valid;
    const nlohmann::json::json_pointer pointer(c.pointer);
    if (c.erase) {
      doc[pointer.parent_pointer()].erase(pointer.back());
    } else {
      doc[pointer] = c.value;
    }
    auto read = ParseRigCalibration(doc.dump(), "rig.json");
    ASSERT_FALSE(read.ok()) << c.pointer;
    EXPECT_EQ(read.status().message(), c.message) << c.pointer;
  }
  EXPECT_NE(
      ParseRigCalibration("{\"format\":", "rig.json").status().message().find("rig.json: not valid JSON"),
      std::string::npos);
  EXPECT_EQ(ParseRigCalibration("[]", "rig.json").status().message(), "rig.json: must be a JSON object");
  EXPECT_EQ(ParseRigCalibration("{\"format\": \"mimic-calibration\", \"version\": 1.5}", "r.json")
                .status()
                .message(),
            "r.json.version: must be an integer");
  const auto missing = ReadRigCalibration(TempPath("absent.json"));
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("absent.json"), std::string::npos);
}

TEST(CalibrationFile, WritingRefusesWhatWouldNotReadBack) {
  const auto path = TempPath("rig.json");
  RigCalibration rig = TwoCameras();
  rig.cameras[1].id = rig.cameras[0].id;
  EXPECT_NE(WriteRigCalibration(path, rig).message().find("appears twice"), std::string::npos);
  rig = TwoCameras();
  rig.cameras[1].world_to_camera.linear() *= 2.0;
  EXPECT_NE(
      WriteRigCalibration(path, rig).message().find("camera \"platform-xhci-usb-0:1.2\": world_to_camera"),
      std::string::npos);
  rig = TwoCameras();
  rig.cameras[0].intrinsics.fx = std::nan("");
  EXPECT_FALSE(WriteRigCalibration(path, rig).ok());
  rig = TwoCameras();
  rig.quality.pop_back();
  EXPECT_FALSE(WriteRigCalibration(path, rig).ok());
  EXPECT_FALSE(WriteRigCalibration(path, RigCalibration()).ok());
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_EQ(WriteRigCalibration("/nonexistent-dir/rig.json", TwoCameras()).code(), StatusCode::kIoError);
}

TEST(MatchCameras, MapsLiveIdsOntoTheFile) {
  const RigCalibration rig = TwoCameras();
  const std::vector<std::string> live = {"platform-xhci-usb-0:1.2", "usb-046d_0825_A1B2C3"};
  auto match = MatchCameras(rig, live);
  ASSERT_TRUE(match.ok());
  EXPECT_EQ(*match, (std::vector<size_t>{1, 0}));
  // One camera unplugged for now: still usable.
  auto one = MatchCameras(rig, std::vector<std::string>{"usb-046d_0825_A1B2C3"});
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(*one, (std::vector<size_t>{0}));
}

TEST(MatchCameras, OtherCamerasAreAnErrorNamingThem) {
  const RigCalibration rig = TwoCameras();
  const std::vector<std::string> live = {"usb-046d_0825_A1B2C3", "usb-1415_2000_XYZ", "usb-1415_2000_ABC"};
  auto match = MatchCameras(rig, live, "lab.json");
  ASSERT_FALSE(match.ok());
  EXPECT_EQ(match.status().message(),
            "lab.json: not calibrated for cameras \"usb-1415_2000_XYZ\", \"usb-1415_2000_ABC\"; it holds "
            "\"usb-046d_0825_A1B2C3\", \"platform-xhci-usb-0:1.2\" (calibrate these cameras, or use the "
            "calibration made for them)");
  auto twice = MatchCameras(rig, std::vector<std::string>{"usb-046d_0825_A1B2C3", "usb-046d_0825_A1B2C3"});
  EXPECT_FALSE(twice.ok());
}

}  // namespace
}  // namespace mimic::calib
