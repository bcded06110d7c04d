#include "mimic/viewer/offscreen.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "gl.h"

namespace mimic::viewer {
namespace {

constexpr int kWantedSamples = 4;

std::string EglError(const char* call) {
  char code[16];
  std::snprintf(code, sizeof(code), "0x%04X", unsigned(eglGetError()));
  return std::string(call) + " failed (EGL error " + code + ")";
}

bool HasExtension(const char* list, std::string_view name) {
  if (list == nullptr) return false;
  std::string_view rest(list);
  while (!rest.empty()) {
    const size_t space = rest.find(' ');
    if (rest.substr(0, space) == name) return true;
    if (space == std::string_view::npos) break;
    rest.remove_prefix(space + 1);
  }
  return false;
}

// eglGetPlatformDisplayEXT hands out one EGLDisplay per platform and device, shared by every
// context on it. Displays stay initialised for the process's life: terminating one would end other
// contexts on it, a new eglInitialize reloads the driver, and leak checkers could not name the
// driver's allocations once it is unloaded.
std::mutex display_mutex;
std::set<EGLDisplay> initialised_displays;

Status Initialize(EGLDisplay display) {
  const std::lock_guard lock(display_mutex);
  if (initialised_displays.contains(display)) return Status::Ok();
  EGLint major = 0;
  EGLint minor = 0;
  if (eglInitialize(display, &major, &minor) != EGL_TRUE)
    return FailedPrecondition(EglError("eglInitialize"));
  initialised_displays.insert(display);
  return Status::Ok();
}

// Surfaceless first: it needs no device node and is what Mesa's llvmpipe offers everywhere. The
// device platform covers EGL builds without it.
Result<EGLDisplay> OpenDisplay() {
  const char* client_extensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (client_extensions == nullptr) {
    return FailedPrecondition("viewer: EGL has no client extensions (is libEGL from GLVND 1.5+ installed?)");
  }
  auto get_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_display == nullptr || !HasExtension(client_extensions, "EGL_EXT_platform_base")) {
    return FailedPrecondition("viewer: EGL lacks EGL_EXT_platform_base, client extensions: " +
                              std::string(client_extensions));
  }
  std::string tried;
  if (HasExtension(client_extensions, "EGL_MESA_platform_surfaceless")) {
    EGLDisplay display = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (display == EGL_NO_DISPLAY) {
      tried += "surfaceless: " + EglError("eglGetPlatformDisplayEXT") + "; ";
    } else if (Status s = Initialize(display); s.ok()) {
      return display;
    } else {
      tried += "surfaceless: " + s.message() + "; ";
    }
  }
  auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  if (query_devices != nullptr && HasExtension(client_extensions, "EGL_EXT_platform_device")) {
    EGLDeviceEXT devices[8];
    EGLint count = 0;
    if (query_devices(8, devices, &count) == EGL_TRUE) {
      for (EGLint i = 0; i < count; ++i) {
        EGLDisplay display = get_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        if (display != EGL_NO_DISPLAY && Initialize(display).ok()) return display;
      }
    }
    tried += "device platform: none of " + std::to_string(count) + " EGL devices initialised; ";
  }
  return FailedPrecondition("viewer: no usable EGL display (" + tried +
                            "client extensions: " + std::string(client_extensions) + ")");
}

}  // namespace

struct OffscreenContext::State {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  int width = 0;
  int height = 0;
  int samples = 0;
  GLuint draw_fbo = 0;     // where draws go: multisampled, or the resolve target itself
  GLuint resolve_fbo = 0;  // single-sampled, read back
  GLuint renderbuffers[3] = {};
  std::vector<uint8_t> rows_bottom_first;  // glReadPixels' row order

  ~State() {
    // The framebuffers go with the context, which shares objects with no other.
    if (context != EGL_NO_CONTEXT) {
      if (eglGetCurrentContext() == context) {
        eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      }
      eglDestroyContext(display, context);
    }
  }

  Status CreateFramebuffers() {
    GLint max_size = 0;
    GLint max_samples = 0;
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    if (width > max_size || height > max_size) {
      return InvalidArgument("viewer: offscreen size " + std::to_string(width) + "x" +
                             std::to_string(height) + " exceeds the driver's " + std::to_string(max_size));
    }
    samples = std::min(kWantedSamples, int(max_samples));
    if (samples < 2) samples = 0;
    glGenRenderbuffers(3, renderbuffers);
    glGenFramebuffers(1, &resolve_fbo);
    glBindRenderbuffer(GL_RENDERBUFFER, renderbuffers[0]);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glBindFramebuffer(GL_FRAMEBUFFER, resolve_fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, renderbuffers[0]);
    if (samples > 0) {
      glGenFramebuffers(1, &draw_fbo);
      glBindRenderbuffer(GL_RENDERBUFFER, renderbuffers[1]);
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, width, height);
      glBindFramebuffer(GL_FRAMEBUFFER, draw_fbo);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, renderbuffers[1]);
    } else {
      draw_fbo = resolve_fbo;
    }
    glBindRenderbuffer(GL_RENDERBUFFER, renderbuffers[2]);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, renderbuffers[2]);
    if (const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER); status != GL_FRAMEBUFFER_COMPLETE) {
      return FailedPrecondition("viewer: offscreen framebuffer incomplete (status " + std::to_string(status) +
                                ")");
    }
    glViewport(0, 0, width, height);
    return Status::Ok();
  }
};

OffscreenContext::OffscreenContext(std::unique_ptr<State> state) : state_(std::move(state)) {}
OffscreenContext::~OffscreenContext() = default;

int OffscreenContext::width() const { return state_->width; }
int OffscreenContext::height() const { return state_->height; }
int OffscreenContext::samples() const { return state_->samples; }

Result<std::unique_ptr<OffscreenContext>> OffscreenContext::Create(int width, int height) {
  if (width <= 0 || height <= 0) {
    return InvalidArgument("viewer: offscreen size must be positive, not " + std::to_string(width) + "x" +
                           std::to_string(height));
  }
  auto display = OpenDisplay();
  if (!display.ok()) return display.status();
  auto state = std::make_unique<State>();
  state->display = *display;
  state->width = width;
  state->height = height;

  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
    return FailedPrecondition("viewer: EGL cannot bind desktop OpenGL: " + EglError("eglBindAPI"));
  }
  const EGLint config_attributes[] = {
      EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint config_count = 0;
  if (eglChooseConfig(state->display, config_attributes, &config, 1, &config_count) != EGL_TRUE ||
      config_count == 0) {
    return FailedPrecondition("viewer: no EGL config renders desktop OpenGL: " + EglError("eglChooseConfig"));
  }
  const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION,
                                       3,
                                       EGL_CONTEXT_MINOR_VERSION,
                                       3,
                                       EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                       EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                       EGL_NONE};
  state->context = eglCreateContext(state->display, config, EGL_NO_CONTEXT, context_attributes);
  if (state->context == EGL_NO_CONTEXT) {
    return FailedPrecondition("viewer: no OpenGL 3.3 core context: " + EglError("eglCreateContext"));
  }
  if (eglMakeCurrent(state->display, EGL_NO_SURFACE, EGL_NO_SURFACE, state->context) != EGL_TRUE) {
    return FailedPrecondition("viewer: cannot make the context current without a surface: " +
                              EglError("eglMakeCurrent"));
  }
  MIMIC_RETURN_IF_ERROR(state->CreateFramebuffers());
  return std::unique_ptr<OffscreenContext>(new OffscreenContext(std::move(state)));
}

void OffscreenContext::Finish() { glFinish(); }

void OffscreenContext::ReadPixels(Image* image) {
  State& s = *state_;
  const size_t row_bytes = size_t(s.width) * 4;
  s.rows_bottom_first.resize(row_bytes * size_t(s.height));
  if (s.samples > 0) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, s.draw_fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, s.resolve_fbo);
    glBlitFramebuffer(0, 0, s.width, s.height, 0, 0, s.width, s.height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
  glBindFramebuffer(GL_READ_FRAMEBUFFER, s.resolve_fbo);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, s.width, s.height, GL_RGBA, GL_UNSIGNED_BYTE, s.rows_bottom_first.data());
  glBindFramebuffer(GL_FRAMEBUFFER, s.draw_fbo);

  image->width = s.width;
  image->height = s.height;
  image->rgba.resize(s.rows_bottom_first.size());
  for (int y = 0; y < s.height; ++y) {
    std::memcpy(&image->rgba[size_t(y) * row_bytes],
                &s.rows_bottom_first[size_t(s.height - 1 - y) * row_bytes],
                row_bytes);
  }
}

Image OffscreenContext::ReadPixels() {
  Image image;
  ReadPixels(&image);
  return image;
}

Result<Image> RenderFace(
    const face::FaceMesh& mesh, const FaceFrame& frame, View view, int width, int height) {
  auto context = OffscreenContext::Create(width, height);
  if (!context.ok()) return context.status();
  auto renderer = FaceRenderer::Create(mesh);
  if (!renderer.ok()) return renderer.status();
  auto camera = Camera::Framing(BoundsOf(frame.positions_mm), view, float(width) / float(height));
  if (!camera.ok()) return camera.status();
  (*renderer)->Draw(frame, *camera, width, height);
  return (*context)->ReadPixels();
}

}  // namespace mimic::viewer
