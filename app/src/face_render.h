// What the face commands (pose, gallery, animate) share: the shipped head and rig, an offscreen
// renderer with a camera fixed on the face, and parsing of "name=value,..." muscle settings.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/rig.h"
#include "mimic/viewer/camera.h"
#include "mimic/viewer/face_renderer.h"
#include "mimic/viewer/image.h"
#include "mimic/viewer/offscreen.h"

namespace mimic::app {

struct ShippedFace {
  std::unique_ptr<face::FaceMesh> mesh;  // the rig points into it
  std::unique_ptr<face::FaceRig> rig;
};

// The rig in the asset folder (face/ict/rig.json) on the mesh it names.
Result<ShippedFace> LoadShippedFace();

// "1280x720" -> (1280, 720).
Result<std::pair<int, int>> ParseImageSize(const std::string& text);

// What every face command starts from: its view, its image size and the shipped rig.
struct FaceCommandInputs {
  viewer::View view = viewer::View::kFront;
  int width = 0, height = 0;
  ShippedFace face;
};
Result<FaceCommandInputs> PrepareFaceCommand(const std::string& view_name, const std::string& size);

// Applies "zygomatic_major_l=1,jaw=0.4" to `pose` (contraction, or bulge when `bulge`). A name
// without its side (zygomatic_major) sets both sides.
Status ApplyMuscleSettings(const std::string& settings,
                           const face::FaceRig& rig,
                           bool bulge,
                           face::RigPose* pose);

// The front of the face at rest (ahead of the ears, below the hairline), with room for an open jaw:
// what the face renderers frame so the muscles' work fills the picture.
Eigen::AlignedBox3f FaceFramingBox(const face::FaceMesh& mesh);

// Renders rig states offscreen from one camera framed on the neutral face, so frames of an
// animation line up.
class FaceImageRenderer {
 public:
  static Result<std::unique_ptr<FaceImageRenderer>> Create(const face::FaceRig& rig,
                                                           viewer::View view,
                                                           int width,
                                                           int height);

  // `highlighted` (one flag per rig muscle) overlays the muscles, those flagged in yellow; empty
  // draws the skin alone.
  const viewer::Image& Render(const face::RigState& state, const std::vector<bool>& highlighted);

 private:
  FaceImageRenderer() = default;

  const face::FaceRig* rig_ = nullptr;
  std::unique_ptr<viewer::OffscreenContext> context_;
  std::unique_ptr<viewer::FaceRenderer> renderer_;
  viewer::Camera camera_;
  std::vector<Eigen::Vector3f> normals_;
  viewer::Image image_;
};

}  // namespace mimic::app
