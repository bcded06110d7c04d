// The capture simulator: a performer with the report's marker set (99 face markers, 7 on a rigid
// headband; chapter 3) performing visemes, expressions, blinks and head motion on the shipped face
// rig, sampled at a capture rate and passed through the faults an optical system adds: broken
// trajectories, overlap duplicates, ghosts, swaps, jitter and noise. It gives the unlabeled take a
// capture system would export together with the ground truth it came from, so tracking and head
// stabilization can be tested against known answers.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/session.h"
#include "mimic/core/status.h"
#include "mimic/face/rig.h"
#include "mimic/retarget/marker_set.h"
#include "mimic/tracking/marker_template.h"
#include "mimic/tracking/rigid_transform.h"

namespace mimic::app {

// Where each marker sits on the head. A face marker rides skin vertex `vertex`, its centre
// `offset_mm` along the vertex normal of the deformed skin (a 3 mm hemisphere's centre is 1.5 mm
// off the skin). A head (headband) marker stands `offset_mm` along the normal of the neutral mesh
// and moves only with the head. On disk: `markers.csv`, header `label,vertex,offset_mm,role`.
struct LayoutMarker {
  std::string label;
  uint32_t vertex = 0;
  double offset_mm = 0.0;
  tracking::MarkerRole role = tracking::MarkerRole::kFace;
};

struct MarkerLayout {
  std::vector<LayoutMarker> markers;
};

// Errors name the source and line. Vertices must lie below `vertex_count`; labels are unique and
// non-empty; role is `face` or `head`.
Result<MarkerLayout> ParseMarkerLayoutCsv(std::string_view text,
                                          std::string_view source,
                                          size_t vertex_count);
Result<MarkerLayout> ReadMarkerLayoutCsv(const std::filesystem::path& path, size_t vertex_count);

// The layout's face markers as a marker set (headband markers are not on the skin): each on a
// triangle around its vertex, at that vertex, at its offset. `mesh_name` is recorded in the set.
retarget::MarkerSet MarkerSetFromLayout(const face::FaceMesh& mesh,
                                        std::string mesh_name,
                                        const MarkerLayout& layout);

// kNone: a perfect capture. kDefault: the rates of the report's takes (106 markers at 120 fps, up
// to 910 trajectories and 200 overlap markers). kHeavy: about three times those, longer gaps, twice
// the noise and a stretch where the headband is mostly hidden.
enum class FaultLevel { kNone, kDefault, kHeavy };

Result<FaultLevel> ParseFaultLevel(std::string_view name);  // "none", "default", "heavy"
const char* FaultLevelName(FaultLevel level);

struct SimulationOptions {
  double seconds = 30.0;  // length of the take (s), > 0
  uint64_t seed = 1;      // the same seed gives the same take, bit for bit
  FaultLevel faults = FaultLevel::kDefault;
  double rate_hz = 120.0;  // capture rate (frames/s), 1 to 1000
  // Called after each simulated second with the frames done so far and the total.
  std::function<void(int64_t frames_done, int64_t frames_total)> progress;

  Status Validate() const;
};

struct FaultCounts {
  int64_t raw_trajectories = 0;        // point slots in the raw take, all kinds
  int64_t marker_trajectories = 0;     // pieces of real markers (breaks and gaps split them)
  int64_t duplicate_trajectories = 0;  // overlap points 0.1-0.9 mm from a marker
  int64_t ghost_trajectories = 0;      // short-lived points off the face
  int64_t occlusions = 0;              // runs of hidden frames of one marker
  int64_t zero_gap_breaks = 0;         // a new trajectory with no frame missing
  int64_t occluded_samples = 0;        // marker-frames hidden from the raw take
  int64_t swaps = 0;                   // two neighbours' trajectories exchange markers
  int64_t jitter_spikes = 0;           // one-frame jumps of ~3 mm
  int64_t head_hidden_frames = 0;      // frames with fewer than 3 headband markers seen
};

enum class TrajectoryKind { kMarker, kDuplicate, kGhost };

// Where one raw point slot came from: the answer key for labeling.
struct RawTrajectory {
  TrajectoryKind kind = TrajectoryKind::kMarker;
  int64_t first_frame = 0, last_frame = 0;  // inclusive; the slot is valid exactly there
  // (frame, layout marker) from which frame on the points belong to which marker, in frame order;
  // a swap starts a new piece. A duplicate has one piece, the marker it doubles; a ghost none.
  std::vector<std::pair<int64_t, uint32_t>> pieces;
};

struct SimulatedCapture {
  // Labeled ground truth, the layout's labels in its order, in the capture volume's frame (mm, Z
  // up). Every sample is valid and holds the marker's true, noise-free position, also while the
  // raw take has lost it. Samples the raw take observed have the observation's residual (> 0) and
  // camera mask (!= 0); hidden ones residual_mm = 0 and camera_mask = 0.
  Session truth;
  // Unlabeled trajectories as a capture system exports them: each piece of a broken trajectory,
  // each duplicate and each ghost is its own slot, labelled "*0", "*1", ... in order of first
  // frame, valid only where that trajectory exists. Observations carry noise and jitter.
  Session raw;
  std::vector<RawTrajectory> trajectories;  // one per raw slot
  // Marker positions at frame 0, the reference frame (neutral face, every marker seen), with roles.
  tracking::MarkerTemplate marker_template;
  // True head motion: x_frame = R x_frame0 + t, so frame 0 is the identity; every frame valid.
  tracking::HeadTrack head;
  FaultCounts counts;
};

// Performs a take on `rig` (built on its mesh) with `layout`'s markers. The performance (face and
// head) depends only on the seed and the length, so a seed gives the same truth at every fault
// level. Memory: the raw take is dense, about 40 bytes per slot per frame (30 s at `default`, about
// 150 MB).
Result<SimulatedCapture> SimulateCapture(const face::FaceRig& rig,
                                         const MarkerLayout& layout,
                                         const SimulationOptions& options);

}  // namespace mimic::app
