#include "mimic/retarget/morph_basis.h"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <string>

namespace mimic::retarget {
namespace {

// Frames projected or measured at once: one matrix product each, about 26 MB of the ICT head's
// moving vertices.
constexpr int64_t kBlockFrames = 128;

struct Eigenpairs {
  Eigen::MatrixXd vectors;  // as columns
  Eigen::VectorXd values;
};

// The `count` leading eigenpairs of a symmetric matrix, largest first.
Eigenpairs Leading(const Eigen::MatrixXd& symmetric, Eigen::Index count) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(symmetric);
  return {solver.eigenvectors().rightCols(count).rowwise().reverse(),
          solver.eigenvalues().tail(count).reverse()};
}

}  // namespace

Status MorphBasisOptions::Validate() const {
  if (targets < 0) return InvalidArgument("morph basis: targets must be 0 (the fewest that do) or more");
  if (!(max_rms_error_mm > 0.0) || !std::isfinite(max_rms_error_mm))
    return InvalidArgument("morph basis: max_rms_error_mm must be positive");
  if (max_targets < 1) return InvalidArgument("morph basis: max_targets must be at least 1");
  if (basis_frames < 1) return InvalidArgument("morph basis: basis_frames must be at least 1");
  if (!(moved_threshold_mm >= 0.0) || !std::isfinite(moved_threshold_mm))
    return InvalidArgument("morph basis: moved_threshold_mm must be 0 or more");
  return Status::Ok();
}

Result<MorphBasisBuilder> MorphBasisBuilder::Create(size_t vertex_count, const MorphBasisOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  MorphBasisBuilder builder;
  builder.options_ = options;
  builder.vertex_count_ = vertex_count;
  builder.slot_.assign(vertex_count, -1);
  return builder;
}

Status MorphBasisBuilder::AddFrame(std::span<const Eigen::Vector3f> displacement_mm) {
  const std::string frame = "morph basis: frame " + std::to_string(frames_.size());
  if (displacement_mm.size() != vertex_count_) {
    return InvalidArgument(frame + ": " + std::to_string(displacement_mm.size()) +
                           " displacements for a mesh of " + std::to_string(vertex_count_) + " vertices");
  }
  for (size_t v = 0; v < vertex_count_; ++v) {
    if (!displacement_mm[v].allFinite())
      return InvalidArgument(frame + ": vertex " + std::to_string(v) + " is not finite");
  }
  const float threshold_sq = float(options_.moved_threshold_mm * options_.moved_threshold_mm);
  for (size_t v = 0; v < vertex_count_; ++v) {
    const Eigen::Vector3f& d = displacement_mm[v];
    if (slot_[v] < 0 && d.squaredNorm() > threshold_sq) {
      slot_[v] = int32_t(moved_.size());
      moved_.push_back(uint32_t(v));
    }
  }
  // Gathered in a scratch buffer that stays in cache, then copied once into the frame's own.
  scratch_.resize(3 * moved_.size());
  double squared_norm = 0.0;
  for (size_t s = 0; s < moved_.size(); ++s) {
    const Eigen::Vector3f& d = displacement_mm[moved_[s]];
    for (int c = 0; c < 3; ++c) scratch_[3 * s + size_t(c)] = d[c];
    squared_norm += d.cast<double>().squaredNorm();
  }
  frames_.emplace_back(scratch_.begin(), scratch_.end());
  squared_norms_.push_back(squared_norm);
  return Status::Ok();
}

void MorphBasisBuilder::FillColumn(int64_t frame, Eigen::Ref<Eigen::VectorXf> column) const {
  const std::vector<float>& stored = frames_[size_t(frame)];
  const Eigen::Index known = Eigen::Index(stored.size());
  column.head(known) = Eigen::Map<const Eigen::VectorXf>(stored.data(), known);
  column.tail(column.size() - known).setZero();
}

void MorphBasisBuilder::FillBlock(int64_t first, int64_t count, Eigen::MatrixXf* block) const {
  block->resize(Eigen::Index(3 * moved_.size()), count);
  for (int64_t j = 0; j < count; ++j) FillColumn(first + j, block->col(j));
}

Result<MorphBasis> MorphBasisBuilder::Build(const MorphBasisProgress& progress) const {
  const int64_t frame_count = frames();
  if (frame_count == 0) return FailedPrecondition("morph basis: no frames to make morph targets from");
  MorphBasis basis;
  basis.frames = frame_count;
  basis.moved_vertices = moved_;
  std::sort(basis.moved_vertices.begin(), basis.moved_vertices.end());
  basis.frame_rms_error_mm.assign(size_t(frame_count), 0.0f);
  const size_t moved = moved_.size();
  if (moved == 0) {
    if (options_.targets > 0) {
      return FailedPrecondition("morph basis: no vertex moves in the " + std::to_string(frame_count) +
                                " frames: nothing to make " + std::to_string(options_.targets) +
                                " targets of");
    }
    return basis;
  }
  const Eigen::Index rows = Eigen::Index(3 * moved);
  const int64_t rank_limit = std::min<int64_t>(frame_count, rows);
  if (options_.targets > rank_limit) {
    return InvalidArgument("morph basis: " + std::to_string(options_.targets) + " targets asked for, but " +
                           std::to_string(frame_count) + " frames of " + std::to_string(moved) +
                           " moving vertices give at most " + std::to_string(rank_limit));
  }
  const int64_t sampled =
      std::min<int64_t>(frame_count, std::max<int64_t>(options_.basis_frames, options_.targets));
  const int64_t most = options_.targets > 0 ? options_.targets
                                            : std::min({int64_t(options_.max_targets), rank_limit, sampled});
  const double goal_sq = options_.max_rms_error_mm * options_.max_rms_error_mm * double(moved);

  // The basis of the sampled frames from their Gram matrix (frames x frames, small), which gives
  // the same leading directions as the SVD of the tall displacement matrix for a fraction of the
  // cost. Uncentred: the neutral face stays at weight 0.
  if (progress) progress("basis", 0, sampled);
  Eigen::MatrixXf sample(rows, sampled);
  for (int64_t i = 0; i < sampled; ++i) {
    const int64_t f =
        sampled == 1 ? 0 : int64_t(std::llround(double(i) * double(frame_count - 1) / double(sampled - 1)));
    FillColumn(f, sample.col(i));
  }
  Eigen::MatrixXf gram(sampled, sampled);
  gram.setZero();
  gram.selfadjointView<Eigen::Lower>().rankUpdate(sample.transpose());
  const Eigenpairs sampled_basis =
      Leading(gram.selfadjointView<Eigen::Lower>().toDenseMatrix().cast<double>(), most);
  if (progress) progress("basis", sampled, sampled);

  // How many directions the sampled frames need (a sampled frame's projection on direction k is
  // sqrt(lambda_k) v_k): with a margin for the frames between them, the span to project the take
  // on, widened to `most` if that proves too few.
  int64_t span = most;
  if (options_.targets == 0) {
    Eigen::VectorXd residual = gram.diagonal().cast<double>();
    for (int64_t k = 0; k < most; ++k) {
      if (residual.maxCoeff() < goal_sq) {
        span = std::min(most, 2 * k + 8);
        break;
      }
      residual -= sampled_basis.values[k] * sampled_basis.vectors.col(k).cwiseAbs2();
    }
  }

  Eigen::MatrixXf q, block;
  Eigen::MatrixXd weights;
  int64_t chosen = 0;
  while (true) {
    // Orthonormal, whatever the Gram's rounding did to the weaker directions: the weights are then
    // true projections and the errors true errors.
    Eigen::HouseholderQR<Eigen::MatrixXf> qr(sample * sampled_basis.vectors.leftCols(span).cast<float>());
    q = qr.householderQ() * Eigen::MatrixXf::Identity(rows, span);

    // Every frame on that basis, then the basis turned within its span to the principal
    // directions of all frames (Rayleigh-Ritz), so the first K targets are the best K for the take.
    Eigen::MatrixXf projections(span, frame_count);
    for (int64_t first = 0; first < frame_count; first += kBlockFrames) {
      const int64_t count = std::min(kBlockFrames, frame_count - first);
      FillBlock(first, count, &block);
      projections.middleCols(first, count).noalias() = q.transpose() * block;
      if (progress) progress("projecting", first + count, frame_count);
    }
    const Eigen::MatrixXd projections_d = projections.cast<double>();
    const Eigen::MatrixXd turn = Leading(projections_d * projections_d.transpose(), span).vectors;
    q = q * turn.cast<float>();
    weights = turn.transpose() * projections_d;

    // The fewest targets whose worst frame is within the goal: a frame's squared error with K
    // targets is its squared norm less its first K squared weights.
    chosen = span;
    if (options_.targets > 0) break;
    basis.met_goal = false;
    Eigen::VectorXd residual = Eigen::Map<const Eigen::VectorXd>(squared_norms_.data(), frame_count);
    for (int64_t k = 0; k <= span; ++k) {
      if (residual.maxCoeff() < goal_sq) {
        chosen = k;
        basis.met_goal = true;
        break;
      }
      if (k < span) residual -= weights.row(k).transpose().cwiseAbs2();
    }
    if (basis.met_goal || span == most) break;
    span = most;
  }

  // Each target scaled so its weights reach 1 and stay within [-1, 1].
  const auto k_count = Eigen::Index(chosen);
  Eigen::VectorXd scale(k_count);
  for (Eigen::Index k = 0; k < k_count; ++k) {
    Eigen::Index at = 0;
    const double peak = weights.row(k).cwiseAbs().maxCoeff(&at);
    scale[k] = peak > 0.0 ? std::copysign(peak, weights(k, at)) : 1.0;
  }
  basis.targets_mm.assign(size_t(chosen),
                          std::vector<Eigen::Vector3f>(vertex_count_, Eigen::Vector3f::Zero()));
  for (Eigen::Index k = 0; k < k_count; ++k) {
    for (size_t s = 0; s < moved; ++s) {
      basis.targets_mm[size_t(k)][moved_[s]] =
          (q.col(k).segment<3>(Eigen::Index(3 * s)).cast<double>() * scale[k]).cast<float>();
    }
  }
  basis.weights.resize(size_t(frame_count * chosen));
  for (int64_t f = 0; f < frame_count; ++f) {
    for (Eigen::Index k = 0; k < k_count; ++k)
      basis.weights[size_t(f * chosen + k)] = float(weights(k, f) / scale[k]);
  }

  // The errors measured on the reconstructed frames, so the maximum over vertices is known too.
  const Eigen::MatrixXf basis_k = q.leftCols(k_count);
  const Eigen::MatrixXf weights_k = weights.topRows(k_count).cast<float>();
  for (int64_t first = 0; first < frame_count; first += kBlockFrames) {
    const int64_t count = std::min(kBlockFrames, frame_count - first);
    FillBlock(first, count, &block);
    if (k_count > 0) block.noalias() -= basis_k * weights_k.middleCols(first, count);
    for (int64_t j = 0; j < count; ++j) {
      const auto vertex_errors = block.col(j).reshaped(3, Eigen::Index(moved)).colwise().squaredNorm();
      const double rms = std::sqrt(vertex_errors.cast<double>().sum() / double(moved));
      basis.frame_rms_error_mm[size_t(first + j)] = float(rms);
      if (rms > basis.max_rms_error_mm) {
        basis.max_rms_error_mm = rms;
        basis.worst_frame = first + j;
      }
      Eigen::Index at = 0;
      const double vertex_error = std::sqrt(double(vertex_errors.maxCoeff(&at)));
      if (vertex_error > basis.max_vertex_error_mm) {
        basis.max_vertex_error_mm = vertex_error;
        basis.worst_vertex = moved_[size_t(at)];
      }
    }
    if (progress) progress("measuring", first + count, frame_count);
  }
  return basis;
}

}  // namespace mimic::retarget
