#include "video_sink.h"

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <iomanip>
#include <sstream>
#include <string>

namespace mimic::app {
namespace {

bool OnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path == nullptr ? "" : path);
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (!dir.empty() && access((std::filesystem::path(dir) / program).c_str(), X_OK) == 0) return true;
  }
  return false;
}

std::string Quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

Result<std::unique_ptr<VideoSink>> VideoSink::Open(
    const std::filesystem::path& out, int width, int height, int fps, const std::filesystem::path& audio) {
  std::unique_ptr<VideoSink> sink(new VideoSink);
  sink->out_ = out;
  if (out.extension() == ".mp4") {
    if (!OnPath("ffmpeg"))
      return Unsupported("writing MP4 needs ffmpeg (Debian package ffmpeg); or give a folder for PNG frames");
    const std::string command =
        "ffmpeg -hide_banner -loglevel error -y -f rawvideo -pix_fmt rgba -s " + std::to_string(width) + "x" +
        std::to_string(height) + " -r " + std::to_string(fps) + " -i - " +
        (audio.empty() ? std::string() : "-i " + Quoted("file:" + audio.string()) + " -c:a aac -b:a 160k ") +
        "-c:v libx264 -pix_fmt yuv420p -movflags +faststart " + Quoted("file:" + out.string());
    // An ffmpeg that stops early (a bad path, a full disk) must become an error from Write, not a
    // SIGPIPE that ends mimic without a word.
    std::signal(SIGPIPE, SIG_IGN);
    sink->pipe_ = popen(command.c_str(), "w");
    if (sink->pipe_ == nullptr) return IoError("cannot start ffmpeg for " + out.string());
  } else {
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) return IoError(out.string() + ": cannot create the folder: " + ec.message());
  }
  return sink;
}

VideoSink::~VideoSink() {
  if (pipe_ != nullptr) pclose(pipe_);
}

Status VideoSink::Write(const viewer::Image& image) {
  ++frames_;
  if (pipe_ != nullptr) {
    if (std::fwrite(image.rgba.data(), 1, image.rgba.size(), pipe_) != image.rgba.size()) {
      return IoError(out_.string() + ": ffmpeg stopped taking frames at frame " + std::to_string(frames_));
    }
    return Status::Ok();
  }
  std::ostringstream name;
  name << "frame_" << std::setw(5) << std::setfill('0') << (frames_ - 1) << ".png";
  return viewer::WritePng(out_ / name.str(), image);
}

Status VideoSink::Close() {
  if (pipe_ == nullptr) return Status::Ok();
  const int status = pclose(pipe_);
  pipe_ = nullptr;
  if (status != 0) {
    std::error_code ec;
    std::filesystem::remove(out_, ec);  // a partial file is no video
    return IoError(out_.string() + ": ffmpeg failed (" +
                   (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                      : std::string("killed by a signal")) +
                   ")");
  }
  return Status::Ok();
}

}  // namespace mimic::app
