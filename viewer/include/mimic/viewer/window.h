// The live viewer's window: GLFW with a GL 3.3 core context, drawing with the same FaceRenderer as
// offscreen rendering. Built only when GLFW 3.3 is found (MIMIC_VIEWER_HAS_WINDOW in CMake).
#pragma once

#include <memory>
#include <string>

#include "mimic/core/status.h"
#include "mimic/face/face_mesh.h"
#include "mimic/viewer/camera.h"
#include "mimic/viewer/face_renderer.h"

struct GLFWwindow;

namespace mimic::viewer {

struct ViewerWindowOptions {
  int width = 1280;  // screen coordinates
  int height = 720;
  std::string title = "mimic";
  bool vsync = true;  // off shows how fast drawing can go

  Status Validate() const;
};

// Owns GLFW (one window at a time), the window, its context and a FaceRenderer for one mesh.
// Create, use and destroy it on one thread, the main one where the platform needs it; the context
// stays current there.
class ViewerWindow {
 public:
  // Fails with GLFW's reason when there is no display or no GL 3.3 core context.
  static Result<std::unique_ptr<ViewerWindow>> Create(const face::FaceMesh& mesh,
                                                      const ViewerWindowOptions& options = {});
  ~ViewerWindow();
  ViewerWindow(const ViewerWindow&) = delete;
  ViewerWindow& operator=(const ViewerWindow&) = delete;

  // The drawable's width / height, for Camera::Framing; it follows resizes.
  float aspect() const;

  // Draws `frame` over the whole window, swaps, polls events and counts the frame. Returns false
  // once the user has asked to close the window.
  bool Frame(const FaceFrame& frame, const Camera& camera);

  // Frames per second over the last whole second of Frame calls; 0 until a second has passed.
  double fps() const { return fps_; }

 private:
  ViewerWindow() = default;

  GLFWwindow* window_ = nullptr;
  std::unique_ptr<FaceRenderer> renderer_;
  double second_start_s_ = 0.0;
  int frames_this_second_ = 0;
  double fps_ = 0.0;
};

}  // namespace mimic::viewer
