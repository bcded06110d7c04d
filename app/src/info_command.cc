// `mimic info TAKE.c3d [--json]`: what a take holds and how complete it is; or what a recording of
// the cameras' images (`mimic live --record-images`) holds.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.h"
#include "mimic/capture/c3d_reader.h"
#include "mimic/capture/camera_recording.h"

namespace mimic::app {
namespace {

using nlohmann::json;

std::string Writer(const capture::C3dParameters& params) {
  std::string out;
  for (const char* field : {"COMPANY", "SOFTWARE", "VERSION_LABEL"}) {
    const auto* p = params.Find("MANUFACTURER", field);
    if (p == nullptr || p->Strings().empty() || p->Strings()[0].empty()) continue;
    if (!out.empty()) out += ' ';
    out += p->Strings()[0];
  }
  return out;
}

std::string Fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

void PrintText(const json& s) {
  std::cout << "file       " << s["file"].get<std::string>() << " (" << s["file_size_bytes"].get<uint64_t>()
            << " bytes)\n";
  std::cout << "writer     "
            << (s["writer"].get<std::string>().empty() ? "not recorded" : s["writer"].get<std::string>())
            << "\n";
  std::cout << "format     " << s["processor"].get<std::string>() << ", " << s["storage"].get<std::string>()
            << " storage, POINT:SCALE " << s["point_scale"].get<double>() << "\n";
  std::cout << "rate       " << s["point_rate_hz"].get<double>() << " Hz\n";
  std::cout << "frames     " << s["frames"].get<int64_t>() << " (numbers "
            << s["first_frame_number"].get<int64_t>() << ".."
            << s["first_frame_number"].get<int64_t>() + s["frames"].get<int64_t>() - 1 << ", "
            << Fixed(s["duration_s"].get<double>(), 2) << " s)";
  if (s["frames_declared"] != s["frames"])
    std::cout << ", " << s["frames_declared"].get<int64_t>() << " declared";
  std::cout << "\n";
  std::cout << "points     " << s["points"].get<int>() << " (" << s["point_units"].get<std::string>() << "), "
            << Fixed(s["valid_percent"].get<double>(), 1) << " % of samples present\n";
  const json& a = s["analog"];
  if (a["channels"].get<int>() == 0) {
    std::cout << "analog     none\n";
  } else {
    std::cout << "analog     " << a["channels"].get<int>() << " channels at " << a["rate_hz"].get<double>()
              << " Hz (" << a["samples_per_frame"].get<int>() << " per frame)\n";
  }
  std::cout << "events     " << s["events"].size() << "\n";
  for (const json& e : s["events"]) {
    std::cout << "           " << Fixed(e["time_s"].get<double>(), 3) << " s  "
              << e["label"].get<std::string>();
    if (!e["context"].get<std::string>().empty()) std::cout << " (" << e["context"].get<std::string>() << ")";
    std::cout << "\n";
  }
  std::cout << "markers    label                       present   gaps  missing  longest gap\n";
  for (const json& m : s["markers"]) {
    char line[160];
    std::snprintf(line,
                  sizeof line,
                  "           %-26s %6.1f %%  %5lld  %7lld  %7lld frames\n",
                  m["label"].get<std::string>().c_str(),
                  m["present_percent"].get<double>(),
                  static_cast<long long>(m["gaps"].get<int64_t>()),
                  static_cast<long long>(m["missing_frames"].get<int64_t>()),
                  static_cast<long long>(m["longest_gap_frames"].get<int64_t>()));
    std::cout << line;
  }
  for (const json& w : s["warnings"]) std::cout << "warning    " << w.get<std::string>() << "\n";
}

json SummarizeTake(const capture::C3dTake& take) {
  const capture::C3dFileInfo& in = take.info;
  const Session& session = take.session;
  json s;
  s["file"] = in.source;
  s["file_size_bytes"] = in.file_size;
  s["writer"] = Writer(in.parameters);
  s["processor"] = capture::C3dProcessorName(in.processor);
  s["storage"] = in.storage == capture::C3dStorage::kFloat ? "float" : "integer";
  s["point_scale"] = in.point_scale;
  s["point_rate_hz"] = session.point_rate_hz;
  s["frames"] = session.frame_count();
  s["frames_declared"] = in.declared_frames;
  s["first_frame_number"] = session.first_frame_number;
  s["duration_s"] = session.point_rate_hz > 0 ? double(session.frame_count()) / session.point_rate_hz : 0.0;
  s["points"] = int(session.marker_count());
  s["point_units"] = in.point_units.empty() ? "mm (assumed)" : in.point_units;
  const auto gaps = SummarizeGaps(session);
  int64_t valid = 0;
  json markers = json::array();
  for (size_t i = 0; i < gaps.size(); ++i) {
    valid += gaps[i].valid_frames;
    markers.push_back(
        {{"label", session.labels[i]},
         {"present_percent",
          session.frame_count() > 0 ? 100.0 * double(gaps[i].valid_frames) / double(session.frame_count())
                                    : 0.0},
         {"gaps", gaps[i].gap_count},
         {"missing_frames", gaps[i].missing_frames},
         {"longest_gap_frames", gaps[i].longest_gap}});
  }
  const double samples = double(session.frame_count()) * double(session.marker_count());
  s["valid_percent"] = samples > 0 ? 100.0 * double(valid) / samples : 0.0;
  s["markers"] = std::move(markers);
  json channels = json::array();
  for (const auto& c : session.analog.channels) channels.push_back({{"label", c.label}, {"unit", c.unit}});
  s["analog"] = {{"channels", int(session.analog.channels.size())},
                 {"rate_hz", session.analog.rate_hz},
                 {"samples_per_frame", session.analog.samples_per_frame},
                 {"labels", std::move(channels)}};
  json events = json::array();
  for (const auto& e : session.events) {
    events.push_back({{"label", e.label}, {"context", e.context}, {"time_s", e.time_s}});
  }
  s["events"] = std::move(events);
  s["warnings"] = in.warnings;
  return s;
}

bool IsJournal(const std::string& path) {
  char magic[8] = {};
  std::ifstream file(path, std::ios::binary);
  return file.read(magic, sizeof magic) && std::memcmp(magic, "MIMICJNL", sizeof magic) == 0;
}

// Plays the whole recording as fast as it reads: cameras, sets, duration and damage.
Result<json> SummarizeCameraRecording(const std::string& path) {
  auto replay = capture::RecordedCameraSource::Open(path);
  if (!replay.ok()) return replay.status();
  capture::CameraFrameSet set;
  int64_t sets = 0, first_number = 0, last_number = 0, first_ns = 0, last_ns = 0;
  while (true) {
    auto more = (*replay)->Next(&set, 0);
    if (!more.ok()) return more.status();
    if (!*more) break;
    if (sets++ == 0) {
      first_number = set.number;
      first_ns = set.exposure_ns;
    }
    last_number = set.number;
    last_ns = set.exposure_ns;
  }
  const capture::CameraSourceHealth health = (*replay)->Health();
  json cameras = json::array();
  for (size_t c = 0; c < (*replay)->cameras().size(); ++c) {
    const capture::CameraInfo& info = (*replay)->cameras()[c];
    cameras.push_back({{"id", info.id},
                       {"label", info.label},
                       {"width", info.width},
                       {"height", info.height},
                       {"frames_per_second", info.frames_per_second},
                       {"pixel_format", info.pixel_format},
                       {"images", health.cameras[c].frames}});
  }
  json s;
  s["file"] = path;
  s["file_size_bytes"] = std::filesystem::file_size(path);
  s["kind"] = capture::kCameraJournalKind;
  s["every_n"] = (*replay)->every_n();
  s["cameras"] = std::move(cameras);
  s["sets"] = sets;
  s["first_set_number"] = first_number;
  s["last_set_number"] = last_number;
  // By the numbers: sets left out while recording (the disk fell behind) or lost to damage. In
  // doubles, as numbers in a damaged file can be anything.
  const double expected =
      sets > 0 ? std::floor((double(last_number) - double(first_number)) / (*replay)->every_n()) + 1.0 : 0.0;
  s["sets_missing"] = int64_t(std::clamp(expected - double(sets), 0.0, 1e18));
  s["duration_s"] = (double(last_ns) - double(first_ns)) * 1e-9;
  s["warnings"] = (*replay)->warnings();
  return s;
}

void PrintCameraRecording(const json& s) {
  std::cout << "file       " << s["file"].get<std::string>() << " (" << s["file_size_bytes"].get<uint64_t>()
            << " bytes)\n";
  const int every_n = s["every_n"].get<int>();
  std::cout << "recording  the cameras' images of "
            << (every_n == 1 ? std::string("every set") : "1 set in " + std::to_string(every_n)) << "\n";
  std::cout << "cameras    " << s["cameras"].size() << "\n";
  for (const json& c : s["cameras"]) {
    std::cout << "           " << c["id"].get<std::string>() << "  " << c["width"].get<int>() << "x"
              << c["height"].get<int>() << " " << c["pixel_format"].get<std::string>() << " "
              << Fixed(c["frames_per_second"].get<double>(), 0) << " Hz, " << c["images"].get<int64_t>()
              << " images  (" << c["label"].get<std::string>() << ")\n";
  }
  std::cout << "sets       " << s["sets"].get<int64_t>() << " (numbers "
            << s["first_set_number"].get<int64_t>() << ".." << s["last_set_number"].get<int64_t>() << ", "
            << Fixed(s["duration_s"].get<double>(), 2) << " s), " << s["sets_missing"].get<int64_t>()
            << " missing\n";
  for (const json& w : s["warnings"]) std::cout << "warning    " << w.get<std::string>() << "\n";
}

}  // namespace

void AddInfoCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("info",
                                 "Summarise a C3D take (writer, format, rate, frames, labels, gaps, "
                                 "analog, events) or a recording of the cameras' images");
  static std::string path;
  static bool as_json = false;
  cmd->add_option("take", path, "C3D file, or cameras.journal (mimic live --record-images)")->required();
  cmd->add_flag("--json", as_json, "Print the summary as JSON");
  cmd->callback([exit_code] {
    // Device labels need not be UTF-8, nor need a C3D's: replace what is not rather than fail.
    const auto print = [](const json& summary, void (*as_text)(const json&)) {
      if (as_json) {
        std::cout << summary.dump(2, ' ', false, json::error_handler_t::replace) << "\n";
      } else {
        as_text(summary);
      }
    };
    if (IsJournal(path)) {
      auto summary = SummarizeCameraRecording(path);
      if (!summary.ok()) {
        std::cerr << "mimic info: " << summary.status().ToString() << "\n";
        *exit_code = 1;
        return;
      }
      print(*summary, PrintCameraRecording);
      return;
    }
    auto take = capture::ReadC3d(path);
    if (!take.ok()) {
      std::cerr << "mimic info: " << take.status().ToString() << "\n";
      *exit_code = 1;
      return;
    }
    print(SummarizeTake(*take), PrintText);
  });
}

}  // namespace mimic::app
