// Synthetic views of the calibration board for the calib tests: the rendered board blurred as the
// lens and the pixels' area blur it, warped by the homography of a pinhole camera (OpenCV's
// warpPerspective; calib tests do not link the capture module's synthetic rig) and noised, with
// every point's true pixel.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "mimic/calib/board.h"
#include "mimic/calib/tag_detector.h"

namespace mimic::calib::board_views {

struct ViewSetup {
  int width = 640, height = 480;
  double fx = 600.0, fy = 600.0, cx = 319.5, cy = 239.5;
  double blur_sigma_px = 0.8;  // Gaussian blur of the lens (camera pixels)
  double noise_sigma = 2.0;    // grey levels
  int background = 90;         // grey level around the sheet
  unsigned seed = 1;
};

struct SyntheticView {
  cv::Mat image;                       // CV_8UC1, width x height
  std::vector<Eigen::Vector2d> truth;  // per board point id, OpenCV convention
  GreyImageView view() const { return {image.data, image.cols, image.rows, int(image.step)}; }
};

// Board centre `distance_mm` in front of the camera, shifted by (dx, dy) mm, tilted about the
// board's x and y axes and rolled about its normal (degrees). The board faces the camera.
inline Eigen::Isometry3d BoardPose(const BoardOptions& board,
                                   double distance_mm,
                                   double tilt_x_deg,
                                   double tilt_y_deg,
                                   double roll_deg,
                                   double dx_mm = 0.0,
                                   double dy_mm = 0.0) {
  const double d2r = M_PI / 180.0;
  // Board frame z points out of the printed face; facing the camera means board z = -camera z,
  // and board y up = camera -y (image up).
  Eigen::Matrix3d facing;
  facing << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const Eigen::Matrix3d rotation = facing * Eigen::AngleAxisd(roll_deg * d2r, Eigen::Vector3d::UnitZ()) *
                                   Eigen::AngleAxisd(tilt_x_deg * d2r, Eigen::Vector3d::UnitX()) *
                                   Eigen::AngleAxisd(tilt_y_deg * d2r, Eigen::Vector3d::UnitY());
  const Eigen::Vector3d centre(0.5 * board.grid_width_mm(), 0.5 * board.grid_height_mm(), 0.0);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = rotation;
  pose.translation() = Eigen::Vector3d(dx_mm, dy_mm, distance_mm) - rotation * centre;
  return pose;
}

// The board image warped into the camera. `rendered` should be two to four times finer than the
// board appears in the camera. The blur is applied before sampling, as optics do (blurring the
// sampled image instead would keep the sampling's aliasing of the edges), at the scale of the
// board's centre.
inline SyntheticView WarpBoard(const BoardImage& rendered,
                               const Eigen::Isometry3d& board_to_camera,
                               const ViewSetup& setup) {
  const BoardOptions& b = rendered.board;
  const double ppm = rendered.pixels_per_mm;
  Eigen::Matrix3d k;
  k << setup.fx, 0, setup.cx, 0, setup.fy, setup.cy, 0, 0, 1;
  Eigen::Matrix3d plane;  // board (x, y, 1) -> camera
  plane.col(0) = board_to_camera.linear().col(0);
  plane.col(1) = board_to_camera.linear().col(1);
  plane.col(2) = board_to_camera.translation();
  // Rendered pixel (OpenCV convention) -> board mm, the inverse of BoardImage::PixelOf.
  Eigen::Matrix3d from_pixel;
  from_pixel << 1.0 / ppm, 0, 0.5 / ppm - b.margin_mm, 0, -1.0 / ppm,
      b.grid_height_mm() + b.margin_mm - 0.5 / ppm, 0, 0, 1;
  const Eigen::Matrix3d h = k * plane * from_pixel;

  // How much finer the rendering is than the view, at the board's centre.
  const double scale = ppm * board_to_camera.translation().z() / setup.fx;
  cv::Mat source(rendered.height, rendered.width, CV_8UC1, const_cast<uint8_t*>(rendered.pixels.data()));
  // The lens blur and a pixel's area (a 1 px box, about a Gaussian of 0.3 px), in rendered pixels.
  const double sigma = scale * std::sqrt(setup.blur_sigma_px * setup.blur_sigma_px + 0.3 * 0.3);
  cv::Mat smoothed;
  cv::GaussianBlur(source, smoothed, cv::Size(0, 0), sigma);
  cv::Mat homography(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) homography.at<double>(r, c) = h(r, c);
  }
  cv::Mat warped;
  cv::warpPerspective(smoothed,
                      warped,
                      homography,
                      cv::Size(setup.width, setup.height),
                      cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT,
                      cv::Scalar(setup.background));
  cv::Mat noisy(warped.size(), CV_8UC1);
  std::mt19937 rng(setup.seed);
  std::normal_distribution<double> noise(0.0, setup.noise_sigma);
  for (int y = 0; y < noisy.rows; ++y) {
    for (int x = 0; x < noisy.cols; ++x) {
      const double value = warped.at<uint8_t>(y, x) + (setup.noise_sigma > 0.0 ? noise(rng) : 0.0);
      noisy.at<uint8_t>(y, x) = uint8_t(std::clamp(std::lround(value), 0L, 255L));
    }
  }
  SyntheticView view;
  view.image = noisy;
  for (const Eigen::Vector3d& p : BoardPoints(b)) {
    const Eigen::Vector3d c = k * (board_to_camera * p);
    view.truth.push_back(c.head<2>() / c.z());
  }
  return view;
}

}  // namespace mimic::calib::board_views
