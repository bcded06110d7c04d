// The retarget module's formats, its marker mesh on the shipped layout, and bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <set>

#include "mimic/face/triangle_queries.h"
#include "mimic/retarget/marker_mesh.h"
#include "mimic/retarget/marker_set.h"
#include "mimic/retarget/marker_set_fit.h"
#include "mimic/retarget/retargeter.h"
#include "mimic/retarget/similarity.h"
#include "support/ict_rig.h"
#include "support/retarget_fixtures.h"
#include "support/simulated_takes.h"

namespace mimic::retarget {
namespace {

using testing::ShippedIctRig;
using testing::ShippedLayoutMarkerSet;

std::string MarkerSetText(const std::string& markers, uint32_t vertex_count = 26719) {
  return "{\"format\": \"mimic-markerset\", \"mesh\": \"m.obj\", \"mesh_vertex_count\": " +
         std::to_string(vertex_count) + ", \"markers\": [" + markers + "]}";
}

TEST(MarkerSetJson, WritesAndReadsBack) {
  const MarkerSet& set = testing::ShippedLayoutMarkerSet();
  const auto path = std::filesystem::path(::testing::TempDir()) / "markerset_round_trip.json";
  ASSERT_TRUE(WriteMarkerSetJson(path, set).ok());
  auto read = ReadMarkerSetJson(path, ShippedIctRig().mesh());
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_EQ(read->markers.size(), set.markers.size());
  EXPECT_EQ(read->mesh, set.mesh);
  for (size_t i = 0; i < set.markers.size(); ++i) {
    EXPECT_EQ(read->markers[i].label, set.markers[i].label);
    EXPECT_EQ(read->markers[i].triangle, set.markers[i].triangle);
    EXPECT_TRUE(read->markers[i].barycentric.isApprox(set.markers[i].barycentric, 1e-6f));
    EXPECT_FLOAT_EQ(read->markers[i].offset_mm, set.markers[i].offset_mm);
  }
}

TEST(MarkerSetJson, ErrorsNameTheField) {
  const std::string good =
      R"({"label": "A", "triangle": 3, "barycentric": [0.2, 0.3, 0.5], "offset_mm": 1.5})";
  EXPECT_TRUE(ParseMarkerSetJson(MarkerSetText(good), "m.json", 10).ok());
  const std::pair<std::string, std::string> cases[] = {
      {"{\"format\": \"other\"}", "m.json.format"},
      {MarkerSetText(R"({"label": "A", "triangle": 10, "barycentric": [1, 0, 0]})"), "markers[0].triangle"},
      {MarkerSetText(R"({"label": "A", "triangle": 1, "barycentric": [0.5, 0.3, 0.1]})"),
       "markers[0].barycentric"},
      {MarkerSetText(R"({"label": "A", "triangle": 1, "barycentric": [1, 0]})"), "markers[0].barycentric"},
      {MarkerSetText(R"({"label": "", "triangle": 1, "barycentric": [1, 0, 0]})"), "markers[0].label"},
      {MarkerSetText(good + "," + good), "markers[1].label"},
      {MarkerSetText(R"({"label": "A", "triangle": 1, "barycentric": [1, 0, 0], "offset_mm": 1e300})"),
       "markers[0].offset_mm"},
      {MarkerSetText(""), "m.json.markers"},
      {"{\"format\": \"mimic-markerset\", \"markers\": [" + good + "]}", "mesh_vertex_count"},
      {"{\"format\": \"mimic-markerset\"", "not valid JSON at byte"},
  };
  for (const auto& [text, expected] : cases) {
    auto parsed = ParseMarkerSetJson(text, "m.json", 10);
    ASSERT_FALSE(parsed.ok()) << text;
    EXPECT_NE(parsed.status().message().find(expected), std::string::npos) << parsed.status().message();
  }
}

TEST(MarkerSetJson, AMarkerSetForAnotherMeshIsRefused) {
  const auto path = std::filesystem::path(::testing::TempDir()) / "markerset_other_mesh.json";
  MarkerSet set = testing::ShippedLayoutMarkerSet();
  set.mesh_vertex_count = 1000;
  ASSERT_TRUE(WriteMarkerSetJson(path, set).ok());
  auto read = ReadMarkerSetJson(path, ShippedIctRig().mesh());
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("1000 vertices"), std::string::npos) << read.status().message();
}

TEST(HintsCsv, ReadsPointsAndVerticesAndNamesBadLines) {
  const face::FaceMesh& mesh = ShippedIctRig().mesh();
  auto points = ParseHintsCsv("label,x,y,z\nNoseTip,0,1.5,110\nChin,0,-80,90\n", "h.csv", mesh);
  ASSERT_TRUE(points.ok()) << points.status().ToString();
  ASSERT_EQ(points->size(), 2u);
  EXPECT_EQ((*points)[1].model_mm, Eigen::Vector3d(0, -80, 90));
  auto vertices = ParseHintsCsv("label,vertex\nNoseTip,4857\n", "h.csv", mesh);
  ASSERT_TRUE(vertices.ok()) << vertices.status().ToString();
  EXPECT_EQ((*vertices)[0].model_mm, mesh.rest_positions_mm[4857].cast<double>());
  const std::pair<std::string, std::string> cases[] = {
      {"label,a,b\n", "line 1"},
      {"label,vertex\nA,99999999\n", "line 2: column 2 (vertex)"},
      {"label,vertex\nA,1.5\n", "line 2: column 2 (vertex)"},
      {"label,x,y,z\nA,1,2\n", "line 2"},
      {"label,x,y,z\nA,1,2,zz\n", "column 4 (z)"},
      {"label,x,y,z\nA,1,2,3\nA,1,2,3\n", "appears twice"},
  };
  for (const auto& [text, expected] : cases) {
    auto parsed = ParseHintsCsv(text, "h.csv", mesh);
    ASSERT_FALSE(parsed.ok()) << text;
    EXPECT_NE(parsed.status().message().find(expected), std::string::npos) << parsed.status().message();
  }
}

// The marker mesh of the shipped layout, from a retargeter set up on its neutral markers.
const RetargetSetup& ShippedSetup() {
  static const RetargetSetup* setup = [] {
    auto r = Retargeter::Create(
        ShippedIctRig(), testing::ShippedLayoutMarkerSet(), testing::NeutralTemplate(), {});
    if (!r.ok()) {
      std::cerr << r.status().ToString() << "\n";
      std::abort();
    }
    return new RetargetSetup((*r)->setup());
  }();
  return *setup;
}

TEST(MarkerMesh, NeverBridgesTheLips) {
  const auto& labels = testing::NeutralTemplate().Labels();
  const MarkerMesh& mesh = ShippedSetup().marker_mesh;
  EXPECT_GT(mesh.triangles.size(), 100u);
  EXPECT_GT(mesh.removed_at_lips, 0);
  for (const auto& tri : mesh.triangles) {
    bool upper = false, lower = false;
    for (uint32_t i : tri) {
      upper |=
          labels[i].starts_with("LipUpper") || labels[i].starts_with("UpperLip") || labels[i] == "Philtrum";
      lower |= labels[i].starts_with("LipLower") || labels[i].starts_with("Labiomental") ||
               labels[i].starts_with("Chin");
    }
    EXPECT_FALSE(upper && lower) << labels[tri[0]] << " " << labels[tri[1]] << " " << labels[tri[2]];
  }
}

TEST(MarkerMesh, NoTriangleCoversAnEye) {
  // Virtual markers on the model, where the mesh was built.
  const auto& set = testing::ShippedLayoutMarkerSet();
  const auto& labels = testing::NeutralTemplate().Labels();
  std::vector<VirtualMarker> in_order;
  for (const auto& l : labels) {
    if (const VirtualMarker* vm = set.Find(l)) in_order.push_back(*vm);
  }
  ASSERT_EQ(in_order.size(), 99u);  // the face markers come first in the layout
  VirtualMarkerEvaluator evaluator(ShippedIctRig().mesh(), in_order);
  std::vector<Eigen::Vector3f> points(in_order.size());
  evaluator.Evaluate(ShippedIctRig().mesh().rest_positions_mm, points);
  const MarkerMesh& mesh = ShippedSetup().marker_mesh;
  EXPECT_GT(mesh.removed_at_eyes, 0);
  for (const face::MuscleSide side : {face::MuscleSide::kLeft, face::MuscleSide::kRight}) {
    const face::Eyeball& eye = ShippedIctRig().eyeball(side);
    for (const auto& tri : mesh.triangles) {
      Eigen::Vector3f bc;
      float s = 0.0f;
      const bool hit = face::LineTriangle(
          eye.centre_mm, eye.rest_gaze, points[tri[0]], points[tri[1]], points[tri[2]], &bc, &s);
      EXPECT_FALSE(hit && s > 0.0f) << labels[tri[0]] << " " << labels[tri[1]] << " " << labels[tri[2]];
    }
  }
}

TEST(MarkerMesh, EveryDrivingMarkerIsInATriangle) {
  const RetargetSetup& setup = ShippedSetup();
  const auto& labels = testing::NeutralTemplate().Labels();
  std::set<std::string> used;
  for (const auto& tri : setup.marker_mesh.triangles) {
    for (uint32_t i : tri) used.insert(labels[i]);
  }
  for (const auto& label : setup.driving) EXPECT_TRUE(used.count(label)) << label;
}

TEST(MarkerMesh, CoincidentMarkersAreAnErrorNamingBoth) {
  MarkerSet set = testing::ShippedLayoutMarkerSet();
  set.markers[1].triangle = set.markers[0].triangle;
  set.markers[1].barycentric = set.markers[0].barycentric;
  auto r = Retargeter::Create(ShippedIctRig(), set, testing::NeutralTemplate(), {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find(set.markers[0].label), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find(set.markers[1].label), std::string::npos) << r.status().message();
}

TEST(RetargeterSetup, RefusesLabelsTheTemplateLacks) {
  MarkerSet set = testing::ShippedLayoutMarkerSet();
  set.markers.push_back({"NotOnThisActor", 0, Eigen::Vector3f(1, 0, 0), 1.5f});
  auto r = Retargeter::Create(ShippedIctRig(), set, testing::NeutralTemplate(), {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("NotOnThisActor"), std::string::npos) << r.status().message();

  RetargetOptions options;
  options.holdout = {"NoSuchMarker"};
  r = Retargeter::Create(
      ShippedIctRig(), testing::ShippedLayoutMarkerSet(), testing::NeutralTemplate(), options);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("NoSuchMarker"), std::string::npos) << r.status().message();
}

TEST(RetargeterSetup, NeedsTheHeadband) {
  tracking::MarkerTemplate no_roles = testing::NeutralTemplate();
  for (auto& m : no_roles.markers) m.role = tracking::MarkerRole::kUnknown;
  auto r = Retargeter::Create(ShippedIctRig(), testing::ShippedLayoutMarkerSet(), no_roles, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("role head"), std::string::npos) << r.status().message();
}

// Every position of the head and every virtual marker is finite.
bool AllFinite(const DrivenFrame& frame) {
  for (const auto& p : frame.state.positions_mm) {
    if (!p.allFinite()) return false;
  }
  for (size_t i = 0; i < frame.virtual_markers_mm.size(); ++i) {
    if (i < 99 && !frame.virtual_markers_mm[i].allFinite()) return false;
  }
  return frame.head.translation.allFinite() && frame.head.rotation.coeffs().allFinite();
}

// A marker lost for a while is filled from its neighbours: its skin point neither jumps when it
// goes nor when it comes back, and stays near where the full data puts it.
TEST(RetargeterDrive, AMissingMarkerDoesNotPop) {
  const app::SimulatedCapture take = testing::Simulate(4.0, 5, app::FaultLevel::kNone);
  const auto labels = take.marker_template.Labels();
  const size_t lost = size_t(std::find(labels.begin(), labels.end(), "LipCornerL") - labels.begin());
  ASSERT_LT(lost, labels.size());
  auto full =
      Retargeter::Create(ShippedIctRig(), testing::ShippedLayoutMarkerSet(), take.marker_template, {});
  auto gappy =
      Retargeter::Create(ShippedIctRig(), testing::ShippedLayoutMarkerSet(), take.marker_template, {});
  ASSERT_TRUE(full.ok() && gappy.ok());
  const size_t n = labels.size();
  std::vector<Eigen::Vector3d> points(n);
  std::vector<uint8_t> valid(n, 1);
  DrivenFrame with, without;
  float worst_offset = 0.0f, worst_step = 0.0f, worst_full_step = 0.0f;
  Eigen::Vector3f last_with = Eigen::Vector3f::Zero(), last_without = Eigen::Vector3f::Zero();
  for (int64_t f = 0; f < take.truth.frame_count(); ++f) {
    for (size_t m = 0; m < n; ++m) points[m] = take.truth.At(f, m).position_mm;
    valid[lost] = 1;
    (*full)->Drive(points, valid, &with);
    valid[lost] = (f >= 300 && f < 340) ? 0 : 1;
    (*gappy)->Drive(points, valid, &without);
    const Eigen::Vector3f a = with.virtual_markers_mm[lost], b = without.virtual_markers_mm[lost];
    worst_offset = std::max(worst_offset, (a - b).norm());
    if (f > 0) {
      worst_full_step = std::max(worst_full_step, (a - last_with).norm());
      worst_step = std::max(worst_step, (b - last_without).norm());
    }
    last_with = a;
    last_without = b;
  }
  std::cout << "lost LipCornerL for 40 frames: off the full drive by up to " << worst_offset
            << " mm; largest step " << worst_step << " mm (full data " << worst_full_step << " mm)\n";
  EXPECT_LT(worst_offset, 3.0f);
  EXPECT_LT(worst_step, worst_full_step + 0.5f);
}

TEST(RetargeterDrive, BadFramesDegradeAndNeverGiveNaN) {
  const app::SimulatedCapture take = testing::Simulate(0.5, 2, app::FaultLevel::kNone);
  auto created =
      Retargeter::Create(ShippedIctRig(), testing::ShippedLayoutMarkerSet(), take.marker_template, {});
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  Retargeter& r = **created;
  const size_t n = take.truth.marker_count();
  std::vector<Eigen::Vector3d> points(n);
  std::vector<uint8_t> valid(n, 1);
  DrivenFrame frame;
  for (size_t m = 0; m < n; ++m) points[m] = take.truth.At(30, m).position_mm;
  r.Drive(points, valid, &frame);
  ASSERT_TRUE(AllFinite(frame));
  const DrivenFrame good = frame;

  // Most face markers missing: the last good face stays.
  std::vector<uint8_t> few = valid;
  for (size_t m = 0; m < 80; ++m) few[m] = 0;
  r.Drive(points, few, &frame);
  EXPECT_TRUE(frame.held);
  EXPECT_TRUE(AllFinite(frame));
  EXPECT_EQ(frame.state.positions_mm[5525], good.state.positions_mm[5525]);

  // Non-finite data flagged valid, and no headband at all.
  std::vector<Eigen::Vector3d> broken = points;
  for (size_t m = 0; m < n; m += 3) broken[m] = Eigen::Vector3d::Constant(std::nan(""));
  for (size_t m = 99; m < n; ++m) broken[m] = Eigen::Vector3d::Constant(INFINITY);
  r.Drive(broken, valid, &frame);
  EXPECT_TRUE(frame.head_held);
  EXPECT_GT(frame.filled_markers, 0);
  EXPECT_TRUE(AllFinite(frame));

  // A collapsed marker triangle: counted, still finite.
  std::vector<Eigen::Vector3d> collapsed = points;
  for (size_t m = 0; m < 12; ++m) collapsed[m] = points[0];
  r.Drive(collapsed, valid, &frame);
  EXPECT_GT(frame.degenerate_triangles, 0);
  EXPECT_TRUE(AllFinite(frame));

  // Nothing at all.
  std::vector<uint8_t> none(n, 0);
  r.Drive(points, none, &frame);
  EXPECT_TRUE(frame.held && frame.head_held);
  EXPECT_TRUE(AllFinite(frame));
}

TEST(MarkerSetFit, FindsTheLayoutFromTheNeutralMarkersAlone) {
  const app::SimulatedCapture take = testing::Simulate(0.1, 3, app::FaultLevel::kNone);
  MarkerSetFitOptions options;
  auto fit = FitMarkerSet(testing::ShippedIctRig().mesh(), take.marker_template, {}, options);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  const MarkerSet& truth = ShippedLayoutMarkerSet();
  VirtualMarkerEvaluator fitted(testing::ShippedIctRig().mesh(), fit->marker_set.markers);
  std::vector<Eigen::Vector3f> at(fit->marker_set.markers.size());
  fitted.Evaluate(testing::ShippedIctRig().mesh().rest_positions_mm, at);
  std::vector<VirtualMarker> expected;
  for (const auto& m : fit->marker_set.markers) expected.push_back(*truth.Find(m.label));
  VirtualMarkerEvaluator layout(testing::ShippedIctRig().mesh(), expected);
  std::vector<Eigen::Vector3f> want(expected.size());
  layout.Evaluate(testing::ShippedIctRig().mesh().rest_positions_mm, want);
  double worst = 0.0;
  for (size_t i = 0; i < at.size(); ++i) worst = std::max(worst, double((at[i] - want[i]).norm()));
  std::cout << "fit rms " << fit->rms_mm << " worst " << worst << " scale " << fit->capture_to_model.scale
            << " candidates " << fit->candidates_tried << "\n";
  EXPECT_LT(worst, 1.0);
}

TEST(RetargetMorph, TheModelTakesTheActorsShape) {
  const app::SimulatedCapture take = testing::SimulateActor(0.05, 4);
  const face::FaceRig& actor = testing::ActorRig();
  auto created =
      Retargeter::Create(testing::ShippedIctRig(), ShippedLayoutMarkerSet(), take.marker_template, {});
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  const Retargeter& r = **created;
  // Where the actor's head stands in the capture: its own virtual markers onto the template.
  std::vector<VirtualMarker> ordered;
  for (const auto& m : take.marker_template.markers) {
    if (const VirtualMarker* vm = ShippedLayoutMarkerSet().Find(m.label)) ordered.push_back(*vm);
  }
  VirtualMarkerEvaluator on_actor(actor.mesh(), ordered);
  std::vector<Eigen::Vector3f> actor_markers(ordered.size());
  on_actor.Evaluate(actor.mesh().rest_positions_mm, actor_markers);
  std::vector<Eigen::Vector3d> from, to;
  for (size_t i = 0; i < ordered.size(); ++i) {
    from.push_back(actor_markers[i].cast<double>());
    to.push_back(take.marker_template.markers[i].position_mm);
  }
  const auto actor_to_capture = FitSimilarity(from, to);
  ASSERT_TRUE(actor_to_capture);
  // Face vertices within 12 mm of a marker: the part of the face the markers describe.
  const face::MeshPart& skin = *actor.mesh().FindPart("face");
  std::vector<double> morphed, unmorphed;
  const Similarity& a = r.setup().face_to_capture;
  for (uint32_t v = skin.first_vertex; v < skin.first_vertex + skin.vertex_count; ++v) {
    const Eigen::Vector3f& p = actor.mesh().rest_positions_mm[v];
    bool near = false;
    for (const auto& m : actor_markers) near |= (m - p).norm() < 12.0f;
    if (!near) continue;
    const Eigen::Vector3d truth = actor_to_capture->Apply(p.cast<double>());
    morphed.push_back((a.Apply(r.mesh().rest_positions_mm[v].cast<double>()) - truth).norm());
    unmorphed.push_back(
        (a.Apply(testing::ShippedIctRig().mesh().rest_positions_mm[v].cast<double>()) - truth).norm());
  }
  auto quantile = [](std::vector<double> x, double q) {
    std::sort(x.begin(), x.end());
    return x[size_t(q * double(x.size() - 1))];
  };
  std::cout << "morph over " << morphed.size() << " face vertices near markers: median "
            << quantile(morphed, 0.5) << " p95 " << quantile(morphed, 0.95) << " max "
            << quantile(morphed, 1.0) << " mm; unmorphed median " << quantile(unmorphed, 0.5) << " p95 "
            << quantile(unmorphed, 0.95) << " mm; scale " << a.scale << "\n";
  EXPECT_LT(quantile(morphed, 0.5), 0.5);
  EXPECT_LT(quantile(morphed, 0.95), 1.5);
  EXPECT_LT(quantile(morphed, 0.95), 0.3 * quantile(unmorphed, 0.95));
  EXPECT_LT(r.setup().morph_rms_mm, 0.5);
}

}  // namespace
}  // namespace mimic::retarget
