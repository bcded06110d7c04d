// The window path under an X server: the test's DISPLAY if it has one, else an Xvfb it starts.
// Skips when neither is there. Tests that set MIMIC_VIEWER_DUMP_DIR get the HUD's image there.
#include "mimic/viewer/window.h"

#include <GLFW/glfw3.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "mimic/viewer/image.h"

#if defined(__SANITIZE_ADDRESS__)
// Mesa's GLX driver leaks a few kilobytes, and glfwTerminate unloads it, so its stacks name no
// module a suppression could match. This binary holds only the window test.
extern "C" int __lsan_is_turned_off() { return 1; }
#endif

namespace mimic::viewer {
namespace {

std::filesystem::path FindXvfb() {
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path != nullptr ? path : "/usr/bin");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const std::filesystem::path candidate = std::filesystem::path(dir) / "Xvfb";
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return {};
}

// An Xvfb on a display number it picks itself (-displayfd), stopped with the test.
class Xvfb {
 public:
  explicit Xvfb(const std::filesystem::path& binary) {
    int fds[2];
    if (::pipe(fds) != 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::close(fds[0]);
      const std::string fd = std::to_string(fds[1]);
      ::execl(binary.c_str(),
              "Xvfb",
              "-displayfd",
              fd.c_str(),
              "-screen",
              "0",
              "1024x768x24",
              "-nolisten",
              "tcp",
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(fds[1]);
    // Xvfb writes the number and the newline separately, and dies if the pipe closes in between.
    std::string number;
    char c = 0;
    while (pid_ > 0 && ::read(fds[0], &c, 1) == 1 && c != '\n') number += c;
    ::close(fds[0]);
    if (c == '\n' && !number.empty()) display_ = ":" + number;
  }
  ~Xvfb() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    ::waitpid(pid_, nullptr, 0);
  }
  Xvfb(const Xvfb&) = delete;
  Xvfb& operator=(const Xvfb&) = delete;

  const std::string& display() const { return display_; }

 private:
  pid_t pid_ = -1;
  std::string display_;
};

face::FaceMesh Quad() {
  face::FaceMesh mesh;
  mesh.rest_positions_mm = {{-50, -50, 0}, {50, -50, 0}, {50, 50, 0}, {-50, 50, 0}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  mesh.parts = {{"face", 0, 4}};
  return mesh;
}

// What the window showed last, top row first. Mesa's software GLX, as under Xvfb, keeps the back
// buffer through the swap and reads the front one as black; other drivers need not keep it.
Image ReadWindow(int width, int height) {
  Image image{width, height, std::vector<uint8_t>(size_t(width) * size_t(height) * 4)};
  std::vector<uint8_t> bottom_up(image.rgba.size());
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, bottom_up.data());
  const size_t row = size_t(width) * 4;
  for (int y = 0; y < height; ++y) {
    std::copy_n(&bottom_up[size_t(height - 1 - y) * row], row, &image.rgba[size_t(y) * row]);
  }
  return image;
}

int Count(const Image& image, bool (*is)(const uint8_t*)) {
  int n = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) n += is(image.Pixel(x, y)) ? 1 : 0;
  }
  return n;
}

bool IsProblemRed(const uint8_t* p) { return p[0] > 120 && p[1] < 40 && p[2] < 40; }
bool IsAmber(const uint8_t* p) { return p[0] > 180 && p[1] > 100 && p[1] + 30 < p[0] && p[2] < 90; }
bool IsCyan(const uint8_t* p) { return p[2] > p[0] + 60 && p[1] > p[0] + 60; }

// Windows under the test's DISPLAY, else an Xvfb of its own.
class ViewerWindowTest : public ::testing::Test {
 protected:
  static constexpr int kWidth = 800;
  static constexpr int kHeight = 500;

  void SetUp() override {
    own_server_ = std::getenv("DISPLAY") == nullptr;
    const std::filesystem::path binary = own_server_ ? FindXvfb() : std::filesystem::path();
    if (own_server_ && binary.empty()) GTEST_SKIP() << "no DISPLAY and no Xvfb on PATH";
    const ViewerWindowOptions options{
        .width = kWidth, .height = kHeight, .title = "mimic test", .vsync = false};
    // A display Xvfb just reported free can be lost to another server starting at the same moment
    // (parallel test runs): start a fresh one, a few times.
    Result<std::unique_ptr<ViewerWindow>> window = FailedPrecondition("not tried");
    for (int attempt = 0; attempt < (own_server_ ? 3 : 1) && !window.ok(); ++attempt) {
      if (own_server_) {
        server_ = std::make_unique<Xvfb>(binary);
        ASSERT_FALSE(server_->display().empty()) << "Xvfb did not report a display";
        ::setenv("DISPLAY", server_->display().c_str(), 1);
      }
      window = ViewerWindow::Create(mesh_, options);
    }
    ASSERT_TRUE(window.ok()) << window.status().ToString();
    window_ = std::move(*window);
  }

  void TearDown() override {
    window_.reset();
    if (own_server_) ::unsetenv("DISPLAY");
  }

  // Tests that look at pixels run on their own Xvfb only (see ReadWindow).
  bool CanReadPixels() const { return own_server_; }

  // Draws a few frames, so ImGui has laid its windows out, and returns the last.
  Image Show(const FaceFrame& frame, const HudState* hud) {
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(window_->Frame(frame, hud));
    return ReadWindow(kWidth, kHeight);
  }

  FaceFrame QuadFrame() const { return {.positions_mm = mesh_.rest_positions_mm, .normals = normals_}; }

  const face::FaceMesh mesh_ = Quad();
  const std::vector<Eigen::Vector3f> normals_ = std::vector<Eigen::Vector3f>(4, Eigen::Vector3f::UnitZ());
  bool own_server_ = false;
  std::unique_ptr<Xvfb> server_;
  std::unique_ptr<ViewerWindow> window_;
};

TEST_F(ViewerWindowTest, DrawsFramesAndCountsThem) {
  EXPECT_NEAR(window_->aspect(), float(kWidth) / float(kHeight), 1e-3f);
  const FaceFrame frame = QuadFrame();
  const HudState hud{.lines = {{"source", "replay"}}};
  const auto start = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - start < std::chrono::milliseconds(1200)) {
    ASSERT_TRUE(window_->Frame(frame, &hud));
  }
  EXPECT_GT(window_->fps(), 5.0);
}

TEST_F(ViewerWindowTest, HudShowsWarningsInAmberAndProblemsInRed) {
  if (!CanReadPixels()) GTEST_SKIP() << "reads pixels on its own Xvfb only";
  window_->SetFramedBox(BoundsOf(mesh_.rest_positions_mm));
  const HudState hud{
      .lines = {{"source", "udp://0.0.0.0:1511"},
                {"packets/s", "0"},
                {"dropped", "12", /*warning=*/true},
                {"recording", "off"}},
      .problems = {"No data for 4.2 s from udp://0.0.0.0:1511\nIs the capture system streaming? Check its "
                   "network settings (multicast group, interface) and the firewall."}};
  const Image image = Show(QuadFrame(), &hud);
  if (const char* dir = std::getenv("MIMIC_VIEWER_DUMP_DIR")) {
    ASSERT_TRUE(WritePng(std::filesystem::path(dir) / "window-hud.png", image).ok());
  }
  EXPECT_GT(Count(image, IsProblemRed), 5000) << "a red problem panel";
  EXPECT_GT(Count(image, IsAmber), 20) << "the dropped line in amber";

  const HudState healthy{.lines = hud.lines};
  const Image without_problems = Show(QuadFrame(), &healthy);
  EXPECT_LT(Count(without_problems, IsProblemRed), 50);

  window_->HandleKey(GLFW_KEY_H);
  EXPECT_FALSE(window_->toggles().hud);
  const Image hidden = Show(QuadFrame(), &hud);
  EXPECT_EQ(Count(hidden, IsAmber), 0) << "the lines are hidden";
  EXPECT_GT(Count(hidden, IsProblemRed), 5000) << "problems show regardless";
}

TEST_F(ViewerWindowTest, KeysFlipTheTogglesAndTurnTheCamera) {
  const ViewerToggles defaults;
  for (const auto& [key, toggle] : {std::pair{GLFW_KEY_M, &ViewerToggles::markers},
                                    {GLFW_KEY_C, &ViewerToggles::captured_markers},
                                    {GLFW_KEY_U, &ViewerToggles::muscles},
                                    {GLFW_KEY_T, &ViewerToggles::marker_mesh},
                                    {GLFW_KEY_H, &ViewerToggles::hud}}) {
    window_->HandleKey(key);
    EXPECT_NE(window_->toggles().*toggle, defaults.*toggle) << "key " << key;
    window_->HandleKey(key);
    EXPECT_EQ(window_->toggles().*toggle, defaults.*toggle) << "key " << key;
  }

  window_->SetFramedBox(BoundsOf(mesh_.rest_positions_mm), View::kThreeQuarter);
  EXPECT_EQ(window_->orbit_pose().yaw_deg, OrbitPose::Of(View::kThreeQuarter).yaw_deg);
  window_->HandleKey(GLFW_KEY_S);
  EXPECT_EQ(window_->orbit_pose().yaw_deg, 90.0f);
  window_->HandleKey(GLFW_KEY_F);
  EXPECT_EQ(window_->orbit_pose().yaw_deg, 0.0f);
  window_->HandleKey(GLFW_KEY_R);
  EXPECT_EQ(window_->orbit_pose().yaw_deg, OrbitPose::Of(View::kThreeQuarter).yaw_deg);

  window_->HandleKey(GLFW_KEY_ESCAPE);
  EXPECT_FALSE(window_->Frame(QuadFrame(), nullptr)) << "Esc closes";
}

TEST_F(ViewerWindowTest, WhatAToggleHasOffIsLeftOut) {
  if (!CanReadPixels()) GTEST_SKIP() << "reads pixels on its own Xvfb only";
  const std::vector<Eigen::Vector3f> markers = {{-20, 10, 0}, {20, 10, 0}, {0, -20, 0}};
  FaceFrame frame = QuadFrame();
  frame.markers_mm = markers;
  EXPECT_GT(Count(Show(frame, nullptr), IsCyan), 20);
  window_->HandleKey(GLFW_KEY_M);
  EXPECT_EQ(Count(Show(frame, nullptr), IsCyan), 0);
}

}  // namespace
}  // namespace mimic::viewer
