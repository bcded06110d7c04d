#include "mimic/viewer/window.h"

#include "gl.h"
// After gl.h: GLFW must not pull in the legacy <GL/gl.h> next to glcorearb.h.
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

namespace mimic::viewer {
namespace {

std::string GlfwError(const char* what) {
  const char* description = nullptr;
  glfwGetError(&description);
  return std::string("viewer: ") + what + ": " +
         (description != nullptr ? description : "unknown GLFW error");
}

}  // namespace

Status ViewerWindowOptions::Validate() const {
  if (width <= 0 || height <= 0) {
    return InvalidArgument("viewer window: size must be positive, not " + std::to_string(width) + "x" +
                           std::to_string(height));
  }
  return Status::Ok();
}

Result<std::unique_ptr<ViewerWindow>> ViewerWindow::Create(const face::FaceMesh& mesh,
                                                           const ViewerWindowOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  if (glfwInit() != GLFW_TRUE) return FailedPrecondition(GlfwError("cannot start GLFW"));
  std::unique_ptr<ViewerWindow> viewer(new ViewerWindow());
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_SAMPLES, 4);
  viewer->window_ = glfwCreateWindow(options.width, options.height, options.title.c_str(), nullptr, nullptr);
  if (viewer->window_ == nullptr) return FailedPrecondition(GlfwError("cannot open a GL 3.3 core window"));
  glfwMakeContextCurrent(viewer->window_);
  glfwSwapInterval(options.vsync ? 1 : 0);
  auto renderer = FaceRenderer::Create(mesh);
  if (!renderer.ok()) return renderer.status();
  viewer->renderer_ = std::move(*renderer);
  viewer->second_start_s_ = glfwGetTime();
  return viewer;
}

ViewerWindow::~ViewerWindow() {
  renderer_.reset();  // its GL objects need the context, which dies with the window
  if (window_ != nullptr) glfwDestroyWindow(window_);
  glfwTerminate();
}

float ViewerWindow::aspect() const {
  int width = 0;
  int height = 0;
  glfwGetFramebufferSize(window_, &width, &height);
  return height > 0 ? float(width) / float(height) : 1.0f;
}

bool ViewerWindow::Frame(const FaceFrame& frame, const Camera& camera) {
  int width = 0;
  int height = 0;
  glfwGetFramebufferSize(window_, &width, &height);
  if (width > 0 && height > 0) {  // zero while minimised
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    renderer_->Draw(frame, camera, width, height);
  }
  glfwSwapBuffers(window_);
  glfwPollEvents();

  ++frames_this_second_;
  const double now_s = glfwGetTime();
  if (now_s - second_start_s_ >= 1.0) {
    fps_ = frames_this_second_ / (now_s - second_start_s_);
    frames_this_second_ = 0;
    second_start_s_ = now_s;
  }
  return glfwWindowShouldClose(window_) == GLFW_FALSE;
}

}  // namespace mimic::viewer
