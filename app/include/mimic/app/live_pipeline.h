// The live appliance's pipeline: a receive thread (NatNet datagrams in, decoded, sequence
// checked; or mimic's own cameras' images in, blobs triangulated into the same unlabeled points),
// a processing thread (tracking, retargeting, the skin ready to draw) and a recorder
// thread (the session's journals), joined by bounded single-producer queues. Towards the screen
// the newest face wins through a triple buffer (a stale face is replaced and counted, never
// queued); towards the recorder nothing is dropped while its 10 s queue has room, and the recorder
// never holds up the face. The caller's thread shows the faces (window, video or nothing). With an
// audio input an audio thread captures the performer's voice into the recording beside the markers,
// stamped on the clock the datagrams' arrival is stamped with.
#pragma once

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mimic/app/latency_histogram.h"
#include "mimic/capture/camera_markers.h"
#include "mimic/capture/camera_recording.h"
#include "mimic/capture/natnet_client.h"
#include "mimic/capture/udp.h"
#include "mimic/core/status.h"
#include "mimic/face/rig.h"
#include "mimic/retarget/activation_solver.h"
#include "mimic/retarget/marker_set.h"
#include "mimic/retarget/retargeter.h"
#include "mimic/tracking/marker_template.h"
#include "mimic/tracking/online_tracker.h"

namespace mimic::app {

class AudioCapture;

struct LiveOptions {
  capture::NatNetClientOptions natnet;
  // mimic's own cameras instead of a NatNet server (shared: options are copied). The recording
  // then holds the triangulated points as NatNet 3.0 frames, so it replays like a network session.
  std::shared_ptr<capture::CameraMarkerSource> cameras;
  // The recorder of the cameras' images inside `cameras` (which owns it), if any: shown in the
  // health, closed by Stop, which returns its error.
  capture::RecordingCameraSource* image_recording = nullptr;
  // The actor's neutral markers with roles; without one the pipeline receives, records raw and
  // shows the points.
  std::optional<tracking::MarkerTemplate> marker_template;
  // Which skin point each marker is; without one it is fitted from the template at start.
  std::optional<retarget::MarkerSet> marker_set;
  const face::FaceRig* rig = nullptr;  // the model the face is driven on; needed with a template
  std::filesystem::path record_dir;    // empty: no recording
  // Opens the performer's audio input (OpenAudioCapture), recorded beside the markers; needs
  // record_dir. Called by Create: when it fails, the markers are recorded without audio and the
  // failure is shown until the end, where Stop returns it.
  std::function<Result<std::unique_ptr<AudioCapture>>()> open_audio;
  std::optional<capture::UdpEndpoint> restream;  // labeled markers and the head, as NatNet 3.0
  // VMC out ("udp://HOST:PORT"; empty: none): activations solved from the markers every frame,
  // mapped to ARKit and VRM blendshapes by `vmc_mapping`, and the head. Needs a template.
  std::string vmc;
  std::filesystem::path vmc_mapping;
  retarget::ActivationSolveOptions activation;
  double delay_ms = 0.0;             // the face is shown this much later (delayed feedback)
  size_t process_queue_frames = 64;  // receive -> processing
  tracking::OnlineOptions tracking;
  retarget::RetargetOptions retarget;

  Status Validate() const;
};

// What the screen gets each frame; sizes stay fixed, so the triple buffer never allocates.
struct ShownFrame {
  int64_t frame_number = 0;
  int64_t arrival_ns = 0, tracked_ns = 0, ready_ns = 0;  // steady clock
  // The driven head (FaceMesh order, model frame, head motion removed); empty without a template.
  // Normals are the display's to compute, for the faces it shows.
  std::vector<Eigen::Vector3f> positions_mm;
  std::vector<std::vector<Eigen::Vector3f>> muscle_positions_mm;  // per rig muscle
  std::vector<Eigen::Vector3f> virtual_markers_mm;                // on the driven skin, model frame
  std::vector<Eigen::Vector3f> captured_mm;  // labeled markers, model frame; or the raw points
  std::vector<std::array<Eigen::Vector3f, 2>> marker_mesh_mm;  // the marker mesh over the captured markers
  int points = 0, labeled = 0, filled = 0;
  bool acquired = false, head_valid = false, held = false;
};

// Counters read by any thread while the pipeline runs (relaxed atomics).
struct LiveCounters {
  std::atomic<int64_t> datagrams{0}, bytes{0}, frames{0}, decode_errors{0};
  std::atomic<int64_t> duplicates{0}, out_of_order{0}, missing{0}, restarts{0};
  std::atomic<int64_t> dropped{0};  // never processed: the processing queue was full
  std::atomic<int64_t> processed{0};
  std::atomic<int64_t> shown{0};
  std::atomic<int64_t> recorded_datagrams{0}, recorded_frames{0};
  std::atomic<int64_t> record_dropped{0};  // the recorder's queue overflowed: lost from the record
  std::atomic<int64_t> last_points{0}, last_labeled{0};
  std::atomic<int64_t> last_frame_arrival_ns{0};
  std::atomic<int64_t> acquisitions{0};
  std::atomic<int64_t> vmc_frames{0}, vmc_failures{0};  // VMC frames sent, and those the kernel refused
  std::atomic<int64_t> audio_rate_hz{0};                // 0: no audio input
  std::atomic<int64_t> audio_samples{0};                // captured and queued for the recorder
  // Audio periods lost: the device overran, or the recorder's queue was full.
  std::atomic<int64_t> audio_overruns{0};
  std::atomic<bool> audio_failed{false};  // the input could not be opened or stopped delivering
  std::atomic<bool> acquired{false};
  std::atomic<bool> recording{false}, recording_failed{false};
  // The cameras' images (LiveOptions::image_recording): sets durable, and those the queue to the
  // disk had no room for; republished about once a second.
  std::atomic<int64_t> images_recorded{0}, images_left_out{0};
  std::atomic<bool> recording_images{false}, images_failed{false};
};

class LivePipeline {
 public:
  // Sets up tracking and retargeting (fitting a marker set if none was given) and opens the
  // socket; the threads start with Start().
  static Result<std::unique_ptr<LivePipeline>> Create(LiveOptions options);
  ~LivePipeline();  // stops

  Status Start();
  // Stops the threads, closes the journals and writes the session's C3D files. Idempotent.
  Status Stop();

  // The caller's (display) thread: true when a newer face is in front().
  bool UpdateShown();
  const ShownFrame& shown() const;
  // The caller reports when it put front() on screen, for the shown latency.
  void MarkShown(int64_t shown_ns);

  const LiveCounters& counters() const { return counters_; }
  // Latency percentiles so far (thread-safe snapshot).
  LatencySummary Latencies() const;
  // Stream health for the HUD and the log: source, rate, markers, drops, latency, recording, and
  // when nothing arrives, what was tried and what to check.
  std::vector<std::pair<std::string, std::string>> HealthLines() const;
  std::vector<std::string> Problems() const;
  double frames_per_second() const;  // over the last second
  int64_t frames_late() const;       // processed faces replaced by newer ones before shown
  std::string ToJson() const;        // the --stats file
  const retarget::Retargeter* retargeter() const;
  const face::FaceMesh* mesh() const;
  std::string setup_text() const;
  std::string recording_text() const;  // the C3D conversion's report after Stop()

 private:
  LivePipeline();
  struct Impl;
  std::unique_ptr<Impl> impl_;
  LiveCounters counters_;
};

}  // namespace mimic::app
