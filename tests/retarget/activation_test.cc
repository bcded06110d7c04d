// Activations from markers: the solver's forward model against the rig itself, recovery of known
// poses, bounds, robustness to a mislabeled marker and to missing ones; the blendshape mapping.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "mimic/retarget/activation_solver.h"
#include "mimic/retarget/blendshape_mapping.h"
#include "support/retarget_fixtures.h"

namespace mimic::retarget {
namespace {

using testing::ShippedIctRig;

Retargeter& ShippedRetargeter() {
  static Retargeter* r = [] {
    auto created = Retargeter::Create(
        ShippedIctRig(), testing::ShippedLayoutMarkerSet(), testing::NeutralTemplate(), {});
    if (!created.ok()) {
      std::cerr << created.status().ToString() << "\n";
      std::abort();
    }
    return created.value().release();
  }();
  return *r;
}

std::unique_ptr<ActivationSolver> MakeSolver(const ActivationSolveOptions& options = {}) {
  auto s = ActivationSolver::Create(ShippedRetargeter(), options);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return std::move(s.value());
}

// A sparse random expression: a few muscles, the jaw and the lids.
std::vector<double> RandomValues(const ActivationSolver& solver, std::mt19937& random) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> values(solver.parameters().size(), 0.0);
  for (size_t k = 0; k < values.size(); ++k) {
    const auto& p = solver.parameters()[k];
    const bool bulge = p.kind == ActivationParameter::Kind::kBulge;
    if (unit(random) < (bulge ? 0.1 : 0.25)) values[k] = unit(random) * (bulge ? 0.5 : 1.0);
  }
  values[0] = 0.6 * unit(random);  // the jaw
  return values;
}

face::RigPose PoseOf(const ActivationSolver& solver, const std::vector<double>& values) {
  face::RigPose pose = ShippedIctRig().NeutralPose();
  for (size_t k = 0; k < values.size(); ++k) {
    const auto& p = solver.parameters()[k];
    const float v = float(values[k]);
    switch (p.kind) {
      case ActivationParameter::Kind::kContraction: pose.muscles[p.muscle].contraction = v; break;
      case ActivationParameter::Kind::kBulge: pose.muscles[p.muscle].bulge = v; break;
      case ActivationParameter::Kind::kBlinkLeft: pose.blink_l = v; break;
      case ActivationParameter::Kind::kBlinkRight: pose.blink_r = v; break;
    }
  }
  return pose;
}

// The captured markers of a performer making `pose` with the head at `head`: the template's
// neutral moved by the rig's virtual-marker motion, the headband rigidly.
std::vector<Eigen::Vector3d> CaptureOf(const face::RigPose& pose, const tracking::RigidTransform& head) {
  Retargeter& r = ShippedRetargeter();
  DrivenFrame posed, rest;
  r.Pose(pose, head, &posed);
  r.Pose(ShippedIctRig().NeutralPose(), head, &rest);
  const auto& markers = r.marker_template().markers;
  std::vector<Eigen::Vector3d> capture(markers.size());
  for (size_t i = 0; i < markers.size(); ++i) {
    capture[i] = head.Apply(markers[i].position_mm);
    if (posed.virtual_markers_capture_mm[i].allFinite())
      capture[i] += posed.virtual_markers_capture_mm[i] - rest.virtual_markers_capture_mm[i];
  }
  return capture;
}

tracking::RigidTransform TurnedHead() {
  tracking::RigidTransform head;
  head.rotation = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 0.3, 1.0).normalized());
  head.translation = {40.0, -25.0, 12.0};
  return head;
}

TEST(ActivationSolver, ItsForwardModelIsTheRigs) {
  auto solver = MakeSolver();
  Retargeter& r = ShippedRetargeter();
  std::mt19937 random(5);
  std::vector<double> errors;
  DrivenFrame posed, rest;
  r.Pose(ShippedIctRig().NeutralPose(), {}, &rest);
  std::vector<Eigen::Vector3d> predicted;
  for (int trial = 0; trial < 40; ++trial) {
    const auto values = RandomValues(*solver, random);
    solver->Predict(values, &predicted);
    r.Pose(PoseOf(*solver, values), {}, &posed);
    for (size_t m = 0; m < solver->markers().size(); ++m) {
      const uint32_t i = solver->markers()[m];
      const Eigen::Vector3d truth = (posed.virtual_markers_mm[i] - rest.virtual_markers_mm[i]).cast<double>();
      errors.push_back((predicted[m] - truth).norm());
    }
  }
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2], p99 = errors[errors.size() * 99 / 100];
  std::cout << "forward model vs rig over " << errors.size() << " marker samples: median " << median
            << " mm, p99 " << p99 << " mm, max " << errors.back() << " mm\n";
  EXPECT_LT(median, 0.01);
  EXPECT_LT(p99, 0.3);
}

TEST(ActivationSolver, RecoversTheMarkersOfKnownPosesInAnyHeadPose) {
  auto solver = MakeSolver();
  Retargeter& r = ShippedRetargeter();
  std::mt19937 random(9);
  StabilizedFrame stabilized;
  ActivationFrame solved;
  DrivenFrame refit, posed;
  const std::vector<uint8_t> valid(r.marker_template().size(), 1);
  for (int trial = 0; trial < 10; ++trial) {
    const auto values = RandomValues(*solver, random);
    const face::RigPose pose = PoseOf(*solver, values);
    const auto capture = CaptureOf(pose, TurnedHead());
    solver->Reset();
    r.Stabilize(capture, valid, &stabilized);
    solver->Solve(stabilized, &solved);
    EXPECT_FALSE(solved.held);
    EXPECT_LE(solved.iterations, 8);
    // The solved face puts the markers where the pose did.
    r.Pose(solved.pose, TurnedHead(), &refit);
    r.Pose(pose, TurnedHead(), &posed);
    double worst = 0.0;
    for (uint32_t i : solver->markers()) {
      worst =
          std::max(worst, (refit.virtual_markers_capture_mm[i] - posed.virtual_markers_capture_mm[i]).norm());
    }
    EXPECT_LT(solved.rms_mm, 0.25) << trial;
    EXPECT_LT(worst, 1.0) << trial;
    // The jaw, which every mouth marker sees, comes back closely.
    EXPECT_NEAR(solved.values[0], values[0], 0.03) << trial;
    for (double v : solved.values) {
      EXPECT_GE(v, 0.0);
      EXPECT_LE(v, 1.0);
    }
  }
}

TEST(ActivationSolver, StaysInRangeForMotionBeyondTheRig) {
  auto solver = MakeSolver();
  Retargeter& r = ShippedRetargeter();
  face::RigPose pose = ShippedIctRig().NeutralPose();
  pose.muscles[*ShippedIctRig().FindMuscle("zygomatic_major_l")].contraction = 1.0f;
  // The same motion three times over.
  const auto& markers = r.marker_template().markers;
  auto capture = CaptureOf(pose, {});
  for (size_t i = 0; i < markers.size(); ++i)
    capture[i] = markers[i].position_mm + 3.0 * (capture[i] - markers[i].position_mm);
  StabilizedFrame stabilized;
  ActivationFrame solved;
  r.Stabilize(capture, std::vector<uint8_t>(markers.size(), 1), &stabilized);
  solver->Solve(stabilized, &solved);
  const size_t smile = size_t(std::find_if(solver->parameters().begin(),
                                           solver->parameters().end(),
                                           [](const auto& p) { return p.name == "zygomatic_major_l"; }) -
                              solver->parameters().begin());
  EXPECT_EQ(solved.values[smile], 1.0);
  for (double v : solved.values) {
    EXPECT_GE(v, 0.0);
    EXPECT_LE(v, 1.0);
  }
}

TEST(ActivationSolver, OneMislabeledMarkerBarelyMovesTheFace) {
  Retargeter& r = ShippedRetargeter();
  std::mt19937 random(21);
  auto clean_solver = MakeSolver(), robust_solver = MakeSolver();
  ActivationSolveOptions squared;
  squared.huber_mm = 1e6;
  auto squared_solver = MakeSolver(squared);
  const auto values = RandomValues(*clean_solver, random);
  const auto capture = CaptureOf(PoseOf(*clean_solver, values), {});
  auto broken = capture;
  // A brow marker swapped onto its neighbour's position 15 mm away, as a mislabel does.
  const uint32_t brow = clean_solver->markers()[3];
  broken[brow] += Eigen::Vector3d(0.0, 15.0, 0.0);
  const std::vector<uint8_t> valid(capture.size(), 1);
  StabilizedFrame stabilized;
  ActivationFrame clean, robust, plain;
  r.Stabilize(capture, valid, &stabilized);
  clean_solver->Solve(stabilized, &clean);
  r.Stabilize(broken, valid, &stabilized);
  robust_solver->Solve(stabilized, &robust);
  squared_solver->Solve(stabilized, &plain);
  double robust_change = 0.0, plain_change = 0.0;
  for (size_t k = 0; k < clean.values.size(); ++k) {
    robust_change = std::max(robust_change, std::abs(robust.values[k] - clean.values[k]));
    plain_change = std::max(plain_change, std::abs(plain.values[k] - clean.values[k]));
  }
  std::cout << "largest activation change from one marker 15 mm off: " << robust_change << " (Huber), "
            << plain_change << " (squared)\n";
  EXPECT_LT(robust_change, 0.5 * plain_change);
}

TEST(ActivationSolver, TooFewMarkersKeepThePreviousFrame) {
  auto solver = MakeSolver();
  Retargeter& r = ShippedRetargeter();
  std::mt19937 random(2);
  const auto values = RandomValues(*solver, random);
  const auto capture = CaptureOf(PoseOf(*solver, values), {});
  std::vector<uint8_t> valid(capture.size(), 1);
  StabilizedFrame stabilized;
  ActivationFrame first, second;
  r.Stabilize(capture, valid, &stabilized);
  solver->Solve(stabilized, &first);
  for (size_t m = 0; m < solver->markers().size(); m += 3) valid[solver->markers()[m]] = 0;
  for (size_t m = 1; m < solver->markers().size(); m += 3) valid[solver->markers()[m]] = 0;
  r.Stabilize(capture, valid, &stabilized);
  solver->Solve(stabilized, &second);
  EXPECT_TRUE(second.held);
  EXPECT_EQ(second.values, first.values);
}

TEST(ActivationSolver, NoisyStillMarkersGiveSteadyActivations) {
  Retargeter& r = ShippedRetargeter();
  std::mt19937 random(4);
  auto smooth = MakeSolver();
  ActivationSolveOptions none;
  none.smoothness_mm2 = 0.0;
  auto jumpy = MakeSolver(none);
  const auto values = RandomValues(*smooth, random);
  const auto capture = CaptureOf(PoseOf(*smooth, values), {});
  std::normal_distribution<double> noise(0.0, 0.3);
  const std::vector<uint8_t> valid(capture.size(), 1);
  StabilizedFrame stabilized;
  ActivationFrame a, b;
  double smooth_jitter = 0.0, jumpy_jitter = 0.0;
  std::vector<double> last_smooth, last_jumpy;
  for (int frame = 0; frame < 60; ++frame) {
    auto noisy = capture;
    for (auto& p : noisy) p += Eigen::Vector3d(noise(random), noise(random), noise(random));
    r.Stabilize(noisy, valid, &stabilized);
    smooth->Solve(stabilized, &a);
    jumpy->Solve(stabilized, &b);
    if (frame > 0) {
      for (size_t k = 0; k < a.values.size(); ++k) {
        smooth_jitter += std::abs(a.values[k] - last_smooth[k]);
        jumpy_jitter += std::abs(b.values[k] - last_jumpy[k]);
      }
    }
    last_smooth = a.values;
    last_jumpy = b.values;
  }
  std::cout << "frame-to-frame activation change under 0.3 mm noise: " << smooth_jitter << " (smoothed), "
            << jumpy_jitter << " (not)\n";
  EXPECT_LT(smooth_jitter, 0.5 * jumpy_jitter);
}

TEST(BlendshapeMapping, TheShippedMappingGivesArkitsNamesAndFollowsTheMuscles) {
  auto solver = MakeSolver();
  auto mapping = BlendshapeMapping::Read(
      std::filesystem::path(MIMIC_ASSET_DIR) / "face" / "arkit-mapping.json", solver->parameters());
  ASSERT_TRUE(mapping.ok()) << mapping.status().ToString();
  const auto& arkit = ArkitBlendshapeNames();
  ASSERT_EQ(arkit.size(), 52u);
  ASSERT_GE(mapping->names().size(), 52u);
  EXPECT_EQ(std::vector<std::string>(mapping->names().begin(), mapping->names().begin() + 52), arkit);
  for (const char* preset :
       {"A", "I", "U", "E", "O", "Blink", "Joy", "Angry", "Sorrow", "Fun", "Blink_L", "Blink_R"}) {
    EXPECT_NE(std::find(mapping->names().begin(), mapping->names().end(), preset), mapping->names().end())
        << preset;
  }
  auto weight_of = [&](const std::vector<float>& w, const std::string& name) {
    return w[size_t(std::find(mapping->names().begin(), mapping->names().end(), name) -
                    mapping->names().begin())];
  };
  auto value_index = [&](const std::string& name) {
    return size_t(std::find_if(solver->parameters().begin(),
                               solver->parameters().end(),
                               [&](const auto& p) { return p.name == name; }) -
                  solver->parameters().begin());
  };
  std::vector<double> values(solver->parameters().size(), 0.0);
  std::vector<float> weights(mapping->names().size());
  mapping->Evaluate(values, weights);
  for (float w : weights) EXPECT_EQ(w, 0.0f);  // the rest face is every blendshape at 0
  values[value_index("zygomatic_major_l")] = 0.8;
  values[value_index("jaw")] = 0.5;
  values[value_index("inner_frontalis_l")] = 1.0;
  values[value_index("inner_frontalis_r")] = 1.0;
  values[value_index("blink_r")] = 1.0;
  mapping->Evaluate(values, weights);
  EXPECT_FLOAT_EQ(weight_of(weights, "mouthSmileLeft"), 0.8f);
  EXPECT_FLOAT_EQ(weight_of(weights, "mouthSmileRight"), 0.0f);
  EXPECT_FLOAT_EQ(weight_of(weights, "jawOpen"), 0.5f);
  EXPECT_FLOAT_EQ(weight_of(weights, "browInnerUp"), 1.0f);
  EXPECT_FLOAT_EQ(weight_of(weights, "eyeBlinkRight"), 1.0f);
  EXPECT_FLOAT_EQ(weight_of(weights, "Blink_R"), 1.0f);
  EXPECT_FLOAT_EQ(weight_of(weights, "A"), 0.5f);
  EXPECT_FLOAT_EQ(weight_of(weights, "Joy"), 0.4f);
}

TEST(BlendshapeMapping, ErrorsNameTheField) {
  auto solver = MakeSolver();
  const std::pair<const char*, const char*> cases[] = {
      {"[", "m.json: not valid JSON"},
      {R"({"blendshapes": []})", "not a mimic blendshape mapping"},
      {R"({"format": 16, "blendshapes": []})", "not a mimic blendshape mapping"},  // found by the fuzzer
      {R"({"format": "mimic-blendshapes"})", "m.json.blendshapes: must be a list"},
      {R"({"format": "mimic-blendshapes", "blendshapes": [{"from": {}}]})", "blendshapes[0].name"},
      {R"({"format": "mimic-blendshapes", "blendshapes": [{"name": "a", "from": {"buccinator": 1}}]})",
       "blendshapes[0].from.buccinator: 'buccinator' is neither"},
      {R"({"format": "mimic-blendshapes", "blendshapes": [{"name": "a", "from": {"b": 1}}, {"name": "b"}]})",
       "blendshapes[0].from.b"},
      {R"({"format": "mimic-blendshapes", "blendshapes": [{"name": "a", "from": {"jaw": "x"}}]})",
       "blendshapes[0].from.jaw: the weight must be a finite number"},
      {R"({"format": "mimic-blendshapes", "blendshapes": [{"name": "a"}, {"name": "a"}]})",
       "blendshapes[1].name: 'a' is defined twice"},
  };
  for (const auto& [text, expected] : cases) {
    auto parsed = BlendshapeMapping::Parse(text, "m.json", solver->parameters());
    ASSERT_FALSE(parsed.ok()) << text;
    EXPECT_NE(parsed.status().message().find(expected), std::string::npos) << parsed.status().message();
  }
}

}  // namespace
}  // namespace mimic::retarget
