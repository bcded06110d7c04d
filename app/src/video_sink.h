// Where rendered frames go: numbered PNGs in a folder, or an MP4 through ffmpeg.
#pragma once

#include <cstdio>
#include <filesystem>
#include <memory>

#include "mimic/core/status.h"
#include "mimic/viewer/image.h"

namespace mimic::app {

// Frames go either to numbered PNGs (frame_00000.png, ...) in a folder or down a pipe into ffmpeg's
// H.264 encoder, by the extension of `out`: ".mp4" is a video, anything else a folder.
class VideoSink {
 public:
  // Starts ffmpeg for width x height RGBA frames at `fps`, or creates the folder. MP4 needs ffmpeg
  // on PATH. `audio` (any file ffmpeg reads), when given, is muxed into an MP4 as AAC starting with
  // the first frame; a folder of frames ignores it.
  static Result<std::unique_ptr<VideoSink>> Open(const std::filesystem::path& out,
                                                 int width,
                                                 int height,
                                                 int fps,
                                                 const std::filesystem::path& audio = {});
  ~VideoSink();
  VideoSink(const VideoSink&) = delete;
  VideoSink& operator=(const VideoSink&) = delete;

  // `image` must have the size given to Open.
  Status Write(const viewer::Image& image);

  // Waits for ffmpeg to finish the file; its failure is reported here.
  Status Close();

 private:
  VideoSink() = default;
  std::filesystem::path out_;
  FILE* pipe_ = nullptr;
  int frames_ = 0;
};

}  // namespace mimic::app
