#include "retarget_render.h"

#include <algorithm>
#include <cassert>
#include <cstring>
#include <limits>
#include <string>

#include "face_render.h"

namespace mimic::app {
namespace {

void KeepFinite(std::span<const Eigen::Vector3f> points_mm, std::vector<Eigen::Vector3f>* finite_mm) {
  finite_mm->clear();
  for (const auto& p : points_mm) {
    if (p.allFinite()) finite_mm->push_back(p);
  }
}

}  // namespace

void CapturedToModel(const retarget::Retargeter& retargeter,
                     const retarget::DrivenFrame& frame,
                     std::span<const Eigen::Vector3d> capture_mm,
                     std::span<const uint8_t> valid,
                     std::vector<Eigen::Vector3f>* model_mm) {
  const retarget::Similarity& face_to_capture = retargeter.setup().face_to_capture;
  model_mm->resize(capture_mm.size());
  for (size_t i = 0; i < capture_mm.size(); ++i) {
    if (i < valid.size() && valid[i] != 0) {
      (*model_mm)[i] = face_to_capture.ApplyInverse(frame.head.ApplyInverse(capture_mm[i])).cast<float>();
    } else {
      (*model_mm)[i].setConstant(std::numeric_limits<float>::quiet_NaN());
    }
  }
}

Result<std::unique_ptr<RetargetVideoRenderer>> RetargetVideoRenderer::Create(
    const retarget::Retargeter& retargeter, int width, int height) {
  if (width % 2 != 0) {
    return InvalidArgument("retarget video: the width must be even for two views of one size, not " +
                           std::to_string(width));
  }
  std::unique_ptr<RetargetVideoRenderer> out(new RetargetVideoRenderer);
  out->retargeter_ = &retargeter;
  auto context = viewer::OffscreenContext::Create(width / 2, height);
  if (!context.ok()) return context.status();
  out->context_ = std::move(context.value());
  auto renderer = viewer::FaceRenderer::Create(retargeter.mesh());
  if (!renderer.ok()) return renderer.status();
  out->renderer_ = std::move(renderer.value());
  const Eigen::AlignedBox3f box = FaceFramingBox(retargeter.mesh());
  for (size_t v = 0; v < kViews.size(); ++v) {
    auto camera = viewer::Camera::Framing(box, kViews[v], float(width / 2) / float(height));
    if (!camera.ok()) return camera.status();
    out->cameras_[v] = camera.value();
  }
  out->image_.width = width;
  out->image_.height = height;
  out->image_.rgba.resize(size_t(width) * size_t(height) * 4);
  return out;
}

const viewer::Image& RetargetVideoRenderer::Render(const retarget::DrivenFrame& frame,
                                                   std::span<const Eigen::Vector3f> captured_model_mm) {
  assert(frame.state.positions_mm.size() == retargeter_->mesh().rest_positions_mm.size());
  face::ComputeVertexNormals(frame.state.positions_mm, retargeter_->mesh().triangles, &normals_);
  KeepFinite(captured_model_mm, &captured_dots_);
  KeepFinite(frame.virtual_markers_mm, &virtual_dots_);
  const viewer::FaceFrame face{.positions_mm = frame.state.positions_mm,
                               .normals = normals_,
                               .markers_mm = virtual_dots_,
                               .captured_markers_mm = captured_dots_};
  const int panel_width = context_->width();
  const size_t panel_row_bytes = size_t(panel_width) * 4;
  for (size_t v = 0; v < kViews.size(); ++v) {
    renderer_->Draw(face, cameras_[v], panel_width, context_->height());
    context_->ReadPixels(&panel_);
    for (int y = 0; y < image_.height; ++y) {
      std::memcpy(&image_.rgba[(size_t(y) * size_t(image_.width) + v * size_t(panel_width)) * 4],
                  &panel_.rgba[size_t(y) * panel_row_bytes],
                  panel_row_bytes);
    }
  }
  return image_;
}

Result<viewer::Image> RenderRetargetFigure(const retarget::Retargeter& retargeter,
                                           const retarget::DrivenFrame& frame,
                                           std::span<const Eigen::Vector3f> captured_model_mm,
                                           int panel_size) {
  const face::FaceMesh& mesh = retargeter.mesh();
  const face::FaceRig& rig = retargeter.rig();
  const face::RigState& state = frame.state;
  if (state.positions_mm.size() != mesh.rest_positions_mm.size() ||
      state.muscle_positions_mm.size() != rig.muscles().size()) {
    return InvalidArgument("retarget figure: the frame was not driven by this retargeter");
  }
  auto context = viewer::OffscreenContext::Create(panel_size, panel_size);
  if (!context.ok()) return context.status();
  auto renderer = viewer::FaceRenderer::Create(mesh);
  if (!renderer.ok()) return renderer.status();
  auto camera = viewer::Camera::Framing(FaceFramingBox(mesh), viewer::View::kFront, 1.0f);
  if (!camera.ok()) return camera.status();

  std::vector<Eigen::Vector3f> captured;
  KeepFinite(captured_model_mm, &captured);
  // The marker mesh spans the captured markers; triangles with a missing corner are left out.
  std::vector<std::array<uint32_t, 3>> marker_triangles;
  for (const auto& t : retargeter.setup().marker_mesh.triangles) {
    if (std::all_of(t.begin(), t.end(), [&](uint32_t i) {
          return i < captured_model_mm.size() && captured_model_mm[i].allFinite();
        })) {
      marker_triangles.push_back(t);
    }
  }
  std::vector<Eigen::Vector3f> normals;
  face::ComputeVertexNormals(state.positions_mm, mesh.triangles, &normals);
  const auto muscles = [&](bool highlighted) {
    std::vector<viewer::OverlayMesh> overlays;
    for (size_t m = 0; m < rig.muscles().size(); ++m) {
      overlays.push_back({state.muscle_positions_mm[m], rig.muscles()[m].triangles, highlighted});
    }
    return overlays;
  };

  const std::array<viewer::FaceFrame, 6> panels = {{
      {.captured_markers_mm = captured},
      {.muscles = {{captured_model_mm, marker_triangles, true}}, .captured_markers_mm = captured},
      {.muscles = muscles(true)},
      {.positions_mm = state.positions_mm, .normals = normals, .muscles = muscles(false)},
      {.positions_mm = state.positions_mm, .normals = normals},
      {.positions_mm = state.positions_mm, .normals = normals, .captured_markers_mm = captured},
  }};
  std::vector<viewer::Image> tiles;
  for (const auto& panel : panels) {
    (*renderer)->Draw(panel, *camera, panel_size, panel_size);
    tiles.push_back((*context)->ReadPixels());
  }
  // A thin dark gap keeps the panels apart.
  return viewer::ContactSheet(tiles, int(tiles.size()), {.gap_px = std::max(2, panel_size / 64)});
}

}  // namespace mimic::app
