// Retargeting (report section 3.3, made automatic): the face model morphed to the actor's neutral
// markers, then every frame the head-stabilized markers drive the muscles' geometry, the muscles
// drive the skin through their attachments, the jaw angle comes from the chin, blinks from the lid
// markers, and the head pose carries the whole head into the capture's coordinates.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/rig.h"
#include "mimic/retarget/marker_mesh.h"
#include "mimic/retarget/marker_set.h"
#include "mimic/retarget/similarity.h"
#include "mimic/tracking/marker_template.h"
#include "mimic/tracking/rigid_transform.h"

namespace mimic::retarget {

struct RetargetOptions {
  std::vector<std::string> holdout;  // template labels kept from driving (and morphing) the face
  bool morph = true;                 // morph the model to the actor's neutral markers first
  // Correct the muscles from the report's projection by the least change that makes the skin they
  // drive pass through the markers; off, the muscles follow the marker mesh alone.
  bool fit_skin_to_markers = true;
  // Ridge weight of that correction, relative to the mean of the skin map's diagonal: larger keeps
  // the muscles nearer the projection and lets the skin miss the markers more.
  double skin_fit_regularization = 0.02;
  // Parts of the face no marker triangle projects onto follow the nearest one less and less, to
  // not at all at this distance from the marker mesh.
  double fade_mm = 30.0;
  // A frame with fewer of the driving markers than this share keeps the last good face.
  double min_marker_share = 0.5;
  MarkerMeshOptions mesh;

  Status Validate() const;
};

// What setting up found, for the user and the tests.
struct RetargetSetup {
  Similarity face_to_capture;     // the model frame into the capture's at the reference frame
  double alignment_rms_mm = 0.0;  // of the driving virtual markers after that similarity
  double morph_rms_mm = 0.0;      // virtual markers on the morphed face vs the neutral markers
  double morph_max_mm = 0.0;
  std::vector<std::string> driving, lid, held_out, ignored;  // labels; ignored: not in the marker set
  std::vector<std::string> jaw;                              // driving markers the jaw angle is measured from
  size_t head_markers = 0;
  size_t muscle_vertices = 0, muscle_projected = 0, muscle_faded = 0;
  size_t skin_vertices = 0, skin_projected = 0, skin_faded = 0;
  MarkerMesh marker_mesh;  // over the template's labels (indices into the template)

  std::string ToText() const;
};

// One driven frame. Sizes stay the same across frames, so a reused DrivenFrame does not allocate.
struct DrivenFrame {
  face::RigState state;           // the actor's head in the model frame (FaceMesh order), head motion removed
  tracking::RigidTransform head;  // capture frame: x_frame = R x_reference + t
  // Per template label, in the template's order: its virtual marker on the driven skin, in the
  // model frame and in the capture's; labels without a virtual marker hold NaN.
  std::vector<Eigen::Vector3f> virtual_markers_mm;
  std::vector<Eigen::Vector3d> virtual_markers_capture_mm;
  float jaw_opening_deg = 0.0f;
  float blink_l = 0.0f, blink_r = 0.0f;
  int filled_markers = 0;        // driving markers missing this frame, filled from their neighbours
  int degenerate_triangles = 0;  // marker triangles collapsed or flipped this frame
  bool held = false;             // too few markers: the last good face was kept
  bool head_held = false;        // too few head markers: the last head pose was kept
};

// A frame's markers with the head's motion removed: where the retargeter and the activation solver
// start. Sizes stay the same across frames, so a reused StabilizedFrame does not allocate.
struct StabilizedFrame {
  tracking::RigidTransform head;  // capture frame: x_frame = R x_reference + t
  bool head_held = false;         // too few head markers: the last head pose was kept
  // Per template marker (only the driving and lid markers are filled in): its displacement from
  // the neutral in the model frame, and whether the frame saw it.
  std::vector<Eigen::Vector3f> displacement_mm;
  std::vector<uint8_t> observed;
  size_t driving_observed = 0;
};

class Retargeter {
 public:
  // `rig` (built on its mesh) is the model; it must outlive the retargeter. The template gives the
  // actor's neutral markers with roles (head markers carry the head pose). Every marker-set label
  // must be in the template.
  static Result<std::unique_ptr<Retargeter>> Create(const face::FaceRig& rig,
                                                    const MarkerSet& marker_set,
                                                    const tracking::MarkerTemplate& marker_template,
                                                    const RetargetOptions& options);

  const RetargetSetup& setup() const { return setup_; }
  const face::FaceRig& rig() const { return *rig_; }  // the morphed rig, the actor's face
  const face::FaceMesh& mesh() const { return *mesh_; }
  const tracking::MarkerTemplate& marker_template() const { return template_; }
  // The neutral markers in the model frame (template order), the morph's target.
  const std::vector<Eigen::Vector3f>& neutral_markers_mm() const { return neutral_mm_; }
  // The virtual markers on the morphed face at rest, model frame (template order; NaN where none).
  const std::vector<Eigen::Vector3f>& rest_virtual_markers_mm() const;

  // Drives one frame from the template's markers in capture coordinates (template order; `valid`
  // 0 where a marker has no data). Never produces NaN: missing and non-finite data degrade as
  // DrivenFrame counts. Frames must come in time order (missing markers keep their last shape).
  void Drive(std::span<const Eigen::Vector3d> capture_mm, std::span<const uint8_t> valid, DrivenFrame* out);
  // The same in two steps, for callers that also solve activations from the stabilized markers.
  // Stabilize keeps the last good head pose for frames without enough head markers.
  void Stabilize(std::span<const Eigen::Vector3d> capture_mm,
                 std::span<const uint8_t> valid,
                 StabilizedFrame* out);
  void Drive(const StabilizedFrame& frame, DrivenFrame* out);

  // The morphed face at given activations instead of from markers (the rig's own forward model):
  // `out` as Drive fills it, with `head` placing it in the capture.
  void Pose(const face::RigPose& pose, const tracking::RigidTransform& head, DrivenFrame* out);

  // The model frame of a frame's head into capture coordinates.
  Eigen::Vector3d ToCapture(const Eigen::Vector3f& model_mm, const tracking::RigidTransform& head) const;
  // A frame's head motion (capture frame) as a rigid motion of the model frame, in the model's
  // millimetres: the driven face placed by it is where the capture saw the head, seen from the
  // reference frame's face (what engines and exporters want for the head bone or node).
  tracking::RigidTransform ModelHead(const tracking::RigidTransform& head) const;

  ~Retargeter();

 private:
  Retargeter();
  // The frame's jaw, blinks and virtual markers from its evaluated state.
  void FinishFrame(const face::RigPose& pose, DrivenFrame* out);
  struct Impl;
  std::unique_ptr<Impl> impl_;
  RetargetSetup setup_;
  tracking::MarkerTemplate template_;
  std::vector<Eigen::Vector3f> neutral_mm_;
  const face::FaceRig* rig_ = nullptr;
  const face::FaceMesh* mesh_ = nullptr;
};

}  // namespace mimic::retarget
