// Pictures of retargeting: video frames of the driven face from the front and the side with the
// captured and virtual markers over it, and the report's Figure 3.5, from markers to skin.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/retarget/retargeter.h"
#include "mimic/viewer/camera.h"
#include "mimic/viewer/face_renderer.h"
#include "mimic/viewer/image.h"
#include "mimic/viewer/offscreen.h"

namespace mimic::app {

// A frame's captured markers (template order, capture coordinates, `valid` 0 where missing) in the
// model frame the renderers take: the frame's head motion and the face-to-capture similarity
// undone. Missing markers are NaN. Allocates only when `model_mm` is too small.
void CapturedToModel(const retarget::Retargeter& retargeter,
                     const retarget::DrivenFrame& frame,
                     std::span<const Eigen::Vector3d> capture_mm,
                     std::span<const uint8_t> valid,
                     std::vector<Eigen::Vector3f>* model_mm);

// Renders driven frames as one image of two views side by side, kViews left to right, each framed
// once on the actor's neutral face so the frames of a take line up: the driven skin, the captured
// markers as magenta dots and the virtual markers on the skin as cyan dots over them.
//
// It owns an offscreen GL context, current on the thread that created it: render there, and not
// after another offscreen context was made on that thread (RenderRetargetFigure makes one), which
// leaves this one no longer current.
class RetargetVideoRenderer {
 public:
  static constexpr std::array<viewer::View, 2> kViews = {viewer::View::kFront, viewer::View::kSide};

  // `retargeter` must outlive the renderer. The width must be even, for two views of one size.
  static Result<std::unique_ptr<RetargetVideoRenderer>> Create(const retarget::Retargeter& retargeter,
                                                               int width,
                                                               int height);

  // `frame` driven by the retargeter; `captured_model_mm` its captured markers in the model frame
  // (CapturedToModel), NaN ones not drawn. After the first frame it allocates nothing.
  const viewer::Image& Render(const retarget::DrivenFrame& frame,
                              std::span<const Eigen::Vector3f> captured_model_mm);

  // The camera of kViews[view], for its panel of half the width.
  const viewer::Camera& camera(size_t view) const { return cameras_[view]; }

 private:
  RetargetVideoRenderer() = default;

  const retarget::Retargeter* retargeter_ = nullptr;
  std::unique_ptr<viewer::OffscreenContext> context_;  // one panel's size
  std::unique_ptr<viewer::FaceRenderer> renderer_;
  std::array<viewer::Camera, kViews.size()> cameras_;
  std::vector<Eigen::Vector3f> normals_;
  std::vector<Eigen::Vector3f> captured_dots_, virtual_dots_;  // the finite markers
  viewer::Image panel_;
  viewer::Image image_;
};

// Figure 3.5 of the report for one driven frame, as one image of six panel_size-square front views
// in a row: (a) the captured markers alone, (b) the marker mesh over them, (c) the muscles it
// drives, (d) the skin the muscles drive with the muscles seen through it, (e) the skin, (f) the
// skin with the captured markers. Makes (and ends) its own offscreen GL context.
Result<viewer::Image> RenderRetargetFigure(const retarget::Retargeter& retargeter,
                                           const retarget::DrivenFrame& frame,
                                           std::span<const Eigen::Vector3f> captured_model_mm,
                                           int panel_size);

}  // namespace mimic::app
