// libFuzzer target for the camera calibration formats: the calibration file and BOARD.json. Any
// text must parse or fail with a message naming the source; what parses must hold what the formats
// promise (unique non-empty camera ids, image sizes and focal lengths in range, finite numbers,
// rotations, one quality entry per camera, a valid board), and must write and read back the same.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <set>
#include <string_view>

#include "mimic/calib/board.h"
#include "mimic/calib/calibration.h"

namespace {

void Check(bool condition, const char* what) {
  if (!condition) {
    std::cerr << "broken promise: " << what << "\n";
    std::abort();
  }
}

const std::filesystem::path& Scratch() {
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("calibration-fuzz-" + std::to_string(getpid()) + ".json");
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto rig = mimic::calib::ParseRigCalibration(text, "fuzz-calibration.json");
  if (rig.ok()) {
    Check(!rig->cameras.empty() && rig->quality.size() == rig->cameras.size(),
          "one quality entry per camera");
    std::set<std::string> ids;
    for (const auto& c : rig->cameras) {
      Check(!c.id.empty() && ids.insert(c.id).second, "unique non-empty camera ids");
      const auto& k = c.intrinsics;
      Check(k.width >= 1 && k.height >= 1 && k.fx > 0.0 && k.fy > 0.0, "sizes and focal lengths in range");
      Check(std::isfinite(k.fx) && std::isfinite(k.fy) && std::isfinite(k.cx) && std::isfinite(k.cy),
            "finite intrinsics");
      const Eigen::Matrix3d r = c.world_to_camera.linear();
      Check((r.transpose() * r).isIdentity(1e-9) && c.world_to_camera.translation().allFinite(),
            "a rotation");
    }
    if (rig->board) Check(rig->board->Validate().ok(), "a valid board");
    // What was read writes and reads back the same.
    Check(mimic::calib::WriteRigCalibration(Scratch(), *rig).ok(), "what was read can be written");
    auto again = mimic::calib::ReadRigCalibration(Scratch());
    Check(again.ok() && again->cameras.size() == rig->cameras.size(), "what was written reads back");
    for (size_t i = 0; i < rig->cameras.size(); ++i) {
      Check(again->cameras[i].id == rig->cameras[i].id &&
                again->cameras[i].intrinsics.fx == rig->cameras[i].intrinsics.fx &&
                again->cameras[i].world_to_camera.isApprox(rig->cameras[i].world_to_camera, 1e-9),
            "the round trip keeps the cameras");
    }
    std::filesystem::remove(Scratch());
  } else {
    Check(rig.status().message().starts_with("fuzz-calibration.json"), "errors name the source");
  }
  auto board = mimic::calib::ParseBoardJson(text, "fuzz-board.json");
  if (board.ok()) {
    Check(board->Validate().ok(), "a valid board");
    Check(int(mimic::calib::BoardPoints(*board).size()) == board->point_count(), "four points a tag");
  } else {
    Check(board.status().message().starts_with("fuzz-board.json"), "board errors name the source");
  }
  return 0;
}
