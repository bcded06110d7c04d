// Morph targets for a driven take: an uncentred principal basis of its frames' displacements from
// the rest mesh (so weight 0 on every target is the neutral face), and each frame's weights, its
// projection on that basis. For exporters (glTF) and engines that play blend shapes.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <span>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"

namespace mimic::retarget {

struct MorphBasisOptions {
  // Exactly this many targets; 0: the fewest that keep every frame's RMS error under
  // `max_rms_error_mm`.
  int targets = 0;
  double max_rms_error_mm = 0.5;  // per frame: RMS over the moved vertices of each one's error, mm
  int max_targets = 96;           // the automatic choice goes no further
  // Frames the basis is computed from, evenly spaced over the take (every frame is projected on
  // it and measured): the cost grows with their square.
  int basis_frames = 300;
  // A vertex moves when its displacement exceeds this (mm) in some frame; the others are left out
  // of the basis and of the error, and are off by at most this.
  double moved_threshold_mm = 1e-3;

  Status Validate() const;
};

struct MorphBasis {
  std::vector<uint32_t> moved_vertices;  // mesh indices of the vertices that move, ascending
  // Per target, per mesh vertex: its displacement at weight 1, mm. Each target is scaled so its
  // weights stay within [-1, 1] and reach 1.
  std::vector<std::vector<Eigen::Vector3f>> targets_mm;
  std::vector<float> weights;  // frame-major: frames x targets
  int64_t frames = 0;
  std::vector<float> frame_rms_error_mm;  // per frame, over the moved vertices
  double max_rms_error_mm = 0.0;          // the worst frame's
  double max_vertex_error_mm = 0.0;       // the worst vertex of any frame
  int64_t worst_frame = 0;                // where max_rms_error_mm is
  uint32_t worst_vertex = 0;              // mesh index: where max_vertex_error_mm is
  // The automatic choice met max_rms_error_mm within max_targets (always true for a fixed count).
  bool met_goal = true;

  size_t target_count() const { return targets_mm.size(); }
};

// Reports a long step: its name, and how far it is (frames).
using MorphBasisProgress = std::function<void(std::string_view step, int64_t done, int64_t total)>;

// Collects a take's displacements frame by frame (only the vertices that have moved so far are
// stored), then computes the basis. Not thread-safe.
class MorphBasisBuilder {
 public:
  static Result<MorphBasisBuilder> Create(size_t vertex_count, const MorphBasisOptions& options);

  // One frame's displacement from the rest mesh, one per mesh vertex, mm.
  Status AddFrame(std::span<const Eigen::Vector3f> displacement_mm);

  int64_t frames() const { return int64_t(frames_.size()); }
  size_t moved_vertex_count() const { return moved_.size(); }

  Result<MorphBasis> Build(const MorphBasisProgress& progress = {}) const;

 private:
  MorphBasisBuilder() = default;

  // A frame as a column of moved-vertex coordinates, zero where a vertex had not moved yet; frames
  // [first, first + count) as the columns of `block`.
  void FillColumn(int64_t frame, Eigen::Ref<Eigen::VectorXf> column) const;
  void FillBlock(int64_t first, int64_t count, Eigen::MatrixXf* block) const;

  MorphBasisOptions options_;
  size_t vertex_count_ = 0;
  std::vector<int32_t> slot_;    // per mesh vertex: its place among the moved ones, -1 until it moves
  std::vector<uint32_t> moved_;  // per slot: the mesh vertex, in the order they first moved
  // Per frame: the moved vertices' displacements (x, y, z per slot), for the slots known by then.
  std::vector<std::vector<float>> frames_;
  std::vector<double> squared_norms_;  // per frame, over the moved vertices
  std::vector<float> scratch_;
};

}  // namespace mimic::retarget
