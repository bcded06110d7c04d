// A live session on disk. While it runs, two crash-safe journals in the session folder: every
// datagram exactly as it arrived, with its arrival time (`raw.journal`), and every labeled frame
// (`labeled.journal`). When the session ends, or after a crash through `mimic recover`, they are
// turned into `raw.c3d` and `labeled.c3d` (mm). The files follow the stream's frame numbers: the
// first frame number is the first received (modulo 65536), a number that never arrived is an
// all-invalid frame, late frames go in their place, duplicates are dropped, and a sender that
// restarts with lower numbers continues the file (an event marks where). With the performer's voice
// (`mimic live --audio-in`) a third journal, `audio.journal`, holds every captured period stamped on
// the same clock as the datagrams' arrival; it becomes `audio.wav` and `audio.json`, which places
// the audio against the first marker frame.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mimic/capture/journal.h"
#include "mimic/capture/natnet.h"
#include "mimic/capture/natnet_client.h"
#include "mimic/core/marker_frame.h"
#include "mimic/core/status.h"

namespace mimic::app {

namespace natnet = capture::natnet;

inline constexpr const char* kRawJournalName = "raw.journal";
inline constexpr const char* kLabeledJournalName = "labeled.journal";
inline constexpr const char* kRawC3dName = "raw.c3d";
inline constexpr const char* kLabeledC3dName = "labeled.c3d";
inline constexpr const char* kAudioJournalName = "audio.journal";
inline constexpr const char* kAudioWavName = "audio.wav";
inline constexpr const char* kAudioInfoName = "audio.json";

struct SessionRecorderOptions {
  capture::JournalOptions journal;
  natnet::Version natnet_version;  // what the stream is decoded as until a server info says
  bool version_forced = false;     // the user chose it: server infos do not change it
  std::string source;              // where the stream came from, for the record
  std::string audio_source;        // the audio input ("hw:1,0", "file:voice.wav"), for the record
  unsigned audio_rate_hz = 0;      // Hz; 0: no audio journal
};

// The journals of one session; owned by the recorder thread. Never overwrites a session.
class SessionRecorder {
 public:
  // `labels` are the labeled frames' markers (the template's); none: only the raw stream is kept.
  static Result<SessionRecorder> Create(const std::filesystem::path& dir,
                                        const std::vector<std::string>& labels,
                                        const SessionRecorderOptions& options);

  Status AppendDatagram(const capture::NatNetDatagram& datagram);
  // `stream_timestamp_s` is the frame's NatNet timestamp, from which the rate is estimated.
  Status AppendLabeled(const LabeledFrame& frame, double stream_timestamp_s);
  // One captured period: `start_ns` is its first sample's time on the steady clock, `lost_frames`
  // the samples lost just before it (silence takes their place in audio.wav) and `overruns` how
  // many periods or device overruns lost them.
  Status AppendAudio(int64_t start_ns, int64_t lost_frames, int64_t overruns, std::span<const float> samples);
  Status FlushIfDue();
  Status Close();

  bool has_labeled() const { return labeled_.has_value(); }
  bool has_audio() const { return audio_.has_value(); }
  int64_t datagrams() const { return raw_.records_appended(); }
  int64_t labeled_frames() const { return labeled_ ? labeled_->records_appended() : 0; }

 private:
  SessionRecorder(capture::JournalWriter raw,
                  std::optional<capture::JournalWriter> labeled,
                  std::optional<capture::JournalWriter> audio)
      : raw_(std::move(raw)), labeled_(std::move(labeled)), audio_(std::move(audio)) {}
  capture::JournalWriter raw_;
  std::optional<capture::JournalWriter> labeled_, audio_;
  std::vector<uint8_t> scratch_;
};

struct SessionC3dReport {
  double rate_hz = 0.0;
  int64_t datagrams = 0, decode_errors = 0;
  int64_t raw_frames = 0;  // in raw.c3d, missing ones included
  int64_t labeled_frames = 0;
  int64_t frames_received = 0, missing = 0, duplicates = 0, out_of_order = 0, restarts = 0;
  size_t raw_points = 0;              // the most markers any frame carried
  std::vector<std::string> warnings;  // torn journal tails, frames that could not be placed

  std::string ToText() const;
};

// Writes raw.c3d and labeled.c3d from the session folder's journals. A leftover `.partial` of an
// interrupted conversion is replaced (the journals are the record); a finished C3D is never
// overwritten. `progress` gets the share done, 0 to 1.
Result<SessionC3dReport> WriteSessionC3d(const std::filesystem::path& dir,
                                         const std::function<void(double)>& progress = {});

struct SessionAudioReport {
  std::string source;
  unsigned rate_hz = 0;
  int64_t samples = 0;         // in audio.wav, the silence in place of lost samples included
  int64_t filled_samples = 0;  // that silence
  int64_t overruns = 0;        // periods lost to device overruns or a recorder that fell behind
  int64_t start_ns = 0;        // steady clock: audio.wav's first sample was captured
  int64_t end_ns = 0;          // steady clock: just past the last sample
  // The first marker frame received (raw.c3d's first frame): its number and arrival time on the
  // same clock; absent when no frame arrived.
  std::optional<int64_t> first_marker_arrival_ns;
  int64_t first_marker_frame_number = 0;
  // start_ns minus the first marker frame's arrival, s: sample i was captured at
  // offset_s + i / rate_hz after raw.c3d's first frame arrived.
  std::optional<double> offset_s;
  double clock_rate_hz = 0.0;  // samples per second of the steady clock: the device's true rate
  std::vector<std::string> warnings;

  std::string ToText() const;
};

// Writes audio.wav (mono 32-bit float) and audio.json from the session folder's audio journal and
// the first frame of its raw journal. Like WriteSessionC3d: a leftover `.partial` is replaced, a
// finished audio.wav is never overwritten.
Result<SessionAudioReport> WriteSessionAudio(const std::filesystem::path& dir);

// The points of a frame as the recorder keeps them: the labeled-marker list (which carries the
// unlabeled point-cloud markers too), or the legacy unlabeled list for streams older than 2.3
// that lack it; mm.
void FramePoints(const natnet::FrameOfData& frame, const natnet::Version& version, MarkerFrame* out);

}  // namespace mimic::app
