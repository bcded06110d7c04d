#include "mimic/retarget/retargeter.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

#include "cylinder.h"
#include "mimic/face/jaw.h"
#include "mimic/tracking/rigid_fit.h"
#include "surface_binding.h"

namespace mimic::retarget {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
// A marker whose skin point a full blink moves further than this is a lid marker: it measures the
// blink and does not drive the muscles.
constexpr float kLidMotionMm = 1.0f;
// Per frame, what is left of a marker's fill error once it is seen again (0.8: a tenth after ten
// frames), so a marker coming back from a gap does not pop.
constexpr float kReentryDecay = 0.8f;

struct SparseRow {
  std::vector<uint32_t> index;
  std::vector<float> weight;

  float Dot(std::span<const float> x) const {
    float sum = 0.0f;
    for (size_t k = 0; k < index.size(); ++k) sum += weight[k] * x[index[k]];
    return sum;
  }
  Eigen::Vector3f Dot(std::span<const Eigen::Vector3f> x) const {
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    for (size_t k = 0; k < index.size(); ++k) sum += weight[k] * x[index[k]];
    return sum;
  }
};

// The morph's displacement at any point: the cylindrical binding to the source marker mesh.
class MorphField {
 public:
  MorphField(std::span<const Eigen::Vector3f> source_markers,
             const MarkerMesh& mesh,
             const Cylinder& cylinder,
             float fade_mm,
             std::vector<Eigen::Vector3f> marker_displacement)
      : source_(source_markers),
        mesh_(mesh),
        cylinder_(cylinder),
        fade_mm_(fade_mm),
        displacement_(std::move(marker_displacement)) {}

  std::vector<Eigen::Vector3f> At(std::span<const Eigen::Vector3f> points, Bindings* stats = nullptr) const {
    Bindings b = BindToMarkerMesh(points, source_, mesh_, cylinder_, fade_mm_);
    std::vector<Eigen::Vector3f> out(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      out[i] = b.points[i].Displacement<Eigen::Vector3f>(displacement_);
    }
    if (stats != nullptr) *stats = std::move(b);
    return out;
  }
  Eigen::Vector3f At(const Eigen::Vector3f& p) const {
    return At(std::span<const Eigen::Vector3f>(&p, 1))[0];
  }

 private:
  std::span<const Eigen::Vector3f> source_;
  const MarkerMesh& mesh_;
  const Cylinder& cylinder_;
  float fade_mm_;
  std::vector<Eigen::Vector3f> displacement_;
};

// Parts that keep their shape in the morph and move as a whole: the teeth and gums, and each eye
// with the films over it (by the displacement at the eyeball's centre).
std::vector<std::vector<std::string>> RigidGroups() {
  return {{"upper_teeth"},
          {"lower_teeth"},
          {"gums_tongue"},
          {"eyeball_l", "lacrimal_fluid_l", "eye_blend_l", "eye_occlusion_l"},
          {"eyeball_r", "lacrimal_fluid_r", "eye_blend_r", "eye_occlusion_r"}};
}

void MorphPoints(const MorphField& field, std::vector<Eigen::Vector3f>* points) {
  const std::vector<Eigen::Vector3f> d = field.At(*points);
  for (size_t i = 0; i < points->size(); ++i) (*points)[i] += d[i];
}

void MorphPoint(const MorphField& field, Eigen::Vector3f* p) { *p += field.At(*p); }

// The rig definition's landmarks moved with the face: muscle skin points and attachments, the jaw
// hinge, the lip line (through the front of the lips), the tongue's axis.
face::RigDefinition MorphDefinition(const face::FaceRig& rig, const MorphField& field) {
  face::RigDefinition def = rig.definition();
  auto morph_muscle = [&](face::MuscleDefinition* m) {
    for (auto& row : m->skin_points_mm) MorphPoints(field, &row);
    MorphPoint(field, &m->contraction.origin_mm);
    MorphPoint(field, &m->contraction.centre_mm);
  };
  for (auto& m : def.muscles) morph_muscle(&m);
  morph_muscle(&def.jaw.muscle);
  MorphPoint(field, &def.jaw.hinge.pivot_mm);
  MorphPoint(field, &def.tongue.root_mm);
  MorphPoint(field, &def.tongue.tip_mm);
  const face::FaceMesh& mesh = rig.mesh();
  const face::MeshPart* skin = mesh.FindPart("face");
  for (Eigen::Vector2f& xy : def.lips.line_xy_mm) {
    float z = -std::numeric_limits<float>::infinity();
    if (skin != nullptr) {
      for (uint32_t v = skin->first_vertex; v < skin->first_vertex + skin->vertex_count; ++v) {
        const Eigen::Vector3f& p = mesh.rest_positions_mm[v];
        if (std::abs(p.x() - xy.x()) < 2.0f && std::abs(p.y() - xy.y()) < 3.0f) z = std::max(z, p.z());
      }
    }
    if (!std::isfinite(z)) continue;
    const Eigen::Vector3f moved =
        Eigen::Vector3f(xy.x(), xy.y(), z) + field.At(Eigen::Vector3f(xy.x(), xy.y(), z));
    xy = moved.head<2>();
  }
  std::sort(def.lips.line_xy_mm.begin(),
            def.lips.line_xy_mm.end(),
            [](const Eigen::Vector2f& a, const Eigen::Vector2f& b) { return a.x() < b.x(); });
  return def;
}

std::string Join(const std::vector<std::string>& labels) {
  std::string s;
  for (const auto& l : labels) s += (s.empty() ? "" : " ") + l;
  return s.empty() ? "-" : s;
}

}  // namespace

Status RetargetOptions::Validate() const {
  if (!(skin_fit_regularization > 0.0) || !std::isfinite(skin_fit_regularization)) {
    return InvalidArgument("retarget: the skin fit's regularization must be positive");
  }
  if (!(fade_mm > 0.0) || !std::isfinite(fade_mm))
    return InvalidArgument("retarget: fade_mm must be positive");
  if (!(min_marker_share >= 0.0 && min_marker_share <= 1.0)) {
    return InvalidArgument("retarget: min_marker_share must lie within [0, 1]");
  }
  return mesh.Validate();
}

std::string RetargetSetup::ToText() const {
  std::ostringstream out;
  out.precision(3);
  out << "alignment: scale " << face_to_capture.scale << ", rms " << alignment_rms_mm << " mm over "
      << driving.size() << " driving markers\n"
      << "morph: virtual markers on the morphed face within " << morph_rms_mm << " mm rms (max "
      << morph_max_mm << " mm) of the neutral markers\n"
      << "marker mesh: " << marker_mesh.triangles.size() << " triangles (" << marker_mesh.removed_at_lips
      << " removed at the lips, " << marker_mesh.removed_at_eyes << " at the eyes, "
      << marker_mesh.removed_at_outline << " on the outline)\n"
      << "muscle vertices: " << muscle_vertices << ", " << muscle_projected << " projected, " << muscle_faded
      << " fading\n"
      << "head markers: " << head_markers << "; lid markers (blinks): " << Join(lid) << "\n"
      << "jaw angle from: " << Join(jaw) << "\n"
      << "held out: " << Join(held_out) << "; not in the marker set: " << Join(ignored) << "\n";
  return out.str();
}

struct Retargeter::Impl {
  std::unique_ptr<face::FaceMesh> morphed_mesh;
  std::unique_ptr<face::FaceRig> morphed_rig;
  RetargetOptions options;
  std::vector<size_t> head;  // template indices of the head markers
  std::vector<Eigen::Vector3d> head_reference;
  std::vector<uint8_t> has_virtual;     // per template marker
  std::vector<uint32_t> driving, lids;  // template indices
  std::vector<uint32_t> virtual_of;     // per template marker: its row in the evaluator
  std::unique_ptr<VirtualMarkerEvaluator> evaluator;
  std::vector<SurfaceBinding> muscle_bindings;
  std::vector<SparseRow> skin_rows;  // per template marker: its skin point's map from muscle deltas
  Eigen::MatrixXf ridge_inverse;     // (S S^T + lambda I)^-1 over the driving markers
  std::vector<uint32_t> jaw_markers;
  std::vector<float> jaw_coupling;              // per jaw marker: its turn per degree of jaw opening
  std::vector<Eigen::Vector3f> lid_full_blink;  // per template marker (lids only): skin point at a full blink
  std::vector<std::vector<uint32_t>> neighbours;  // per template marker, along the marker mesh
  std::vector<Eigen::Vector3f> rest_virtual;      // per template marker, on the morphed neutral face

  // Per-frame state.
  std::vector<Eigen::Vector3f> displacement;  // per template marker, model frame
  std::vector<uint8_t> have;
  std::vector<Eigen::Vector3f> local_offset;  // per marker: last displacement minus its neighbours' mean
  std::vector<Eigen::Vector3f> displacement_before;  // per marker, the previous frame's
  std::vector<Eigen::Vector3f> reentry;  // per marker: what its fill was off by when it came back, fading
  std::vector<uint8_t> filled;           // per marker: filled last frame
  std::vector<Eigen::Vector3f> virtual_scratch;
  std::vector<Eigen::Vector3d> head_observed, head_used;
  Eigen::MatrixXf residual, correction;
  std::vector<Eigen::Vector3f> last_deltas;  // the last good frame's muscle deltas, for held frames
  tracking::RigidTransform last_head;
  face::RigPose pose;
  StabilizedFrame stabilized;
};

Retargeter::Retargeter() : impl_(std::make_unique<Impl>()) {}
Retargeter::~Retargeter() = default;

Result<std::unique_ptr<Retargeter>> Retargeter::Create(const face::FaceRig& rig,
                                                       const MarkerSet& marker_set,
                                                       const tracking::MarkerTemplate& marker_template,
                                                       const RetargetOptions& options) {
  MIMIC_RETURN_IF_ERROR(options.Validate());
  const face::FaceMesh& source_mesh = rig.mesh();
  if (marker_set.mesh_vertex_count != source_mesh.rest_positions_mm.size()) {
    return InvalidArgument("marker set: made for a mesh of " + std::to_string(marker_set.mesh_vertex_count) +
                           " vertices, the rig's has " +
                           std::to_string(source_mesh.rest_positions_mm.size()));
  }
  std::unique_ptr<Retargeter> r(new Retargeter());
  Impl& im = *r->impl_;
  im.options = options;
  r->template_ = marker_template;
  RetargetSetup& setup = r->setup_;
  const auto& markers = marker_template.markers;
  const size_t n = markers.size();
  std::map<std::string, size_t> index_of;
  for (size_t i = 0; i < n; ++i) index_of[markers[i].label] = i;
  for (const VirtualMarker& vm : marker_set.markers) {
    if (vm.triangle >= source_mesh.triangles.size()) {
      return InvalidArgument("marker set: " + vm.label + " names triangle " + std::to_string(vm.triangle) +
                             ", past the mesh's " + std::to_string(source_mesh.triangles.size()));
    }
    if (!index_of.count(vm.label)) {
      return InvalidArgument("marker set: label " + vm.label + " is not in the template");
    }
  }
  std::set<std::string> holdout(options.holdout.begin(), options.holdout.end());
  for (const std::string& label : holdout) {
    if (!index_of.count(label)) return InvalidArgument("holdout: label " + label + " is not in the template");
    if (marker_set.Find(label) == nullptr) {
      return InvalidArgument("holdout: label " + label + " has no virtual marker in the marker set");
    }
  }
  im.head = marker_template.IndicesWithRole(tracking::MarkerRole::kHead);
  if (im.head.size() < 3) {
    return InvalidArgument("template: " + std::to_string(im.head.size()) +
                           " markers have the role head; the head pose needs at least 3 (the headband)");
  }
  for (size_t h : im.head) im.head_reference.push_back(markers[h].position_mm);
  setup.head_markers = im.head.size();

  // Virtual markers in template order.
  std::vector<VirtualMarker> virtual_markers;
  im.has_virtual.assign(n, 0);
  im.virtual_of.assign(n, UINT32_MAX);
  for (size_t i = 0; i < n; ++i) {
    const VirtualMarker* vm = marker_set.Find(markers[i].label);
    if (vm == nullptr || markers[i].role == tracking::MarkerRole::kHead) {
      if (markers[i].role != tracking::MarkerRole::kHead) setup.ignored.push_back(markers[i].label);
      continue;
    }
    im.has_virtual[i] = 1;
    im.virtual_of[i] = uint32_t(virtual_markers.size());
    virtual_markers.push_back(*vm);
  }
  auto to_template_order = [&](std::span<const Eigen::Vector3f> per_virtual) {
    std::vector<Eigen::Vector3f> out(n, Eigen::Vector3f::Constant(kNaN));
    for (size_t i = 0; i < n; ++i) {
      if (im.has_virtual[i]) out[i] = per_virtual[im.virtual_of[i]];
    }
    return out;
  };
  const VirtualMarkerEvaluator source_evaluator(source_mesh, virtual_markers);
  std::vector<Eigen::Vector3f> scratch(virtual_markers.size());
  source_evaluator.Evaluate(source_mesh.rest_positions_mm, scratch);
  const std::vector<Eigen::Vector3f> source_virtual = to_template_order(scratch);

  // Lid markers: their skin point moves with a blink.
  {
    face::RigState state;
    face::RigPose blink = rig.NeutralPose();
    blink.blink_l = blink.blink_r = 1.0f;
    rig.Evaluate(blink, &state);
    source_evaluator.Evaluate(state.positions_mm, scratch);
    const auto blinked = to_template_order(scratch);
    for (uint32_t i = 0; i < n; ++i) {
      if (!im.has_virtual[i] || holdout.count(markers[i].label)) continue;
      if ((blinked[i] - source_virtual[i]).norm() > kLidMotionMm) {
        im.lids.push_back(i);
        setup.lid.push_back(markers[i].label);
      } else {
        im.driving.push_back(i);
        setup.driving.push_back(markers[i].label);
      }
    }
    for (const auto& label : holdout) setup.held_out.push_back(label);
  }
  if (im.driving.size() < 4) return InvalidArgument("retarget: fewer than 4 face markers drive the face");

  // The model frame into the capture's: a similarity over the driving markers, refitted once
  // without the ones that sit far off it (a marker placed elsewhere on the actor than the set says).
  {
    std::vector<Eigen::Vector3d> from, to;
    for (uint32_t i : im.driving) {
      from.push_back(source_virtual[i].cast<double>());
      to.push_back(markers[i].position_mm);
    }
    std::vector<double> weights(from.size(), 1.0);
    std::optional<Similarity> fit;
    for (int pass = 0; pass < 2; ++pass) {
      fit = FitSimilarity(from, to, weights);
      if (!fit)
        return InvalidArgument("retarget: the driving markers are degenerate (collinear or coincident)");
      std::vector<double> residuals;
      for (size_t k = 0; k < from.size(); ++k) residuals.push_back((fit->Apply(from[k]) - to[k]).norm());
      std::vector<double> sorted = residuals;
      std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
      const double limit = std::max(3.0 * sorted[sorted.size() / 2], 5.0 * fit->scale);
      for (size_t k = 0; k < from.size(); ++k) weights[k] = residuals[k] <= limit ? 1.0 : 0.0;
    }
    setup.face_to_capture = *fit;
    double sum = 0.0;
    for (size_t k = 0; k < from.size(); ++k) sum += (fit->Apply(from[k]) - to[k]).squaredNorm();
    setup.alignment_rms_mm = std::sqrt(sum / double(from.size()));
  }
  const Similarity& a = setup.face_to_capture;
  r->neutral_mm_.assign(n, Eigen::Vector3f::Constant(kNaN));
  for (size_t i = 0; i < n; ++i) r->neutral_mm_[i] = a.ApplyInverse(markers[i].position_mm).cast<float>();

  // The marker mesh, over the virtual markers on the model.
  std::vector<uint8_t> in_mesh(n, 0);
  for (uint32_t i : im.driving) in_mesh[i] = 1;
  std::vector<Eigen::Vector3f> mesh_points = source_virtual;
  for (size_t i = 0; i < n; ++i) {
    if (!in_mesh[i]) mesh_points[i] = Eigen::Vector3f::Zero();
  }
  const std::vector<std::string> labels = marker_template.Labels();
  auto marker_mesh = TriangulateMarkers(mesh_points, in_mesh, labels, rig, options.mesh);
  if (!marker_mesh.ok()) return marker_mesh.status();
  setup.marker_mesh = std::move(*marker_mesh);
  const MarkerMesh& tmesh = setup.marker_mesh;
  const Cylinder cylinder = Cylinder::Of(rig, mesh_points, in_mesh);

  // Morph: every part of the model moves by the marker mesh's displacement from the virtual
  // markers to the actor's neutral markers where it projects, fading out where it does not.
  const face::FaceRig* target_rig = &rig;
  if (options.morph) {
    std::vector<Eigen::Vector3f> dm(n, Eigen::Vector3f::Zero());
    for (uint32_t i : im.driving) dm[i] = r->neutral_mm_[i] - source_virtual[i];
    const MorphField field(mesh_points, tmesh, cylinder, float(options.fade_mm), dm);
    auto mesh = std::make_unique<face::FaceMesh>(source_mesh);
    std::vector<uint8_t> rigid(mesh->rest_positions_mm.size(), 0);
    for (const auto& group : RigidGroups()) {
      std::vector<const face::MeshPart*> parts;
      for (const auto& name : group) {
        if (const face::MeshPart* p = mesh->FindPart(name)) parts.push_back(p);
      }
      if (parts.empty()) continue;
      Eigen::Vector3f centre = Eigen::Vector3f::Zero();
      if (group.front().starts_with("eyeball_")) {
        centre =
            rig.eyeball(group.front().ends_with("_l") ? face::MuscleSide::kLeft : face::MuscleSide::kRight)
                .centre_mm;
      } else {
        for (uint32_t v = parts[0]->first_vertex; v < parts[0]->first_vertex + parts[0]->vertex_count; ++v) {
          centre += source_mesh.rest_positions_mm[v];
        }
        centre /= float(std::max<uint32_t>(1, parts[0]->vertex_count));
      }
      const Eigen::Vector3f shift = field.At(centre);
      for (const face::MeshPart* p : parts) {
        for (uint32_t v = p->first_vertex; v < p->first_vertex + p->vertex_count; ++v) {
          mesh->rest_positions_mm[v] += shift;
          rigid[v] = 1;
        }
      }
    }
    std::vector<Eigen::Vector3f> free_points;
    std::vector<uint32_t> free_vertices;
    for (uint32_t v = 0; v < rigid.size(); ++v) {
      if (rigid[v]) continue;
      free_vertices.push_back(v);
      free_points.push_back(source_mesh.rest_positions_mm[v]);
    }
    Bindings skin_stats;
    const auto d = field.At(free_points, &skin_stats);
    for (size_t k = 0; k < free_vertices.size(); ++k) mesh->rest_positions_mm[free_vertices[k]] += d[k];
    setup.skin_vertices = free_vertices.size();
    setup.skin_projected = skin_stats.projected;
    setup.skin_faded = skin_stats.faded;
    const face::RigDefinition def = MorphDefinition(rig, field);
    auto built = face::FaceRig::Build(*mesh, def);
    if (!built.ok()) return Status(built.status().code(), "morphing the rig: " + built.status().message());
    im.morphed_mesh = std::move(mesh);
    im.morphed_rig = std::make_unique<face::FaceRig>(std::move(*built));
    target_rig = im.morphed_rig.get();
  }
  r->rig_ = target_rig;
  r->mesh_ = &target_rig->mesh();
  const face::FaceRig& trig = *target_rig;

  im.evaluator = std::make_unique<VirtualMarkerEvaluator>(*r->mesh_, virtual_markers);
  im.virtual_scratch.resize(virtual_markers.size());
  im.evaluator->Evaluate(r->mesh_->rest_positions_mm, im.virtual_scratch);
  im.rest_virtual = to_template_order(im.virtual_scratch);
  {
    double sum = 0.0, worst = 0.0;
    for (uint32_t i : im.driving) {
      const double e = (im.rest_virtual[i] - r->neutral_mm_[i]).norm();
      sum += e * e;
      worst = std::max(worst, e);
    }
    setup.morph_rms_mm = std::sqrt(sum / double(im.driving.size()));
    setup.morph_max_mm = worst;
  }

  // Muscles follow the actor's marker mesh (same connectivity, the neutral markers).
  {
    std::vector<Eigen::Vector3f> muscle_points;
    for (const face::Muscle& m : trig.muscles())
      muscle_points.insert(muscle_points.end(), m.rest_mm.begin(), m.rest_mm.end());
    std::vector<Eigen::Vector3f> targets = r->neutral_mm_;
    for (size_t i = 0; i < n; ++i) {
      if (!in_mesh[i]) targets[i] = Eigen::Vector3f::Zero();
    }
    const Cylinder target_cylinder = Cylinder::Of(trig, targets, in_mesh);
    Bindings b = BindToMarkerMesh(muscle_points, targets, tmesh, target_cylinder, float(options.fade_mm));
    setup.muscle_vertices = muscle_points.size();
    setup.muscle_projected = b.projected;
    setup.muscle_faded = b.faded;
    im.muscle_bindings = std::move(b.points);
  }

  // Each virtual marker's skin point as a sparse row of the skin map.
  im.skin_rows.resize(n);
  for (size_t i = 0; i < n; ++i) {
    if (!im.has_virtual[i]) continue;
    std::map<uint32_t, float> row;
    const uint32_t v = im.virtual_of[i];
    for (int k = 0; k < 3; ++k) {
      for (const auto& w : trig.SkinWeightsOf(im.evaluator->corners(v)[size_t(k)])) {
        row[w.muscle_vertex] += im.evaluator->barycentric(v)[k] * w.weight;
      }
    }
    for (const auto& [index, weight] : row) {
      im.skin_rows[i].index.push_back(index);
      im.skin_rows[i].weight.push_back(weight);
    }
  }
  {
    const size_t m = im.driving.size();
    Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(long(m), long(m));
    std::vector<float> dense(trig.muscle_vertex_count(), 0.0f);
    for (size_t p = 0; p < m; ++p) {
      const SparseRow& rp = im.skin_rows[im.driving[p]];
      for (size_t k = 0; k < rp.index.size(); ++k) dense[rp.index[k]] = rp.weight[k];
      for (size_t q = 0; q < m; ++q) gram(long(p), long(q)) = im.skin_rows[im.driving[q]].Dot(dense);
      for (size_t k = 0; k < rp.index.size(); ++k) dense[rp.index[k]] = 0.0f;
    }
    const double lambda = options.skin_fit_regularization * std::max(1e-6, gram.diagonal().mean());
    gram.diagonal().array() += lambda;
    im.ridge_inverse = gram.ldlt().solve(Eigen::MatrixXd::Identity(long(m), long(m))).cast<float>();
    im.residual.resize(long(m), 3);
    im.correction.resize(long(m), 3);
  }

  // The jaw: markers whose skin point the opening carries almost rigidly.
  {
    face::RigState state;
    face::RigPose open = trig.NeutralPose();
    open.muscles[0].contraction = 1.0f;
    trig.Evaluate(open, &state);
    im.evaluator->Evaluate(state.positions_mm, im.virtual_scratch);
    const auto opened = to_template_order(im.virtual_scratch);
    const face::JawHinge& hinge = trig.definition().jaw.hinge;
    const float max_deg = trig.definition().jaw.max_opening_deg;
    const Eigen::Isometry3f jaw = face::JawTransform(hinge, max_deg);
    for (uint32_t i : im.driving) {
      const Eigen::Vector3f rigid = jaw * im.rest_virtual[i] - im.rest_virtual[i];
      const Eigen::Vector3f moved = opened[i] - im.rest_virtual[i];
      if (rigid.norm() < 4.0f) continue;
      const float along = moved.dot(rigid) / rigid.squaredNorm();
      if (along < 0.6f || (moved - along * rigid).norm() > 0.4f * moved.norm()) continue;
      im.jaw_markers.push_back(i);
      im.jaw_coupling.push_back(along);
      setup.jaw.push_back(markers[i].label);
    }
  }
  // Lids: where each lid marker's skin point goes at a full blink.
  {
    face::RigState state;
    face::RigPose blink = trig.NeutralPose();
    blink.blink_l = blink.blink_r = 1.0f;
    trig.Evaluate(blink, &state);
    im.evaluator->Evaluate(state.positions_mm, im.virtual_scratch);
    const auto blinked = to_template_order(im.virtual_scratch);
    im.lid_full_blink.assign(n, Eigen::Vector3f::Zero());
    for (uint32_t i : im.lids) im.lid_full_blink[i] = blinked[i] - im.rest_virtual[i];
  }
  im.neighbours.resize(n);
  for (const auto& tri : tmesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      const uint32_t p = tri[size_t(e)], q = tri[size_t((e + 1) % 3)];
      if (std::find(im.neighbours[p].begin(), im.neighbours[p].end(), q) == im.neighbours[p].end()) {
        im.neighbours[p].push_back(q);
        im.neighbours[q].push_back(p);
      }
    }
  }
  im.displacement.assign(n, Eigen::Vector3f::Zero());
  im.have.assign(n, 0);
  im.local_offset.assign(n, Eigen::Vector3f::Zero());
  im.displacement_before.assign(n, Eigen::Vector3f::Zero());
  im.reentry.assign(n, Eigen::Vector3f::Zero());
  im.filled.assign(n, 0);
  im.pose = trig.NeutralPose();
  return r;
}

const std::vector<Eigen::Vector3f>& Retargeter::rest_virtual_markers_mm() const {
  return impl_->rest_virtual;
}

Eigen::Vector3d Retargeter::ToCapture(const Eigen::Vector3f& model_mm,
                                      const tracking::RigidTransform& head) const {
  return head.Apply(setup_.face_to_capture.Apply(model_mm.cast<double>()));
}

tracking::RigidTransform Retargeter::ModelHead(const tracking::RigidTransform& head) const {
  // x_capture = R (s A m + c) + t, read back through the reference similarity: A^T R A m plus
  // A^T (R c + t - c) / s.
  const Similarity& a = setup_.face_to_capture;
  tracking::RigidTransform model;
  model.rotation = Eigen::Quaterniond(a.rotation.transpose() * head.rotation.toRotationMatrix() * a.rotation);
  model.rotation.normalize();
  model.translation = a.rotation.transpose() * (head.Apply(a.translation) - a.translation) / a.scale;
  return model;
}

void Retargeter::Drive(std::span<const Eigen::Vector3d> capture_mm,
                       std::span<const uint8_t> valid,
                       DrivenFrame* out) {
  Stabilize(capture_mm, valid, &impl_->stabilized);
  Drive(impl_->stabilized, out);
}

void Retargeter::Stabilize(std::span<const Eigen::Vector3d> capture_mm,
                           std::span<const uint8_t> valid,
                           StabilizedFrame* out) {
  Impl& im = *impl_;
  const auto& markers = template_.markers;
  auto usable = [&](size_t i) {
    return i < capture_mm.size() && i < valid.size() && valid[i] && capture_mm[i].allFinite();
  };

  // Head pose from the headband.
  im.head_observed.clear();
  im.head_used.clear();
  for (size_t k = 0; k < im.head.size(); ++k) {
    if (!usable(im.head[k])) continue;
    im.head_used.push_back(im.head_reference[k]);
    im.head_observed.push_back(capture_mm[im.head[k]]);
  }
  std::optional<tracking::RigidTransform> head;
  if (im.head_used.size() >= 3) head = tracking::FitRigid(im.head_used, im.head_observed);
  out->head_held = false;
  if (head && head->translation.allFinite() && head->rotation.coeffs().allFinite()) {
    im.last_head = *head;
  } else {
    out->head_held = true;
  }
  out->head = im.last_head;

  // Face markers in the model frame, as displacements from the neutral.
  const Similarity& a = setup_.face_to_capture;
  out->displacement_mm.resize(markers.size(), Eigen::Vector3f::Zero());
  out->observed.assign(markers.size(), 0);
  auto take = [&](uint32_t i) {
    if (!usable(i)) return false;
    const Eigen::Vector3d stabilized = im.last_head.ApplyInverse(capture_mm[i]);
    out->displacement_mm[i] =
        (a.rotation.transpose() * (stabilized - markers[i].position_mm) / a.scale).cast<float>();
    out->observed[i] = 1;
    return true;
  };
  out->driving_observed = 0;
  for (uint32_t i : im.driving) out->driving_observed += take(i) ? 1 : 0;
  for (uint32_t i : im.lids) take(i);
}

void Retargeter::Drive(const StabilizedFrame& frame, DrivenFrame* out) {
  Impl& im = *impl_;
  const face::FaceRig& rig = *rig_;
  out->filled_markers = 0;
  out->degenerate_triangles = 0;
  out->held = false;
  out->head_held = frame.head_held;
  out->head = frame.head;
  auto take = [&](uint32_t i) {
    im.have[i] = frame.observed[i];
    im.displacement_before[i] = im.displacement[i];
    if (im.have[i]) im.displacement[i] = frame.displacement_mm[i];
  };
  for (uint32_t i : im.driving) take(i);
  for (uint32_t i : im.lids) take(i);
  const size_t seen = frame.driving_observed;

  auto& all = out->state.all_muscle_delta_mm;
  if (double(seen) < im.options.min_marker_share * double(im.driving.size())) {
    out->held = true;
    all = im.last_deltas;
    if (all.empty()) all.assign(rig.muscle_vertex_count(), Eigen::Vector3f::Zero());
  } else {
    // A missing marker keeps its last shape relative to its neighbours along the marker mesh.
    for (uint32_t i : im.driving) {
      Eigen::Vector3f mean = Eigen::Vector3f::Zero();
      int count = 0;
      for (uint32_t q : im.neighbours[i]) {
        if (!im.have[q]) continue;
        mean += im.displacement[q];
        ++count;
      }
      if (count > 0) mean /= float(count);
      if (im.have[i]) {
        // Back after a gap: the fill's last guess eases into the measurement over a few frames.
        if (im.filled[i]) im.reentry[i] = im.displacement_before[i] - im.displacement[i];
        im.filled[i] = 0;
        im.displacement[i] += im.reentry[i];
        im.reentry[i] *= kReentryDecay;
        if (count > 0) im.local_offset[i] = im.displacement[i] - mean;
        continue;
      }
      ++out->filled_markers;
      if (count > 0) im.displacement[i] = mean + im.local_offset[i];
      im.filled[i] = 1;
    }
    for (const auto& tri : setup_.marker_mesh.triangles) {
      const Eigen::Vector3f r0 = neutral_mm_[tri[0]], r1 = neutral_mm_[tri[1]], r2 = neutral_mm_[tri[2]];
      const Eigen::Vector3f c0 = r0 + im.displacement[tri[0]];
      const Eigen::Vector3f c1 = r1 + im.displacement[tri[1]];
      const Eigen::Vector3f c2 = r2 + im.displacement[tri[2]];
      const Eigen::Vector3f rest_normal = (r1 - r0).cross(r2 - r0);
      if ((c1 - c0).cross(c2 - c0).dot(rest_normal) < 0.1f * rest_normal.squaredNorm())
        ++out->degenerate_triangles;
    }

    // The report's projection: each muscle vertex moves as its marker triangle does.
    all.resize(rig.muscle_vertex_count());
    for (size_t v = 0; v < all.size(); ++v) {
      all[v] = im.muscle_bindings[v].Displacement<Eigen::Vector3f>(im.displacement);
    }
    // The least change to the muscles that makes the skin they drive pass through the markers.
    if (im.options.fit_skin_to_markers) {
      for (size_t p = 0; p < im.driving.size(); ++p) {
        const uint32_t i = im.driving[p];
        im.residual.row(long(p)) = (im.displacement[i] - im.skin_rows[i].Dot(all)).transpose();
      }
      im.correction.noalias() = im.ridge_inverse * im.residual;
      for (size_t p = 0; p < im.driving.size(); ++p) {
        const SparseRow& row = im.skin_rows[im.driving[p]];
        const Eigen::Vector3f c = im.correction.row(long(p)).transpose();
        for (size_t k = 0; k < row.index.size(); ++k) all[row.index[k]] += row.weight[k] * c;
      }
    }

    // The jaw's opening from the markers it carries: their turn about the hinge, per the share of
    // the jaw's turn their skin takes.
    const face::JawHinge& hinge = rig.definition().jaw.hinge;
    const Eigen::Vector3f axis = hinge.axis.normalized();
    double turn = 0.0, coupling = 0.0;
    for (size_t k = 0; k < im.jaw_markers.size(); ++k) {
      const uint32_t i = im.jaw_markers[k];
      Eigen::Vector3f r = im.rest_virtual[i] - hinge.pivot_mm;
      Eigen::Vector3f q = r + im.displacement[i];
      r -= r.dot(axis) * axis;
      q -= q.dot(axis) * axis;
      const float w = r.squaredNorm();
      turn += w * std::atan2(axis.dot(r.cross(q)), r.dot(q)) * 180.0 / std::numbers::pi;
      coupling += w * im.jaw_coupling[k];
    }
    const float max_deg = rig.definition().jaw.max_opening_deg;
    if (coupling > 0.0)
      im.pose.muscles[0].contraction = std::clamp(float(turn / coupling) / max_deg, 0.0f, 1.0f);

    // Blinks: what the lid markers move beyond the skin the muscles drive, against a full blink.
    std::array<float, 2> along{0.0f, 0.0f}, full{0.0f, 0.0f};
    for (uint32_t i : im.lids) {
      if (!im.have[i]) continue;
      const int side = im.rest_virtual[i].x() >= 0.0f ? 0 : 1;
      const Eigen::Vector3f& f = im.lid_full_blink[i];
      along[size_t(side)] += (im.displacement[i] - im.skin_rows[i].Dot(all)).dot(f);
      full[size_t(side)] += f.squaredNorm();
    }
    if (full[0] > 0.0f) im.pose.blink_l = std::clamp(along[0] / full[0], 0.0f, 1.0f);
    if (full[1] > 0.0f) im.pose.blink_r = std::clamp(along[1] / full[1], 0.0f, 1.0f);
    im.last_deltas.assign(all.begin(), all.end());
  }
  rig.EvaluateFromMuscleDeltas(im.pose, &out->state);
  FinishFrame(im.pose, out);
}

void Retargeter::Pose(const face::RigPose& pose, const tracking::RigidTransform& head, DrivenFrame* out) {
  *out = DrivenFrame{};
  out->head = head;
  rig_->Evaluate(pose, &out->state);
  FinishFrame(pose, out);
}

void Retargeter::FinishFrame(const face::RigPose& pose, DrivenFrame* out) {
  Impl& im = *impl_;
  const size_t n = template_.markers.size();
  out->jaw_opening_deg = pose.muscles[0].contraction * rig_->definition().jaw.max_opening_deg;
  out->blink_l = pose.blink_l;
  out->blink_r = pose.blink_r;
  out->virtual_markers_mm.resize(n);
  out->virtual_markers_capture_mm.resize(n);
  im.evaluator->Evaluate(out->state.positions_mm, im.virtual_scratch);
  for (size_t i = 0; i < n; ++i) {
    if (!im.has_virtual[i]) {
      out->virtual_markers_mm[i] = Eigen::Vector3f::Constant(kNaN);
      out->virtual_markers_capture_mm[i] = Eigen::Vector3d::Constant(double(kNaN));
      continue;
    }
    out->virtual_markers_mm[i] = im.virtual_scratch[im.virtual_of[i]];
    out->virtual_markers_capture_mm[i] = ToCapture(out->virtual_markers_mm[i], out->head);
  }
}

}  // namespace mimic::retarget
