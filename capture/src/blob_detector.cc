#include "mimic/capture/blob_detector.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

namespace mimic::capture {

Status BlobDetectorOptions::Validate() const {
  if (threshold < 1 || threshold > 255) return InvalidArgument("blobs: threshold must be 1 to 255 DN");
  if (background < 0 || background >= threshold)
    return InvalidArgument("blobs: background must be 0 to below the threshold");
  if (!(min_area_px >= 1.0) || !(max_area_px >= min_area_px))
    return InvalidArgument("blobs: need 1 <= min_area_px <= max_area_px");
  if (!(min_roundness >= 0.0 && min_roundness <= 1.0))
    return InvalidArgument("blobs: min_roundness must be 0 to 1");
  if (edge_margin_px < 0 || pad_px < 0 || pad_px > 16)
    return InvalidArgument("blobs: edge_margin_px must be >= 0 and pad_px 0 to 16");
  return Status::Ok();
}

Status ReflectionMask::Learn(const CameraImage& empty_scene, int threshold, int grow_px) {
  if (empty()) *this = ReflectionMask(empty_scene.width, empty_scene.height);
  if (empty_scene.width != width_ || empty_scene.height != height_) {
    return InvalidArgument("reflection mask: image is " + std::to_string(empty_scene.width) + "x" +
                           std::to_string(empty_scene.height) + ", the mask " + std::to_string(width_) + "x" +
                           std::to_string(height_));
  }
  for (int y = 0; y < height_; ++y) {
    const uint8_t* row = empty_scene.row(y);
    for (int x = 0; x < width_; ++x) {
      if (row[x] < threshold) continue;
      for (int dy = std::max(0, y - grow_px); dy <= std::min(height_ - 1, y + grow_px); ++dy) {
        for (int dx = std::max(0, x - grow_px); dx <= std::min(width_ - 1, x + grow_px); ++dx) {
          uint8_t& pixel = masked_[size_t(dy) * width_ + dx];
          masked_count_ += pixel == 0;
          pixel = 1;
        }
      }
    }
  }
  return Status::Ok();
}

struct BlobDetector::Scratch {
  std::vector<uint8_t> binary;
  std::vector<std::vector<cv::Point>> contours;
  cv::Mat own;  // one blob's filled shape in its window
};

BlobDetector::BlobDetector(const BlobDetectorOptions& options)
    : options_(options), scratch_(std::make_unique<Scratch>()) {}
BlobDetector::~BlobDetector() = default;
BlobDetector::BlobDetector(BlobDetector&&) noexcept = default;
BlobDetector& BlobDetector::operator=(BlobDetector&&) noexcept = default;

Status BlobDetector::Detect(const CameraImage& image, const ReflectionMask& mask, std::vector<Blob>* out) {
  out->clear();
  rejected_last_ = 0;
  const int w = image.width, h = image.height;
  if (w <= 0 || h <= 0 || image.stride < w || image.pixels.size() < size_t(image.stride) * size_t(h)) {
    return InvalidArgument("blobs: the image's size, stride and pixel buffer disagree");
  }
  if (!mask.empty() && (mask.width() != w || mask.height() != h)) {
    return InvalidArgument("blobs: the reflection mask is " + std::to_string(mask.width()) + "x" +
                           std::to_string(mask.height()) + ", the image " + std::to_string(w) + "x" +
                           std::to_string(h));
  }
  scratch_->binary.resize(size_t(w) * size_t(h));
  const uint8_t threshold = uint8_t(options_.threshold);
  for (int y = 0; y < h; ++y) {
    const uint8_t* row = image.row(y);
    uint8_t* bin = scratch_->binary.data() + size_t(y) * w;
    for (int x = 0; x < w; ++x) bin[x] = row[x] >= threshold ? 255 : 0;
    if (!mask.empty()) {
      for (int x = 0; x < w; ++x) {
        if (mask.masked(x, y)) bin[x] = 0;
      }
    }
  }
  cv::Mat binary(h, w, CV_8UC1, scratch_->binary.data());
  scratch_->contours.clear();
  cv::findContours(binary, scratch_->contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  const double background = options_.background;
  const int margin = options_.edge_margin_px, pad = options_.pad_px;
  for (size_t i = 0; i < scratch_->contours.size(); ++i) {
    const cv::Rect box = cv::boundingRect(scratch_->contours[i]);
    if (box.x < margin || box.y < margin || box.x + box.width > w - margin ||
        box.y + box.height > h - margin) {
      ++rejected_last_;
      continue;
    }
    const int x0 = std::max(0, box.x - pad), x1 = std::min(w - 1, box.x + box.width - 1 + pad);
    const int y0 = std::max(0, box.y - pad), y1 = std::min(h - 1, box.y + box.height - 1 + pad);
    // The blob's own filled shape in its window, so a neighbour's bright pixels reaching into the
    // window are left out.
    cv::Mat& own = scratch_->own;
    own.create(y1 - y0 + 1, x1 - x0 + 1, CV_8UC1);
    own.setTo(0);
    cv::drawContours(own,
                     scratch_->contours,
                     int(i),
                     cv::Scalar(255),
                     cv::FILLED,
                     cv::LINE_8,
                     cv::noArray(),
                     0,
                     cv::Point(-x0, -y0));
    double sum = 0.0, sx = 0.0, sy = 0.0, sxx = 0.0, syy = 0.0, sxy = 0.0;
    int area = 0;
    for (int y = y0; y <= y1; ++y) {
      const uint8_t* row = image.row(y);
      const uint8_t* bright = scratch_->binary.data() + size_t(y) * w;
      const uint8_t* mine = own.ptr<uint8_t>(y - y0);
      for (int x = x0; x <= x1; ++x) {
        if (mine[x - x0]) {
          ++area;
        } else if (bright[x]) {
          continue;  // another blob's
        }
        if (!mask.empty() && mask.masked(x, y)) continue;
        const double weight = double(row[x]) - background;
        if (weight <= 0.0) continue;
        // Moments about the window's corner keep the sums small and well conditioned.
        const double u = x - x0, v = y - y0;
        sum += weight;
        sx += weight * u;
        sy += weight * v;
        sxx += weight * u * u;
        syy += weight * v * v;
        sxy += weight * u * v;
      }
    }
    if (area < options_.min_area_px || area > options_.max_area_px || !(sum > 0.0)) {
      ++rejected_last_;
      continue;
    }
    const double mx = sx / sum, my = sy / sum;
    const double cxx = sxx / sum - mx * mx, cyy = syy / sum - my * my, cxy = sxy / sum - mx * my;
    const double mean = 0.5 * (cxx + cyy);
    const double spread = std::sqrt(std::max(0.0, 0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy));
    const double major = mean + spread, minor = std::max(0.0, mean - spread);
    const double roundness = major > 0.0 ? std::sqrt(minor / major) : 1.0;
    if (roundness < options_.min_roundness) {
      ++rejected_last_;
      continue;
    }
    Blob blob;
    blob.pixel = {x0 + mx, y0 + my};
    blob.area_px = area;
    blob.roundness = roundness;
    blob.brightness = sum;
    out->push_back(blob);
  }
  std::sort(out->begin(), out->end(), [](const Blob& a, const Blob& b) {
    return a.pixel.y() != b.pixel.y() ? a.pixel.y() < b.pixel.y() : a.pixel.x() < b.pixel.x();
  });
  return Status::Ok();
}

}  // namespace mimic::capture
