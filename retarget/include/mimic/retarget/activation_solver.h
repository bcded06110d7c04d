// Muscle activations from markers: per frame, the contractions, bulges, jaw opening and blinks
// whose face, through the rig's own forward model, best reproduces the head-stabilized marker
// displacements. The motion becomes editable keys and a performance portable to other faces.
//
// The rig is linear in every contraction and bulge (each muscle's field scales with it, the fields
// add, the skin map is linear), so each of them is one column of marker displacement per unit of
// activation, measured on the morphed rig. The jaw and the lids turn, so their effect is tabulated
// over their range and interpolated. A frame is then a small bounded nonlinear least-squares
// problem: Gauss-Newton on the tabulated terms, each step an exact bounded quadratic solve (all
// values within [0, 1]), with a ridge towards rest and a pull towards the previous frame, markers
// far off the fit down-weighted (Huber) so that one mislabeled marker cannot drive the face.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mimic/core/box_qp.h"
#include "mimic/core/status.h"
#include "mimic/face/rig.h"
#include "mimic/retarget/retargeter.h"

namespace mimic::retarget {

struct ActivationSolveOptions {
  // Weights of the priors, in mm^2 of marker error per unit of activation squared (a unit moves a
  // marker set by a few to tens of millimetres, summed over the markers it moves).
  double ridge_mm2 = 0.5;        // towards rest: the least activation that explains the markers
  double smoothness_mm2 = 20.0;  // towards the previous frame
  double huber_mm = 3.0;         // markers off the fit by more count linearly, not squared
  int max_iterations = 8;        // Gauss-Newton iterations per frame
  double tolerance = 1e-4;       // stop when no value moves more than this
  bool bulges = true;            // solve bulges as well as contractions
  // A frame with fewer of the driving markers than this share keeps the previous activations.
  double min_marker_share = 0.5;

  Status Validate() const;
};

// One value the solver finds.
struct ActivationParameter {
  enum class Kind : uint8_t { kContraction, kBulge, kBlinkLeft, kBlinkRight };
  Kind kind = Kind::kContraction;
  uint32_t muscle = 0;  // contraction and bulge: the rig muscle (0, the jaw, is its opening)
  std::string name;     // "zygomatic_major_l", "zygomatic_major_l.bulge", "jaw", "blink_l"
};

struct ActivationFrame {
  face::RigPose pose;          // the solved values; gaze and tongue at rest
  std::vector<double> values;  // the same, one per parameter, in parameters() order
  int iterations = 0;          // Gauss-Newton iterations taken
  int qp_iterations = 0;       // active-set iterations over them
  double rms_mm = 0.0;         // observed markers against the model's, model frame
  size_t markers = 0;          // markers the frame used
  bool held = false;           // too few markers: the previous activations were kept
};

class ActivationSolver {
 public:
  // Measures the forward model on the retargeter's morphed rig (a few dozen rig evaluations).
  // The retargeter must outlive the solver.
  static Result<std::unique_ptr<ActivationSolver>> Create(Retargeter& retargeter,
                                                          const ActivationSolveOptions& options);

  const std::vector<ActivationParameter>& parameters() const { return parameters_; }
  // Template indices of the markers the solve fits: the retargeter's driving and lid markers.
  const std::vector<uint32_t>& markers() const { return markers_; }

  // One frame; frames in time order (each warm-starts from and is pulled towards the previous).
  void Solve(const StabilizedFrame& frame, ActivationFrame* out);
  // Forgets the previous frame, as at the start of a take.
  void Reset();

  // The forward model as the solve sees it: each fitted marker's displacement (model frame, in
  // markers() order) for the values. Tests hold it against the rig itself.
  void Predict(const std::vector<double>& values, std::vector<Eigen::Vector3d>* displacement) const;

 private:
  ActivationSolver() = default;
  // A tabulated value's displacement of marker row `m` at `value`, and its derivative.
  void Tabulated(size_t table, size_t m, double value, Eigen::Vector3d* at, Eigen::Vector3d* slope) const;
  void ToPose(const std::vector<double>& values, face::RigPose* pose) const;

  ActivationSolveOptions options_;
  face::RigPose neutral_;
  std::vector<ActivationParameter> parameters_;
  std::vector<uint32_t> markers_;
  size_t driving_markers_ = 0;  // the first markers_ are driving, the rest lids
  // Per linear parameter (contractions and bulges other than the jaw's), the displacement of
  // every fitted marker at full activation: rows 3 m .. 3 m + 2 for marker m.
  std::vector<int> linear_;  // parameter indices
  Eigen::MatrixXd linear_basis_;
  Eigen::MatrixXd linear_gram_;  // linear_basis_^T linear_basis_: every marker at full weight
  // Per tabulated parameter (jaw opening, blinks), the displacements at evenly spaced values.
  struct Table {
    int parameter = 0;
    std::vector<Eigen::MatrixXd> samples;  // per sample, 3 x markers
  };
  std::vector<Table> tables_;

  // Per-frame state and scratch.
  Eigen::VectorXd previous_, values_, step_values_, lower_, upper_, rhs_;
  bool have_previous_ = false;
  Eigen::MatrixXd jacobian_, normal_, linear_normal_;
  Eigen::VectorXd target_, weights_, marker_weight_, tabulated_column_;
  std::vector<uint32_t> rows_;  // the frame's observed markers (rows into markers_)
  std::vector<Eigen::Vector3d> predicted_;
  BoxQp qp_;
};

}  // namespace mimic::retarget
