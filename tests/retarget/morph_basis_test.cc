// The morph basis on synthetic takes of known rank and noise.
#include "mimic/retarget/morph_basis.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace mimic::retarget {
namespace {

// Frames of `rank` random displacement fields over the first `moving` of `vertices` vertices (mm
// scale), mixed by smooth weights of different strengths, plus Gaussian noise of `noise_mm` per
// coordinate on the moving vertices.
struct SyntheticTake {
  std::vector<std::vector<Eigen::Vector3f>> frames;
};

SyntheticTake MakeTake(size_t vertices, size_t moving, int rank, int frames, double noise_mm, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<std::vector<Eigen::Vector3f>> fields(static_cast<size_t>(rank),
                                                   std::vector<Eigen::Vector3f>(moving));
  for (auto& field : fields) {
    for (auto& d : field) d = 3.0f * Eigen::Vector3f(normal(rng), normal(rng), normal(rng));
  }
  SyntheticTake take;
  for (int f = 0; f < frames; ++f) {
    std::vector<Eigen::Vector3f> frame(vertices, Eigen::Vector3f::Zero());
    for (int r = 0; r < rank; ++r) {
      // Weaker components later, all of them well above the noise.
      const float w = std::sin(0.05f * float(f) * float(r + 1) + float(r)) / float(r + 1);
      for (size_t v = 0; v < moving; ++v) frame[v] += w * fields[size_t(r)][v];
    }
    if (noise_mm > 0.0) {
      for (size_t v = 0; v < moving; ++v) {
        frame[v] += float(noise_mm) * Eigen::Vector3f(normal(rng), normal(rng), normal(rng));
      }
    }
    take.frames.push_back(std::move(frame));
  }
  return take;
}

Result<MorphBasis> BuildBasis(const SyntheticTake& take, const MorphBasisOptions& options) {
  auto builder = MorphBasisBuilder::Create(take.frames.front().size(), options);
  if (!builder.ok()) return builder.status();
  for (const auto& frame : take.frames) MIMIC_RETURN_IF_ERROR(builder->AddFrame(frame));
  return builder->Build();
}

// The largest vertex error of frame f rebuilt from the basis.
double MaxVertexError(const MorphBasis& basis, const std::vector<Eigen::Vector3f>& frame, int64_t f) {
  double worst = 0.0;
  for (size_t v = 0; v < frame.size(); ++v) {
    Eigen::Vector3f rebuilt = Eigen::Vector3f::Zero();
    for (size_t k = 0; k < basis.target_count(); ++k)
      rebuilt += basis.weights[size_t(f) * basis.target_count() + k] * basis.targets_mm[k][v];
    worst = std::max(worst, double((rebuilt - frame[v]).norm()));
  }
  return worst;
}

TEST(MorphBasis, FindsTheRankOfANoiselessTake) {
  const SyntheticTake take = MakeTake(400, 250, 5, 300, 0.0, 1);
  auto basis = BuildBasis(take, {});
  ASSERT_TRUE(basis.ok()) << basis.status().ToString();
  EXPECT_EQ(basis->target_count(), 5u);
  EXPECT_TRUE(basis->met_goal);
  EXPECT_EQ(basis->moved_vertices.size(), 250u);
  EXPECT_EQ(basis->moved_vertices.front(), 0u);
  EXPECT_EQ(basis->moved_vertices.back(), 249u);
  EXPECT_LT(basis->max_rms_error_mm, 1e-3);
  EXPECT_LT(basis->max_vertex_error_mm, 1e-2);
  ASSERT_EQ(basis->weights.size(), 300u * 5u);
  // Weights are projections of every frame: they rebuild it.
  for (int64_t f : {0, 123, 299}) EXPECT_LT(MaxVertexError(*basis, take.frames[size_t(f)], f), 1e-2) << f;
  // Each target scaled so its weights reach 1 and stay within [-1, 1].
  for (size_t k = 0; k < 5; ++k) {
    float peak = 0.0f;
    for (int64_t f = 0; f < 300; ++f) peak = std::max(peak, std::abs(basis->weights[size_t(f) * 5 + k]));
    EXPECT_NEAR(peak, 1.0f, 1e-5f) << k;
    // A vertex that never moves has no part in any target.
    EXPECT_EQ(basis->targets_mm[k][300], Eigen::Vector3f::Zero());
  }
}

TEST(MorphBasis, StopsAtTheRankWhenTheNoiseIsUnderTheGoal) {
  // Noise of 0.1 mm a coordinate is 0.17 mm a vertex: under the 0.5 mm goal, which the signal's
  // weakest component (0.6 mm rms at its peak) is not.
  const SyntheticTake take = MakeTake(300, 300, 4, 500, 0.1, 2);
  auto basis = BuildBasis(take, {});
  ASSERT_TRUE(basis.ok()) << basis.status().ToString();
  EXPECT_EQ(basis->target_count(), 4u);
  EXPECT_LT(basis->max_rms_error_mm, 0.5);
  // What is left is the noise: the error is its size, and the worst vertex a few times more.
  EXPECT_NEAR(basis->max_rms_error_mm, 0.1 * std::sqrt(3.0), 0.05);
  EXPECT_GT(basis->max_vertex_error_mm, basis->max_rms_error_mm);
  EXPECT_LT(basis->max_vertex_error_mm, 1.0);
  for (float e : basis->frame_rms_error_mm) EXPECT_LE(e, basis->max_rms_error_mm);
}

TEST(MorphBasis, AFixedCountIsExactAndErrsMoreBelowTheRank) {
  const SyntheticTake take = MakeTake(200, 150, 6, 200, 0.0, 3);
  MorphBasisOptions options;
  options.targets = 3;
  auto three = BuildBasis(take, options);
  ASSERT_TRUE(three.ok()) << three.status().ToString();
  EXPECT_EQ(three->target_count(), 3u);
  EXPECT_TRUE(three->met_goal);
  EXPECT_GT(three->max_rms_error_mm, 0.5);
  options.targets = 9;
  auto nine = BuildBasis(take, options);
  ASSERT_TRUE(nine.ok()) << nine.status().ToString();
  EXPECT_EQ(nine->target_count(), 9u);
  EXPECT_LT(nine->max_rms_error_mm, 1e-3);
}

TEST(MorphBasis, WeightZeroIsTheNeutralFace) {
  // Every frame is one pose at some strength, never the neutral: uncentred, that is one target,
  // and a frame's weight is its strength (no mean pose is taken out).
  const SyntheticTake poses = MakeTake(100, 100, 1, 32, 0.0, 4);  // frame 31: the field at full strength
  SyntheticTake take;
  for (int f = 0; f < 50; ++f) {
    const float strength = 0.5f + 0.5f * float(f) / 49.0f;
    std::vector<Eigen::Vector3f> frame = poses.frames[31];
    for (auto& d : frame) d *= strength;
    take.frames.push_back(std::move(frame));
  }
  auto basis = BuildBasis(take, {});
  ASSERT_TRUE(basis.ok()) << basis.status().ToString();
  ASSERT_EQ(basis->target_count(), 1u);
  EXPECT_NEAR(basis->weights[0], 0.5f, 1e-5f);
  EXPECT_NEAR(basis->weights[49], 1.0f, 1e-5f);
  EXPECT_TRUE(basis->targets_mm[0][7].isApprox(take.frames[49][7], 1e-4f));
}

TEST(MorphBasis, ProjectsEveryFrameNotOnlyTheSampledOnes) {
  // A long take with the basis from 40 of its 2000 frames: every frame is still measured and rebuilt.
  const SyntheticTake take = MakeTake(300, 200, 5, 2000, 0.02, 5);
  MorphBasisOptions options;
  options.basis_frames = 40;
  auto basis = BuildBasis(take, options);
  ASSERT_TRUE(basis.ok()) << basis.status().ToString();
  EXPECT_EQ(basis->frames, 2000);
  EXPECT_EQ(basis->target_count(), 5u);
  EXPECT_EQ(basis->frame_rms_error_mm.size(), 2000u);
  EXPECT_LT(basis->max_rms_error_mm, 0.1);
  EXPECT_LT(MaxVertexError(*basis, take.frames[1001], 1001), 0.2);
}

TEST(MorphBasis, ReportsTheWorstVertexAsWellAsTheRms) {
  // One vertex jumps 3 mm in one frame: 3 / sqrt(200) = 0.21 mm rms, within the goal, so the
  // rank stays 3 and only the worst vertex shows it.
  SyntheticTake take = MakeTake(200, 200, 3, 100, 0.0, 6);
  take.frames[40][17] += Eigen::Vector3f(3.0f, 0.0f, 0.0f);
  auto basis = BuildBasis(take, {});
  ASSERT_TRUE(basis.ok()) << basis.status().ToString();
  EXPECT_EQ(basis->target_count(), 3u);
  EXPECT_EQ(basis->worst_frame, 40);
  EXPECT_LT(basis->max_rms_error_mm, 0.5);
  EXPECT_GT(basis->max_vertex_error_mm, 2.5);
}

TEST(MorphBasis, AStillTakeNeedsNoTargets) {
  SyntheticTake take;
  take.frames.assign(10, std::vector<Eigen::Vector3f>(50, Eigen::Vector3f::Zero()));
  auto basis = BuildBasis(take, {});
  ASSERT_TRUE(basis.ok()) << basis.status().ToString();
  EXPECT_EQ(basis->target_count(), 0u);
  EXPECT_TRUE(basis->moved_vertices.empty());
  EXPECT_EQ(basis->max_rms_error_mm, 0.0);
  MorphBasisOptions options;
  options.targets = 2;
  EXPECT_EQ(BuildBasis(take, options).status().code(), StatusCode::kFailedPrecondition);
}

TEST(MorphBasis, RefusesBadInput) {
  MorphBasisOptions options;
  options.targets = -1;
  EXPECT_NE(MorphBasisBuilder::Create(10, options).status().message().find("targets"), std::string::npos);
  options = {};
  options.max_rms_error_mm = 0.0;
  EXPECT_NE(MorphBasisBuilder::Create(10, options).status().message().find("max_rms_error_mm"),
            std::string::npos);

  auto builder = MorphBasisBuilder::Create(10, {});
  ASSERT_TRUE(builder.ok());
  EXPECT_EQ(builder->Build().status().code(), StatusCode::kFailedPrecondition);  // no frames
  const Status short_frame = builder->AddFrame(std::vector<Eigen::Vector3f>(9, Eigen::Vector3f::Zero()));
  EXPECT_NE(short_frame.message().find("frame 0: 9 displacements for a mesh of 10 vertices"),
            std::string::npos)
      << short_frame.message();
  std::vector<Eigen::Vector3f> frame(10, Eigen::Vector3f::Ones());
  frame[4].y() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(builder->AddFrame(frame).message().find("vertex 4 is not finite"), std::string::npos);

  // More targets than the take's rank can give: 2 frames.
  options = {};
  options.targets = 3;
  auto small = MorphBasisBuilder::Create(10, options);
  ASSERT_TRUE(small.ok());
  for (int f = 0; f < 2; ++f) {
    ASSERT_TRUE(
        small->AddFrame(std::vector<Eigen::Vector3f>(10, Eigen::Vector3f::Constant(float(f + 1)))).ok());
  }
  const Status too_many = small->Build().status();
  EXPECT_EQ(too_many.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(too_many.message().find("at most 2"), std::string::npos) << too_many.message();
}

}  // namespace
}  // namespace mimic::retarget
