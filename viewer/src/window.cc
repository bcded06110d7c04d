#include "mimic/viewer/window.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string_view>

#include "gl.h"
// After gl.h: GLFW must not pull in the legacy <GL/gl.h> next to glcorearb.h.
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

namespace mimic::viewer {
namespace {

constexpr double kDoubleClickS = 0.35;
constexpr float kBaseFontPx = 13.0f;  // ImGui's own bitmap-like font is crisp at whole multiples
constexpr float kMarginPx = 10.0f;    // at kBaseFontPx
constexpr float kProblemWidthPx = 720.0f;
constexpr float kMinProblemWidthPx = 320.0f;
const ImVec4 kAmber(1.0f, 0.72f, 0.18f, 1.0f);
const ImVec4 kProblemBackground(0.60f, 0.06f, 0.06f, 0.94f);

std::string GlfwError(const char* what) {
  const char* description = nullptr;
  glfwGetError(&description);
  return std::string("viewer: ") + what + ": " +
         (description != nullptr ? description : "unknown GLFW error");
}

ViewerWindow* Self(GLFWwindow* window) {
  return static_cast<ViewerWindow*>(glfwGetWindowUserPointer(window));
}

void Unformatted(std::string_view text) { ImGui::TextUnformatted(text.data(), text.data() + text.size()); }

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
  GLFWwindow* window =
      glfwCreateWindow(options.width, options.height, options.title.c_str(), nullptr, nullptr);
  viewer->window_ = window;
  if (window == nullptr) return FailedPrecondition(GlfwError("cannot open a GL 3.3 core window"));
  glfwMakeContextCurrent(window);
  glfwSwapInterval(options.vsync ? 1 : 0);
  auto renderer = FaceRenderer::Create(mesh);
  if (!renderer.ok()) return renderer.status();
  viewer->renderer_ = std::move(*renderer);

  IMGUI_CHECKVERSION();
  viewer->imgui_ = ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;  // nothing written to the working directory
  io.LogFilename = nullptr;
  float x_scale = 1.0f;
  float y_scale = 1.0f;
  glfwGetWindowContentScale(window, &x_scale, &y_scale);
  const float scale = std::max(1.0f, std::round(y_scale));
  ImFontConfig font;
  font.OversampleH = 1;
  font.OversampleV = 1;
  font.PixelSnapH = true;
  font.SizePixels = kBaseFontPx * scale;
  io.Fonts->AddFontDefault(&font);
  font.SizePixels = 2.0f * kBaseFontPx * scale;
  viewer->headline_font_ = io.Fonts->AddFontDefault(&font);
  ImGui::StyleColorsDark();
  ImGui::GetStyle().ScaleAllSizes(scale);
  ImGui::GetStyle().WindowRounding = 4.0f * scale;
  viewer->imgui_glfw_ = ImGui_ImplGlfw_InitForOpenGL(window, /*install_callbacks=*/false);
  if (!viewer->imgui_glfw_) return FailedPrecondition("viewer: ImGui's GLFW backend did not start");
  viewer->imgui_opengl_ = ImGui_ImplOpenGL3_Init("#version 330 core");
  if (!viewer->imgui_opengl_) return FailedPrecondition("viewer: ImGui's OpenGL 3 backend did not start");

  // Our callbacks feed ImGui first, then act on what it does not want.
  glfwSetWindowUserPointer(window, viewer.get());
  glfwSetKeyCallback(window, [](GLFWwindow* w, int key, int scancode, int action, int mods) {
    ImGui_ImplGlfw_KeyCallback(w, key, scancode, action, mods);
    if (action == GLFW_PRESS && !ImGui::GetIO().WantCaptureKeyboard) Self(w)->HandleKey(key);
  });
  glfwSetMouseButtonCallback(window, [](GLFWwindow* w, int button, int action, int mods) {
    ImGui_ImplGlfw_MouseButtonCallback(w, button, action, mods);
    Self(w)->OnMouseButton(button, action);
  });
  glfwSetCursorPosCallback(window, [](GLFWwindow* w, double x, double y) { Self(w)->OnCursor(x, y); });
  glfwSetScrollCallback(window, [](GLFWwindow* w, double x_steps, double y_steps) {
    ImGui_ImplGlfw_ScrollCallback(w, x_steps, y_steps);
    Self(w)->OnScroll(y_steps);
  });
  glfwSetCharCallback(window, ImGui_ImplGlfw_CharCallback);
  glfwSetWindowFocusCallback(window, ImGui_ImplGlfw_WindowFocusCallback);
  glfwSetCursorEnterCallback(window, ImGui_ImplGlfw_CursorEnterCallback);

  viewer->second_start_s_ = glfwGetTime();
  return viewer;
}

ViewerWindow::~ViewerWindow() {
  // ImGui's and the renderer's GL objects need the context, which dies with the window.
  if (imgui_opengl_) ImGui_ImplOpenGL3_Shutdown();
  if (imgui_glfw_) ImGui_ImplGlfw_Shutdown();
  if (imgui_ != nullptr) ImGui::DestroyContext(imgui_);
  renderer_.reset();
  if (window_ != nullptr) glfwDestroyWindow(window_);
  glfwTerminate();
}

float ViewerWindow::aspect() const {
  int width = 0;
  int height = 0;
  glfwGetFramebufferSize(window_, &width, &height);
  return height > 0 ? float(width) / float(height) : 1.0f;
}

void ViewerWindow::SetFramedBox(const Eigen::AlignedBox3f& box_mm, View initial) {
  box_mm_ = box_mm;
  initial_view_ = initial;
  orbit_.pose = OrbitPose::Of(initial);
}

bool ViewerWindow::Frame(const FaceFrame& frame, const HudState* hud) {
  if (box_mm_.isEmpty()) {
    box_mm_ = BoundsOf(!frame.positions_mm.empty() ? frame.positions_mm
                       : !frame.markers_mm.empty() ? frame.markers_mm
                                                   : frame.captured_markers_mm);
  }
  int width = 0;
  int height = 0;
  glfwGetFramebufferSize(window_, &width, &height);
  if (width > 0 && height > 0) {  // zero while minimised
    // With nothing to frame yet the last camera stays, and the frame has nothing to show anyway.
    if (auto camera = Camera::Orbit(box_mm_, orbit_.pose, float(width) / float(height)); camera.ok()) {
      camera_ = *camera;
    }
    shown_.positions_mm = frame.positions_mm;
    shown_.normals = frame.normals;
    shown_.muscles.clear();
    if (toggles_.muscles)
      shown_.muscles.insert(shown_.muscles.end(), frame.muscles.begin(), frame.muscles.end());
    shown_.markers_mm = toggles_.markers ? frame.markers_mm : std::span<const Eigen::Vector3f>();
    shown_.captured_markers_mm =
        toggles_.captured_markers ? frame.captured_markers_mm : std::span<const Eigen::Vector3f>();
    shown_.lines_mm =
        toggles_.marker_mesh ? frame.lines_mm : std::span<const std::array<Eigen::Vector3f, 2>>();
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    renderer_->Draw(shown_, camera_, width, height);

    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    if (hud != nullptr) DrawHud(*hud);
    ImGui::Render();
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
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

void ViewerWindow::HandleKey(int glfw_key) {
  switch (glfw_key) {
    case GLFW_KEY_M: toggles_.markers = !toggles_.markers; break;
    case GLFW_KEY_C: toggles_.captured_markers = !toggles_.captured_markers; break;
    case GLFW_KEY_U: toggles_.muscles = !toggles_.muscles; break;
    case GLFW_KEY_T: toggles_.marker_mesh = !toggles_.marker_mesh; break;
    case GLFW_KEY_H: toggles_.hud = !toggles_.hud; break;
    case GLFW_KEY_R: orbit_.pose = OrbitPose::Of(initial_view_); break;
    case GLFW_KEY_F: orbit_.pose = OrbitPose::Of(View::kFront); break;
    case GLFW_KEY_S: orbit_.pose = OrbitPose::Of(View::kSide); break;
    case GLFW_KEY_Q: orbit_.pose = OrbitPose::Of(View::kThreeQuarter); break;
    case GLFW_KEY_ESCAPE: glfwSetWindowShouldClose(window_, GLFW_TRUE); break;
    default: break;
  }
}

void ViewerWindow::OnMouseButton(int button, int action) {
  if (action == GLFW_RELEASE) {
    if (button == dragging_button_) dragging_button_ = -1;
    return;
  }
  if (action != GLFW_PRESS || dragging_button_ != -1 || ImGui::GetIO().WantCaptureMouse) return;
  dragging_button_ = button;
  glfwGetCursorPos(window_, &cursor_.x(), &cursor_.y());
  if (button != GLFW_MOUSE_BUTTON_LEFT) return;
  const double now_s = glfwGetTime();
  if (now_s - last_click_s_ < kDoubleClickS) {
    orbit_.pose = OrbitPose::Of(initial_view_);
    last_click_s_ = -std::numeric_limits<double>::infinity();  // a third click starts afresh
  } else {
    last_click_s_ = now_s;
  }
}

void ViewerWindow::OnCursor(double x, double y) {
  const Eigen::Vector2d cursor(x, y);
  const Eigen::Vector2f drag = (cursor - cursor_).cast<float>();
  cursor_ = cursor;
  if (dragging_button_ == GLFW_MOUSE_BUTTON_LEFT) {
    orbit_.Turn(drag);
  } else if ((dragging_button_ == GLFW_MOUSE_BUTTON_RIGHT || dragging_button_ == GLFW_MOUSE_BUTTON_MIDDLE) &&
             !box_mm_.isEmpty()) {
    // Cursor positions are in screen coordinates, so scale by the window's height in them.
    int width = 0;
    int height = 0;
    glfwGetWindowSize(window_, &width, &height);
    if (height > 0) orbit_.Pan(drag, camera_.MmPerPixelAt(box_mm_.center(), height));
  }
}

void ViewerWindow::OnScroll(double steps) {
  if (!ImGui::GetIO().WantCaptureMouse) orbit_.Zoom(float(steps));
}

void ViewerWindow::DrawHud(const HudState& hud) {
  constexpr ImGuiWindowFlags kOverlay = ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoSavedSettings |
                                        ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_NoNav |
                                        ImGuiWindowFlags_NoMove;
  const ImVec2 display = ImGui::GetIO().DisplaySize;
  const float scale = ImGui::GetFontSize() / kBaseFontPx;
  const float margin = kMarginPx * scale;

  ImVec2 hud_size(0.0f, 0.0f);
  if (toggles_.hud) {
    ImGui::SetNextWindowPos(ImVec2(margin, margin));
    ImGui::SetNextWindowBgAlpha(0.7f);
    ImGui::Begin("mimic HUD", nullptr, kOverlay | ImGuiWindowFlags_AlwaysAutoResize);
    if (ImGui::BeginTable("stream", 2)) {
      for (const HudLine& line : hud.lines) {
        if (line.warning) ImGui::PushStyleColor(ImGuiCol_Text, kAmber);
        ImGui::TableNextColumn();
        Unformatted(line.label);
        ImGui::TableNextColumn();
        Unformatted(line.value);
        if (line.warning) ImGui::PopStyleColor();
      }
      ImGui::TableNextColumn();
      Unformatted("viewer");
      ImGui::TableNextColumn();
      if (fps_ > 0.0) {
        ImGui::Text("%.0f fps", fps_);
      } else {
        Unformatted("measuring");
      }
      ImGui::EndTable();
    }
    ImGui::Separator();
    if (ImGui::BeginTable("toggles", 2)) {
      ImGui::TableNextColumn();
      ImGui::Checkbox("markers (M)", &toggles_.markers);
      ImGui::TableNextColumn();
      ImGui::Checkbox("captured (C)", &toggles_.captured_markers);
      ImGui::TableNextColumn();
      ImGui::Checkbox("muscles (U)", &toggles_.muscles);
      ImGui::TableNextColumn();
      ImGui::Checkbox("marker mesh (T)", &toggles_.marker_mesh);
      ImGui::EndTable();
    }
    ImGui::TextDisabled("drag: turn   right drag: pan   wheel: zoom");
    ImGui::TextDisabled("R: reset   F S Q: views   H: hide this");
    hud_size = ImGui::GetWindowSize();
    ImGui::End();
  }
  if (hud.problems.empty()) return;

  // Right of the HUD when there is room, else under it.
  float left = margin;
  float top = margin;
  if (hud_size.x > 0.0f) {
    if (display.x - hud_size.x - 3.0f * margin >= kMinProblemWidthPx * scale) {
      left = hud_size.x + 2.0f * margin;
    } else {
      top = hud_size.y + 2.0f * margin;
    }
  }
  const float room = std::max(display.x - left - margin, 1.0f);
  const float width = std::min(room, kProblemWidthPx * scale);
  ImGui::SetNextWindowPos(ImVec2(left + (room - width) / 2.0f, top));
  ImGui::SetNextWindowSize(ImVec2(width, 0.0f));  // 0: fit the height to the text
  ImGui::PushStyleColor(ImGuiCol_WindowBg, kProblemBackground);
  ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(1.0f, 1.0f, 1.0f, 1.0f));
  ImGui::Begin("mimic problems", nullptr, kOverlay | ImGuiWindowFlags_NoInputs);
  ImGui::PushTextWrapPos(0.0f);
  for (size_t i = 0; i < hud.problems.size(); ++i) {
    if (i > 0) ImGui::Separator();
    const std::string_view problem = hud.problems[i];
    const size_t newline = std::min(problem.find('\n'), problem.size());
    ImGui::PushFont(headline_font_);
    Unformatted(problem.substr(0, newline));
    ImGui::PopFont();
    if (newline + 1 < problem.size()) Unformatted(problem.substr(newline + 1));
  }
  ImGui::PopTextWrapPos();
  ImGui::End();
  ImGui::PopStyleColor(2);
}

}  // namespace mimic::viewer
