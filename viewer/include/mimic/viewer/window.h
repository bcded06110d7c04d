// The live viewer's window: GLFW with a GL 3.3 core context, drawing the face with the same
// FaceRenderer as offscreen rendering, a camera the mouse orbits, and a Dear ImGui HUD of the
// stream's health. Built only when GLFW 3.3 is found (MIMIC_VIEWER_HAS_WINDOW in CMake).
#pragma once

#include <Eigen/Geometry>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/face_mesh.h"
#include "mimic/viewer/camera.h"
#include "mimic/viewer/face_renderer.h"

struct GLFWwindow;
struct ImFont;
struct ImGuiContext;

namespace mimic::viewer {

struct ViewerWindowOptions {
  int width = 1280;  // screen coordinates
  int height = 720;
  std::string title = "mimic";
  bool vsync = true;  // off shows how fast drawing can go

  Status Validate() const;
};

// One row of the HUD, such as {"packets/s", "100"}; a warning is drawn in amber.
struct HudLine {
  std::string label{};
  std::string value{};
  bool warning = false;
};

// What the HUD shows: the stream's health in `lines` (source, interface, group, packets/s, rate,
// markers seen and labeled, dropped, latency, recording), and any `problems` in a red panel. A
// problem's first line is its headline ("No data for 4.2 s from udp://0.0.0.0:1511"), drawn large;
// the lines after it say what to check.
struct HudState {
  std::vector<HudLine> lines{};
  std::vector<std::string> problems{};
};

// What the user has switched on, by key or by the HUD's checkboxes. The window leaves out of the
// picture what is off; the app can also skip making it.
struct ViewerToggles {
  bool markers = true;           // M: FaceFrame::markers_mm
  bool captured_markers = true;  // C: FaceFrame::captured_markers_mm
  bool muscles = false;          // U: FaceFrame::muscles
  bool marker_mesh = false;      // T: FaceFrame::lines_mm
  bool hud = true;               // H: the HUD's lines and checkboxes (problems show regardless)
};

// Owns GLFW (one window at a time), the window, its context, a FaceRenderer for one mesh and the
// process's Dear ImGui context (ImGui keeps its current context in a global, so nothing else in the
// process may use ImGui while a window lives). Create, use and destroy it on one thread, the main
// one where the platform needs it; the GL context stays current there.
//
// Mouse: left drag orbits about the framed box's centre, the scroll wheel zooms, right or middle
// drag pans, a double click resets. Keys: R resets, F / S / Q look from the front, side or three
// quarters, M C U T H flip the toggles, Esc closes. Input over the HUD goes to the HUD.
class ViewerWindow {
 public:
  // Fails with GLFW's reason when there is no display or no GL 3.3 core context.
  static Result<std::unique_ptr<ViewerWindow>> Create(const face::FaceMesh& mesh,
                                                      const ViewerWindowOptions& options = {});
  ~ViewerWindow();
  ViewerWindow(const ViewerWindow&) = delete;
  ViewerWindow& operator=(const ViewerWindow&) = delete;

  // The drawable's width / height; it follows resizes.
  float aspect() const;

  // The box (face frame, mm) the camera frames and orbits, typically the head's rest bounds, and
  // the view R and a double click return to; the camera goes there now. Until it is called, the
  // first frame with a head (or else markers) frames its own bounds.
  void SetFramedBox(const Eigen::AlignedBox3f& box_mm, View initial = View::kFront);

  // Draws `frame` over the whole window from the window's own camera, leaving out what the toggles
  // have off, then the HUD when `hud` is not null; swaps, polls events and counts the frame. The
  // spans in `frame` need to stay valid for the call only. Returns false once the user has asked
  // to close the window.
  bool Frame(const FaceFrame& frame, const HudState* hud);

  // What a key press does, as the window's key callback calls it: `glfw_key` is a GLFW_KEY_* code.
  // Other keys do nothing.
  void HandleKey(int glfw_key);

  const ViewerToggles& toggles() const { return toggles_; }
  const OrbitPose& orbit_pose() const { return orbit_.pose; }

  // Frames per second over the last whole second of Frame calls; 0 until a second has passed.
  double fps() const { return fps_; }

 private:
  ViewerWindow() = default;
  void DrawHud(const HudState& hud);
  void OnMouseButton(int button, int action);
  void OnCursor(double x, double y);
  void OnScroll(double steps);

  GLFWwindow* window_ = nullptr;
  ImGuiContext* imgui_ = nullptr;
  bool imgui_glfw_ = false;  // the backends are up, so they need shutting down
  bool imgui_opengl_ = false;
  ImFont* headline_font_ = nullptr;  // ImGui's own font at twice its size, for problems
  std::unique_ptr<FaceRenderer> renderer_;

  Eigen::AlignedBox3f box_mm_;  // empty until set or framed from a frame
  View initial_view_ = View::kFront;
  OrbitControl orbit_;
  Camera camera_;    // the last frame's, for the pan's scale
  FaceFrame shown_;  // the frame less what the toggles leave out; its muscles keep their capacity
  ViewerToggles toggles_;

  int dragging_button_ = -1;  // GLFW_MOUSE_BUTTON_*, or -1
  Eigen::Vector2d cursor_ = Eigen::Vector2d::Zero();
  double last_click_s_ = -std::numeric_limits<double>::infinity();

  double second_start_s_ = 0.0;
  int frames_this_second_ = 0;
  double fps_ = 0.0;
};

}  // namespace mimic::viewer
