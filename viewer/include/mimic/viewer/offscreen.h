// Rendering without a display: an EGL context on Mesa's surfaceless platform (no X server, no GPU
// needed) drawing into a framebuffer object, and a one-call render of a face to an Image.
#pragma once

#include <memory>

#include "mimic/core/status.h"
#include "mimic/face/face_mesh.h"
#include "mimic/viewer/camera.h"
#include "mimic/viewer/face_renderer.h"
#include "mimic/viewer/image.h"

namespace mimic::viewer {

// Owns a GL 3.3 core context and a width x height framebuffer with colour and depth, 4x
// multisampled where the driver allows. The EGL display under it stays initialised for the
// process's life. Create leaves the context current on the calling thread and the framebuffer bound
// for drawing; use and destroy it on that thread.
class OffscreenContext {
 public:
  // Tries EGL_PLATFORM_SURFACELESS_MESA, then the EGL device platform. The error says which step
  // failed (no EGL, no surfaceless context, no GL 3.3 core).
  static Result<std::unique_ptr<OffscreenContext>> Create(int width, int height);
  ~OffscreenContext();
  OffscreenContext(const OffscreenContext&) = delete;
  OffscreenContext& operator=(const OffscreenContext&) = delete;

  int width() const;
  int height() const;
  int samples() const;  // 0 when not multisampled

  // Waits until every command so far has finished, as timing needs.
  void Finish();

  // Resolves the multisampled image and reads it back, top row first. The reusing form allocates
  // only when `image` has another size.
  void ReadPixels(Image* image);
  Image ReadPixels();

 private:
  struct State;
  explicit OffscreenContext(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

// Renders one frame of `mesh` from `view`, framing the frame's own positions, in a fresh offscreen
// context: for tools and tests that want an image, not a loop.
Result<Image> RenderFace(
    const face::FaceMesh& mesh, const FaceFrame& frame, View view, int width, int height);

}  // namespace mimic::viewer
