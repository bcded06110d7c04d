// `mimic live`, shared with `mimic demo`, which runs it against an in-process replay.
#pragma once

#include <atomic>
#include <functional>
#include <string>

namespace mimic::app {

struct LiveArgs {
  std::string natnet = "udp://127.0.0.1:1511";
  std::string template_path;
  std::string markerset_path;
  std::string multicast;
  std::string interface_ip = "0.0.0.0";
  int command_port = 0;
  bool unicast = false;
  std::string natnet_version;
  std::string record_dir;
  std::string restream;
  std::string vmc;          // udp://HOST:PORT
  std::string vmc_mapping;  // empty: the shipped face/arkit-mapping.json
  bool headless = false;
  std::string video;  // with --headless: MP4 or a folder of PNGs
  std::string video_size = "960x540";
  int video_fps = 30;
  double duration_s = 0.0;  // 0: until interrupted
  std::string stats_path;
  double delay_ms = 0.0;
  // mimic's own cameras instead of --natnet: the calibration file names them (by identity).
  std::string cameras;
  std::string camera_format;  // GREY, YUYV or MJPG; empty: the best the camera offers
  double camera_fps = 120.0;
  int exposure_us = -1;  // -1: the camera's own
  int gain = -1;
  double mask_seconds = 0.0;  // learn the reflection mask from this much empty scene first
  // The USB sync box that triggers the cameras at camera_fps: VID:PID[:SERIAL]; empty: none.
  std::string sync_box;
  // A recording of the cameras' images played in real time instead of the cameras themselves.
  std::string camera_replay;
  bool record_images = false;   // the cameras' images into the --record folder too
  int record_images_every = 1;  // of the sets, every Nth
  // The performer's voice, recorded beside the markers: an ALSA device or file:PATH; empty: none.
  std::string audio_in;
  unsigned audio_rate_hz = 48000;
};

// Runs the live appliance until `duration_s`, an interrupt, the window closing or `finished`
// returning true (checked once a frame). Returns the process exit code.
int RunLive(const LiveArgs& args, const std::function<bool()>& finished = {});

// Set by SIGINT / SIGTERM while RunLive (or live feedback) runs.
extern std::atomic<bool> g_interrupted;
// The handler that sets it.
void OnInterrupt(int signal);

}  // namespace mimic::app
