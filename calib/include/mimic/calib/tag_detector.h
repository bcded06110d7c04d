// Finding the calibration board in an image: libapriltag's tag36h11 detector at full resolution,
// corners moved to OpenCV's pixel convention, refined by fitting each tag's four edges to the
// image, named by the board's point ids; doubtful tags dropped.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string_view>
#include <vector>

#include "mimic/calib/board.h"
#include "mimic/core/status.h"

namespace mimic::calib {

// An 8-bit grey image owned by the caller, rows top to bottom `stride` bytes apart.
struct GreyImageView {
  const uint8_t* pixels = nullptr;
  int width = 0, height = 0;
  int stride = 0;  // bytes per row, at least width
};

// An image file's pixels as 8-bit grey, rows without padding.
struct GreyImage {
  int width = 0, height = 0;
  std::vector<uint8_t> pixels;
  GreyImageView view() const { return {pixels.data(), width, height, width}; }
};

// PNG, JPEG, PGM and the other formats OpenCV reads, colour converted to grey and 16-bit scaled
// to 8. Errors name the file.
Result<GreyImage> ReadGreyImage(const std::filesystem::path& path);

struct TagDetectorOptions {
  int max_hamming = 1;                // bits the decoder may correct (0..2); more invites false tags
  double min_decision_margin = 20.0;  // libapriltag's decision margin (grey levels); lower is doubtful
  double border_px = 4.0;             // a tag with a corner closer than this to the image edge is dropped
  int min_tags = 4;                   // a view with fewer usable tags is rejected
  // Refit each tag's outer edges with a blurred-step model and intersect them (on synthetic views
  // 2 to 10 times closer to the true corners than libapriltag's own edge refinement, which drifts
  // outwards with blur; cv::cornerSubPix, which pulls the square's corners inwards, is worse
  // still). A tag whose corners would move further than max_refine_shift_px keeps libapriltag's.
  bool refine_edges = true;
  double max_refine_shift_px = 1.0;
  // Grey levels a tag's black and white must differ by for libapriltag to look there. Its default
  // of 5 lets camera noise (2 DN) grow ten times as many candidate regions and the detection ten
  // times slower; a printed board under light differs by far more.
  int min_contrast = 25;

  Status Validate() const;
};

// The board points one image shows, ascending point id.
struct BoardDetection {
  std::vector<int> point_ids;
  std::vector<Eigen::Vector2d> pixels;  // OpenCV convention: centre of the top-left pixel at (0, 0)
  std::vector<int> tag_ids;             // the tags used, ascending
  // Tags libapriltag decoded but this detector did not use, by reason.
  int rejected_margin = 0;
  int rejected_not_on_board = 0;
  int rejected_duplicate = 0;  // every copy of an id seen twice (a stray print or a reflection)
  int rejected_near_border = 0;
};

// Owns a libapriltag detector (one thread). Not thread-safe: use one per thread.
class TagDetector {
 public:
  static Result<TagDetector> Create(const BoardOptions& board, const TagDetectorOptions& options = {});
  TagDetector(TagDetector&& other) noexcept;
  TagDetector& operator=(TagDetector&& other) noexcept;
  ~TagDetector();

  // `source` names the image in errors ("cam0/view03.png"). Fails on an image under 16 or over
  // 32767 px on a side or badly strided, and with NotFound on an image showing fewer than
  // `min_tags` usable tags of the board.
  Result<BoardDetection> Detect(const GreyImageView& image, std::string_view source);

 private:
  struct Impl;
  explicit TagDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mimic::calib
