// `mimic poses extract CLEAN.c3d --template T.csv --segments S.TextGrid|EVENTS --out POSES.json`: a
// captured actor's own poses (visemes, FACS poses, head motions) from the marked segments of a
// cleaned take, as a pose library that `mimic speak --poses` lays over the shipped one.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <iostream>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>

#include "commands.h"
#include "mimic/core/json_text.h"
#include "mimic/core/text_file.h"
#include "mimic/face/pose_library.h"
#include "mimic/retarget/activation_solver.h"
#include "mimic/retarget/retarget_take.h"
#include "mimic/speech/textgrid.h"
#include "take_inputs.h"

namespace mimic::app {
namespace {

constexpr std::string_view kEventSegments = "EVENTS";

// A marked span of the take, in the take's time: 0 s at its first frame.
struct Segment {
  std::string name;
  double start_s = 0.0, end_s = 0.0;
};

std::string Trimmed(std::string_view text) {
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!text.empty() && blank(text.front())) text.remove_prefix(1);
  while (!text.empty() && blank(text.back())) text.remove_suffix(1);
  return std::string(text);
}

std::string Seconds(double t_s) {
  std::ostringstream out;
  out.precision(3);
  out << std::fixed << t_s << " s";
  return out.str();
}

std::string SegmentText(const Segment& segment) {
  return "'" + segment.name + "' (" + Seconds(segment.start_s) + " to " + Seconds(segment.end_s) + ")";
}

// `label` ends in " `word`", compared without case; the rest of the label goes to `rest`.
bool EndsWithWord(std::string_view label, std::string_view word, std::string* rest) {
  if (label.size() <= word.size() + 1 || label[label.size() - word.size() - 1] != ' ') return false;
  const std::string_view tail = label.substr(label.size() - word.size());
  for (size_t i = 0; i < word.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(tail[i])) != word[i]) return false;
  }
  *rest = Trimmed(label.substr(0, label.size() - word.size() - 1));
  return true;
}

// Every non-empty interval of the tier (the first interval tier when `tier_name` is empty).
Result<std::vector<Segment>> TextGridSegments(const std::string& path, const std::string& tier_name) {
  auto grid = speech::ReadTextGrid(path);
  if (!grid.ok()) return grid.status();
  const speech::TextGridTier* tier = nullptr;
  if (tier_name.empty()) {
    for (const auto& t : grid->tiers) {
      if (t.kind == speech::TextGridTier::Kind::kInterval) {
        tier = &t;
        break;
      }
    }
    if (tier == nullptr) return InvalidArgument(path + ": no interval tier to take segments from");
  } else {
    tier = grid->FindTier(tier_name);
    if (tier == nullptr) {
      std::string names;
      for (const auto& t : grid->tiers) names += (names.empty() ? "" : ", ") + ("'" + t.name + "'");
      return InvalidArgument(path + ": no tier '" + tier_name + "'; its tiers: " + names);
    }
    if (tier->kind != speech::TextGridTier::Kind::kInterval) {
      return InvalidArgument(path + ": tier '" + tier_name + "' is a point tier; segments need intervals");
    }
  }
  std::vector<Segment> segments;
  for (const auto& interval : tier->intervals) {
    std::string label = Trimmed(interval.text);
    if (!label.empty()) segments.push_back({std::move(label), interval.xmin, interval.xmax});
  }
  if (segments.empty()) return InvalidArgument(path + ": tier '" + tier->name + "' has no labelled interval");
  return segments;
}

// Where the audio a TextGrid segments started, in seconds from the recording's first marker frame:
// a number, or the recording's audio.json (its offset_s, negative when the audio started first).
Result<double> AudioOffset(const std::string& value) {
  double number = 0.0;
  const auto [end, error] = std::from_chars(value.data(), value.data() + value.size(), number);
  if (error == std::errc() && end == value.data() + value.size() && std::isfinite(number)) return number;
  auto text = ReadTextFile(value);
  if (!text.ok())
    return InvalidArgument("--audio-offset " + value + ": neither seconds nor a readable audio.json");
  auto json = ParseJsonText(*text, value);
  if (!json.ok()) return json.status();
  if (!json->is_object() || !json->contains("offset_s") || !(*json)["offset_s"].is_number() ||
      !std::isfinite((*json)["offset_s"].get<double>())) {
    return InvalidArgument(value + ".offset_s: missing or not a finite number");
  }
  return (*json)["offset_s"].get<double>();
}

// The take's C3D events in time order: an event labelled X starts segment X, which ends at the next
// event or at the end of the take. "X start" starts X as well; "X end" (or an unlabelled event)
// ends the open segment and starts none, so start/end pairs and plain markers both work.
Result<std::vector<Segment>> EventSegments(const Session& take, double rate_hz, const std::string& source) {
  if (take.events.empty()) {
    return InvalidArgument(source + ": the take has no events (--segments " + std::string(kEventSegments) +
                           " reads the C3D's EVENT group)");
  }
  for (const Event& event : take.events) {
    if (!std::isfinite(event.time_s))
      return InvalidArgument(source + ": event '" + event.label + "' has no finite time (EVENT:TIMES)");
  }
  std::vector<Event> events = take.events;
  std::stable_sort(
      events.begin(), events.end(), [](const Event& a, const Event& b) { return a.time_s < b.time_s; });
  // C3D event times count from frame number 1; the take's time from its first frame.
  const double offset_s = double(take.first_frame_number - 1) / rate_hz;
  const double take_end_s = double(take.frame_count()) / rate_hz;
  std::vector<Segment> segments;
  std::optional<Segment> open;
  for (const Event& event : events) {
    const std::string label = Trimmed(event.label);
    const double t_s = event.time_s - offset_s;
    std::string name;
    const bool ends_only = label.empty() || EndsWithWord(label, "end", &name);
    const std::string what =
        (label.empty() ? "an unlabelled event" : "event '" + label + "'") + " at " + Seconds(t_s);
    if (ends_only && !open) return InvalidArgument(source + ": " + what + " ends no segment");
    if (ends_only && !name.empty() && name != open->name) {
      return InvalidArgument(source + ": " + what + " ends segment '" + open->name + "'");
    }
    if (open) {
      open->end_s = t_s;
      segments.push_back(std::move(*open));
      open.reset();
    }
    if (ends_only) continue;
    if (!EndsWithWord(label, "start", &name)) name = label;
    open = Segment{std::move(name), t_s, take_end_s};
  }
  if (open) segments.push_back(std::move(*open));
  return segments;
}

// What the pass over the take keeps of one segment: its apex (the solved frame whose driving
// markers are furthest from the neutral) and its largest head excursion from its first frame.
struct SegmentApex {
  int64_t first_frame = 0, end_frame = 0;  // the frames whose time lies in [start, end)
  int64_t frame = -1;
  double displacement_rms_mm = -1.0;
  face::RigPose pose;
  float fit_rms_mm = 0.0f;
  std::optional<tracking::RigidTransform> start_head;  // model frame
  double head_angle_deg = -1.0;
  tracking::RigidTransform head_motion;  // from the segment's first frame, in the face's frame there
};

// RMS over the observed driving markers of their displacement from the neutral.
double DisplacementRms(const retarget::StabilizedFrame& frame, const std::vector<size_t>& driving) {
  double sum_mm2 = 0.0;
  size_t seen = 0;
  for (size_t i : driving) {
    if (!frame.observed[i]) continue;
    sum_mm2 += double(frame.displacement_mm[i].squaredNorm());
    ++seen;
  }
  return seen > 0 ? std::sqrt(sum_mm2 / double(seen)) : 0.0;
}

void AddExtractCommand(CLI::App& poses, int* exit_code) {
  auto* cmd = poses.add_subcommand(
      "extract",
      "Solve the poses of a cleaned take's marked segments (visemes, FACS poses, head motions) into "
      "POSES.json. Each segment's pose is its apex: the frame whose driving markers are furthest from "
      "the neutral, solved as `mimic solve` solves it. Segments come from a TextGrid's interval tier "
      "(every labelled interval, its times those of the recorded audio: --audio-offset places them on the "
      "take) or, with --segments EVENTS, from "
      "the C3D's events: an event X starts segment X, which ends at the next event or the take's "
      "end; 'X start' / 'X end' pairs bound a segment explicitly.");
  static TakeArgs take_args;
  static std::string segments_path, tier_name, emotion = "neutral", out_path, audio_offset;
  AddTakeOptions(cmd, &take_args);
  cmd->add_option("--segments",
                  segments_path,
                  "S.TextGrid of the take's recorded audio, or EVENTS for the take's own C3D events")
      ->required();
  cmd->add_option("--tier", tier_name, "The TextGrid's interval tier; default: its first interval tier");
  cmd->add_option("--audio-offset",
                  audio_offset,
                  "SECONDS or the recording's audio.json: where the TextGrid's audio started from the first "
                  "marker frame (mimic live --audio-in records it); default 0");
  std::vector<std::string> emotions = {"neutral"};
  emotions.insert(emotions.end(), face::kEmotions.begin(), face::kEmotions.end());
  cmd->add_option("--emotion", emotion, "The emotion the poses are filed under")
      ->capture_default_str()
      ->check(CLI::IsMember(std::move(emotions)));
  cmd->add_option("--out", out_path, "POSES.json for mimic speak --poses")->required();
  cmd->callback([exit_code] {
    const auto fail = FailureReporter("mimic poses extract", exit_code);
    const bool from_events = segments_path == kEventSegments;
    if (from_events && (!tier_name.empty() || !audio_offset.empty()))
      return fail(InvalidArgument(
          "--tier and --audio-offset are for a TextGrid; the segments are the take's events"));
    auto inputs = LoadTakeInputs("mimic poses extract", take_args);
    if (!inputs.ok()) return fail(inputs.status());
    Session& take = inputs->take.session;
    if (take.frame_count() == 0) return fail(InvalidArgument(take_args.take + ": the take has no frames"));
    const double rate = take.point_rate_hz > 0.0 ? take.point_rate_hz : 120.0;
    auto segments_or =
        from_events ? EventSegments(take, rate, take_args.take) : TextGridSegments(segments_path, tier_name);
    if (!segments_or.ok()) return fail(segments_or.status());
    if (!from_events) {
      // Audio time to take time: the audio's start on the recording's clock, less the frames a
      // trimmed take no longer begins with.
      double offset_s = 0.0;
      if (!audio_offset.empty()) {
        auto read = AudioOffset(audio_offset);
        if (!read.ok()) return fail(read.status());
        offset_s = *read;
      }
      offset_s -= double(take.first_frame_number - 1) / rate;
      for (Segment& segment : *segments_or) segment.start_s += offset_s, segment.end_s += offset_s;
    }
    const std::vector<Segment>& segments = *segments_or;
    const std::string& segments_source = from_events ? take_args.take : segments_path;

    // Half a frame of slack: a boundary rounded to the audio's or the events' precision.
    const double take_end_s = double(take.frame_count()) / rate, slack_s = 0.5 / rate;
    std::vector<SegmentApex> apexes(segments.size());
    int64_t frames_needed = 0;
    for (size_t k = 0; k < segments.size(); ++k) {
      const Segment& segment = segments[k];
      if (!(segment.start_s >= -slack_s && segment.start_s < take_end_s &&
            segment.end_s <= take_end_s + slack_s)) {
        return fail(InvalidArgument(segments_source + ": segment " + SegmentText(segment) +
                                    " lies outside the take's 0 s to " + Seconds(take_end_s)));
      }
      const auto frame_at = [&](double t_s) {
        return std::clamp<int64_t>(int64_t(std::ceil(t_s * rate - 1e-6)), 0, take.frame_count());
      };
      apexes[k].first_frame = frame_at(segment.start_s);
      apexes[k].end_frame = frame_at(segment.end_s);
      frames_needed = std::max(frames_needed, apexes[k].end_frame);
    }
    // The solve runs in time order from the first frame, as `mimic solve` does (each frame
    // warm-starts from and is pulled towards the previous), so a pose is that command's frame; the
    // frames after the last segment are not needed.
    take.ResizeFrames(frames_needed);

    auto created = retarget::Retargeter::Create(
        *inputs->face.rig, inputs->marker_set, inputs->marker_template, retarget::RetargetOptions{});
    if (!created.ok()) return fail(created.status());
    retarget::Retargeter& retargeter = **created;
    auto solver_or = retarget::ActivationSolver::Create(retargeter, retarget::ActivationSolveOptions{});
    if (!solver_or.ok()) return fail(solver_or.status());
    retarget::ActivationSolver& solver = **solver_or;
    std::vector<size_t> driving;
    const auto& template_markers = retargeter.marker_template().markers;
    for (const std::string& label : retargeter.setup().driving) {
      for (size_t i = 0; i < template_markers.size(); ++i) {
        if (template_markers[i].label == label) driving.push_back(i);
      }
    }

    retarget::StabilizedFrame stabilized;
    retarget::ActivationFrame solved;
    size_t segments_done = 0;
    auto solve = [&](int64_t f,
                     std::span<const Eigen::Vector3d> captured,
                     std::span<const uint8_t> valid,
                     const retarget::DrivenFrame&) -> Status {
      retargeter.Stabilize(captured, valid, &stabilized);
      solver.Solve(stabilized, &solved);
      const double displacement_rms_mm = DisplacementRms(stabilized, driving);
      for (size_t k = 0; k < segments.size(); ++k) {
        SegmentApex& apex = apexes[k];
        if (f < apex.first_frame || f >= apex.end_frame) continue;
        if (!stabilized.head_held) {
          const tracking::RigidTransform head = retargeter.ModelHead(stabilized.head);
          if (!apex.start_head) apex.start_head = head;
          const double angle_deg = tracking::RotationAngleDeg(apex.start_head->rotation, head.rotation);
          if (angle_deg > apex.head_angle_deg) {
            apex.head_angle_deg = angle_deg;
            apex.head_motion = apex.start_head->Inverse() * head;
          }
        }
        if (!solved.held && displacement_rms_mm > apex.displacement_rms_mm) {
          apex.frame = f;
          apex.displacement_rms_mm = displacement_rms_mm;
          apex.pose = solved.pose;
          apex.fit_rms_mm = float(solved.rms_mm);
        }
        if (f + 1 == apex.end_frame) {
          std::cerr << "mimic poses extract: segment " << ++segments_done << " / " << segments.size() << " "
                    << SegmentText(segments[k]) << " solved\n";
        }
      }
      return Status::Ok();
    };
    auto counts = retarget::RetargetTake(take, retargeter, solve);
    if (!counts.ok())
      return fail(Status(counts.status().code(), take_args.take + ": " + counts.status().message()));

    // One pose per name and emotion: of segments sharing a label, the one that moves furthest.
    face::PoseLibrary library;
    std::map<std::string, size_t> pose_of_name;
    std::vector<double> pose_displacement_mm;
    for (size_t k = 0; k < segments.size(); ++k) {
      const SegmentApex& apex = apexes[k];
      if (apex.frame < 0) {
        std::cerr << "mimic poses extract: warning: segment " << SegmentText(segments[k])
                  << (apex.first_frame == apex.end_frame ? " holds no frame"
                                                         : " has no frame with enough markers")
                  << "; skipped\n";
        continue;
      }
      face::FacePose pose = face::FacePoseFromRigPose(retargeter.rig(), apex.pose);
      pose.name = segments[k].name;
      pose.emotion = emotion;
      pose.start_s = segments[k].start_s;
      pose.end_s = segments[k].end_s;
      pose.frame = int(apex.frame);
      pose.fit_rms_mm = apex.fit_rms_mm;
      if (apex.start_head) {
        const Eigen::AngleAxisd rotation(apex.head_motion.rotation);
        pose.head =
            face::HeadMotion{(rotation.axis() * rotation.angle() * 180.0 / std::numbers::pi).cast<float>(),
                             apex.head_motion.translation.cast<float>()};
      }
      std::cout << SegmentText(segments[k]) << ": frame " << apex.frame << " ("
                << Seconds(double(apex.frame) / rate) << "), markers " << apex.displacement_rms_mm
                << " mm rms from the neutral, fit " << apex.fit_rms_mm << " mm rms, "
                << pose.contraction.size() + pose.bulge.size() << " activations, head turned "
                << std::max(0.0, apex.head_angle_deg) << " deg\n";
      const auto [it, added] = pose_of_name.emplace(pose.name, library.poses.size());
      if (added) {
        library.poses.push_back(std::move(pose));
        pose_displacement_mm.push_back(apex.displacement_rms_mm);
      } else {
        if (apex.displacement_rms_mm > pose_displacement_mm[it->second]) {
          library.poses[it->second] = std::move(pose);
          pose_displacement_mm[it->second] = apex.displacement_rms_mm;
        }
        std::cout << "  '" << segments[k].name << "' again: the pose is frame "
                  << library.poses[it->second].frame << ", the one that moves further\n";
      }
    }
    if (library.poses.empty())
      return fail(InvalidArgument(segments_source + ": no segment has a frame to solve"));
    if (Status s = face::WritePoseLibrary(out_path, library); !s.ok()) return fail(s);
    std::cout << "wrote " << library.poses.size() << " poses (" << emotion << ") from " << segments.size()
              << " segments to " << out_path << "\n";
  });
}

}  // namespace

void AddPosesCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("poses", "Build pose libraries (POSES.json) from captures");
  cmd->require_subcommand(1);
  AddExtractCommand(*cmd, exit_code);
}

}  // namespace mimic::app
