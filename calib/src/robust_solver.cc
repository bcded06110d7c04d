#include "robust_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace mimic::calib {

Status RobustSchedule::Validate() const {
  if (huber_px.empty()) return InvalidArgument("robust schedule: huber_px needs at least one round");
  for (double h : huber_px) {
    if (!(h > 0.0) || !std::isfinite(h)) {
      return InvalidArgument("robust schedule: every huber_px threshold must be a finite number > 0");
    }
  }
  if (!(outlier_factor > 0.0)) return InvalidArgument("robust schedule: outlier_factor must be > 0");
  if (max_iterations < 1) return InvalidArgument("robust schedule: max_iterations must be >= 1");
  if (!(function_tolerance > 0.0)) return InvalidArgument("robust schedule: function_tolerance must be > 0");
  return Status::Ok();
}

namespace internal {

PoseBlock ToPoseBlock(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  const Eigen::Vector3d& t = pose.translation();
  return {q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z()};
}

Eigen::Isometry3d FromPoseBlock(const PoseBlock& b) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Quaterniond(b[0], b[1], b[2], b[3]).normalized().toRotationMatrix();
  pose.translation() = Eigen::Vector3d(b[4], b[5], b[6]);
  return pose;
}

IntrinsicsBlock ToIntrinsicsBlock(const CameraIntrinsics& in) {
  const auto& d = in.distortion;
  return {in.fx, in.fy, in.cx, in.cy, d[0], d[1], d[2], d[3], d[4]};
}

void FromIntrinsicsBlock(const IntrinsicsBlock& b, CameraIntrinsics* in) {
  in->fx = b[0];
  in->fy = b[1];
  in->cx = b[2];
  in->cy = b[3];
  for (int i = 0; i < 5; ++i) in->distortion[size_t(i)] = b[size_t(4 + i)];
}

std::vector<int> HeldIntrinsics(const IntrinsicsRefinement& r) {
  std::vector<int> held;
  if (!r.focal) held.insert(held.end(), {0, 1});
  if (!r.principal_point) held.insert(held.end(), {2, 3});
  if (!r.radial) held.insert(held.end(), {4, 5});
  if (!r.tangential) held.insert(held.end(), {6, 7});
  if (!r.k3) held.push_back(8);
  return held;
}

std::string CameraName(std::span<const CameraModel> cameras, int index) {
  std::string name = "camera " + std::to_string(index);
  if (index >= 0 && size_t(index) < cameras.size() && !cameras[size_t(index)].id.empty()) {
    name += " ('" + cameras[size_t(index)].id + "')";
  }
  return name;
}

void RobustSolver::AddBlock(double* values, ceres::Manifold* manifold, bool constant, bool eliminate) {
  blocks_.push_back({values, manifold, constant, eliminate});
}

void RobustSolver::AddObservation(int camera, ceres::CostFunction* cost, std::vector<double*> blocks) {
  observations_.push_back({camera, std::unique_ptr<ceres::CostFunction>(cost), std::move(blocks)});
}

ceres::Manifold* RobustSolver::Own(std::unique_ptr<ceres::Manifold> manifold) {
  manifolds_.push_back(std::move(manifold));
  return manifolds_.back().get();
}

double RobustSolver::Error(int index) const {
  const Observation& o = observations_[size_t(index)];
  double residual[2];
  if (!o.cost->Evaluate(o.blocks.data(), residual, nullptr)) return std::numeric_limits<double>::infinity();
  const double e = std::hypot(residual[0], residual[1]);
  return std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
}

Status RobustSolver::Solve(const RobustSchedule& schedule, const std::string& what, SolveReport* report) {
  MIMIC_RETURN_IF_ERROR(schedule.Validate());
  const auto start = std::chrono::steady_clock::now();
  *report = SolveReport{};
  report->cameras.assign(size_t(camera_count_), CameraFit{});

  // A start that puts a point behind its camera cannot be linearized there; such observations
  // (a wrong PnP branch, a mislabelled sighting) are outliers before the first round.
  for (int i = 0; i < observation_count(); ++i) {
    if (!std::isfinite(Error(i))) observations_[size_t(i)].active = false;
  }

  bool converged = false;
  for (size_t round = 0; round < schedule.huber_px.size(); ++round) {
    const double huber = schedule.huber_px[round];
    if (round > 0) {
      bool dropped = false;
      double largest = 0.0;
      for (int i = 0; i < observation_count(); ++i) {
        if (!active(i)) continue;
        const double e = Error(i);
        if (e > schedule.outlier_factor * huber) {
          observations_[size_t(i)].active = false;
          dropped = true;
        } else {
          largest = std::max(largest, e);
        }
      }
      // Every residual inside the new threshold (and so inside the last one) with none dropped: the
      // loss is quadratic at all of them in both rounds, so the last solution is this round's too.
      if (!dropped && largest <= huber && converged) continue;
    }
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    ceres::HuberLoss loss(huber);
    int used = 0;
    for (Observation& o : observations_) {
      if (!o.active) continue;
      problem.AddResidualBlock(o.cost.get(), &loss, o.blocks);
      ++used;
    }
    if (used == 0) return FailedPrecondition(what + ": no observation left to fit");

    // The per-view (per-wand-frame) blocks are eliminated first, leaving a camera-sized system.
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (const Block& b : blocks_) {
      if (!problem.HasParameterBlock(b.values)) continue;
      if (b.manifold) problem.SetManifold(b.values, b.manifold);
      if (b.constant) problem.SetParameterBlockConstant(b.values);
      ordering->AddElementToGroup(b.values, b.eliminate ? 0 : 1);
    }
    ceres::Solver::Options options;
    // COLMAP's rule: the dense Schur complement is the fastest while the cameras are few.
    options.linear_solver_type = camera_count_ <= 50 ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
    options.linear_solver_ordering = ordering;
    options.num_threads = 1;
    options.max_num_iterations = schedule.max_iterations;
    options.function_tolerance = schedule.function_tolerance;
    options.logging_type = ceres::SILENT;
    options.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      return FailedPrecondition(what + ": round " + std::to_string(round + 1) +
                                " failed: " + summary.message);
    }
    report->iterations += int(summary.iterations.size()) - 1;
    ++report->rounds;
    converged = summary.termination_type == ceres::CONVERGENCE;
  }
  report->converged = converged;

  std::vector<double> sum_squared(size_t(camera_count_), 0.0);
  double total_squared = 0.0;
  for (int i = 0; i < observation_count(); ++i) {
    const Observation& o = observations_[size_t(i)];
    CameraFit& fit = report->cameras[size_t(o.camera)];
    if (!o.active) {
      ++fit.rejected;
      ++report->rejected;
      continue;
    }
    const double e = Error(i);
    ++fit.observations;
    ++report->observations;
    sum_squared[size_t(o.camera)] += e * e;
    total_squared += e * e;
  }
  for (int c = 0; c < camera_count_; ++c) {
    CameraFit& fit = report->cameras[size_t(c)];
    if (fit.observations > 0) fit.rms_px = std::sqrt(sum_squared[size_t(c)] / fit.observations);
  }
  if (report->observations > 0) report->rms_px = std::sqrt(total_squared / report->observations);
  report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return Status::Ok();
}

}  // namespace internal
}  // namespace mimic::calib
