// A calibrated camera rig as mimic stores it (the calibration file, JSON): every camera's
// intrinsics and pose in the world frame (mm; z up from the floor once a floor frame is set),
// keyed by the camera's stable identity, and how well the calibration fitted.
//
// On disk (`"format": "mimic-calibration"`, version 1):
//   {"format", "version", "created": "2025-01-31T12:00:00Z",
//    "cameras": [{"id", "width", "height", "fx", "fy", "cx", "cy", "distortion": [k1, k2, p1, p2, k3],
//                 "world_to_camera": {"rotation_wxyz": [w, x, y, z], "translation_mm": [x, y, z]},
//                 "quality": {"reprojection_rms_px": number or null, "observations"}}, ...],
//    "wand": null or {"length_mm", "frames", "length_error_mean_mm", "length_error_sd_mm"},
//    "board": null or the fields of BOARD.json without "format" and "version"}
#pragma once

#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/calib/board.h"
#include "mimic/calib/camera_model.h"
#include "mimic/core/status.h"

namespace mimic::calib {

inline constexpr int kCalibrationFileVersion = 1;

struct CameraQuality {
  double reprojection_rms_px = -1.0;  // over the observations the calibration used; -1: unknown
  int observations = 0;
};

struct RigCalibration {
  std::vector<CameraModel> cameras;
  std::vector<CameraQuality> quality;  // per camera, same order
  double wand_length_mm = 0.0;         // 0: no wand refinement
  double wand_length_error_sd_mm = -1.0;
  double wand_length_error_mean_mm = 0.0;  // signed: measured minus true length
  int wand_frames = 0;                     // wand observations the statistics are over
  std::string created;                     // ISO 8601 UTC, for calibration-age warnings
  std::optional<BoardOptions> board;       // the board the calibration used, if any
};

// "2025-01-31T12:00:00Z" for now.
std::string UtcTimestamp();

// Errors name the source and the field ("rig.json: cameras[1].fx: must be a positive number").
// Camera ids are unique and non-empty, sizes 1..65535 px, focal lengths positive, every number
// finite; rotations are unit quaternions within 1e-3 (renormalised). Missing quality reads as
// unknown.
Result<RigCalibration> ParseRigCalibration(std::string_view text, std::string_view source);
Result<RigCalibration> ReadRigCalibration(const std::filesystem::path& path);
// Written atomically (a temporary file renamed over `path`), every number at full precision;
// `created` empty is stamped with UtcTimestamp(). Fails, naming the camera, on a calibration that
// would not read back (duplicate ids, a non-rotation, non-finite numbers, quality of another size).
Status WriteRigCalibration(const std::filesystem::path& path, const RigCalibration& calibration);

// For each of a live source's camera ids, the index of that camera in `calibration.cameras`. A
// camera the calibration does not know (or an id given twice) is an error naming it and listing
// the calibrated ids; calibrated cameras absent from `ids` are allowed (unplugged for now).
// `source` names the calibration in the message.
Result<std::vector<size_t>> MatchCameras(const RigCalibration& calibration,
                                         std::span<const std::string> ids,
                                         std::string_view source = "calibration");

}  // namespace mimic::calib
