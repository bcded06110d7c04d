// The face rig as data: muscles, jaw, lip marks, eyelids and tongue, read from one JSON file a
// technical artist edits (docs/rig-format.md describes every field). Nothing here touches a
// mesh; FaceRig (rig.h) builds the muscles on a FaceMesh from this definition.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/jaw.h"

namespace mimic::face {

enum class MuscleSide { kCentre, kLeft, kRight };
enum class ContractionKind { kLinear, kSphincter };

struct Contraction {
  ContractionKind kind = ContractionKind::kLinear;
  // Linear: vertices move towards the bone attachment `origin_mm` by up to `pull_mm`.
  Eigen::Vector3f origin_mm = Eigen::Vector3f::Zero();
  float pull_mm = 0.0f;
  // Sphincter: vertices move towards `centre_mm` by `squeeze` (a fraction of their offset from the
  // centre, per axis) and forward along +Z by `protrude_mm`.
  Eigen::Vector3f centre_mm = Eigen::Vector3f::Zero();
  Eigen::Vector3f squeeze = Eigen::Vector3f::Zero();
  float protrude_mm = 0.0f;
  // Outward along the skin normal at full contraction: the belly thickening as the muscle shortens.
  float bulge_mm = 0.0f;
  // How much of the contraction each row of skin points takes (row 0 first); empty means a ramp
  // from 0 at the first row to 1 at the last. Negative weights push away from the attachment, as
  // skin bunching up beyond a muscle's end does.
  std::vector<float> row_weights;
};

struct MuscleDefinition {
  std::string name;  // unique, with its side suffix (_l, _r) for paired muscles
  MuscleSide side = MuscleSide::kCentre;
  std::string action;
  bool driving = true;
  // Rows of points on (or near) the skin, millimetres in the face frame; each row has the same
  // count. Consecutive rows and columns span the muscle's quads. `closed` joins each row's last
  // point to its first (ring muscles).
  std::vector<std::vector<Eigen::Vector3f>> skin_points_mm;
  bool closed = false;
  float offset_mm = 3.0f;  // below the skin, along the skin normal
  int subdivisions = 0;    // each level splits every quad into four, re-fitted to the skin
  Contraction contraction;
  float bulge_mm = 0.0f;                 // outward, along the skin normal, at full keyed bulge
  float influence_mm = 0.0f;             // linear falloff radius on connected muscles and on the skin
  float full_influence_mm = 0.0f;        // full strength out to here, then the linear falloff
  std::vector<std::string> connections;  // muscles this one pulls (resolved names)
};

struct JawDefinition {
  JawHinge hinge;
  float max_opening_deg = 30.0f;
  MuscleDefinition muscle;               // the rigid jaw muscle: skin points, offset, influence, connections
  std::vector<std::string> rigid_parts;  // rotate with the jaw as they are
  std::vector<std::array<uint32_t, 2>> rigid_vertex_ranges;  // inclusive; painted jaw-bound vertices
  int blend_rings = 0;  // rings of neighbours around the jaw-bound vertices that blend to the skull
};

// Which skin is upper and which is lower lip: inside the zone, above the lip line is upper lip.
struct LipMarks {
  std::vector<Eigen::Vector2f> line_xy_mm;  // (x, y), sorted by x
  float half_width_mm = 0.0f;
  float above_mm = 0.0f;
  float below_mm = 0.0f;
  float min_z_mm = 0.0f;  // deeper vertices (far inside the mouth) carry no mark
  // Skin within this distance of the lip line is where the lips touch; the rig keeps each upper
  // contact vertex above its lower partner so the lips press together but never pass through.
  float contact_mm = 0.0f;
};

// One eyelid, as angles about the eyeball centre: elevation is the angle above the rest gaze in
// the vertical plane, azimuth the angle towards the subject's outside (+X on the left eye).
struct EyelidDefinition {
  float margin_deg = 0.0f;        // elevation of the lid's edge; the edge closes by the full angle
  float fold_deg = 0.0f;          // elevation where the lid stops moving (the crease)
  float close_deg = 0.0f;         // how far the edge turns at a full blink (signed: + closes downward)
  float inner_corner_deg = 0.0f;  // azimuths of the corners, where the lid does not move
  float outer_corner_deg = 0.0f;
};

struct EyesDefinition {
  std::string eyeball_part;            // "{side}" is replaced by l or r
  uint32_t shell_vertices = 0;         // the first vertices of each eyeball part: its clear shell
  std::vector<std::string> lid_parts;  // "{side}" is replaced by l or r
  float lid_reach_mm = 0.0f;           // lid vertices lie within this distance of the centre
  EyelidDefinition upper;
  EyelidDefinition lower;
};

struct TonguePose {
  float tip_up_mm = 0.0f;
  float tip_forward_mm = 0.0f;
  float body_up_mm = 0.0f;
  float body_back_mm = 0.0f;
};

struct TongueDefinition {
  std::string part;
  uint32_t seed_vertex = 0;  // a vertex of the tongue's UV island in `part`
  Eigen::Vector3f root_mm = Eigen::Vector3f::Zero();
  Eigen::Vector3f tip_mm = Eigen::Vector3f::Zero();
  float max_speed_mm_s = 0.0f;
  float max_acceleration_mm_s2 = 0.0f;
  std::map<std::string, TonguePose> visemes;
};

struct RigDefinition {
  std::string mesh;  // file name next to the rig file
  float unit_to_mm = 1.0f;
  float projection_axis_z_mm = 0.0f;    // the vertical cylinder axis skin is projected towards
  std::vector<std::string> skin_parts;  // parts whose vertices attach to the muscles
  // Passes of Laplacian smoothing over the skin's displacement (not its shape), each moving a
  // vertex `smoothing_strength` of the way to its neighbours' mean: it blends the seams where
  // neighbouring skin follows different muscles. Zero displacement stays zero, so the rest pose is
  // untouched.
  int smoothing_passes = 0;
  float smoothing_strength = 0.0f;
  std::vector<MuscleDefinition> muscles;
  JawDefinition jaw;
  LipMarks lips;
  EyesDefinition eyes;
  TongueDefinition tongue;

  const MuscleDefinition* FindMuscle(std::string_view name) const;
};

// The name the jaw goes by wherever muscles are named (poses, keys, connections).
inline constexpr std::string_view kJawName = "jaw";

// `source` names the text in error messages (usually the file name).
Result<RigDefinition> ParseRigDefinition(std::string_view json_text, std::string_view source);
Result<RigDefinition> ReadRigDefinition(const std::filesystem::path& path);

}  // namespace mimic::face
