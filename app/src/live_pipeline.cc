#include "mimic/app/live_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "audio_capture.h"
#include "mimic/app/frame_sequence.h"
#include "mimic/app/session_recording.h"
#include "mimic/capture/natnet_server.h"
#include "mimic/capture/replay_source.h"
#include "mimic/capture/vmc.h"
#include "mimic/core/spsc_ring.h"
#include "mimic/core/triple_buffer.h"
#include "mimic/retarget/blendshape_mapping.h"
#include "mimic/retarget/marker_set_fit.h"
#include "retarget_render.h"

namespace mimic::app {
namespace {

using capture::SteadyNowNs;

// The most points a frame is prepared for without allocating; larger frames still work.
constexpr size_t kPointsPrepared = 1024;
// Recorder slots hold a datagram this large without allocating: a NatNet 3 frame of 200 markers
// in both lists. Larger ones grow their slot once.
constexpr size_t kDatagramPrepared = 8192;
constexpr size_t kRecordSlots = 8192;  // 68 s at 120 Hz, 8 s at 1 kHz
// A frame that waited longer than this while newer ones queued behind it is skipped (and counted
// as dropped): when processing falls behind, the face stays near the newest frame instead of
// lagging by a whole queue, while short hiccups at high rates cost nothing.
constexpr int64_t kMaxQueueWaitNs = 25'000'000;
// How much history the delay line holds at most, in frames.
constexpr size_t kMaxDelayFrames = 4096;
// The audio recorder's queue, in seconds of periods: like the markers', it rides out a slow disk.
constexpr size_t kAudioRecordSeconds = 10;
// How long the audio thread waits for a period before it looks whether to stop.
constexpr int kAudioWaitMs = 50;

// A decoded frame on its way to processing.
struct StreamFrame {
  MarkerFrame points;
  double timestamp_s = 0.0;
};

// A labeled frame on its way to the recorder.
struct LabeledRecord {
  LabeledFrame frame;
  double timestamp_s = 0.0;
};

// A captured period on its way to the recorder.
struct AudioPeriod {
  std::vector<float> samples;  // period_frames long; the first `frames` hold audio
  size_t frames = 0;
  int64_t start_ns = 0;                   // steady clock, the first sample
  int64_t lost_frames = 0, overruns = 0;  // lost just before this period
};

// What a camera session's raw journal holds: NatNet 3.0 frames (labeled-marker list with residuals).
constexpr natnet::Version kCameraRecordVersion{3, 0, 0, 0};

// A triangulated frame as a NatNet server sends unlabeled points: point-cloud markers with their
// residual, stamped with the exposure (mid-exposure ticks, nanoseconds of the steady clock).
void CameraFrameToNatNet(const StreamFrame& in, natnet::FrameOfData* out) {
  out->frame_number = int32_t(in.points.frame_number);
  out->timestamp_s = in.timestamp_s;
  out->mid_exposure_ticks = uint64_t(in.points.capture_time_ns);
  out->data_received_ticks = out->transmit_ticks = uint64_t(in.points.arrival_time_ns);
  out->labeled_markers.resize(in.points.points.size());
  for (size_t i = 0; i < in.points.points.size(); ++i) {
    const MarkerPoint& p = in.points.points[i];
    natnet::LabeledMarker& m = out->labeled_markers[i];
    m.id = int32_t(i + 1);
    m.position_m = (p.position_mm * 1e-3).cast<float>();
    m.residual_m = float(p.residual_mm * 1e-3);
    m.flags = natnet::kPointCloudSolved | natnet::kUnlabeled;
  }
}

std::string Fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

}  // namespace

Status LiveOptions::Validate() const {
  if (!cameras) MIMIC_RETURN_IF_ERROR(natnet.Validate());
  if (marker_template && rig == nullptr)
    return InvalidArgument("live: a template needs the face rig to drive");
  if (!(delay_ms >= 0.0) || delay_ms > 10'000.0) return InvalidArgument("live: delay_ms must be 0 to 10000");
  if (process_queue_frames < 2) return InvalidArgument("live: process_queue_frames must be >= 2");
  if (open_audio && record_dir.empty())
    return InvalidArgument("live: the audio input is recorded beside the markers: give --record DIR");
  if (image_recording != nullptr && !cameras)
    return InvalidArgument("live: an image recording needs the cameras it records");
  MIMIC_RETURN_IF_ERROR(tracking.Validate());
  return retarget.Validate();
}

struct LivePipeline::Impl {
  LiveOptions options;
  std::unique_ptr<capture::NatNetClient> client;
  std::optional<retarget::MarkerSet> marker_set;
  std::optional<tracking::OnlineTracker> tracker;
  std::unique_ptr<retarget::Retargeter> retargeter;
  std::unique_ptr<capture::NatNetServer> restream;
  std::unique_ptr<retarget::ActivationSolver> solver;
  std::optional<retarget::BlendshapeMapping> mapping;
  std::unique_ptr<capture::VmcSender> vmc;
  std::string setup_text;

  std::unique_ptr<SpscRing<StreamFrame>> process_ring;
  std::unique_ptr<SpscRing<capture::NatNetDatagram>> raw_ring;
  std::unique_ptr<SpscRing<LabeledRecord>> labeled_ring;
  std::unique_ptr<TripleBuffer<ShownFrame>> shown;
  std::optional<SessionRecorder> recorder;
  std::unique_ptr<AudioCapture> audio;
  std::unique_ptr<SpscRing<AudioPeriod>> audio_ring;

  std::atomic<bool> stop{false};
  // Bumped with every frame queued for processing: the processing thread sleeps on it.
  std::atomic<uint32_t> process_wake{0};
  std::atomic<bool> receive_done{false}, process_done{false}, audio_done{true};
  std::atomic<bool> audio_ended{false};  // the input (a file) played out
  std::jthread receive_thread, process_thread, record_thread, audio_thread;
  bool started = false, stopped = false;

  LatencyHistogram tracked_latency, ready_latency, shown_latency, vmc_latency;
  std::atomic<double> fps{0.0}, packets_per_second{0.0};
  std::atomic<int64_t> started_ns{0};
  int64_t shown_frame_arrival_ns = 0;  // display thread

  mutable std::mutex text_mutex;  // guards what follows, written rarely
  std::string record_error, receive_error, recording_report;
  Status audio_failure;  // why the audio input is not being recorded
  // The client's state as the receive thread last published it (once a second and on news).
  std::string listening, last_sender = "none yet", bitstream;
  std::vector<std::string> diagnosis;  // when frames stopped coming, or cameras that are not streaming
  capture::CameraMarkerHealth camera_health;

  // The processing thread's reused buffers.
  retarget::StabilizedFrame stabilized;
  retarget::ActivationFrame activation;
  std::vector<float> blend_weights;
  retarget::DrivenFrame driven;
  std::vector<Eigen::Vector3d> capture_mm;
  std::vector<uint8_t> valid;
  std::vector<ShownFrame> delay_line;
  size_t delay_begin = 0, delay_count = 0;
  natnet::FrameOfData restream_frame;

  void Receive(LiveCounters* counters);
  void ReceiveCameras(LiveCounters* counters);
  // Counts the frame's place in the sequence; false for a frame the face must not go back to.
  bool Sequence(int64_t frame_number, FrameSequence* sequence, LiveCounters* counters);
  void QueueForProcessing(const StreamFrame& frame, LiveCounters* counters);
  void NoteReceiveError(const Status& error);
  // Counts a datagram and hands it to the recorder, when recording.
  void RecordDatagram(const capture::NatNetDatagram& datagram, LiveCounters* counters);
  // The counts at the start of the current second, for the rates the HUD shows.
  struct RateWindow {
    int64_t start_ns = 0, frames = 0, datagrams = 0;
  };
  // Once a second: the frame and packet rates, and the source's status republished.
  void UpdateRates(const LiveCounters& counters, int64_t now_ns, RateWindow* window);
  void PublishClientStatus(const LiveCounters& counters, int64_t now_ns);
  void PublishImageRecording(LiveCounters* counters) const;
  void Process(LiveCounters* counters);
  void Record(LiveCounters* counters);
  void CaptureAudio(LiveCounters* counters);
  void NoteAudioError(const Status& error, LiveCounters* counters);
  void FillShown(const tracking::OnlineFrame* tracked,
                 const StreamFrame& in,
                 int64_t tracked_ns,
                 ShownFrame* out);
  void Restream(const tracking::OnlineFrame& tracked, const StreamFrame& in);
  // The tracked frame's markers, template order, into capture_mm / valid, head removed.
  void Stabilize(const tracking::OnlineFrame& tracked);
  void SendVmc(const StreamFrame& in, LiveCounters* counters);
  void PublishDue(int64_t now_ns, bool all);
};

LivePipeline::LivePipeline() : impl_(std::make_unique<Impl>()) {}

LivePipeline::~LivePipeline() { (void)Stop(); }

Result<std::unique_ptr<LivePipeline>> LivePipeline::Create(LiveOptions options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<LivePipeline> pipeline(new LivePipeline());
  Impl& m = *pipeline->impl_;
  m.options = std::move(options);
  const LiveOptions& o = m.options;
  size_t labels = 0;
  if (o.marker_template) {
    labels = o.marker_template->size();
    if (o.marker_set) {
      m.marker_set = *o.marker_set;
    } else {
      auto fit = retarget::FitMarkerSet(o.rig->mesh(), *o.marker_template, {}, {});
      if (!fit.ok()) return fit.status();
      m.setup_text +=
          "marker set fitted from the template: " + std::to_string(fit->marker_set.markers.size()) +
          " markers, rms " + Fixed(fit->rms_mm, 2) + " mm to the skin\n";
      m.marker_set = std::move(fit->marker_set);
    }
    auto retargeter = retarget::Retargeter::Create(*o.rig, *m.marker_set, *o.marker_template, o.retarget);
    if (!retargeter.ok()) return retargeter.status();
    m.retargeter = std::move(retargeter.value());
    m.setup_text += m.retargeter->setup().ToText();
    m.tracker.emplace(*o.marker_template, o.tracking);
  }
  if (!o.vmc.empty()) {
    if (!m.retargeter) return InvalidArgument("live: VMC output needs a template (--template)");
    auto solver = retarget::ActivationSolver::Create(*m.retargeter, o.activation);
    if (!solver.ok()) return solver.status();
    m.solver = std::move(solver.value());
    auto mapping = retarget::BlendshapeMapping::Read(o.vmc_mapping, m.solver->parameters());
    if (!mapping.ok()) return mapping.status();
    m.mapping.emplace(std::move(mapping.value()));
    m.blend_weights.resize(m.mapping->names().size());
    auto vmc = capture::VmcSender::Create(o.vmc, m.mapping->names());
    if (!vmc.ok()) return vmc.status();
    m.vmc = std::move(vmc.value());
    m.setup_text += "VMC to " + m.vmc->destination() + ": " + std::to_string(m.mapping->names().size()) +
                    " blendshapes from " + std::to_string(m.solver->parameters().size()) +
                    " solved activations, and the head\n";
  }
  if (o.cameras) {
    m.listening = o.cameras->Describe();
    m.bitstream = "triangulated here, recorded as NatNet " + kCameraRecordVersion.ToString();
  } else {
    auto client = capture::NatNetClient::Open(o.natnet);
    if (!client.ok()) return client.status();
    m.client = std::move(client.value());
    m.listening = m.client->Describe();
    m.bitstream = m.client->version().ToString() + (m.client->version_confirmed() ? "" : " (assumed)");
  }
  if (o.restream) {
    capture::NatNetServerOptions restream_options;
    restream_options.destination = *o.restream;
    restream_options.serve_commands = false;
    restream_options.version = {3, 0, 0, 0};
    natnet::ModelDefinitions models;
    if (o.marker_template) {
      models.marker_sets.push_back({"mimic", o.marker_template->Labels()});
      natnet::RigidBodyDescription head;
      head.name = "head";
      head.id = 1;
      models.rigid_bodies.push_back(head);
    }
    auto server = capture::NatNetServer::Open(restream_options, std::move(models));
    if (!server.ok()) return server.status();
    m.restream = std::move(server.value());
  }

  StreamFrame stream_prototype;
  stream_prototype.points.points.resize(kPointsPrepared);
  m.process_ring = std::make_unique<SpscRing<StreamFrame>>(o.process_queue_frames, stream_prototype);
  if (!o.record_dir.empty()) {
    capture::NatNetDatagram datagram_prototype;
    datagram_prototype.bytes.resize(kDatagramPrepared);
    m.raw_ring = std::make_unique<SpscRing<capture::NatNetDatagram>>(kRecordSlots, datagram_prototype);
    SessionRecorderOptions recorder_options;
    recorder_options.natnet_version = m.client ? m.client->version() : kCameraRecordVersion;
    recorder_options.version_forced = m.client ? o.natnet.version.has_value() : true;
    recorder_options.source =
        m.client ? o.natnet.server.ToString() : "mimic cameras: " + o.cameras->Describe();
    if (o.open_audio) {
      auto audio = o.open_audio();
      if (audio.ok()) {
        m.audio = std::move(audio.value());
        recorder_options.audio_source = m.audio->name();
        recorder_options.audio_rate_hz = m.audio->rate_hz();
        m.setup_text += "audio: " + m.audio->name() + " at " + std::to_string(m.audio->rate_hz()) +
                        " Hz, periods of " + std::to_string(m.audio->period_frames()) + " frames\n";
      } else {
        m.NoteAudioError(audio.status(), &pipeline->counters_);
      }
    }
    auto recorder =
        SessionRecorder::Create(o.record_dir,
                                o.marker_template ? o.marker_template->Labels() : std::vector<std::string>{},
                                recorder_options);
    if (!recorder.ok()) return recorder.status();
    m.recorder.emplace(std::move(recorder.value()));
    if (m.audio) {
      AudioPeriod audio_prototype;
      audio_prototype.samples.resize(m.audio->period_frames());
      m.audio_ring = std::make_unique<SpscRing<AudioPeriod>>(
          kAudioRecordSeconds * m.audio->rate_hz() / m.audio->period_frames(), audio_prototype);
      pipeline->counters_.audio_rate_hz = m.audio->rate_hz();
    }
    if (labels > 0) {
      LabeledRecord labeled_prototype;
      labeled_prototype.frame.markers.resize(labels);
      m.labeled_ring = std::make_unique<SpscRing<LabeledRecord>>(kRecordSlots, labeled_prototype);
    }
  }

  ShownFrame shown_prototype;
  if (m.retargeter) {
    const size_t vertices = m.retargeter->mesh().rest_positions_mm.size();
    shown_prototype.positions_mm.resize(vertices);
    shown_prototype.virtual_markers_mm.resize(labels);
    shown_prototype.captured_mm.resize(labels);
    shown_prototype.marker_mesh_mm.reserve(3 * m.retargeter->setup().marker_mesh.triangles.size());
    m.capture_mm.resize(labels);
    m.valid.resize(labels);
  } else {
    shown_prototype.captured_mm.reserve(kPointsPrepared);
  }
  m.shown = std::make_unique<TripleBuffer<ShownFrame>>(shown_prototype);
  if (o.delay_ms > 0.0) {
    // Room for the delay at 1,000 frames a second.
    m.delay_line.assign(std::min(kMaxDelayFrames, size_t(o.delay_ms) + 16), shown_prototype);
  }
  return pipeline;
}

Status LivePipeline::Start() {
  Impl& m = *impl_;
  if (m.started) return FailedPrecondition("live: the pipeline runs already");
  m.started = true;
  m.started_ns = SteadyNowNs();
  counters_.recording = m.recorder.has_value();
  counters_.recording_images = m.options.image_recording != nullptr;
  if (m.recorder) m.record_thread = std::jthread([this] { impl_->Record(&counters_); });
  if (m.audio) {
    m.audio_done = false;
    m.audio_thread = std::jthread([this] { impl_->CaptureAudio(&counters_); });
  }
  m.process_thread = std::jthread([this] { impl_->Process(&counters_); });
  m.receive_thread = std::jthread([this] {
    if (impl_->options.cameras) {
      impl_->ReceiveCameras(&counters_);
    } else {
      impl_->Receive(&counters_);
    }
  });
  return Status::Ok();
}

void LivePipeline::Impl::Receive(LiveCounters* counters) {
  capture::NatNetDatagram datagram;
  datagram.bytes.reserve(65536);
  natnet::FrameOfData frame;
  StreamFrame decoded;
  decoded.points.points.reserve(kPointsPrepared);
  FrameSequence sequence;
  RateWindow rates{SteadyNowNs()};
  Status error;
  PublishClientStatus(*counters, rates.start_ns);
  while (!stop.load(std::memory_order_relaxed)) {
    auto got = client->Receive(&datagram, 50);
    const int64_t now = SteadyNowNs();
    UpdateRates(*counters, now, &rates);
    if (!got.ok()) {
      NoteReceiveError(got.status());
      continue;
    }
    if (!*got) continue;
    RecordDatagram(datagram, counters);
    const auto kind = client->Handle(datagram, &frame, &error);
    if (kind == capture::NatNetClient::Kind::kError) {
      counters->decode_errors.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    if (kind == capture::NatNetClient::Kind::kServerInfo) PublishClientStatus(*counters, now);
    if (kind != capture::NatNetClient::Kind::kFrame) continue;
    counters->frames.fetch_add(1, std::memory_order_relaxed);
    counters->last_frame_arrival_ns.store(datagram.arrival_ns, std::memory_order_relaxed);
    // The face moves forward in time only: a duplicate or a frame overtaken by a later one is
    // recorded (above) but not tracked.
    if (!Sequence(frame.frame_number, &sequence, counters)) continue;
    FramePoints(frame, client->version(), &decoded.points);
    decoded.points.arrival_time_ns = datagram.arrival_ns;
    decoded.points.capture_time_ns = int64_t(frame.timestamp_s * 1e9);
    decoded.timestamp_s = frame.timestamp_s;
    QueueForProcessing(decoded, counters);
  }
  receive_done = true;
  process_wake.fetch_add(1, std::memory_order_release);
  process_wake.notify_one();
}

void LivePipeline::Impl::NoteReceiveError(const Status& error) {
  {
    std::lock_guard lock(text_mutex);
    receive_error = error.ToString();
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the source is tried again
}

void LivePipeline::Impl::RecordDatagram(const capture::NatNetDatagram& datagram, LiveCounters* counters) {
  counters->datagrams.fetch_add(1, std::memory_order_relaxed);
  counters->bytes.fetch_add(int64_t(datagram.bytes.size()), std::memory_order_relaxed);
  if (!raw_ring) return;
  if (raw_ring->TryPush(datagram)) {
    counters->recorded_datagrams.fetch_add(1, std::memory_order_relaxed);
  } else {
    counters->record_dropped.fetch_add(1, std::memory_order_relaxed);
  }
}

void LivePipeline::Impl::UpdateRates(const LiveCounters& counters, int64_t now_ns, RateWindow* window) {
  if (now_ns - window->start_ns < 1'000'000'000) return;
  const int64_t frames_now = counters.frames.load(std::memory_order_relaxed);
  const int64_t datagrams_now = counters.datagrams.load(std::memory_order_relaxed);
  const double seconds = double(now_ns - window->start_ns) * 1e-9;
  fps.store(double(frames_now - window->frames) / seconds, std::memory_order_relaxed);
  packets_per_second.store(double(datagrams_now - window->datagrams) / seconds, std::memory_order_relaxed);
  *window = {now_ns, frames_now, datagrams_now};
  PublishClientStatus(counters, now_ns);
}

bool LivePipeline::Impl::Sequence(int64_t frame_number, FrameSequence* sequence, LiveCounters* counters) {
  const FrameSequence::Kind order = sequence->Classify(frame_number);
  const FrameSequenceCounts& c = sequence->counts();
  counters->duplicates.store(c.duplicates, std::memory_order_relaxed);
  counters->out_of_order.store(c.out_of_order, std::memory_order_relaxed);
  counters->missing.store(c.missing, std::memory_order_relaxed);
  counters->restarts.store(c.restarts, std::memory_order_relaxed);
  return order != FrameSequence::Kind::kDuplicate && order != FrameSequence::Kind::kOutOfOrder;
}

void LivePipeline::Impl::QueueForProcessing(const StreamFrame& frame, LiveCounters* counters) {
  counters->last_points.store(int64_t(frame.points.points.size()), std::memory_order_relaxed);
  if (process_ring->TryPush(frame)) {
    process_wake.fetch_add(1, std::memory_order_release);
    process_wake.notify_one();
  } else {
    counters->dropped.fetch_add(1, std::memory_order_relaxed);
  }
}

// The cameras' frames take the NatNet path's place: each set's points go to processing, and to the
// recorder as the NatNet 3.0 frame a network system would have sent, so the raw journal, its C3D
// and every replay tool treat a camera session like any other.
void LivePipeline::Impl::ReceiveCameras(LiveCounters* counters) {
  StreamFrame decoded;
  decoded.points.points.reserve(kPointsPrepared);
  natnet::FrameOfData frame;
  capture::NatNetDatagram datagram;
  datagram.bytes.reserve(kDatagramPrepared);
  FrameSequence sequence;
  RateWindow rates{SteadyNowNs()};
  int64_t first_exposure_ns = -1;
  PublishClientStatus(*counters, rates.start_ns);
  while (!stop.load(std::memory_order_relaxed)) {
    auto got = options.cameras->Next(&decoded.points, 50);
    const int64_t now = SteadyNowNs();
    UpdateRates(*counters, now, &rates);
    if (rates.start_ns == now) PublishImageRecording(counters);  // a new second began
    if (!got.ok()) {
      NoteReceiveError(got.status());
      continue;
    }
    if (!*got) continue;
    counters->frames.fetch_add(1, std::memory_order_relaxed);
    counters->last_frame_arrival_ns.store(decoded.points.arrival_time_ns, std::memory_order_relaxed);
    if (first_exposure_ns < 0) first_exposure_ns = decoded.points.capture_time_ns;
    decoded.timestamp_s = double(decoded.points.capture_time_ns - first_exposure_ns) * 1e-9;
    if (raw_ring) {
      CameraFrameToNatNet(decoded, &frame);
      datagram.arrival_ns = decoded.points.arrival_time_ns;
      if (natnet::EncodeFrameOfData(frame, kCameraRecordVersion, &datagram.bytes).ok()) {
        RecordDatagram(datagram, counters);
      } else {
        counters->decode_errors.fetch_add(1, std::memory_order_relaxed);
      }
    }
    if (!Sequence(decoded.points.frame_number, &sequence, counters)) continue;
    QueueForProcessing(decoded, counters);
  }
  receive_done = true;
  process_wake.fetch_add(1, std::memory_order_release);
  process_wake.notify_one();
}

void LivePipeline::Impl::PublishClientStatus(const LiveCounters& counters, int64_t now_ns) {
  const int64_t last = counters.last_frame_arrival_ns.load(std::memory_order_relaxed);
  const double silent_s = double(now_ns - (last != 0 ? last : started_ns.load())) * 1e-9;
  std::vector<std::string> lines;
  if (options.cameras) {
    const capture::CameraMarkerHealth health = options.cameras->Health();
    const std::vector<capture::CameraInfo>& infos = options.cameras->cameras();
    for (size_t c = 0; c < health.source.cameras.size() && c < infos.size(); ++c) {
      if (!health.source.cameras[c].problem.empty())
        lines.push_back("camera " + infos[c].id + ": " + health.source.cameras[c].problem);
    }
    std::lock_guard lock(text_mutex);
    camera_health = health;
    diagnosis = std::move(lines);
    return;
  }
  if (silent_s > 2.0) lines = client->Diagnose(silent_s);
  std::lock_guard lock(text_mutex);
  listening = client->Describe();
  if (client->last_sender()) last_sender = capture::AddressToString(*client->last_sender());
  bitstream = client->version().ToString() + (client->version_confirmed() ? "" : " (assumed)");
  diagnosis = std::move(lines);
}

void LivePipeline::Impl::PublishImageRecording(LiveCounters* counters) const {
  if (options.image_recording == nullptr) return;
  const capture::CameraRecordingHealth health = options.image_recording->RecordingHealth();
  counters->images_recorded.store(health.sets_recorded, std::memory_order_relaxed);
  counters->images_left_out.store(health.sets_left_out, std::memory_order_relaxed);
  counters->images_failed.store(!health.error.empty(), std::memory_order_relaxed);
}

void LivePipeline::Impl::FillShown(const tracking::OnlineFrame* tracked,
                                   const StreamFrame& in,
                                   int64_t tracked_ns,
                                   ShownFrame* out) {
  out->frame_number = in.points.frame_number;
  out->arrival_ns = in.points.arrival_time_ns;
  out->tracked_ns = tracked_ns;
  out->points = int(in.points.points.size());
  if (tracked == nullptr) {
    out->captured_mm.clear();
    for (const MarkerPoint& p : in.points.points) out->captured_mm.push_back(p.position_mm.cast<float>());
    out->ready_ns = SteadyNowNs();
    return;
  }
  out->labeled = int(std::count(valid.begin(), valid.end(), uint8_t{1}));
  out->acquired = tracked->acquired;
  out->head_valid = tracked->head_valid;
  retargeter->Drive(stabilized, &driven);
  out->positions_mm = driven.state.positions_mm;
  out->virtual_markers_mm = driven.virtual_markers_mm;
  out->muscle_positions_mm = driven.state.muscle_positions_mm;
  CapturedToModel(*retargeter, driven, capture_mm, valid, &out->captured_mm);
  out->marker_mesh_mm.clear();
  for (const auto& t : retargeter->setup().marker_mesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      const Eigen::Vector3f& a = out->captured_mm[t[e]];
      const Eigen::Vector3f& b = out->captured_mm[t[(e + 1) % 3]];
      // Each shared edge once: from its lower index.
      if (t[e] < t[(e + 1) % 3] && a.allFinite() && b.allFinite()) out->marker_mesh_mm.push_back({a, b});
    }
  }
  out->filled = driven.filled_markers;
  out->held = driven.held;
  out->ready_ns = SteadyNowNs();
}

void LivePipeline::Impl::Stabilize(const tracking::OnlineFrame& tracked) {
  for (size_t i = 0; i < capture_mm.size(); ++i) {
    const MarkerPoint& p = tracked.labeled.markers[i];
    valid[i] = p.valid && p.position_mm.allFinite();
    capture_mm[i] = valid[i] ? p.position_mm : Eigen::Vector3d::Zero();
  }
  retargeter->Stabilize(capture_mm, valid, &stabilized);
}

void LivePipeline::Impl::SendVmc(const StreamFrame& in, LiveCounters* counters) {
  solver->Solve(stabilized, &activation);
  mapping->Evaluate(activation.values, blend_weights);
  const tracking::RigidTransform head = retargeter->ModelHead(stabilized.head);
  vmc->Send(in.timestamp_s, blend_weights, capture::VmcHeadPose{head.rotation, head.translation});
  vmc_latency.Add(SteadyNowNs() - in.points.arrival_time_ns);
  counters->vmc_frames.store(int64_t(vmc->frames_sent()), std::memory_order_relaxed);
  counters->vmc_failures.store(int64_t(vmc->send_failures()), std::memory_order_relaxed);
}

void LivePipeline::Impl::Restream(const tracking::OnlineFrame& tracked, const StreamFrame& in) {
  natnet::FrameOfData& f = restream_frame;
  f.frame_number = int32_t(in.points.frame_number);
  f.timestamp_s = in.timestamp_s;
  f.labeled_markers.clear();
  for (size_t i = 0; i < tracked.labeled.markers.size(); ++i) {
    const MarkerPoint& p = tracked.labeled.markers[i];
    if (!p.valid || !p.position_mm.allFinite()) continue;
    natnet::LabeledMarker m;
    m.id = int32_t((1u << 16) | uint32_t(i + 1));  // model 1 (the face), member = template row + 1
    m.position_m = (p.position_mm * 1e-3).cast<float>();
    m.residual_m = float(std::max(p.residual_mm, 0.0) * 1e-3);
    m.flags = natnet::kHasModel | (p.residual_mm == 0.0 ? natnet::kModelSolved : natnet::kPointCloudSolved);
    f.labeled_markers.push_back(m);
  }
  f.rigid_bodies.resize(1);
  natnet::RigidBody& head = f.rigid_bodies[0];
  head.id = 1;
  head.tracked = tracked.head_valid;
  head.position_m = (tracked.head.translation * 1e-3).cast<float>();
  const Eigen::Quaterniond& q = tracked.head.rotation;
  head.orientation_xyzw = Eigen::Vector4f(float(q.x()), float(q.y()), float(q.z()), float(q.w()));
  const uint64_t now = uint64_t(SteadyNowNs());
  f.mid_exposure_ticks = f.data_received_ticks = uint64_t(in.points.arrival_time_ns);
  f.transmit_ticks = now;
  (void)restream->Send(&f);  // counted by the server; the face goes on
}

void LivePipeline::Impl::PublishDue(int64_t now_ns, bool all) {
  const int64_t delay_ns = int64_t(options.delay_ms * 1e6);
  while (delay_count > 0) {
    ShownFrame& oldest = delay_line[delay_begin];
    if (!all && oldest.arrival_ns + delay_ns > now_ns) break;
    std::swap(shown->back(), oldest);
    shown->Publish();
    delay_begin = (delay_begin + 1) % delay_line.size();
    --delay_count;
  }
}

void LivePipeline::Impl::Process(LiveCounters* counters) {
  StreamFrame in;
  in.points.points.reserve(kPointsPrepared);
  LabeledRecord record;
  if (options.marker_template) record.frame.markers.resize(options.marker_template->size());
  while (true) {
    const uint32_t wake = process_wake.load(std::memory_order_acquire);
    if (!process_ring->TryPop(&in)) {
      if (receive_done.load() && process_ring->size() == 0) break;
      if (delay_line.empty()) {
        // Woken by the next frame at once, without polling.
        process_wake.wait(wake, std::memory_order_acquire);
      } else {
        PublishDue(SteadyNowNs(), false);
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      }
      continue;
    }
    // Behind: skip towards the newest frames; tracking bridges the skipped ones like short gaps.
    while (SteadyNowNs() - in.points.arrival_time_ns > kMaxQueueWaitNs && process_ring->TryPop(&in)) {
      counters->dropped.fetch_add(1, std::memory_order_relaxed);
    }
    const tracking::OnlineFrame* tracked = nullptr;
    int64_t tracked_ns = 0;
    if (tracker) {
      tracked = &tracker->Process(in.points);
      tracked_ns = SteadyNowNs();
      tracked_latency.Add(tracked_ns - in.points.arrival_time_ns);
      counters->acquired.store(tracked->acquired, std::memory_order_relaxed);
      counters->acquisitions.store(tracker->stats().acquisitions, std::memory_order_relaxed);
      if (labeled_ring) {
        record.frame.frame_number = in.points.frame_number;
        record.frame.capture_time_ns = in.points.capture_time_ns;
        record.frame.arrival_time_ns = in.points.arrival_time_ns;
        std::copy(
            tracked->labeled.markers.begin(), tracked->labeled.markers.end(), record.frame.markers.begin());
        record.timestamp_s = in.timestamp_s;
        if (labeled_ring->TryPush(record)) {
          counters->recorded_frames.fetch_add(1, std::memory_order_relaxed);
        } else {
          counters->record_dropped.fetch_add(1, std::memory_order_relaxed);
        }
      }
      if (restream) Restream(*tracked, in);
      // Engines get the frame before the face is skinned for the screen.
      if (retargeter) Stabilize(*tracked);
      if (vmc) SendVmc(in, counters);
    }
    // The face goes straight to the display's back buffer, or into the delay line.
    if (!delay_line.empty() && delay_count == delay_line.size())
      PublishDue(0, true);  // full: show the oldest now
    ShownFrame& slot =
        delay_line.empty() ? shown->back() : delay_line[(delay_begin + delay_count) % delay_line.size()];
    FillShown(tracked, in, tracked_ns, &slot);
    ready_latency.Add(slot.ready_ns - in.points.arrival_time_ns);
    counters->last_labeled.store(slot.labeled, std::memory_order_relaxed);
    if (delay_line.empty()) {
      shown->Publish();
    } else {
      ++delay_count;
      PublishDue(SteadyNowNs(), false);
    }
    counters->processed.fetch_add(1, std::memory_order_relaxed);
  }
  if (!delay_line.empty()) PublishDue(0, true);
  process_done = true;
}

void LivePipeline::Impl::Record(LiveCounters* counters) {
  capture::NatNetDatagram datagram;
  datagram.bytes.reserve(65536);
  LabeledRecord labeled;
  if (options.marker_template) labeled.frame.markers.resize(options.marker_template->size());
  AudioPeriod audio_period;
  if (audio) audio_period.samples.resize(audio->period_frames());
  bool failed = false;
  auto check = [&](Status status) {
    if (status.ok() || failed) return;
    // Loudly, once; the face goes on, and the queues keep draining so nothing upstream waits.
    failed = true;
    counters->recording_failed = true;
    counters->recording = false;
    std::fprintf(stderr, "mimic live: RECORDING STOPPED: %s\n", status.ToString().c_str());
    std::lock_guard lock(text_mutex);
    record_error = status.ToString();
  };
  while (true) {
    bool any = false;
    while (raw_ring->TryPop(&datagram)) {
      any = true;
      if (!failed) check(recorder->AppendDatagram(datagram));
    }
    while (labeled_ring && labeled_ring->TryPop(&labeled)) {
      any = true;
      if (!failed) check(recorder->AppendLabeled(labeled.frame, labeled.timestamp_s));
    }
    while (audio_ring && audio_ring->TryPop(&audio_period)) {
      any = true;
      if (!failed) {
        check(recorder->AppendAudio(audio_period.start_ns,
                                    audio_period.lost_frames,
                                    audio_period.overruns,
                                    std::span(audio_period.samples).first(audio_period.frames)));
      }
    }
    if (!failed) check(recorder->FlushIfDue());
    if (!any) {
      if (receive_done.load() && process_done.load() && audio_done.load() && raw_ring->size() == 0 &&
          (!labeled_ring || labeled_ring->size() == 0) && (!audio_ring || audio_ring->size() == 0)) {
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  if (!failed) check(recorder->Close());
}

void LivePipeline::Impl::NoteAudioError(const Status& error, LiveCounters* counters) {
  counters->audio_failed = true;
  // Loudly, as a recording that stops: the markers go on being recorded.
  std::fprintf(stderr, "mimic live: AUDIO NOT RECORDED: %s\n", error.ToString().c_str());
  std::lock_guard lock(text_mutex);
  audio_failure = error;
}

// Periods from the input to the recorder. A period the recorder's queue has no room for is lost;
// it is counted as an overrun and, like the samples a device overrun costs (measured by the stamps),
// stands as silence in audio.wav, so the audio after it stays in place against the markers.
void LivePipeline::Impl::CaptureAudio(LiveCounters* counters) {
  const double rate = audio->rate_hz();
  AudioPeriod period;
  period.samples.resize(audio->period_frames());
  int64_t device_overruns = 0, overruns = 0, expected_ns = 0;
  bool first = true;
  while (!stop.load(std::memory_order_relaxed)) {
    int64_t start_ns = 0;
    auto got = audio->Read(period.samples, &start_ns, kAudioWaitMs);
    if (!got.ok()) {
      NoteAudioError(got.status(), counters);
      break;
    }
    if (*got == 0) {
      if (!audio->finished()) continue;
      audio_ended = true;
      break;
    }
    if (audio->overruns() > device_overruns) {
      period.overruns += audio->overruns() - device_overruns;
      overruns += audio->overruns() - device_overruns;
      device_overruns = audio->overruns();
      if (!first)
        period.lost_frames +=
            std::max<int64_t>(0, std::llround(double(start_ns - expected_ns) * 1e-9 * rate));
    }
    first = false;
    period.frames = *got;
    period.start_ns = start_ns;
    expected_ns = start_ns + int64_t(double(*got) * 1e9 / rate);
    if (audio_ring->TryPush(period)) {
      counters->audio_samples.fetch_add(int64_t(*got), std::memory_order_relaxed);
      period.lost_frames = period.overruns = 0;
    } else {
      period.lost_frames += int64_t(*got);
      period.overruns += 1;
      overruns += 1;
    }
    counters->audio_overruns.store(overruns, std::memory_order_relaxed);
  }
  audio_done = true;
}

Status LivePipeline::Stop() {
  Impl& m = *impl_;
  if (!m.started || m.stopped) return Status::Ok();
  m.stopped = true;
  m.stop = true;
  if (m.receive_thread.joinable()) m.receive_thread.join();
  if (m.process_thread.joinable()) m.process_thread.join();
  if (m.audio_thread.joinable()) m.audio_thread.join();
  if (m.record_thread.joinable()) m.record_thread.join();
  Status images;
  if (m.options.image_recording != nullptr) {
    images = m.options.image_recording->Close();
    m.PublishImageRecording(&counters_);
    counters_.recording_images = false;
  }
  if (!m.recorder) return images;
  counters_.recording = false;
  {
    std::lock_guard lock(m.text_mutex);
    if (!m.record_error.empty()) return DataLoss("recording stopped during the session: " + m.record_error);
  }
  auto report = WriteSessionC3d(m.options.record_dir);
  if (!report.ok()) return report.status();
  std::string text = report->ToText();
  if (m.recorder->has_audio()) {
    auto audio_report = WriteSessionAudio(m.options.record_dir);
    if (!audio_report.ok()) return audio_report.status();
    text += "\n" + audio_report->ToText();
  }
  if (m.options.image_recording != nullptr) {
    const capture::CameraRecordingHealth health = m.options.image_recording->RecordingHealth();
    text += "\nimages: " + std::to_string(health.sets_recorded) + " sets in " +
            m.options.image_recording->path().string() + " (" + Fixed(double(health.bytes) * 1e-6, 1) +
            " MB), " + std::to_string(health.sets_left_out) + " left out";
  }
  std::lock_guard lock(m.text_mutex);
  m.recording_report = std::move(text);
  if (!images.ok()) {
    return Status(images.code(),
                  "the markers are recorded, the cameras' images not all: " + images.message());
  }
  // The markers are on disk; the session still failed to record what was asked of it.
  if (!m.audio_failure.ok()) {
    return Status(m.audio_failure.code(),
                  "the markers are recorded, the audio is not: " + m.audio_failure.message());
  }
  return Status::Ok();
}

bool LivePipeline::UpdateShown() { return impl_->shown->Update(); }
const ShownFrame& LivePipeline::shown() const { return impl_->shown->front(); }

void LivePipeline::MarkShown(int64_t shown_ns) {
  const ShownFrame& frame = impl_->shown->front();
  if (frame.arrival_ns == 0 || frame.arrival_ns == impl_->shown_frame_arrival_ns) return;
  impl_->shown_frame_arrival_ns = frame.arrival_ns;
  impl_->shown_latency.Add(shown_ns - frame.arrival_ns - int64_t(impl_->options.delay_ms * 1e6));
  counters_.shown.fetch_add(1, std::memory_order_relaxed);
}

LatencySummary LivePipeline::Latencies() const {
  return {Summarize(impl_->tracked_latency),
          Summarize(impl_->ready_latency),
          Summarize(impl_->shown_latency),
          Summarize(impl_->vmc_latency)};
}

int64_t LivePipeline::frames_late() const { return impl_->shown->replaced(); }
double LivePipeline::frames_per_second() const { return impl_->fps.load(std::memory_order_relaxed); }
const retarget::Retargeter* LivePipeline::retargeter() const { return impl_->retargeter.get(); }
const face::FaceMesh* LivePipeline::mesh() const {
  return impl_->retargeter ? &impl_->retargeter->mesh() : nullptr;
}
std::string LivePipeline::setup_text() const { return impl_->setup_text; }
std::string LivePipeline::recording_text() const {
  std::lock_guard lock(impl_->text_mutex);
  return impl_->recording_report;
}

std::vector<std::string> LivePipeline::Problems() const {
  const Impl& m = *impl_;
  std::vector<std::string> problems;
  {
    std::lock_guard lock(m.text_mutex);
    // One problem: the headline, then what to check, a line each.
    if (!m.diagnosis.empty()) {
      std::string text = m.diagnosis[0];
      for (size_t i = 1; i < m.diagnosis.size(); ++i) text += "\n" + m.diagnosis[i];
      problems.push_back(std::move(text));
    }
    if (!m.receive_error.empty()) problems.push_back("receiving: " + m.receive_error);
    if (counters_.recording_failed.load()) problems.push_back("RECORDING STOPPED: " + m.record_error);
    if (!m.audio_failure.ok()) problems.push_back("AUDIO NOT RECORDED: " + m.audio_failure.ToString());
  }
  if (counters_.audio_overruns.load() > 0) {
    problems.push_back("audio: " + std::to_string(counters_.audio_overruns.load()) +
                       " periods lost to overruns (silence stands in their place)");
  }
  if (m.options.image_recording != nullptr) {
    const capture::CameraRecordingHealth images = m.options.image_recording->RecordingHealth();
    if (!images.error.empty()) problems.push_back("IMAGES NOT RECORDED: " + images.error);
    if (images.sets_left_out > 0) {
      problems.push_back("the disk fell behind the cameras: " + std::to_string(images.sets_left_out) +
                         " sets are not in the image recording");
    }
  }
  if (counters_.record_dropped.load() > 0) {
    problems.push_back("the recorder fell behind: " + std::to_string(counters_.record_dropped.load()) +
                       " datagrams or frames are not in the record");
  }
  if (m.tracker && counters_.frames.load() > 0 && !counters_.acquired.load()) {
    problems.push_back("tracking lost: looking for the template's markers (" +
                       std::to_string(counters_.last_points.load()) + " points in the last frame)");
  }
  return problems;
}

std::vector<std::pair<std::string, std::string>> LivePipeline::HealthLines() const {
  const Impl& m = *impl_;
  const LiveCounters& c = counters_;
  const LatencySummary latency = Latencies();
  std::vector<std::pair<std::string, std::string>> lines;
  if (m.options.cameras) {
    std::lock_guard lock(m.text_mutex);
    lines.emplace_back("source", m.listening);
    const capture::CameraMarkerHealth& h = m.camera_health;
    const std::vector<capture::CameraInfo>& infos = m.options.cameras->cameras();
    for (size_t i = 0; i < h.source.cameras.size() && i < infos.size(); ++i) {
      const capture::CameraSourceHealth::Camera& camera = h.source.cameras[i];
      lines.emplace_back("camera " + infos[i].id,
                         (camera.streaming ? "" : "NOT STREAMING, ") + std::to_string(camera.frames) +
                             " frames, " + std::to_string(camera.dropped) + " dropped, " +
                             std::to_string(camera.reconnects) + " reconnects, " +
                             std::to_string(i < h.blobs.size() ? h.blobs[i] : 0) + " blobs");
    }
    lines.emplace_back("triangulation",
                       std::to_string(h.triangulation.points) + " points (" +
                           std::to_string(h.triangulation.new_points) + " new), " +
                           Fixed(h.triangulation.mean_residual_px, 2) + " px mean residual, " +
                           std::to_string(h.triangulation.rejected_pairs) + " ghost pairs rejected, " +
                           Fixed(h.process_ms, 2) + " ms per set, " +
                           std::to_string(h.source.incomplete_sets) + " incomplete sets");
  } else {
    lines.emplace_back("source", m.options.natnet.server.ToString());
    std::lock_guard lock(m.text_mutex);
    lines.emplace_back("listening", m.listening);
    lines.emplace_back("last sender", m.last_sender);
    lines.emplace_back("bitstream", m.bitstream);
  }
  lines.emplace_back("rate",
                     Fixed(frames_per_second(), 1) + " frames/s, " +
                         Fixed(m.packets_per_second.load(std::memory_order_relaxed), 1) + " packets/s");
  lines.emplace_back(
      "datagrams",
      std::to_string(c.datagrams.load()) + " (" + std::to_string(c.decode_errors.load()) + " undecodable)");
  lines.emplace_back("markers",
                     std::to_string(c.last_points.load()) + " seen, " +
                         std::to_string(c.last_labeled.load()) + " labeled" +
                         (m.tracker ? (c.acquired.load() ? "" : " (searching)") : ""));
  lines.emplace_back("frames",
                     std::to_string(c.frames.load()) + " received, " + std::to_string(c.missing.load()) +
                         " never came, " + std::to_string(c.dropped.load()) + " dropped, " +
                         std::to_string(c.out_of_order.load()) + " out of order, " +
                         std::to_string(c.duplicates.load()) + " duplicates");
  lines.emplace_back("latency",
                     "ready p50 " + Fixed(latency.ready.p50_ms, 2) + " / p99 " +
                         Fixed(latency.ready.p99_ms, 2) + " ms, shown p99 " + Fixed(latency.shown.p99_ms, 1) +
                         " ms");
  std::string recording = "off";
  if (m.recorder) {
    recording = c.recording_failed.load() ? "FAILED" : (c.recording.load() ? "recording " : "stopped ");
    recording += "to " + m.options.record_dir.string() + ": " + std::to_string(c.recorded_datagrams.load()) +
                 " datagrams";
  }
  lines.emplace_back("recording", recording);
  if (m.options.image_recording != nullptr) {
    const capture::CameraRecordingHealth images = m.options.image_recording->RecordingHealth();
    lines.emplace_back("images",
                       images.error.empty() ? "to " + m.options.image_recording->path().string() + ": " +
                                                  std::to_string(images.sets_recorded) + " sets, " +
                                                  Fixed(double(images.bytes) * 1e-6, 1) + " MB, " +
                                                  std::to_string(images.sets_left_out) + " left out"
                                            : "FAILED: " + images.error);
  }
  if (m.options.open_audio) {
    std::string audio;
    {
      std::lock_guard lock(m.text_mutex);
      if (!m.audio_failure.ok()) audio = "FAILED: " + m.audio_failure.ToString();
    }
    if (audio.empty()) {
      audio = m.audio->name() + ": " + Fixed(double(c.audio_samples.load()) / double(m.audio->rate_hz()), 1) +
              " s at " + std::to_string(m.audio->rate_hz()) + " Hz, " +
              std::to_string(c.audio_overruns.load()) + " overruns" +
              (m.audio_ended.load() ? ", ended (the file played out)" : "");
    }
    lines.emplace_back("audio", audio);
  }
  if (m.vmc) {
    lines.emplace_back("VMC",
                       "to " + m.vmc->destination() + ": " + std::to_string(c.vmc_frames.load()) +
                           " frames, " + std::to_string(c.vmc_failures.load()) + " refused; p99 " +
                           Fixed(latency.vmc.p99_ms, 2) + " ms from arrival");
  }
  return lines;
}

std::string LivePipeline::ToJson() const {
  const LiveCounters& c = counters_;
  const LatencySummary latency = Latencies();
  auto stage = [](const StageLatency& s) {
    return nlohmann::json{{"count", s.count},
                          {"p50_ms", s.p50_ms},
                          {"p90_ms", s.p90_ms},
                          {"p99_ms", s.p99_ms},
                          {"max_ms", s.max_ms}};
  };
  nlohmann::json j = {
      {"source",
       impl_->options.cameras ? impl_->options.cameras->Describe() : impl_->options.natnet.server.ToString()},
      {"bitstream",
       [&] {
         std::lock_guard lock(impl_->text_mutex);
         return impl_->bitstream;
       }()},
      {"packets", c.datagrams.load()},
      {"bytes", c.bytes.load()},
      {"frames", c.frames.load()},
      {"decode_errors", c.decode_errors.load()},
      {"dropped", c.dropped.load()},
      {"late", frames_late()},
      {"out_of_order", c.out_of_order.load()},
      {"duplicates", c.duplicates.load()},
      {"missing", c.missing.load()},
      {"restarts", c.restarts.load()},
      {"processed", c.processed.load()},
      {"shown", c.shown.load()},
      {"acquisitions", c.acquisitions.load()},
      {"recorded_datagrams", c.recorded_datagrams.load()},
      {"recorded_frames", c.recorded_frames.load()},
      {"record_dropped", c.record_dropped.load()},
      {"recording_failed", c.recording_failed.load()},
      {"latency_ms",
       {{"receive_to_tracked", stage(latency.tracked)},
        {"receive_to_retargeted", stage(latency.ready)},
        {"receive_to_shown", stage(latency.shown)},
        {"receive_to_vmc", stage(latency.vmc)}}},
      {"vmc_frames", c.vmc_frames.load()},
      {"vmc_failures", c.vmc_failures.load()},
      {"audio_samples", c.audio_samples.load()},
      {"audio_overruns", c.audio_overruns.load()},
      {"audio_failed", c.audio_failed.load()},
      {"images_recorded", c.images_recorded.load()},
      {"images_left_out", c.images_left_out.load()},
      {"images_failed", c.images_failed.load()},
  };
  return j.dump(2);
}

}  // namespace mimic::app
