#include "mimic/face/rig_fit.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

namespace mimic::face {
namespace {

// Ordered, so a tuned rig file keeps the order its author wrote it in.
using json = nlohmann::ordered_json;

struct Knob {
  json::json_pointer where;
  double step, low, high;
};

void AddMuscleKnobs(const json& muscle, const std::string& at, std::vector<Knob>* knobs) {
  auto add = [&](const std::string& path, double step, double low, double high) {
    knobs->push_back({json::json_pointer(at + path), step, low, high});
  };
  add("/influence_mm", 4.0, 3.0, 60.0);
  add("/offset_mm", 1.0, 0.0, 12.0);
  if (!muscle.contains("contraction")) return;
  const json& c = muscle["contraction"];
  if (c.value("type", "") == "linear") {
    add("/contraction/pull_mm", 2.0, 0.5, 40.0);
    for (int k = 0; k < 3; ++k) add("/contraction/origin_mm/" + std::to_string(k), 5.0, -150.0, 150.0);
  } else {
    for (int k = 0; k < 3; ++k) add("/contraction/squeeze/" + std::to_string(k), 0.05, -1.0, 1.0);
    add("/contraction/centre_mm/2", 3.0, -150.0, 150.0);
    add("/contraction/protrude_mm", 1.0, -10.0, 30.0);
  }
  if (c.contains("row_weights")) {
    for (size_t k = 0; k < c["row_weights"].size(); ++k) {
      add("/contraction/row_weights/" + std::to_string(k), 0.1, -1.0, 1.0);
    }
  }
}

std::vector<Knob> DefaultKnobs(const json& rig) {
  std::vector<Knob> knobs;
  AddMuscleKnobs(rig["jaw"], "/jaw", &knobs);
  for (size_t i = 0; i < rig["muscles"].size(); ++i) {
    AddMuscleKnobs(rig["muscles"][i], "/muscles/" + std::to_string(i), &knobs);
  }
  for (const char* lid : {"upper_lid", "lower_lid"}) {
    knobs.push_back({json::json_pointer(std::string("/eyes/") + lid + "/close_deg"), 3.0, -60.0, 60.0});
  }
  knobs.push_back({json::json_pointer("/eyes/lid_reach_mm"), 2.0, 15.0, 40.0});
  knobs.push_back({json::json_pointer("/skin_smoothing/strength"), 0.1, 0.0, 1.0});
  return knobs;
}

std::string OneLine(const json& value) {
  if (value.is_primitive()) return value.dump();
  std::string out = value.is_object() ? "{" : "[";
  for (auto it = value.begin(); it != value.end(); ++it) {
    if (it != value.begin()) out += ", ";
    if (value.is_object()) out += json(it.key()).dump() + ": ";
    out += OneLine(*it);
  }
  return out + (value.is_object() ? "}" : "]");
}

// The rig file as people write it: lists that fit on a line (points, short lists) on one line,
// objects and long lists one entry a line.
void WriteReadable(const json& value, int indent, std::string* out) {
  const std::string pad(size_t(indent) * 2, ' ');
  const std::string line = OneLine(value);
  if (value.is_primitive() || value.empty() || (value.is_array() && line.size() + pad.size() <= 100)) {
    *out += line;
    return;
  }
  const bool object = value.is_object();
  *out += object ? "{\n" : "[\n";
  size_t i = 0;
  for (auto it = value.begin(); it != value.end(); ++it, ++i) {
    *out += pad + "  ";
    if (object) *out += json(it.key()).dump() + ": ";
    WriteReadable(*it, indent + 1, out);
    *out += i + 1 < value.size() ? ",\n" : "\n";
  }
  *out += pad + (object ? "}" : "]");
}

}  // namespace

float GoldenSectionMinimum(const std::function<double(float)>& f, float low, float high, int iterations) {
  constexpr float kRatio = 0.618034f;
  for (int i = 0; i < iterations; ++i) {
    const float c = high - kRatio * (high - low), d = low + kRatio * (high - low);
    if (f(c) < f(d)) {
      high = d;
    } else {
      low = c;
    }
  }
  return 0.5f * (low + high);
}

Result<TargetFit> FitTargetShape(const FaceRig& rig, const TargetShape& target) {
  const auto& rest = rig.mesh().rest_positions_mm;
  if (target.mesh.rest_positions_mm.size() != rest.size()) {
    return InvalidArgument("target '" + target.name + "' has " +
                           std::to_string(target.mesh.rest_positions_mm.size()) +
                           " vertices, the rig's mesh " + std::to_string(rest.size()));
  }
  std::vector<uint32_t> muscles;
  for (const auto& name : target.muscles) {
    const auto m = rig.FindMuscle(name);
    if (!m) return InvalidArgument("target '" + target.name + "': the rig has no muscle '" + name + "'");
    muscles.push_back(*m);
  }
  double target_norm = 0.0;
  for (size_t v = 0; v < rest.size(); ++v)
    target_norm += (target.mesh.rest_positions_mm[v] - rest[v]).squaredNorm();
  if (!(target_norm > 0.0)) return InvalidArgument("target '" + target.name + "' does not move any vertex");
  RigState state;
  RigPose pose = rig.NeutralPose();
  auto residual = [&](float a) {
    for (uint32_t m : muscles) pose.muscles[m].contraction = a;
    pose.blink_l = target.blink_left ? a : 0.0f;
    rig.Evaluate(pose, &state);
    double sum = 0.0;
    for (size_t v = 0; v < rest.size(); ++v)
      sum += (state.positions_mm[v] - target.mesh.rest_positions_mm[v]).squaredNorm();
    return std::sqrt(sum / target_norm);
  };
  // A coarse scan, then golden-section refinement around the best level: the residual is unimodal
  // near its minimum but need not be over the whole range.
  TargetFit best{0.0f, residual(0.0f)};
  for (int i = 1; i <= 20; ++i) {
    const double r = residual(float(i) / 20.0f);
    if (r < best.residual) best = {float(i) / 20.0f, r};
  }
  const float a = GoldenSectionMinimum(
      residual, std::max(0.0f, best.activation - 0.05f), std::min(1.0f, best.activation + 0.05f), 30);
  const double r = residual(a);
  return r < best.residual ? TargetFit{a, r} : best;
}

Result<std::vector<TargetShape>> ReadFitTargets(std::string_view rig_json,
                                                std::string_view source,
                                                const std::filesystem::path& dir,
                                                const FaceMesh& neutral,
                                                float unit_to_mm) {
  const json doc = json::parse(rig_json, nullptr, /*allow_exceptions=*/false);
  const std::string where = std::string(source) + ".fit_targets";
  if (!doc.is_object() || !doc.contains("fit_targets") || !doc["fit_targets"].is_array()) {
    return InvalidArgument(where + ": the rig file lists no targets to fit");
  }
  std::vector<TargetShape> targets;
  for (size_t i = 0; i < doc["fit_targets"].size(); ++i) {
    const json& t = doc["fit_targets"][i];
    const std::string at = where + "[" + std::to_string(i) + "]";
    if (!t.is_object() || !t.contains("file") || !t["file"].is_string() || !t.contains("muscles") ||
        !t["muscles"].is_array() || (t.contains("goal") && !t["goal"].is_number()) ||
        (t.contains("blink_left") && !t["blink_left"].is_boolean())) {
      return InvalidArgument(
          at + ": needs \"file\", a list of \"muscles\" and optionally \"goal\" and \"blink_left\"");
    }
    TargetShape target;
    target.name = std::filesystem::path(t["file"].get<std::string>()).stem().string();
    for (const json& m : t["muscles"]) {
      if (!m.is_string()) return InvalidArgument(at + ".muscles: must be names");
      target.muscles.push_back(m.get<std::string>());
    }
    if ((t.contains("blink_left") && !t["blink_left"].is_boolean()) ||
        (t.contains("goal") && !t["goal"].is_number()))
      return InvalidArgument(at + ": \"blink_left\" must be true or false and \"goal\" a number");
    target.blink_left = t.value("blink_left", false);
    target.goal = t.value("goal", 0.5);
    auto mesh = LoadFaceMesh(dir / t["file"].get<std::string>(), neutral.parts, unit_to_mm);
    if (!mesh.ok()) return mesh.status();
    target.mesh = std::move(mesh.value());
    targets.push_back(std::move(target));
  }
  return targets;
}

Result<TuningReport> TuneRig(std::string_view rig_json,
                             std::string_view source,
                             const FaceMesh& neutral,
                             const std::vector<TargetShape>& targets,
                             const TuningOptions& options) {
  json doc = json::parse(rig_json, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return InvalidArgument(std::string(source) + ": not valid JSON");
  std::vector<Knob> knobs = DefaultKnobs(doc);
  if (!options.only.empty()) {
    std::vector<Knob> chosen;
    for (const auto& pointer : options.only) {
      auto it = std::find_if(
          knobs.begin(), knobs.end(), [&](const Knob& k) { return k.where.to_string() == pointer; });
      if (it == knobs.end())
        return InvalidArgument("tuning: '" + pointer + "' is not a number the tuner adjusts");
      chosen.push_back(*it);
    }
    knobs = std::move(chosen);
  }
  TuningReport report;
  // The objective of one rig file; infinity when the file no longer builds.
  auto evaluate = [&](const json& candidate, std::vector<TargetFit>* fits) -> double {
    auto definition = ParseRigDefinition(candidate.dump(), source);
    if (!definition.ok()) return INFINITY;
    auto rig = FaceRig::Build(neutral, definition.value());
    ++report.rigs_built;
    if (!rig.ok()) return INFINITY;
    double objective = 0.0;
    fits->clear();
    for (const TargetShape& target : targets) {
      auto fit = FitTargetShape(rig.value(), target);
      if (!fit.ok()) return INFINITY;
      fits->push_back(fit.value());
      const double q = fit->residual / target.goal;
      objective += q * q * q * q;
    }
    return objective;
  };
  double best = evaluate(doc, &report.fits);
  if (!std::isfinite(best))
    return InvalidArgument(std::string(source) + ": the rig does not build or fit its targets");
  std::vector<TargetFit> fits;
  for (int round = 0; round < options.rounds; ++round) {
    const double scale = 1.0 / double(1 << round);
    for (const Knob& knob : knobs) {
      if (!doc.contains(knob.where) || !doc[knob.where].is_number()) continue;
      for (double direction : {1.0, -1.0}) {
        // Keep stepping while it helps.
        while (true) {
          json candidate = doc;
          const double value = candidate[knob.where].get<double>() + direction * knob.step * scale;
          if (value < knob.low || value > knob.high) break;
          candidate[knob.where] = std::round(value * 1000.0) / 1000.0;
          const double objective = evaluate(candidate, &fits);
          if (!(objective < best * 0.999)) break;
          best = objective;
          doc = std::move(candidate);
          report.fits = fits;
          if (options.progress) {
            std::string line = knob.where.to_string() + " = " + doc[knob.where].dump() + ":";
            for (size_t t = 0; t < targets.size(); ++t) {
              line += " " + targets[t].name + " " + std::to_string(fits[t].residual).substr(0, 5);
            }
            options.progress(line);
          }
        }
      }
    }
  }
  WriteReadable(doc, 0, &report.rig_json);
  report.rig_json += "\n";
  return report;
}

}  // namespace mimic::face
