// MJPEG frames decoded to grey through OpenCV, kept apart from the V4L2 code so that a program
// streaming only GREY or YUYV (the virtual-machine probe, built static) does not link OpenCV.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mimic/capture/v4l2_camera.h"

namespace mimic::capture {

bool DecodeMjpegToGrey(std::span<const uint8_t> jpeg, CameraImage* out) {
  if (jpeg.size() < 4 || jpeg[0] != 0xff || jpeg[1] != 0xd8) return false;  // no start-of-image marker
  // OpenCV reports corrupt data through exceptions, which must not leave a camera thread.
  try {
    const cv::Mat encoded(1, int(jpeg.size()), CV_8U, const_cast<uint8_t*>(jpeg.data()));
    // Luma only: libjpeg-turbo then skips the chroma planes altogether.
    const cv::Mat grey = cv::imdecode(encoded, cv::IMREAD_GRAYSCALE);
    if (grey.empty() || grey.type() != CV_8U) return false;
    out->width = grey.cols;
    out->height = grey.rows;
    out->stride = grey.cols;
    out->pixels.resize(size_t(grey.cols) * size_t(grey.rows));
    for (int y = 0; y < grey.rows; ++y) {
      std::memcpy(
          out->pixels.data() + size_t(y) * size_t(grey.cols), grey.ptr<uint8_t>(y), size_t(grey.cols));
    }
    return true;
  } catch (const cv::Exception&) {
    return false;
  }
}

}  // namespace mimic::capture
