// The window path under an X server: the test's DISPLAY if it has one, else an Xvfb it starts.
// Skips when neither is there.
#include "mimic/viewer/window.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>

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
              "640x480x24",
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

TEST(ViewerWindow, DrawsFramesAndCountsThem) {
  const bool own_server = std::getenv("DISPLAY") == nullptr;
  const std::filesystem::path binary = own_server ? FindXvfb() : std::filesystem::path();
  if (own_server && binary.empty()) GTEST_SKIP() << "no DISPLAY and no Xvfb on PATH";
  const face::FaceMesh mesh = Quad();
  const ViewerWindowOptions options{.width = 320, .height = 240, .title = "mimic test", .vsync = false};
  // A display Xvfb just reported free can be lost to another server starting at the same moment
  // (parallel test runs): start a fresh one, a few times.
  std::unique_ptr<Xvfb> server;
  Result<std::unique_ptr<ViewerWindow>> window = FailedPrecondition("not tried");
  for (int attempt = 0; attempt < (own_server ? 3 : 1) && !window.ok(); ++attempt) {
    if (own_server) {
      server = std::make_unique<Xvfb>(binary);
      ASSERT_FALSE(server->display().empty()) << "Xvfb did not report a display";
      ::setenv("DISPLAY", server->display().c_str(), 1);
    }
    window = ViewerWindow::Create(mesh, options);
  }
  ASSERT_TRUE(window.ok()) << window.status().ToString();
  const std::vector<Eigen::Vector3f> normals(4, Eigen::Vector3f::UnitZ());
  const FaceFrame frame{.positions_mm = mesh.rest_positions_mm, .normals = normals};
  auto camera = Camera::Framing(BoundsOf(mesh.rest_positions_mm), View::kFront, (*window)->aspect());
  ASSERT_TRUE(camera.ok());
  EXPECT_NEAR((*window)->aspect(), 320.0f / 240.0f, 1e-3f);

  const auto start = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - start < std::chrono::milliseconds(1200)) {
    ASSERT_TRUE((*window)->Frame(frame, *camera));
  }
  EXPECT_GT((*window)->fps(), 5.0);
  window->reset();
  if (own_server) ::unsetenv("DISPLAY");
}

}  // namespace
}  // namespace mimic::viewer
