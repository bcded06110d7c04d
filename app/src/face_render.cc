#include "face_render.h"

#include <charconv>
#include <sstream>
#include <tuple>

#include "commands.h"

namespace mimic::app {

Result<ShippedFace> LoadShippedFace() {
  const auto dir = AssetDir() / "face" / "ict";
  auto definition = face::ReadRigDefinition(dir / "rig.json");
  if (!definition.ok()) return definition.status();
  auto mesh = face::LoadFaceMesh(dir / definition->mesh, face::IctFaceParts(), definition->unit_to_mm);
  if (!mesh.ok()) return mesh.status();
  ShippedFace face;
  face.mesh = std::make_unique<face::FaceMesh>(std::move(mesh.value()));
  auto rig = face::FaceRig::Build(*face.mesh, definition.value());
  if (!rig.ok()) return rig.status();
  face.rig = std::make_unique<face::FaceRig>(std::move(rig.value()));
  return face;
}

Result<std::pair<int, int>> ParseImageSize(const std::string& text) {
  const auto x = text.find('x');
  int w = 0, h = 0;
  if (x != std::string::npos) {
    const char* end = text.data() + text.size();
    const auto a = std::from_chars(text.data(), text.data() + x, w);
    const auto b = std::from_chars(text.data() + x + 1, end, h);
    if (a.ec == std::errc() && a.ptr == text.data() + x && b.ec == std::errc() && b.ptr == end && w >= 16 &&
        h >= 16 && w <= 8192 && h <= 8192) {
      return std::pair{w, h};
    }
  }
  return InvalidArgument("size '" + text + "': expected WIDTHxHEIGHT, each 16 to 8192, e.g. 1280x720");
}

Result<FaceCommandInputs> PrepareFaceCommand(const std::string& view_name, const std::string& size) {
  FaceCommandInputs inputs;
  auto view = viewer::ParseView(view_name);
  if (!view.ok()) return view.status();
  inputs.view = view.value();
  auto dims = ParseImageSize(size);
  if (!dims.ok()) return dims.status();
  std::tie(inputs.width, inputs.height) = dims.value();
  auto face = LoadShippedFace();
  if (!face.ok()) return face.status();
  inputs.face = std::move(face.value());
  return inputs;
}

Status ApplyMuscleSettings(const std::string& settings,
                           const face::FaceRig& rig,
                           bool bulge,
                           face::RigPose* pose) {
  std::stringstream items(settings);
  std::string item;
  while (std::getline(items, item, ',')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos) return InvalidArgument("'" + item + "': expected muscle=value");
    const std::string name = item.substr(0, eq);
    float value = 0.0f;
    const char* end = item.data() + item.size();
    const auto parsed = std::from_chars(item.data() + eq + 1, end, value);
    if (parsed.ec != std::errc() || parsed.ptr != end || !(value >= 0.0f && value <= 1.0f)) {
      return InvalidArgument("'" + item + "': the value must be a number within [0, 1]");
    }
    const std::vector<uint32_t> muscles = rig.FindMuscles(name);
    if (muscles.empty()) {
      std::string known;
      for (const auto& m : rig.muscles()) known += (known.empty() ? "" : ", ") + m.name;
      return InvalidArgument("'" + name + "' is not a muscle of the rig; it has " + known);
    }
    for (uint32_t m : muscles) {
      if (!rig.muscles()[m].driving)
        return InvalidArgument("'" + rig.muscles()[m].name + "' is not a driving muscle");
      (bulge ? pose->muscles[m].bulge : pose->muscles[m].contraction) = value;
    }
  }
  return Status::Ok();
}

Eigen::AlignedBox3f FaceFramingBox(const face::FaceMesh& mesh) {
  const face::MeshPart* skin = mesh.FindPart("face");
  const auto& rest = mesh.rest_positions_mm;
  Eigen::AlignedBox3f box;
  if (skin != nullptr) {
    for (uint32_t v = skin->first_vertex; v < skin->first_vertex + skin->vertex_count; ++v) {
      if (rest[v].z() > 55.0f && rest[v].y() < 100.0f) box.extend(rest[v]);
    }
  }
  if (box.isEmpty()) box = viewer::BoundsOf(rest);
  box.extend(box.min() - Eigen::Vector3f(0.0f, 12.0f, 0.0f));
  return box;
}

Result<std::unique_ptr<FaceImageRenderer>> FaceImageRenderer::Create(const face::FaceRig& rig,
                                                                     viewer::View view,
                                                                     int width,
                                                                     int height) {
  std::unique_ptr<FaceImageRenderer> out(new FaceImageRenderer);
  out->rig_ = &rig;
  auto context = viewer::OffscreenContext::Create(width, height);
  if (!context.ok()) return context.status();
  out->context_ = std::move(context.value());
  auto renderer = viewer::FaceRenderer::Create(rig.mesh());
  if (!renderer.ok()) return renderer.status();
  out->renderer_ = std::move(renderer.value());
  auto camera = viewer::Camera::Framing(FaceFramingBox(rig.mesh()), view, float(width) / float(height));
  if (!camera.ok()) return camera.status();
  out->camera_ = camera.value();
  return out;
}

const viewer::Image& FaceImageRenderer::Render(const face::RigState& state,
                                               const std::vector<bool>& highlighted) {
  face::ComputeVertexNormals(state.positions_mm, rig_->mesh().triangles, &normals_);
  viewer::FaceFrame frame;
  frame.positions_mm = state.positions_mm;
  frame.normals = normals_;
  for (size_t m = 0; m < highlighted.size() && m < rig_->muscles().size(); ++m) {
    frame.muscles.push_back(
        {state.muscle_positions_mm[m], rig_->muscles()[m].triangles, bool(highlighted[m])});
  }
  renderer_->Draw(frame, camera_, context_->width(), context_->height());
  context_->ReadPixels(&image_);
  return image_;
}

}  // namespace mimic::app
