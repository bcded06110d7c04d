#include "mimic/retarget/activation_solver.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace mimic::retarget {
namespace {

// Samples of the jaw's and lids' effect over their range: with cubic interpolation between them
// the tabulated model agrees with the rig to well under the markers' noise.
constexpr int kTableSamples = 21;

}  // namespace

Status ActivationSolveOptions::Validate() const {
  if (!(ridge_mm2 >= 0.0) || !(smoothness_mm2 >= 0.0))
    return InvalidArgument("activation solve: the ridge and smoothness weights must be non-negative");
  if (!(huber_mm > 0.0)) return InvalidArgument("activation solve: the Huber threshold must be positive");
  if (max_iterations < 1) return InvalidArgument("activation solve: at least one iteration is needed");
  if (!(tolerance > 0.0)) return InvalidArgument("activation solve: the tolerance must be positive");
  if (!(min_marker_share >= 0.0 && min_marker_share <= 1.0))
    return InvalidArgument("activation solve: the marker share must be within [0, 1]");
  return Status::Ok();
}

Result<std::unique_ptr<ActivationSolver>> ActivationSolver::Create(Retargeter& retargeter,
                                                                   const ActivationSolveOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<ActivationSolver> s(new ActivationSolver());
  s->options_ = options;
  const face::FaceRig& rig = retargeter.rig();
  s->neutral_ = rig.NeutralPose();

  std::unordered_map<std::string, uint32_t> index;
  const auto& markers = retargeter.marker_template().markers;
  for (size_t i = 0; i < markers.size(); ++i) index[markers[i].label] = uint32_t(i);
  for (const auto& label : retargeter.setup().driving) s->markers_.push_back(index.at(label));
  s->driving_markers_ = s->markers_.size();
  for (const auto& label : retargeter.setup().lid) s->markers_.push_back(index.at(label));
  if (s->driving_markers_ == 0)
    return FailedPrecondition("activation solve: the retargeter has no driving markers");

  // The jaw first, then every driving muscle's contraction, then their bulges, then the blinks.
  using Kind = ActivationParameter::Kind;
  const auto& muscles = rig.muscles();
  s->parameters_.push_back({Kind::kContraction, 0, muscles[0].name});
  for (uint32_t m = 1; m < muscles.size(); ++m) {
    if (muscles[m].driving && !muscles[m].rigid)
      s->parameters_.push_back({Kind::kContraction, m, muscles[m].name});
  }
  if (options.bulges) {
    for (uint32_t m = 1; m < muscles.size(); ++m) {
      if (muscles[m].driving && !muscles[m].rigid)
        s->parameters_.push_back({Kind::kBulge, m, muscles[m].name + ".bulge"});
    }
  }
  // Always present, so a mapping can name them; without lid markers they stay at rest.
  s->parameters_.push_back({Kind::kBlinkLeft, 0, "blink_l"});
  s->parameters_.push_back({Kind::kBlinkRight, 0, "blink_r"});

  // The forward model, measured on the morphed rig.
  const size_t rows = 3 * s->markers_.size();
  DrivenFrame frame;
  auto displacement_at = [&](const std::vector<double>& values, const std::vector<Eigen::Vector3f>& rest) {
    face::RigPose pose;
    s->ToPose(values, &pose);
    retargeter.Pose(pose, tracking::RigidTransform{}, &frame);
    Eigen::VectorXd d(static_cast<long>(rows));
    for (size_t m = 0; m < s->markers_.size(); ++m) {
      d.segment<3>(3 * long(m)) = (frame.virtual_markers_mm[s->markers_[m]] - rest[m]).cast<double>();
    }
    return d;
  };
  const size_t n = s->parameters_.size();
  std::vector<double> values(n, 0.0);
  std::vector<Eigen::Vector3f> rest(s->markers_.size());
  {
    face::RigPose pose = s->neutral_;
    retargeter.Pose(pose, tracking::RigidTransform{}, &frame);
    for (size_t m = 0; m < s->markers_.size(); ++m) {
      rest[m] = frame.virtual_markers_mm[s->markers_[m]];
      if (!rest[m].allFinite())
        return FailedPrecondition("activation solve: marker '" + markers[s->markers_[m]].label +
                                  "' has no virtual marker");
    }
  }
  for (size_t k = 0; k < n; ++k) {
    const ActivationParameter& p = s->parameters_[k];
    const bool tabulated = p.kind == Kind::kBlinkLeft || p.kind == Kind::kBlinkRight ||
                           (p.kind == Kind::kContraction && p.muscle == 0);
    if (!tabulated) {
      s->linear_.push_back(int(k));
      continue;
    }
    Table table;
    table.parameter = int(k);
    for (int j = 0; j < kTableSamples; ++j) {
      values[k] = double(j) / (kTableSamples - 1);
      const Eigen::VectorXd d = displacement_at(values, rest);
      table.samples.push_back(Eigen::Map<const Eigen::MatrixXd>(d.data(), 3, long(s->markers_.size())));
    }
    values[k] = 0.0;
    s->tables_.push_back(std::move(table));
  }
  s->linear_basis_.resize(long(rows), long(s->linear_.size()));
  for (size_t c = 0; c < s->linear_.size(); ++c) {
    values[size_t(s->linear_[c])] = 1.0;
    s->linear_basis_.col(long(c)) = displacement_at(values, rest);
    values[size_t(s->linear_[c])] = 0.0;
  }

  s->linear_gram_.noalias() = s->linear_basis_.transpose() * s->linear_basis_;
  s->normal_.resize(long(n), long(n));
  s->jacobian_.resize(long(rows), long(n));
  s->target_.resize(long(rows));
  s->weights_.resize(long(s->markers_.size()));
  s->marker_weight_.resize(long(s->markers_.size()));
  s->lower_ = Eigen::VectorXd::Zero(long(n));
  s->upper_ = Eigen::VectorXd::Ones(long(n));
  s->Reset();
  return s;
}

void ActivationSolver::Reset() {
  previous_ = Eigen::VectorXd::Zero(long(parameters_.size()));
  have_previous_ = false;
}

void ActivationSolver::ToPose(const std::vector<double>& values, face::RigPose* pose) const {
  *pose = neutral_;
  using Kind = ActivationParameter::Kind;
  for (size_t k = 0; k < parameters_.size(); ++k) {
    const ActivationParameter& p = parameters_[k];
    const float v = float(values[k]);
    switch (p.kind) {
      case Kind::kContraction: pose->muscles[p.muscle].contraction = v; break;
      case Kind::kBulge: pose->muscles[p.muscle].bulge = v; break;
      case Kind::kBlinkLeft: pose->blink_l = v; break;
      case Kind::kBlinkRight: pose->blink_r = v; break;
    }
  }
}

void ActivationSolver::Tabulated(
    size_t table, size_t m, double value, Eigen::Vector3d* at, Eigen::Vector3d* slope) const {
  // A cubic Hermite through the samples with central-difference tangents: smooth, so
  // Gauss-Newton sees a continuous derivative.
  const auto& samples = tables_[table].samples;
  const int last = int(samples.size()) - 1;
  const double u = std::clamp(value, 0.0, 1.0) * last;
  const int i = std::min(int(u), last - 1);
  const double s = u - i;
  auto sample = [&](int j) -> Eigen::Vector3d { return samples[size_t(j)].col(long(m)); };
  auto tangent = [&](int j) -> Eigen::Vector3d {
    if (j == 0) return sample(1) - sample(0);
    if (j == last) return sample(last) - sample(last - 1);
    return 0.5 * (sample(j + 1) - sample(j - 1));
  };
  const Eigen::Vector3d p0 = sample(i), p1 = sample(i + 1), m0 = tangent(i), m1 = tangent(i + 1);
  const double s2 = s * s, s3 = s2 * s;
  *at = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1;
  *slope =
      ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * m1) *
      double(last);
}

void ActivationSolver::Predict(const std::vector<double>& values,
                               std::vector<Eigen::Vector3d>* displacement) const {
  displacement->assign(markers_.size(), Eigen::Vector3d::Zero());
  for (size_t m = 0; m < markers_.size(); ++m) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    for (size_t c = 0; c < linear_.size(); ++c) {
      d += linear_basis_.block<3, 1>(3 * long(m), long(c)) * values[size_t(linear_[c])];
    }
    for (size_t t = 0; t < tables_.size(); ++t) {
      Eigen::Vector3d at, slope;
      Tabulated(t, m, values[size_t(tables_[t].parameter)], &at, &slope);
      d += at;
    }
    (*displacement)[m] = d;
  }
}

void ActivationSolver::Solve(const StabilizedFrame& frame, ActivationFrame* out) {
  const long n = long(parameters_.size());
  rows_.clear();
  size_t driving_seen = 0;
  for (size_t m = 0; m < markers_.size(); ++m) {
    const uint32_t i = markers_[m];
    if (i >= frame.observed.size() || !frame.observed[i] || !frame.displacement_mm[i].allFinite()) continue;
    rows_.push_back(uint32_t(m));
    if (m < driving_markers_) ++driving_seen;
  }
  out->markers = rows_.size();
  out->iterations = 0;
  out->qp_iterations = 0;
  out->held =
      double(driving_seen) < options_.min_marker_share * double(driving_markers_) || driving_seen == 0;
  values_ = previous_;
  if (!out->held) {
    const long r = 3 * long(rows_.size());
    // Views of the first rows of buffers sized for every marker: no allocation per frame.
    auto jacobian = jacobian_.topRows(r);
    auto target = target_.head(r);
    // The linear columns do not change over the iterations; the tabulated ones are re-linearised.
    jacobian.setZero();
    for (size_t q = 0; q < rows_.size(); ++q) {
      for (size_t c = 0; c < linear_.size(); ++c) {
        jacobian_.block<3, 1>(3 * long(q), linear_[c]) =
            linear_basis_.block<3, 1>(3 * long(rows_[q]), long(c));
      }
    }
    const double smoothness = have_previous_ ? options_.smoothness_mm2 : 0.0;
    for (int iteration = 0; iteration < options_.max_iterations; ++iteration) {
      for (size_t q = 0; q < rows_.size(); ++q) {
        Eigen::Vector3d observed = frame.displacement_mm[markers_[rows_[q]]].cast<double>();
        for (size_t t = 0; t < tables_.size(); ++t) {
          const int k = tables_[t].parameter;
          Eigen::Vector3d at, slope;
          Tabulated(t, rows_[q], values_[k], &at, &slope);
          jacobian_.block<3, 1>(3 * long(q), k) = slope;
          observed -= at - slope * values_[k];
        }
        target_.segment<3>(3 * long(q)) = observed;
        const double miss = (jacobian_.middleRows<3>(3 * long(q)) * values_ - observed).norm();
        weights_[long(q)] = miss <= options_.huber_mm ? 1.0 : options_.huber_mm / miss;
      }
      for (size_t q = 0; q < rows_.size(); ++q) {
        const double w = std::sqrt(weights_[long(q)]);
        jacobian_.middleRows<3>(3 * long(q)) *= w;
        target_.segment<3>(3 * long(q)) *= w;
      }
      // The normal matrix. Its linear block is the precomputed Gram matrix of every marker at
      // full weight, less what the frame's missing and down-weighted markers take away: a few
      // rank-3 updates instead of a product over every marker, per iteration.
      marker_weight_.setZero();
      for (size_t q = 0; q < rows_.size(); ++q) marker_weight_[rows_[q]] = weights_[long(q)];
      linear_normal_ = linear_gram_;
      for (size_t m = 0; m < markers_.size(); ++m) {
        const double shortfall = 1.0 - marker_weight_[long(m)];
        if (shortfall <= 0.0) continue;
        const auto block = linear_basis_.middleRows<3>(3 * long(m));
        linear_normal_.noalias() -= shortfall * (block.transpose() * block);
      }
      for (size_t i = 0; i < linear_.size(); ++i) {
        for (size_t j = 0; j < linear_.size(); ++j)
          normal_(linear_[i], linear_[j]) = linear_normal_(long(i), long(j));
      }
      for (const Table& table : tables_) {
        const int k = table.parameter;
        tabulated_column_.noalias() = jacobian.transpose() * jacobian.col(k);
        normal_.col(k) = tabulated_column_;
        normal_.row(k) = tabulated_column_.transpose();
      }
      normal_.diagonal().array() += options_.ridge_mm2 + smoothness;
      rhs_.noalias() = jacobian.transpose() * target;
      rhs_ += smoothness * previous_;
      // Undo the weights on the linear columns for the next iteration's fresh weights.
      for (size_t q = 0; q < rows_.size(); ++q) {
        const double w = std::sqrt(weights_[long(q)]);
        jacobian_.middleRows<3>(3 * long(q)) /= w;
      }
      step_values_ = values_;
      out->qp_iterations += qp_.Solve(normal_, rhs_, lower_, upper_, &step_values_).iterations;
      const double moved = (step_values_ - values_).cwiseAbs().maxCoeff();
      values_ = step_values_;
      ++out->iterations;
      if (moved < options_.tolerance) break;
    }
    previous_ = values_;
    have_previous_ = true;
  }
  out->values.assign(values_.data(), values_.data() + n);
  ToPose(out->values, &out->pose);
  // The fit's residual through the full model at the answer.
  double sum = 0.0;
  if (!rows_.empty()) {
    Predict(out->values, &predicted_);
    for (uint32_t m : rows_)
      sum += (predicted_[m] - frame.displacement_mm[markers_[m]].cast<double>()).squaredNorm();
    sum /= double(rows_.size());
  }
  out->rms_mm = std::sqrt(sum);
}

}  // namespace mimic::retarget
