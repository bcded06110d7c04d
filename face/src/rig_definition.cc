#include "mimic/face/rig_definition.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "mimic/core/json_text.h"

namespace mimic::face {
namespace {

using nlohmann::json;

// Vertex indices and counts arrive as floats, exact up to 2^24.
constexpr int kMaxVertexIndex = 1 << 24;

// Reads fields of one JSON object, remembering the first error with the path to the field, so the
// parser reads straight through and reports e.g. "rig.json: muscles[3] (zygomatic_major).pull_mm".
class FieldReader {
 public:
  FieldReader(const json& object, std::string path, Status* error)
      : object_(object), path_(std::move(path)), error_(error) {
    if (!object_.is_object()) Fail("", "must be an object");
  }

  const std::string& path() const { return path_; }
  bool failed() const { return !error_->ok(); }

  void Fail(std::string_view field, std::string_view what) {
    if (!error_->ok()) return;
    std::string message = path_;
    if (!field.empty()) message.append(".").append(field);
    message.append(": ").append(what);
    *error_ = InvalidArgument(std::move(message));
  }

  const json* Find(std::string_view field, bool required) {
    if (!object_.is_object()) return nullptr;
    auto it = object_.find(std::string(field));
    if (it == object_.end()) {
      if (required) Fail(field, "is missing");
      return nullptr;
    }
    return &*it;
  }

  float Number(std::string_view field, std::optional<float> fallback = std::nullopt) {
    const json* v = Find(field, !fallback.has_value());
    if (v == nullptr) return fallback.value_or(0.0f);
    if (!v->is_number()) {
      Fail(field, "must be a number");
      return 0.0f;
    }
    return v->get<float>();
  }

  float Positive(std::string_view field, std::optional<float> fallback = std::nullopt) {
    const float value = Number(field, fallback);
    if (!(value > 0.0f)) Fail(field, "must be greater than zero");
    return value;
  }

  std::string String(std::string_view field, std::optional<std::string> fallback = std::nullopt) {
    const json* v = Find(field, !fallback.has_value());
    if (v == nullptr) return fallback.value_or("");
    if (!v->is_string()) {
      Fail(field, "must be a string");
      return "";
    }
    return v->get<std::string>();
  }

  // Checked before converting: a float outside the integer's range does not convert.
  int WholeNumber(std::string_view field, int min, int max, std::optional<float> fallback = std::nullopt) {
    const float value = Number(field, fallback);
    if (!(value >= float(min) && value <= float(max)) || value != std::floor(value)) {
      Fail(field, "must be a whole number from " + std::to_string(min) + " to " + std::to_string(max));
      return min;
    }
    return int(value);
  }

  bool Bool(std::string_view field, bool fallback) {
    const json* v = Find(field, false);
    if (v == nullptr) return fallback;
    if (!v->is_boolean()) Fail(field, "must be true or false");
    return v->is_boolean() ? v->get<bool>() : fallback;
  }

  Eigen::Vector3f Vector(const json& v, std::string_view field) {
    if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number()) {
      Fail(field, "must be [x, y, z]");
      return Eigen::Vector3f::Zero();
    }
    return {v[0].get<float>(), v[1].get<float>(), v[2].get<float>()};
  }

  Eigen::Vector3f Vector(std::string_view field) {
    const json* v = Find(field, true);
    return v == nullptr ? Eigen::Vector3f::Zero() : Vector(*v, field);
  }

  std::vector<std::string> Strings(std::string_view field) {
    std::vector<std::string> out;
    const json* v = Find(field, false);
    if (v == nullptr) return out;
    if (!v->is_array()) {
      Fail(field, "must be a list of names");
      return out;
    }
    for (const json& item : *v) {
      if (!item.is_string()) {
        Fail(field, "must be a list of names");
        return {};
      }
      out.push_back(item.get<std::string>());
    }
    return out;
  }

  std::vector<float> Numbers(std::string_view field) {
    std::vector<float> out;
    const json* v = Find(field, false);
    if (v == nullptr) return out;
    if (!v->is_array()) Fail(field, "must be a list of numbers");
    for (const json& item : v->is_array() ? *v : json::array()) {
      if (!item.is_number()) {
        Fail(field, "must be a list of numbers");
        return {};
      }
      out.push_back(item.get<float>());
    }
    return out;
  }

  FieldReader Child(std::string_view field, bool required = true) {
    static const json kEmpty = json::object();
    const json* v = Find(field, required);
    return FieldReader(v == nullptr ? kEmpty : *v, path_ + "." + std::string(field), error_);
  }

 private:
  const json& object_;
  std::string path_;
  Status* error_;
};

Eigen::Vector3f Mirrored(const Eigen::Vector3f& p) { return {-p.x(), p.y(), p.z()}; }

MuscleDefinition MirroredMuscle(const MuscleDefinition& left, std::string name) {
  MuscleDefinition right = left;
  right.name = std::move(name);
  right.side = MuscleSide::kRight;
  for (auto& row : right.skin_points_mm) {
    for (auto& p : row) p = Mirrored(p);
  }
  right.contraction.origin_mm = Mirrored(left.contraction.origin_mm);
  right.contraction.centre_mm = Mirrored(left.contraction.centre_mm);
  return right;
}

// Muscle fields shared by the eleven muscles and the jaw.
void ReadMuscleBody(FieldReader& r, MuscleDefinition* m, bool with_contraction) {
  m->action = r.String("action", "");
  m->driving = r.Bool("driving", true);
  m->closed = r.Bool("closed", false);
  m->offset_mm = r.Number("offset_mm");
  if (m->offset_mm < 0.0f) r.Fail("offset_mm", "must not be negative");
  m->subdivisions = r.WholeNumber("subdivisions", 0, 3, 0.0f);
  m->influence_mm = r.Positive("influence_mm");
  m->full_influence_mm = r.Number("full_influence_mm", 0.0f);
  if (!(m->full_influence_mm >= 0.0f && m->full_influence_mm < m->influence_mm)) {
    r.Fail("full_influence_mm", "must be at least 0 and less than influence_mm");
  }
  m->bulge_mm = r.Number("bulge_mm", 0.0f);
  m->connections = r.Strings("connections");

  const json* rows = r.Find("skin_points", true);
  if (rows != nullptr) {
    if (!rows->is_array() || rows->size() < 2) {
      r.Fail("skin_points", "must be a list of at least two rows of [x, y, z] points");
    } else {
      for (size_t i = 0; i < rows->size() && !r.failed(); ++i) {
        const json& row = (*rows)[i];
        const std::string field = "skin_points[" + std::to_string(i) + "]";
        if (!row.is_array() || row.size() < 2) {
          r.Fail(field, "must be a row of at least two [x, y, z] points");
          break;
        }
        if (!m->skin_points_mm.empty() && row.size() != m->skin_points_mm.front().size()) {
          r.Fail(field,
                 "has " + std::to_string(row.size()) + " points, row 0 has " +
                     std::to_string(m->skin_points_mm.front().size()));
          break;
        }
        auto& points = m->skin_points_mm.emplace_back();
        for (const json& p : row) points.push_back(r.Vector(p, field));
      }
    }
  }
  if (!with_contraction) return;

  FieldReader c = r.Child("contraction");
  const std::string kind = c.String("type");
  if (kind == "linear") {
    m->contraction.kind = ContractionKind::kLinear;
    m->contraction.origin_mm = c.Vector("origin_mm");
    m->contraction.pull_mm = c.Positive("pull_mm");
  } else if (kind == "sphincter") {
    m->contraction.kind = ContractionKind::kSphincter;
    m->contraction.centre_mm = c.Vector("centre_mm");
    m->contraction.squeeze = c.Vector("squeeze");
    m->contraction.protrude_mm = c.Number("protrude_mm", 0.0f);
  } else if (!c.failed()) {
    c.Fail("type", "must be \"linear\" or \"sphincter\", not \"" + kind + "\"");
  }
  m->contraction.bulge_mm = c.Number("bulge_mm", 0.0f);
  m->contraction.row_weights = c.Numbers("row_weights");
  for (float w : m->contraction.row_weights) {
    if (!(w >= -1.0f && w <= 1.0f)) c.Fail("row_weights", "must each be within [-1, 1]");
  }
  if (!m->contraction.row_weights.empty() && m->contraction.row_weights.size() != m->skin_points_mm.size()) {
    c.Fail("row_weights",
           "needs one weight per row of skin_points (" + std::to_string(m->skin_points_mm.size()) + ")");
  }
}

void ReadMuscles(const json& list, const std::string& path, RigDefinition* rig, Status* error) {
  if (!list.is_array()) {
    *error = InvalidArgument(path + ": must be a list of muscles");
    return;
  }
  for (size_t i = 0; i < list.size() && error->ok(); ++i) {
    FieldReader probe(list[i], path + "[" + std::to_string(i) + "]", error);
    const std::string name = probe.String("name");
    FieldReader r(list[i], probe.path() + " (" + name + ")", error);
    const std::string sides = r.String("sides");
    MuscleDefinition m;
    ReadMuscleBody(r, &m, /*with_contraction=*/true);
    if (r.failed()) return;
    if (name.empty() || name == kJawName) r.Fail("name", "must be a name other than \"jaw\"");
    if (sides == "paired") {
      m.name = name + "_l";
      m.side = MuscleSide::kLeft;
      MuscleDefinition right = MirroredMuscle(m, name + "_r");
      rig->muscles.push_back(std::move(m));
      rig->muscles.push_back(std::move(right));
    } else if (sides == "centre") {
      m.name = name;
      rig->muscles.push_back(std::move(m));
    } else {
      r.Fail("sides", "must be \"paired\" (defined on the left, mirrored) or \"centre\"");
    }
  }
}

std::string_view SideSuffix(MuscleSide side) {
  return side == MuscleSide::kLeft ? "_l" : side == MuscleSide::kRight ? "_r" : "";
}

// A connection names a muscle exactly, or a paired muscle without its side: the same side from a
// paired muscle, both sides from a central one.
Status ResolveConnections(std::string_view source, RigDefinition* rig) {
  std::set<std::string> names{std::string(kJawName)};
  for (const auto& m : rig->muscles) {
    if (!names.insert(m.name).second) {
      return InvalidArgument(std::string(source) + ": muscle '" + m.name + "' is defined twice");
    }
  }
  auto resolve = [&](MuscleDefinition& m) -> Status {
    std::vector<std::string> resolved;
    for (const std::string& c : m.connections) {
      if (names.count(c)) {
        resolved.push_back(c);
      } else if (m.side != MuscleSide::kCentre && names.count(c + std::string(SideSuffix(m.side)))) {
        resolved.push_back(c + std::string(SideSuffix(m.side)));
      } else if (names.count(c + "_l") && names.count(c + "_r")) {
        resolved.push_back(c + "_l");
        resolved.push_back(c + "_r");
      } else {
        return InvalidArgument(std::string(source) + ": muscle '" + m.name + "': connection '" + c +
                               "' names no muscle");
      }
    }
    for (const auto& c : resolved) {
      if (c == m.name) {
        return InvalidArgument(std::string(source) + ": muscle '" + m.name + "' is connected to itself");
      }
    }
    m.connections = std::move(resolved);
    return Status::Ok();
  };
  for (auto& m : rig->muscles) MIMIC_RETURN_IF_ERROR(resolve(m));
  MIMIC_RETURN_IF_ERROR(resolve(rig->jaw.muscle));

  // Movement flows along connections once; a cycle would have no order to move in.
  std::map<std::string, int> state;  // 0 unvisited, 1 on the current path, 2 done
  std::vector<std::string> path;
  std::function<Status(const MuscleDefinition&)> visit = [&](const MuscleDefinition& m) -> Status {
    state[m.name] = 1;
    path.push_back(m.name);
    for (const auto& c : m.connections) {
      const MuscleDefinition* next = c == kJawName ? &rig->jaw.muscle : rig->FindMuscle(c);
      if (state[c] == 1) {
        std::string cycle;
        for (auto it = std::find(path.begin(), path.end(), c); it != path.end(); ++it) cycle += *it + " -> ";
        return InvalidArgument(std::string(source) + ": connections form a cycle: " + cycle + c);
      }
      if (state[c] == 0) MIMIC_RETURN_IF_ERROR(visit(*next));
    }
    path.pop_back();
    state[m.name] = 2;
    return Status::Ok();
  };
  MIMIC_RETURN_IF_ERROR(visit(rig->jaw.muscle));
  for (const auto& m : rig->muscles) {
    if (state[m.name] == 0) MIMIC_RETURN_IF_ERROR(visit(m));
  }
  return Status::Ok();
}

void ReadLid(FieldReader r, EyelidDefinition* lid) {
  lid->margin_deg = r.Number("margin_deg");
  lid->fold_deg = r.Number("fold_deg");
  lid->close_deg = r.Number("close_deg");
  lid->inner_corner_deg = r.Number("inner_corner_deg");
  lid->outer_corner_deg = r.Number("outer_corner_deg");
  if (lid->margin_deg == lid->fold_deg) r.Fail("fold_deg", "must differ from margin_deg");
  if (!(lid->inner_corner_deg < 0.0f && lid->outer_corner_deg > 0.0f)) {
    r.Fail("inner_corner_deg", "must be negative (towards the nose) and outer_corner_deg positive");
  }
}

}  // namespace

const MuscleDefinition* RigDefinition::FindMuscle(std::string_view name) const {
  if (name == kJawName) return &jaw.muscle;
  for (const auto& m : muscles) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

Result<RigDefinition> ParseRigDefinition(std::string_view json_text, std::string_view source) {
  auto parsed = ParseJsonText(json_text, source);
  if (!parsed.ok()) return parsed.status();
  json doc = std::move(*parsed);
  Status error;
  RigDefinition rig;
  FieldReader top(doc, std::string(source), &error);
  if (top.String("format") != "mimic-rig" && !top.failed()) top.Fail("format", "must be \"mimic-rig\"");
  rig.mesh = top.String("mesh");
  rig.unit_to_mm = top.Positive("mesh_unit_mm");
  rig.projection_axis_z_mm = top.Number("projection_axis_z_mm");
  rig.skin_parts = top.Strings("skin_parts");
  {
    FieldReader smoothing = top.Child("skin_smoothing");
    rig.smoothing_passes = smoothing.WholeNumber("passes", 0, 200);
    rig.smoothing_strength = smoothing.Number("strength");
    if (!(rig.smoothing_strength >= 0.0f && rig.smoothing_strength <= 1.0f)) {
      smoothing.Fail("strength", "must be within [0, 1]");
    }
  }
  if (rig.skin_parts.empty() && !top.failed()) top.Fail("skin_parts", "must name the parts muscles move");

  if (const json* muscles = top.Find("muscles", true); muscles != nullptr && !top.failed()) {
    ReadMuscles(*muscles, std::string(source) + ".muscles", &rig, &error);
  }

  {
    FieldReader j = top.Child("jaw");
    FieldReader hinge = j.Child("hinge");
    rig.jaw.hinge.pivot_mm = hinge.Vector("pivot_mm");
    const Eigen::Vector3f axis = hinge.Vector("axis");
    if (!(axis.norm() > 0.0f)) hinge.Fail("axis", "must not be zero");
    rig.jaw.hinge.axis = axis.normalized();
    rig.jaw.max_opening_deg = j.Positive("max_opening_deg");
    rig.jaw.muscle.name = std::string(kJawName);
    ReadMuscleBody(j, &rig.jaw.muscle, /*with_contraction=*/false);
    FieldReader rigid = j.Child("rigid");
    rig.jaw.rigid_parts = rigid.Strings("parts");
    if (const json* ranges = rigid.Find("vertex_ranges", false); ranges != nullptr) {
      for (const json& range : *ranges) {
        if (!range.is_array() || range.size() != 2 || !range[0].is_number_unsigned() ||
            !range[1].is_number_unsigned() || range[0].get<uint32_t>() > range[1].get<uint32_t>()) {
          rigid.Fail("vertex_ranges", "must be a list of [first, last] vertex indices, first <= last");
          break;
        }
        rig.jaw.rigid_vertex_ranges.push_back({range[0].get<uint32_t>(), range[1].get<uint32_t>()});
      }
    }
    rig.jaw.blend_rings = rigid.WholeNumber("blend_rings", 0, 20, 0.0f);
  }

  {
    FieldReader l = top.Child("lips");
    if (const json* line = l.Find("line_xy_mm", true); line != nullptr) {
      for (const json& p : line->is_array() ? *line : json::array()) {
        if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number()) {
          l.Fail("line_xy_mm", "must be a list of [x, y] points");
          break;
        }
        rig.lips.line_xy_mm.emplace_back(p[0].get<float>(), p[1].get<float>());
      }
      if (rig.lips.line_xy_mm.size() < 2) l.Fail("line_xy_mm", "needs at least two [x, y] points");
      for (size_t i = 1; i < rig.lips.line_xy_mm.size(); ++i) {
        if (!(rig.lips.line_xy_mm[i].x() > rig.lips.line_xy_mm[i - 1].x())) {
          l.Fail("line_xy_mm", "points must be in increasing x");
          break;
        }
      }
    }
    rig.lips.half_width_mm = l.Positive("half_width_mm");
    rig.lips.above_mm = l.Positive("above_mm");
    rig.lips.below_mm = l.Positive("below_mm");
    rig.lips.min_z_mm = l.Number("min_z_mm");
    rig.lips.contact_mm = l.Positive("contact_mm");
  }

  {
    FieldReader e = top.Child("eyes");
    rig.eyes.shell_vertices = uint32_t(e.WholeNumber("shell_vertices", 1, kMaxVertexIndex));
    rig.eyes.eyeball_part = e.String("eyeball_part");
    rig.eyes.lid_parts = e.Strings("lid_parts");
    rig.eyes.lid_reach_mm = e.Positive("lid_reach_mm");
    ReadLid(e.Child("upper_lid"), &rig.eyes.upper);
    ReadLid(e.Child("lower_lid"), &rig.eyes.lower);
  }

  {
    FieldReader t = top.Child("tongue");
    rig.tongue.part = t.String("part");
    rig.tongue.seed_vertex = uint32_t(t.WholeNumber("seed_vertex", 0, kMaxVertexIndex));
    rig.tongue.root_mm = t.Vector("root_mm");
    rig.tongue.tip_mm = t.Vector("tip_mm");
    rig.tongue.max_speed_mm_s = t.Positive("max_speed_mm_s");
    rig.tongue.max_acceleration_mm_s2 = t.Positive("max_acceleration_mm_s2");
    if (const json* visemes = t.Find("visemes", true); visemes != nullptr && visemes->is_object()) {
      for (const auto& [name, value] : visemes->items()) {
        FieldReader v(value, t.path() + ".visemes." + name, &error);
        TonguePose pose;
        pose.tip_up_mm = v.Number("tip_up_mm", 0.0f);
        pose.tip_forward_mm = v.Number("tip_forward_mm", 0.0f);
        pose.body_up_mm = v.Number("body_up_mm", 0.0f);
        pose.body_back_mm = v.Number("body_back_mm", 0.0f);
        rig.tongue.visemes[name] = pose;
      }
    } else if (visemes != nullptr) {
      t.Fail("visemes", "must be an object of viseme name -> pose");
    }
  }
  MIMIC_RETURN_IF_ERROR(error);
  MIMIC_RETURN_IF_ERROR(ResolveConnections(source, &rig));
  return rig;
}

Result<RigDefinition> ReadRigDefinition(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path.string() + ": cannot open the rig file");
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) return IoError(path.string() + ": read error");
  return ParseRigDefinition(text.str(), path.string());
}

}  // namespace mimic::face
