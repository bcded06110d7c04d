// The muscle-based face rig (report chapter 2): muscles built as polygonal sheets under the skin,
// moved by activation and by their connections, with the skin, eyelids, eyes, teeth and tongue
// following. Built once from a RigDefinition on a FaceMesh, then evaluated every frame without
// allocating.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/eyes.h"
#include "mimic/face/face_mesh.h"
#include "mimic/face/rig_definition.h"

namespace mimic::face {

enum class LipSide : uint8_t { kNone, kUpper, kLower };

struct MuscleActivation {
  float contraction = 0.0f;  // 0..1; for the jaw, the opening as a fraction of its maximum
  float bulge = 0.0f;        // 0..1
};

struct RigPose {
  std::vector<MuscleActivation> muscles;          // one per FaceRig::muscles(), the jaw first
  float blink_l = 0.0f, blink_r = 0.0f;           // 0 open, 1 closed
  std::optional<Eigen::Vector3f> gaze_target_mm;  // none: the eyes keep their rest gaze
  TonguePose tongue;
};

// Where one vertex sits on a muscle: a triangle, barycentric coordinates and rest distance.
struct MuscleAnchor {
  uint32_t triangle = 0;
  Eigen::Vector3f barycentric = Eigen::Vector3f::Zero();
  float distance_mm = 0.0f;
  float weight = 0.0f;  // linear falloff of the anchoring muscle at this distance
};

struct Muscle {
  std::string name;
  MuscleSide side = MuscleSide::kCentre;
  bool driving = true;
  bool rigid = false;  // the jaw: rotates, does not contract
  float influence_mm = 0.0f;
  float full_influence_mm = 0.0f;
  float offset_mm = 0.0f;
  std::vector<Eigen::Vector3f> rest_mm;
  std::vector<std::array<uint32_t, 3>> triangles;
  std::vector<LipSide> lip_side;          // per vertex, from the skin it was built on
  std::vector<Eigen::Vector3f> pull_mm;   // per vertex, displacement at full contraction
  std::vector<Eigen::Vector3f> bulge_mm;  // per vertex, displacement at full bulge
  // Muscles that pull this one, and for each, every vertex's anchor on it (weight 0: out of reach).
  std::vector<uint32_t> pulled_by;
  std::vector<std::vector<MuscleAnchor>> anchors;
};

// A skin vertex attached to a muscle.
struct SkinAttachment {
  uint32_t vertex = 0;
  uint32_t muscle = 0;
  MuscleAnchor anchor;
  bool projected = false;  // found by cylindrical projection rather than as the closest point
};

// Per-frame output and scratch, reused across evaluations.
struct RigState {
  std::vector<Eigen::Vector3f> positions_mm;                  // the whole head, FaceMesh order
  std::vector<std::vector<Eigen::Vector3f>> muscle_delta_mm;  // per muscle, per vertex
  std::vector<std::vector<Eigen::Vector3f>> muscle_positions_mm;
  std::vector<Eigen::Vector3f> all_muscle_delta_mm;  // every muscle's deltas, end to end
  std::vector<Eigen::Vector4f> padded_delta_mm;      // the same, padded to four lanes for the skin map
  std::vector<uint8_t> moved;   // per muscle: 1 if an active muscle reaches it this frame
  std::vector<uint32_t> order;  // the muscles that moved, pullers before the muscles they pull
};

class FaceRig {
 public:
  static Result<FaceRig> Build(const FaceMesh& mesh, const RigDefinition& definition);

  const FaceMesh& mesh() const { return *mesh_; }
  const RigDefinition& definition() const { return definition_; }
  const std::vector<Muscle>& muscles() const { return muscles_; }
  const std::vector<SkinAttachment>& skin_attachments() const { return skin_; }
  const Eyeball& eyeball(MuscleSide side) const { return side == MuscleSide::kRight ? eyes_[1] : eyes_[0]; }
  std::optional<uint32_t> FindMuscle(std::string_view name) const;
  // The muscle of that name, or both sides of a paired muscle named without its side
  // ("zygomatic_major"); empty when the rig has neither.
  std::vector<uint32_t> FindMuscles(std::string_view name) const;
  LipSide LipSideOf(const Eigen::Vector3f& rest_point_mm) const;
  // Height of the lip line at `x_mm` (clamped to its ends).
  float LipLineY(float x_mm) const;
  // Vertices the jaw carries and how much (1 rigid, less where they blend into the skull).
  const std::vector<std::pair<uint32_t, float>>& jaw_bound_vertices() const { return jaw_bound_; }
  const std::vector<uint32_t>& tongue_vertices() const { return tongue_vertices_; }
  // Pairs of skin vertices closer than the contact distance across the closed lips, upper first.
  const std::vector<std::array<uint32_t, 2>>& lip_contacts() const { return lip_contacts_; }

  RigPose NeutralPose() const;
  // Checks a pose against the rig: one activation per muscle, values within [0, 1], finite.
  Status Validate(const RigPose& pose) const;
  // Evaluates `pose` (assumed valid) into `state`.
  void Evaluate(const RigPose& pose, RigState* state) const;
  // The skin and every part from muscle geometry the caller gives instead of activations, as
  // retargeting from markers does: `state->all_muscle_delta_mm` holds every muscle vertex's
  // displacement (muscle_vertex_count() of them, muscle_vertex_first() of each muscle onwards).
  // The muscles drive the skin through the attachments; `pose` gives the jaw's opening (which
  // carries the teeth and tongue), blinks, gaze and tongue, and its other activations are unused.
  void EvaluateFromMuscleDeltas(const RigPose& pose, RigState* state) const;
  // One term of the skin map: a skin vertex moves by the sum of weight x delta of muscle vertices.
  struct SkinWeight {
    uint32_t muscle_vertex;  // index into all muscles' vertices, end to end (muscle_vertex_first)
    float weight;
  };
  // The terms that move `vertex` (seam smoothing included); empty for a vertex no muscle moves.
  std::span<const SkinWeight> SkinWeightsOf(uint32_t vertex) const;
  uint32_t muscle_vertex_first(uint32_t muscle) const { return muscle_first_[muscle]; }
  uint32_t muscle_vertex_count() const {
    return muscle_first_.back() + uint32_t(muscles_.back().rest_mm.size());
  }

 private:
  struct LidVertex {
    uint32_t vertex;
    float upper, lower;  // fraction of each lid's closing angle this vertex turns by
  };
  struct TongueWeights {
    float tip, body;
  };

  // How one driving muscle's movement spreads along the connections when it alone is active:
  // each muscle it reaches follows, per vertex, the nearest (in reach) of its pullers moved at an
  // earlier step, as a fixed weighted sum of three vertices of that puller. A frame superposes the
  // fields of the active muscles, so the rig is continuous in every activation and a single
  // muscle's shape is exactly its own field.
  struct FollowStep {
    uint32_t vertex;               // index into all muscles' vertices, end to end (muscle_first_)
    std::array<uint32_t, 3> from;  // the puller's vertices it follows, same indexing
    Eigen::Vector3f weight;        // falloff x barycentric coordinate, per vertex of `from`
  };
  struct FieldEntry {
    uint32_t vertex;           // index into all muscles' vertices, end to end
    Eigen::Vector3f pull_mm;   // its displacement at full contraction of the source
    Eigen::Vector3f bulge_mm;  // its displacement at full bulge of the source
  };
  struct SourceField {
    std::vector<uint32_t> reached;    // the source and every muscle it moves
    std::vector<FieldEntry> entries;  // non-rigid source: its field, linear in its activation
    std::vector<FollowStep> steps;    // rigid source (the jaw): its propagation, run every frame
  };
  // Lips, tongue, jaw-carried vertices, lids and eyes over the skin in `state`, and the
  // per-muscle copies of the deltas.
  void ApplyNonMuscleParts(const RigPose& pose, RigState* state) const;

  std::vector<SourceField> fields_;    // per muscle; empty for a muscle that is not driving
  std::vector<uint32_t> topological_;  // every muscle, pullers before the muscles they pull

  const FaceMesh* mesh_ = nullptr;
  RigDefinition definition_;
  std::vector<Muscle> muscles_;  // the jaw first
  std::vector<SkinAttachment> skin_;
  std::vector<std::pair<uint32_t, float>> jaw_bound_;
  std::array<Eyeball, 2> eyes_;
  std::array<std::vector<LidVertex>, 2> lids_;
  std::vector<std::array<uint32_t, 2>> lip_contacts_;
  // The skin's displacement as a sparse linear map of the muscles' vertex deltas: the attachments
  // with the seam smoothing folded in, so a frame costs one pass however much smoothing the rig
  // asks for. Row i (skin_vertices_[i]) spans skin_row_offsets_[i] .. [i + 1] of the weights.
  std::vector<uint32_t> muscle_first_;
  std::vector<uint32_t> skin_vertices_;
  std::vector<uint32_t> skin_row_offsets_;
  std::vector<SkinWeight> skin_weights_;
  // The same weights packed for the frame: muscle vertex in the low 16 bits, the weight as a
  // signed 16-bit multiple of its row's scale in the high.
  std::vector<uint32_t> packed_skin_weights_;
  std::vector<float> skin_row_scales_;
  std::vector<uint32_t> tongue_vertices_;
  std::vector<TongueWeights> tongue_weights_;
  Eigen::Vector3f tongue_forward_ = Eigen::Vector3f::UnitZ();
};

}  // namespace mimic::face
