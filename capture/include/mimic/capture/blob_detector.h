// Marker blobs in a grey camera image: the bright, round spots retro-reflective markers make under
// IR light, each reduced to a sub-pixel centre. The centre is the brightness-weighted centroid over
// the blob and its soft edge, background subtracted, which is several times more accurate than the
// centroid of the thresholded shape (camera-anchors: 0.03 px against 0.1-0.2 px). Static
// reflections (a shiny screw, a lamp) are masked from an empty-scene recording.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "mimic/capture/camera_source.h"
#include "mimic/core/status.h"

namespace mimic::capture {

struct BlobDetectorOptions {
  int threshold = 60;        // DN: a pixel this bright or brighter belongs to a blob
  int background = 16;       // DN subtracted before weighting: the dark level around markers
  double min_area_px = 3.0;  // thresholded pixels; smaller is sensor noise or a far stray
  double max_area_px = 2500.0;
  // Minor over major axis of the blob's second moments (1 = circle). A marker seen whole is round;
  // two touching markers or an edge glint is elongated.
  double min_roundness = 0.55;
  int edge_margin_px = 1;  // blobs touching the image edge are cut off: their centre is biased
  int pad_px = 2;          // the centroid window reaches this far past the thresholded shape

  Status Validate() const;
};

struct Blob {
  Eigen::Vector2d pixel{0.0, 0.0};  // sub-pixel centre, OpenCV convention (pixel centres at integers)
  double area_px = 0.0;             // thresholded pixel count
  double roundness = 0.0;
  double brightness = 0.0;  // summed DN above background, a proxy for marker size and distance
};

// Pixels to ignore in one camera: what lit up while the scene held no markers.
class ReflectionMask {
 public:
  ReflectionMask() = default;
  ReflectionMask(int width, int height)
      : width_(width), height_(height), masked_(size_t(width) * height, 0) {}

  // Marks every pixel at or above `threshold` in `empty_scene`, grown by `grow_px` so the glow
  // around a reflection goes too. Call for several frames of the empty scene.
  Status Learn(const CameraImage& empty_scene, int threshold, int grow_px);
  bool empty() const { return width_ == 0; }
  bool masked(int x, int y) const { return masked_[size_t(y) * width_ + x] != 0; }
  int width() const { return width_; }
  int height() const { return height_; }
  int64_t masked_pixels() const { return masked_count_; }

 private:
  int width_ = 0, height_ = 0;
  std::vector<uint8_t> masked_;
  int64_t masked_count_ = 0;
};

class BlobDetector {
 public:
  explicit BlobDetector(const BlobDetectorOptions& options = {});
  ~BlobDetector();
  BlobDetector(BlobDetector&&) noexcept;
  BlobDetector& operator=(BlobDetector&&) noexcept;

  // The blobs of `image`, sorted by row then column; `mask` (if not empty) must match its size.
  // Reuses `out` and the detector's buffers.
  Status Detect(const CameraImage& image, const ReflectionMask& mask, std::vector<Blob>* out);

  const BlobDetectorOptions& options() const { return options_; }
  // Candidates rejected by the gates in the last Detect, for the camera's health line.
  int rejected_last() const { return rejected_last_; }

 private:
  struct Scratch;  // OpenCV's buffers, kept out of this header
  BlobDetectorOptions options_;
  std::unique_ptr<Scratch> scratch_;
  int rejected_last_ = 0;
};

}  // namespace mimic::capture
