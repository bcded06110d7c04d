// `mimic info TAKE.c3d [--json]`: what a take holds and how complete it is.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.h"
#include "mimic/capture/c3d_reader.h"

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

}  // namespace

void AddInfoCommand(CLI::App& cli, int* exit_code) {
  auto* cmd = cli.add_subcommand("info",
                                 "Summarise a C3D take: writer, format, rate, frames, labels, gaps, "
                                 "analog, events");
  static std::string path;
  static bool as_json = false;
  cmd->add_option("take", path, "C3D file")->required();
  cmd->add_flag("--json", as_json, "Print the summary as JSON");
  cmd->callback([exit_code] {
    auto take = capture::ReadC3d(path);
    if (!take.ok()) {
      std::cerr << "mimic info: " << take.status().ToString() << "\n";
      *exit_code = 1;
      return;
    }
    if (as_json) {
      // Labels from other systems need not be UTF-8: replace what is not rather than fail.
      std::cout << SummarizeTake(*take).dump(2, ' ', false, json::error_handler_t::replace) << "\n";
    } else {
      PrintText(SummarizeTake(*take));
    }
  });
}

}  // namespace mimic::app
