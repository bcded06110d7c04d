// `mimic calib`: calibrating mimic's own cameras.
//   board       writes a printable AprilTag board (PDF or PNG at exact scale) and BOARD.json
//   intrinsics  one camera's lens from images of that board, into a calibration file
//   extrinsics  every camera's pose from board views seen together (bundle adjustment)
//   wand        refines a calibration from a three-marker wand waved through the volume
//   floor       moves a calibration onto the floor: the board lying on it, or three markers
#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "commands.h"
#include "mimic/calib/board.h"
#include "mimic/calib/bundle_adjustment.h"
#include "mimic/calib/calibration.h"
#include "mimic/calib/extrinsics.h"
#include "mimic/calib/floor_frame.h"
#include "mimic/calib/intrinsics.h"
#include "mimic/calib/tag_detector.h"
#include "mimic/calib/wand.h"
#include "mimic/capture/blob_detector.h"

namespace mimic::app {
namespace {

std::string Fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// The smallest common paper the sheet fits on, either way round.
std::string Paper(double width_mm, double height_mm) {
  struct Size {
    const char* name;
    double w, h;
  };
  for (const Size& s : {Size{"A4", 210.0, 297.0},
                        Size{"US Letter", 215.9, 279.4},
                        Size{"A3", 297.0, 420.0},
                        Size{"A2", 420.0, 594.0},
                        Size{"A1", 594.0, 841.0},
                        Size{"A0", 841.0, 1189.0}}) {
    if ((width_mm <= s.w && height_mm <= s.h) || (width_mm <= s.h && height_mm <= s.w)) {
      return std::string("fits ") + s.name + (width_mm > s.w ? " landscape" : "");
    }
  }
  return "larger than A0";
}

void AddBoardCommand(CLI::App& calib, int* exit_code) {
  auto* cmd =
      calib.add_subcommand("board", "Write a printable board of tag36h11 AprilTags and its BOARD.json");
  static std::string out, json_out;
  static calib::BoardOptions board;
  static double dpi = 300.0;
  cmd->add_option("--out", out, "BOARD.pdf (vector, exact size) or BOARD.png (with its dpi)")->required();
  cmd->add_option("--json", json_out, "The layout file the calibration reads (default: --out with .json)");
  cmd->add_option("--columns", board.columns, "Tags across")->capture_default_str();
  cmd->add_option("--rows", board.rows, "Tags down")->capture_default_str();
  cmd->add_option("--tag-mm", board.tag_size_mm, "Edge of a tag's black square (mm)")->capture_default_str();
  cmd->add_option("--spacing", board.spacing, "Gap between tags, as a fraction of --tag-mm (at least 0.25)")
      ->capture_default_str();
  cmd->add_option("--first-id", board.first_id, "tag36h11 id of the bottom-left tag")->capture_default_str();
  cmd->add_option("--margin-mm", board.margin_mm, "White border around the tags (mm)")->capture_default_str();
  cmd->add_option("--dpi", dpi, "Resolution of a PNG board")->capture_default_str();
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic calib board", exit_code);
    if (Status valid = board.Validate(); !valid.ok()) return fail(valid);
    const std::filesystem::path path(out);
    std::string extension = path.extension().string();
    for (char& c : extension) c = char(std::tolower(static_cast<unsigned char>(c)));
    Status written;
    if (extension == ".pdf") {
      written = calib::WriteBoardPdf(path, board);
    } else if (extension == ".png") {
      written = calib::WriteBoardPng(path, board, dpi);
    } else {
      return fail(InvalidArgument(out + ": the board is written as .pdf or .png"));
    }
    if (!written.ok()) return fail(written);
    const std::filesystem::path layout = json_out.empty()
                                             ? std::filesystem::path(path).replace_extension(".json")
                                             : std::filesystem::path(json_out);
    if (Status s = calib::WriteBoardJson(layout, board); !s.ok()) return fail(s);
    std::cout << "wrote " << out << ": " << board.columns << " x " << board.rows << " tag36h11 tags, ids "
              << board.first_id << ".." << board.first_id + board.tag_count() - 1 << ", black squares "
              << Fixed(board.tag_size_mm, 2) << " mm, " << Fixed(board.pitch_mm(), 2) << " mm apart\n";
    std::cout << "sheet " << Fixed(board.sheet_width_mm(), 1) << " x " << Fixed(board.sheet_height_mm(), 1)
              << " mm (" << Paper(board.sheet_width_mm(), board.sheet_height_mm()) << ")"
              << (extension == ".png" ? " at " + Fixed(dpi, 0) + " dpi" : "") << "\n";
    if (Paper(board.sheet_width_mm(), board.sheet_height_mm()).find("A4") == std::string::npos) {
      // The largest whole-millimetre tag whose sheet fits A4 portrait (grid sizes in tag sizes).
      const double wide = board.columns * (1.0 + board.spacing) - board.spacing;
      const double high = board.rows * (1.0 + board.spacing) - board.spacing;
      const double largest = std::floor(
          std::min((210.0 - 2.0 * board.margin_mm) / wide, (297.0 - 2.0 * board.margin_mm) / high));
      if (largest >= 8.0) std::cout << "(--tag-mm " << Fixed(largest, 0) << " fits A4)\n";
    }
    std::cout << "print at 100 % (no fit to page), then measure a black square: it must be "
              << Fixed(board.tag_size_mm, 2) << " mm; glue the sheet flat on a rigid plate\n";
    std::cout << "wrote " << layout.string() << " (the board's layout, for mimic calib)\n";
  });
}

void AddIntrinsicsCommand(CLI::App& calib, int* exit_code) {
  auto* cmd = calib.add_subcommand("intrinsics", "Calibrate one camera's lens from images of the board");
  static std::string board_path, camera_id, out;
  static std::vector<std::string> images;
  cmd->add_option("--board", board_path, "BOARD.json written by mimic calib board")->required();
  cmd->add_option("--camera", camera_id, "The camera's stable id, as the live source reports it")->required();
  cmd->add_option("--out", out, "Calibration file to write (this camera, its pose left at the origin)")
      ->required();
  cmd->add_option("images", images, "Images of the board from this camera (PNG, JPEG, PGM)")->required();
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic calib intrinsics", exit_code);
    auto board = calib::ReadBoardJson(board_path);
    if (!board.ok()) return fail(board.status());
    auto detector = calib::TagDetector::Create(*board);
    if (!detector.ok()) return fail(detector.status());
    std::vector<calib::BoardDetection> views;
    std::vector<std::string> view_files;  // the image of each view
    int width = 0, height = 0;
    for (const std::string& file : images) {
      auto image = calib::ReadGreyImage(file);
      if (!image.ok()) return fail(image.status());
      if (&file == &images.front()) {
        width = image->width;
        height = image->height;
      } else if (image->width != width || image->height != height) {
        return fail(InvalidArgument(file + ": " + std::to_string(image->width) + " x " +
                                    std::to_string(image->height) + " pixels, the first image has " +
                                    std::to_string(width) + " x " + std::to_string(height)));
      }
      auto detection = detector->Detect(image->view(), file);
      if (!detection.ok()) {
        std::cout << "skipped " << detection.status().message() << "\n";
        continue;
      }
      views.push_back(std::move(*detection));
      view_files.push_back(file);
    }
    auto result = calib::CalibrateIntrinsics(camera_id, width, height, *board, views);
    if (!result.ok()) return fail(result.status());
    const calib::CameraIntrinsics& k = result->intrinsics;
    for (size_t v = 0; v < result->views.size(); ++v) {
      const calib::IntrinsicsView& view = result->views[v];
      std::cout << view_files[v] << ": " << views[v].tag_ids.size() << " tags, "
                << (view.used ? "RMS " + Fixed(view.rms_px, 3) + " px" : "not used: " + view.why_not) << "\n";
    }
    std::cout << "camera " << camera_id << ": " << width << " x " << height << ", fx " << Fixed(k.fx, 2)
              << " fy " << Fixed(k.fy, 2) << " (+-" << Fixed(100.0 * result->focal_uncertainty, 2)
              << " %), cx " << Fixed(k.cx, 2) << " cy " << Fixed(k.cy, 2) << ", distortion";
    for (double d : k.distortion) std::cout << " " << Fixed(d, 5);
    std::cout << "\nreprojection RMS " << Fixed(result->rms_px, 3) << " px over " << result->observations
              << " corners, largest board tilt " << Fixed(result->max_tilt_deg, 1) << " degrees\n";
    calib::RigCalibration rig;
    calib::CameraModel camera;
    camera.id = camera_id;
    camera.intrinsics = k;
    rig.cameras.push_back(camera);
    rig.quality.push_back({result->rms_px, result->observations});
    rig.board = *board;
    if (Status s = calib::WriteRigCalibration(out, rig); !s.ok()) return fail(s);
    std::cout << "wrote " << out << "\n";
  });
}

// "ID=VALUE" of the camera options: the camera's id and the rest (ids may hold ':' but not '=').
Result<std::pair<std::string, std::string>> SplitCameraValue(const std::string& text, const char* option) {
  const size_t eq = text.rfind('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size()) {
    return InvalidArgument(std::string(option) + " " + text + ": expected CAMERA_ID=VALUE");
  }
  return std::make_pair(text.substr(0, eq), text.substr(eq + 1));
}

// The image files of a folder, sorted by name: one camera's frames, each named for its instant so
// that the same name in another camera's folder is the same view.
Result<std::vector<std::filesystem::path>> ImageFiles(const std::filesystem::path& dir) {
  std::error_code ec;
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    std::string extension = entry.path().extension().string();
    for (char& c : extension) c = char(std::tolower(static_cast<unsigned char>(c)));
    const bool image = extension == ".png" || extension == ".jpg" || extension == ".jpeg" ||
                       extension == ".pgm" || extension == ".pnm" || extension == ".bmp" ||
                       extension == ".tif" || extension == ".tiff";
    if (image && entry.is_regular_file(ec)) files.push_back(entry.path());
  }
  if (ec) return IoError(dir.string() + ": " + ec.message());
  if (files.empty()) return NotFound(dir.string() + ": no images (PNG, JPEG, PGM, BMP, TIFF)");
  std::sort(files.begin(), files.end());
  return files;
}

// Numbers a view (or wand frame) by its file's stem, shared across the cameras' folders.
int InstantNumber(std::map<std::string, int>& numbers, const std::filesystem::path& file) {
  return numbers.emplace(file.stem().string(), int(numbers.size())).first->second;
}

void PrintFit(const std::string& id, const calib::CameraFit& fit) {
  std::cout << "  " << id << ": RMS " << Fixed(fit.rms_px, 3) << " px over " << fit.observations << " points";
  if (fit.rejected > 0) std::cout << ", " << fit.rejected << " rejected as outliers";
  std::cout << "\n";
}

void PrintSolve(const char* what, const calib::SolveReport& r) {
  std::cout << what << ": RMS " << Fixed(r.rms_px, 3) << " px over " << r.observations << " points, "
            << r.rejected << " rejected; " << r.rounds << (r.rounds == 1 ? " round, " : " rounds, ")
            << r.iterations << " iterations, " << Fixed(r.seconds, 2) << " s"
            << (r.converged ? "" : " (the last round stopped at its iteration limit)") << "\n";
}

void PrintHeights(const std::vector<calib::CameraModel>& cameras) {
  std::cout << "camera positions (mm, z up from the floor):";
  for (const auto& c : cameras) {
    const Eigen::Vector3d p = c.Center();
    std::cout << " " << c.id << " (" << Fixed(p.x(), 0) << ", " << Fixed(p.y(), 0) << ", " << Fixed(p.z(), 0)
              << ")";
  }
  std::cout << "\n";
}

void AddExtrinsicsCommand(CLI::App& calib, int* exit_code) {
  auto* cmd = calib.add_subcommand(
      "extrinsics",
      "All cameras' poses (and refined lenses) from board views seen together, by bundle adjustment");
  static std::string board_path, out, floor_view;
  static std::vector<std::string> intrinsics_files, image_dirs;
  static double thickness_mm = 0.0;
  static bool hold_intrinsics = false;
  cmd->add_option("--board", board_path, "BOARD.json written by mimic calib board")->required();
  cmd->add_option("--intrinsics",
                  intrinsics_files,
                  "Calibration files with the cameras' lenses (mimic calib intrinsics)")
      ->required();
  cmd->add_option(
         "--images",
         image_dirs,
         "CAMERA_ID=DIR, once per camera (the first is the reference): images named for their instant, "
         "the same name in every folder for one board pose")
      ->required();
  cmd->add_option("--out", out, "Calibration file to write")->required();
  cmd->add_option("--floor-view",
                  floor_view,
                  "The image name (without extension) of the board lying on the floor: "
                  "sets the world frame, z up");
  cmd->add_option(
         "--board-thickness-mm", thickness_mm, "The board's printed face above the floor (with --floor-view)")
      ->capture_default_str();
  cmd->add_flag("--hold-intrinsics", hold_intrinsics, "Keep the lenses as the intrinsics files have them");
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic calib extrinsics", exit_code);
    auto board = calib::ReadBoardJson(board_path);
    if (!board.ok()) return fail(board.status());
    const std::vector<Eigen::Vector3d> board_points = calib::BoardPoints(*board);
    std::map<std::string, calib::CameraModel> lenses;
    for (const std::string& file : intrinsics_files) {
      auto rig = calib::ReadRigCalibration(file);
      if (!rig.ok()) return fail(rig.status());
      for (const auto& camera : rig->cameras) lenses[camera.id] = camera;
    }
    auto detector = calib::TagDetector::Create(*board);
    if (!detector.ok()) return fail(detector.status());
    std::vector<calib::CameraModel> cameras;
    std::vector<calib::TargetView> views;
    std::map<std::string, int> view_numbers;
    for (const std::string& item : image_dirs) {
      auto camera_dir = SplitCameraValue(item, "--images");
      if (!camera_dir.ok()) return fail(camera_dir.status());
      const auto& [id, dir] = *camera_dir;
      const auto lens = lenses.find(id);
      if (lens == lenses.end()) {
        std::string known;
        for (const auto& [known_id, camera] : lenses) known += (known.empty() ? "" : ", ") + known_id;
        return fail(
            NotFound("camera " + id + ": no lens in the --intrinsics files (they have: " + known + ")"));
      }
      for (const auto& camera : cameras) {
        if (camera.id == id) return fail(InvalidArgument("camera " + id + ": --images given twice"));
      }
      auto files = ImageFiles(dir);
      if (!files.ok()) return fail(files.status());
      const int index = int(cameras.size());
      cameras.push_back(lens->second);
      int used = 0;
      for (const auto& file : *files) {
        auto image = calib::ReadGreyImage(file);
        if (!image.ok()) return fail(image.status());
        auto detection = detector->Detect(image->view(), file.string());
        if (!detection.ok()) {
          if (detection.status().code() != StatusCode::kNotFound) return fail(detection.status());
          std::cout << "skipped " << detection.status().message() << "\n";
          continue;
        }
        calib::TargetView view;
        view.camera = index;
        view.view = InstantNumber(view_numbers, file);
        for (size_t i = 0; i < detection->point_ids.size(); ++i) {
          view.target_mm.push_back(board_points[size_t(detection->point_ids[i])]);
          view.pixels.push_back(detection->pixels[i]);
        }
        views.push_back(std::move(view));
        ++used;
      }
      std::cout << "camera " << id << ": the board in " << used << " of " << files->size() << " images\n";
    }
    auto poses = calib::EstimateTargetPoses(cameras, views);
    if (!poses.ok()) return fail(poses.status());
    auto initial = calib::EstimateInitialExtrinsics(cameras, *poses);
    if (!initial.ok()) return fail(initial.status());
    for (size_t c = 1; c < cameras.size(); ++c) {
      std::cout << "  " << cameras[c].id << " placed from " << cameras[size_t(initial->parent[c])].id << " ("
                << initial->shared_views[c] << " views seen by both)\n";
    }
    calib::BundleAdjustmentOptions options;
    if (hold_intrinsics) options.intrinsics = calib::IntrinsicsRefinement::None();
    auto result = calib::BundleAdjust(initial->cameras, views, initial->target_to_world, options);
    if (!result.ok()) return fail(result.status());
    PrintSolve("bundle adjustment", result->report);
    for (size_t c = 0; c < cameras.size(); ++c) PrintFit(cameras[c].id, result->report.cameras[c]);
    if (!floor_view.empty()) {
      const auto number = view_numbers.find(floor_view);
      if (number == view_numbers.end() || !result->target_to_world.count(number->second)) {
        return fail(
            NotFound("--floor-view " + floor_view + ": no camera saw the board in an image of that name"));
      }
      auto floor =
          calib::FloorFromTarget(result->target_to_world.at(number->second), result->cameras, thickness_mm);
      if (!floor.ok()) return fail(floor.status());
      calib::ApplyWorldFrame(*floor, result->cameras);
      PrintHeights(result->cameras);
    } else {
      std::cout << "world frame: camera " << cameras[0].id
                << "'s (set the floor with --floor-view or mimic calib floor)\n";
    }
    calib::RigCalibration rig;
    rig.cameras = result->cameras;
    for (const auto& fit : result->report.cameras) rig.quality.push_back({fit.rms_px, fit.observations});
    rig.board = *board;
    if (Status s = calib::WriteRigCalibration(out, rig); !s.ok()) return fail(s);
    std::cout << "wrote " << out << "\n";
  });
}

Result<std::array<double, 3>> ParseWandSpacing(const std::string& text) {
  std::array<double, 3> mm{};
  size_t start = 0;
  for (size_t i = 0; i < 3; ++i) {
    const size_t comma = i < 2 ? text.find(',', start) : text.size();
    if (comma == std::string::npos) break;
    const auto parsed = std::from_chars(text.data() + start, text.data() + comma, mm[i]);
    if (parsed.ec != std::errc() || parsed.ptr != text.data() + comma) break;
    if (i == 2) return mm;
    start = comma + 1;
  }
  return InvalidArgument("--wand-mm " + text + ": expected three positions along the wand, e.g. 0,100,250");
}

void AddWandCommand(CLI::App& calib, int* exit_code) {
  auto* cmd = calib.add_subcommand(
      "wand", "Refine a calibration from a wand of three markers waved through the volume");
  static std::string calibration_path, out, spacing = "0,100,250";
  static std::vector<std::string> image_dirs;
  static bool refine_focal = false;
  static capture::BlobDetectorOptions blobs;
  cmd->add_option("--calibration", calibration_path, "The calibration to refine (mimic calib extrinsics)")
      ->required();
  cmd->add_option("--images",
                  image_dirs,
                  "CAMERA_ID=DIR for every calibrated camera: the wave's frames, named for their instant")
      ->required();
  cmd->add_option("--out", out, "Calibration file to write")->required();
  cmd->add_option("--wand-mm", spacing, "The markers' positions along the wand (mm), unequal gaps")
      ->capture_default_str();
  cmd->add_option("--threshold", blobs.threshold, "Grey level a marker pixel reaches")->capture_default_str();
  cmd->add_flag("--refine-focal", refine_focal, "Refine the focal lengths too (the poses always)");
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic calib wand", exit_code);
    auto rig = calib::ReadRigCalibration(calibration_path);
    if (!rig.ok()) return fail(rig.status());
    calib::WandOptions options;
    auto marker_mm = ParseWandSpacing(spacing);
    if (!marker_mm.ok()) return fail(marker_mm.status());
    options.marker_mm = *marker_mm;
    options.intrinsics.focal = refine_focal;
    if (Status s = options.Validate(); !s.ok()) return fail(s);
    if (Status s = blobs.Validate(); !s.ok()) return fail(s);
    std::vector<std::string> ids;
    std::vector<std::string> dirs;
    for (const std::string& item : image_dirs) {
      auto camera_dir = SplitCameraValue(item, "--images");
      if (!camera_dir.ok()) return fail(camera_dir.status());
      ids.push_back(camera_dir->first);
      dirs.push_back(camera_dir->second);
    }
    auto match = calib::MatchCameras(*rig, ids, calibration_path);
    if (!match.ok()) return fail(match.status());
    for (size_t c = 0; c < rig->cameras.size(); ++c) {
      if (std::find(match->begin(), match->end(), c) == match->end()) {
        return fail(InvalidArgument("camera " + rig->cameras[c].id +
                                    ": no --images; every calibrated camera takes part"));
      }
    }
    capture::BlobDetector detector(blobs);
    std::vector<calib::WandSighting> sightings;
    std::map<std::string, int> frame_numbers;
    std::vector<capture::Blob> found;
    for (size_t i = 0; i < ids.size(); ++i) {
      auto files = ImageFiles(dirs[i]);
      if (!files.ok()) return fail(files.status());
      for (const auto& file : *files) {
        auto grey = calib::ReadGreyImage(file);
        if (!grey.ok()) return fail(grey.status());
        capture::CameraImage image;
        image.width = grey->width;
        image.height = grey->height;
        image.stride = grey->width;
        image.pixels = std::move(grey->pixels);
        image.valid = true;
        if (Status s = detector.Detect(image, {}, &found); !s.ok()) {
          return fail(Status(s.code(), file.string() + ": " + s.message()));
        }
        calib::WandSighting sighting;
        sighting.frame = InstantNumber(frame_numbers, file);
        sighting.camera = int((*match)[i]);
        for (const auto& blob : found) sighting.blobs.push_back(blob.pixel);
        sightings.push_back(std::move(sighting));
      }
    }
    auto result = calib::RefineWithWand(rig->cameras, sightings, options);
    if (!result.ok()) return fail(result.status());
    const calib::WandReport& report = result->report;
    PrintSolve("wand refinement", report.solve);
    for (size_t c = 0; c < rig->cameras.size(); ++c) {
      const auto& r = report.cameras[c];
      PrintFit(rig->cameras[c].id, report.solve.cameras[c]);
      std::cout << "    " << r.sightings_used << " wand sightings used, " << r.skipped_blob_count
                << " frames with other than three blobs, " << r.skipped_shape
                << " with three that were not the wand\n";
    }
    const double length = options.marker_mm[2] - options.marker_mm[0];
    std::cout << "wand " << Fixed(length, 1) << " mm over " << report.length_samples << " of "
              << frame_numbers.size() << " frames: measured " << Fixed(report.length_mean_mm, 3) << " mm, SD "
              << Fixed(report.length_sd_mm, 3) << " mm (before refinement "
              << Fixed(report.length_sd_before_mm, 3) << " mm)\n";
    rig->cameras = result->cameras;
    rig->quality.resize(rig->cameras.size());
    for (size_t c = 0; c < rig->cameras.size(); ++c) {
      rig->quality[c] = {report.solve.cameras[c].rms_px, report.solve.cameras[c].observations};
    }
    rig->wand_length_mm = length;
    rig->wand_length_error_mean_mm = report.length_mean_mm - length;
    rig->wand_length_error_sd_mm = report.length_sd_mm;
    rig->wand_frames = report.length_samples;
    rig->created.clear();
    if (Status s = calib::WriteRigCalibration(out, *rig); !s.ok()) return fail(s);
    std::cout << "wrote " << out << "\n";
  });
}

// "CAMERA_ID=X,Y": one camera's pixel of a floor marker.
Status AddMarkerSightings(const std::vector<std::string>& items,
                          const char* option,
                          const std::vector<calib::CameraModel>& cameras,
                          std::vector<calib::MarkerSighting>* out) {
  for (const std::string& item : items) {
    auto split = SplitCameraValue(item, option);
    if (!split.ok()) return split.status();
    const std::string& xy = split->second;
    const size_t comma = xy.find(',');
    Eigen::Vector2d pixel;
    const char* end = xy.data() + xy.size();
    const auto x = std::from_chars(xy.data(), xy.data() + std::min(comma, xy.size()), pixel.x());
    const auto y = comma == std::string::npos ? x : std::from_chars(xy.data() + comma + 1, end, pixel.y());
    if (comma == std::string::npos || x.ec != std::errc() || y.ec != std::errc() || y.ptr != end) {
      return InvalidArgument(std::string(option) + " " + item + ": expected CAMERA_ID=X,Y (pixels)");
    }
    const auto camera =
        std::find_if(cameras.begin(), cameras.end(), [&](const auto& c) { return c.id == split->first; });
    if (camera == cameras.end()) {
      return NotFound(std::string(option) + " " + item + ": camera " + split->first +
                      " is not in the calibration");
    }
    out->push_back({int(camera - cameras.begin()), pixel});
  }
  return Status::Ok();
}

// The board lying on the floor, from its images: located by all the cameras that see it together
// (the rig held as calibrated), then the floor frame. Each camera's own pose of the board is printed
// against the joint one, a check of the calibration's consistency.
Result<Eigen::Isometry3d> FloorFromBoardImages(const calib::RigCalibration& rig,
                                               const std::string& calibration_path,
                                               const std::string& board_path,
                                               const std::vector<std::string>& board_images,
                                               double thickness_mm) {
  auto board = calib::ReadBoardJson(board_path);
  if (!board.ok()) return board.status();
  auto detector = calib::TagDetector::Create(*board);
  if (!detector.ok()) return detector.status();
  const std::vector<Eigen::Vector3d> board_points = calib::BoardPoints(*board);
  std::vector<calib::TargetView> views;
  for (const std::string& item : board_images) {
    auto split = SplitCameraValue(item, "--board-image");
    if (!split.ok()) return split.status();
    const std::vector<std::string> id{split->first};
    auto match = calib::MatchCameras(rig, id, calibration_path);
    if (!match.ok()) return match.status();
    auto image = calib::ReadGreyImage(split->second);
    if (!image.ok()) return image.status();
    auto detection = detector->Detect(image->view(), split->second);
    if (!detection.ok()) {
      if (detection.status().code() != StatusCode::kNotFound) return detection.status();
      std::cout << "skipped " << detection.status().message() << "\n";
      continue;
    }
    calib::TargetView view;
    view.camera = int(match->front());
    for (size_t i = 0; i < detection->point_ids.size(); ++i) {
      view.target_mm.push_back(board_points[size_t(detection->point_ids[i])]);
      view.pixels.push_back(detection->pixels[i]);
    }
    views.push_back(std::move(view));
  }
  if (views.empty()) return NotFound("--board-image: no image shows the board");
  auto poses = calib::EstimateTargetPoses(rig.cameras, views);
  if (!poses.ok()) return poses.status();
  size_t best = 0;
  for (size_t i = 1; i < poses->size(); ++i) {
    if ((*poses)[i].points > (*poses)[best].points) best = i;
  }
  auto world_from_board = [&](const calib::TargetPose& p) {
    return Eigen::Isometry3d(rig.cameras[size_t(p.camera)].world_to_camera.inverse() * p.target_to_camera);
  };
  calib::BundleAdjustmentOptions options;
  options.intrinsics = calib::IntrinsicsRefinement::None();
  options.refine_poses = false;
  auto located = calib::BundleAdjust(rig.cameras, views, {{0, world_from_board((*poses)[best])}}, options);
  if (!located.ok()) return located.status();
  const Eigen::Isometry3d joint = located->target_to_world.at(0);
  for (const auto& p : *poses) {
    const Eigen::Isometry3d own = world_from_board(p);
    const double degrees =
        Eigen::AngleAxisd(own.linear().transpose() * joint.linear()).angle() * 180.0 / std::numbers::pi;
    std::cout << "  board seen by " << rig.cameras[size_t(p.camera)].id << ": " << p.points
              << " corners, RMS " << Fixed(located->report.cameras[size_t(p.camera)].rms_px, 3)
              << " px; its own pose " << Fixed((own.translation() - joint.translation()).norm(), 2)
              << " mm and " << Fixed(degrees, 3) << " degrees from the joint one\n";
  }
  return calib::FloorFromTarget(joint, rig.cameras, thickness_mm);
}

void AddFloorCommand(CLI::App& calib, int* exit_code) {
  auto* cmd = calib.add_subcommand(
      "floor",
      "Set the world frame on the floor (z up): from the board lying on it, or three L-frame markers");
  static std::string calibration_path, out, board_path;
  static std::vector<std::string> board_images, origin, x_axis, xy_plane;
  static double thickness_mm = 0.0;
  static calib::FloorMarkerOptions marker_options;
  cmd->add_option("--calibration", calibration_path, "The calibration to move")->required();
  cmd->add_option("--out", out, "Calibration file to write")->required();
  cmd->add_option("--board", board_path, "BOARD.json, with --board-image");
  cmd->add_option("--board-image", board_images, "CAMERA_ID=IMAGE of the board lying face up on the floor");
  cmd->add_option("--board-thickness-mm", thickness_mm, "The board's printed face above the floor")
      ->capture_default_str();
  cmd->add_option("--origin", origin, "CAMERA_ID=X,Y: the origin marker's pixel, in two cameras or more");
  cmd->add_option("--x-axis", x_axis, "CAMERA_ID=X,Y: a marker on +x");
  cmd->add_option("--xy-plane", xy_plane, "CAMERA_ID=X,Y: a marker on the floor on the +y side");
  cmd->add_option(
         "--marker-height-mm", marker_options.marker_height_mm, "The markers' centres above the floor")
      ->capture_default_str();
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic calib floor", exit_code);
    auto rig = calib::ReadRigCalibration(calibration_path);
    if (!rig.ok()) return fail(rig.status());
    const bool from_board = !board_images.empty();
    if (from_board == (!origin.empty() || !x_axis.empty() || !xy_plane.empty())) {
      return fail(
          InvalidArgument("give either --board-image (with --board) or --origin, --x-axis and --xy-plane"));
    }
    if (from_board && board_path.empty()) return fail(InvalidArgument("--board-image needs --board"));
    calib::FloorMarkerSightings sightings;
    if (!from_board) {
      for (Status s : {AddMarkerSightings(origin, "--origin", rig->cameras, &sightings.origin),
                       AddMarkerSightings(x_axis, "--x-axis", rig->cameras, &sightings.x_axis),
                       AddMarkerSightings(xy_plane, "--xy-plane", rig->cameras, &sightings.xy_plane)}) {
        if (!s.ok()) return fail(s);
      }
    }
    auto floor = from_board
                     ? FloorFromBoardImages(*rig, calibration_path, board_path, board_images, thickness_mm)
                     : calib::FloorFromMarkerSightings(sightings, rig->cameras, marker_options);
    if (!floor.ok()) return fail(floor.status());
    calib::ApplyWorldFrame(*floor, rig->cameras);
    PrintHeights(rig->cameras);
    rig->created.clear();
    if (Status s = calib::WriteRigCalibration(out, *rig); !s.ok()) return fail(s);
    std::cout << "wrote " << out << "\n";
  });
}

}  // namespace

void AddCalibCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("calib", "Calibrate mimic's own cameras");
  cmd->require_subcommand(1);
  AddBoardCommand(*cmd, exit_code);
  AddIntrinsicsCommand(*cmd, exit_code);
  AddExtrinsicsCommand(*cmd, exit_code);
  AddWandCommand(*cmd, exit_code);
  AddFloorCommand(*cmd, exit_code);
}

}  // namespace mimic::app
