// How well the rig explains an artist's target shape, and tuning of the rig file's numbers towards
// a set of such targets: the automatic counterpart of the report's "the muscle shape is fine tuned
// by hand". Targets share the rig mesh's topology (a target is "neutral + per-vertex delta").
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/rig.h"

namespace mimic::face {

struct TargetShape {
  std::string name;
  std::vector<std::string> muscles;  // contracted together by one activation level
  bool blink_left = false;           // the left lid closes by the same level
  double goal = 0.5;                 // the normalised residual to reach
  FaceMesh mesh;
};

struct TargetFit {
  float activation = 0.0f;
  // |d_rig - d_target| / |d_target| over every vertex, at the best activation in [0, 1].
  double residual = 0.0;
};

// Where a function that is unimodal on [low, high] is smallest, to within (high - low) * 0.618^iterations.
float GoldenSectionMinimum(const std::function<double(float)>& f, float low, float high, int iterations);

// The best single activation level for `target` and the residual there.
Result<TargetFit> FitTargetShape(const FaceRig& rig, const TargetShape& target);

// The rig file's "fit_targets" list, each target OBJ read from `dir` as the rig mesh is read.
Result<std::vector<TargetShape>> ReadFitTargets(std::string_view rig_json,
                                                std::string_view source,
                                                const std::filesystem::path& dir,
                                                const FaceMesh& neutral,
                                                float unit_to_mm);

struct TuningOptions {
  int rounds = 2;  // each halves the step sizes
  // JSON pointers of the numbers to tune; empty tunes every muscle's and the jaw's falloff,
  // offset and contraction numbers, the lids and the skin smoothing strength.
  std::vector<std::string> only;
  std::function<void(const std::string&)> progress;  // one line per accepted change
};

struct TuningReport {
  std::string rig_json;  // the tuned rig file
  std::vector<TargetFit> fits;
  int rigs_built = 0;
};

// Coordinate descent over numbers of the rig file, minimising the sum over targets of
// (residual / goal)^4, so the target farthest from its goal leads.
Result<TuningReport> TuneRig(std::string_view rig_json,
                             std::string_view source,
                             const FaceMesh& neutral,
                             const std::vector<TargetShape>& targets,
                             const TuningOptions& options);

}  // namespace mimic::face
