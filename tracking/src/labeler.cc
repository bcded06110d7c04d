#include "mimic/tracking/labeler.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include "assignment.h"
#include "mimic/tracking/rigid_fit.h"
#include "point_grid.h"
#include "registration.h"

namespace mimic::tracking {
namespace {

constexpr int kNeighbours = 4;
// Frames of rigid-looking motion before a marker without a role counts as headband.
constexpr int64_t kRigidEvidenceFrames = 60;
// Residual scale of the robust fit over skin markers (mm): deformation beyond it counts little.
constexpr double kSkinFitScaleMm = 1.5;

// Running mean and spread of a marker's position in head coordinates (Welford).
struct MotionStats {
  int64_t count = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double m2 = 0.0;

  void Add(const Eigen::Vector3d& x) {
    ++count;
    const Eigen::Vector3d delta = x - mean;
    mean += delta / double(count);
    m2 += delta.dot(x - mean);
  }
  double Sigma() const {
    return count > 1 ? std::sqrt(m2 / double(count - 1)) : std::numeric_limits<double>::infinity();
  }
};

}  // namespace

struct FrameLabeler::State {
  std::vector<Eigen::Vector3d> reference;  // last position in head coordinates, seen or predicted
  std::vector<Eigen::Vector3d> velocity;   // per frame, in head coordinates
  std::vector<Eigen::Vector3d> at_loss;    // reference position when last seen
  std::vector<std::array<Eigen::Vector3d, kNeighbours>> neighbours_at_loss;
  std::vector<int32_t> lost;  // frames since last seen
  std::vector<MotionStats> motion;
  RigidTransform head, previous_head;
  bool have_previous_head = false;
};

struct FrameLabeler::Impl {
  MarkerTemplate marker_template;
  LabelerOptions options;
  std::vector<size_t> head_roles;
  std::vector<std::array<int32_t, kNeighbours>> neighbours;  // nearest template markers
  std::array<size_t, 3> triangle{};                          // for HeadMethod::kTriangle

  State state;
  LabelerStats stats;
  HeadSource head_source = HeadSource::kPredicted;
  int head_markers_used = 0;

  // Scratch reused every frame.
  PointGrid grid;
  GatedAssignment assignment;
  std::vector<AssignmentCandidate> candidates;
  std::vector<double> unassigned_cost;
  std::vector<int32_t> point_of_label, first_pass;
  std::vector<Eigen::Vector3d> predicted_reference, predicted_world;
  std::vector<Eigen::Vector3d> fit_reference, fit_observed;
  std::vector<double> fit_weights, skin_weights;
  std::vector<size_t> rigid_markers;
  std::vector<size_t> fit_labels;

  Impl(MarkerTemplate t, LabelerOptions o) : marker_template(std::move(t)), options(o) {
    const size_t n = marker_template.size();
    head_roles = marker_template.IndicesWithRole(MarkerRole::kHead);
    neighbours.resize(n);
    std::vector<std::pair<double, int32_t>> by_distance;
    for (size_t i = 0; i < n; ++i) {
      by_distance.clear();
      for (size_t j = 0; j < n; ++j) {
        if (j == i || marker_template.markers[j].role == MarkerRole::kHead) continue;
        by_distance.push_back(
            {(marker_template.markers[j].position_mm - marker_template.markers[i].position_mm).squaredNorm(),
             int32_t(j)});
      }
      const size_t k = std::min<size_t>(kNeighbours, by_distance.size());
      std::partial_sort(by_distance.begin(), by_distance.begin() + long(k), by_distance.end());
      neighbours[i].fill(-1);
      for (size_t j = 0; j < k; ++j) neighbours[i][j] = by_distance[j].second;
    }
    ChooseTriangle();
    ResetState();
  }

  // The report's extreme front, left and right headband markers: generalized as the head-marker
  // triangle of largest area.
  void ChooseTriangle() {
    double best = -1.0;
    for (size_t a = 0; a < head_roles.size(); ++a) {
      for (size_t b = a + 1; b < head_roles.size(); ++b) {
        for (size_t c = b + 1; c < head_roles.size(); ++c) {
          const Eigen::Vector3d& pa = marker_template.markers[head_roles[a]].position_mm;
          const double area = (marker_template.markers[head_roles[b]].position_mm - pa)
                                  .cross(marker_template.markers[head_roles[c]].position_mm - pa)
                                  .norm();
          if (area > best) {
            best = area;
            triangle = {head_roles[a], head_roles[b], head_roles[c]};
          }
        }
      }
    }
  }

  void ResetState() {
    const size_t n = marker_template.size();
    state = State{};
    state.reference.resize(n);
    for (size_t i = 0; i < n; ++i) state.reference[i] = marker_template.markers[i].position_mm;
    state.velocity.assign(n, Eigen::Vector3d::Zero());
    state.at_loss = state.reference;
    state.neighbours_at_loss.resize(n);
    state.lost.assign(n, 1);
    state.motion.assign(n, MotionStats{});
    point_of_label.assign(n, -1);
    predicted_reference.resize(n);
    predicted_world.resize(n);
    unassigned_cost.resize(n);
  }

  double Gate(size_t label) const {
    return std::min(options.max_gate_mm,
                    options.gate_mm + options.lost_gate_growth_mm * double(state.lost[label]));
  }

  // Into `rigid_markers` without allocating once warm: this runs every frame.
  const std::vector<size_t>& HeadMarkers() {
    if (!head_roles.empty()) return head_roles;
    rigid_markers.clear();
    for (size_t i = 0; i < marker_template.size(); ++i) {
      const MotionStats& m = state.motion[i];
      if (m.count >= kRigidEvidenceFrames && m.Sigma() <= options.rigid_motion_mm) rigid_markers.push_back(i);
    }
    if (rigid_markers.size() < 3) rigid_markers.clear();
    return rigid_markers;
  }

  // Where a head marker sits in head coordinates: its template position when it has the head role
  // (the band is rigid), else the mean of where it has been seen.
  Eigen::Vector3d HeadReference(size_t label) const {
    if (!head_roles.empty() || state.motion[label].count == 0)
      return marker_template.markers[label].position_mm;
    return state.motion[label].mean;
  }

  void Predict(const RigidTransform& head) {
    const size_t n = marker_template.size();
    for (size_t i = 0; i < n; ++i) {
      Eigen::Vector3d p;
      if (state.lost[i] == 0) {
        p = state.reference[i] + state.velocity[i];
      } else {
        // A lost marker moves as its visible neighbours have moved since it was last seen.
        p = state.at_loss[i];
        Eigen::Vector3d shift = Eigen::Vector3d::Zero();
        int used = 0;
        for (int k = 0; k < kNeighbours; ++k) {
          const int32_t j = neighbours[i][size_t(k)];
          if (j < 0 || state.lost[size_t(j)] != 0 ||
              !std::isfinite(state.neighbours_at_loss[i][size_t(k)].x()))
            continue;
          shift += state.reference[size_t(j)] - state.neighbours_at_loss[i][size_t(k)];
          ++used;
        }
        if (used > 0) p += shift / double(used);
      }
      predicted_reference[i] = p;
      predicted_world[i] = head.Apply(p);
    }
  }

  // Matches and returns the assignment's total cost.
  double Match(std::span<const Eigen::Vector3d> points) {
    candidates.clear();
    const size_t n = marker_template.size();
    // Costs are negative log-likelihoods under each label's Gaussian prediction (the gate is three
    // standard deviations), so a lost marker, whose prediction is vaguer, pays for its wider
    // gate: it may pick up a point far from its prediction but not outbid a tracked marker for the
    // point at that marker's prediction. Leaving a label out costs what a point at 3 sigma does.
    const double base_sigma = options.gate_mm / 3.0;
    for (size_t i = 0; i < n; ++i) {
      const double gate = Gate(i);
      const double sigma = gate / 3.0;
      const double inverse_variance = 1.0 / (sigma * sigma);
      const double spread_cost = state.lost[i] == 0 ? 0.0 : 3.0 * std::log(sigma / base_sigma);
      unassigned_cost[i] = 4.5;
      grid.ForEachWithin(predicted_world[i], gate, [&](uint32_t point, double d2) {
        candidates.push_back({uint32_t(i), point, 0.5 * d2 * inverse_variance + spread_cost});
      });
    }
    assignment.Solve(n, points.size(), candidates, unassigned_cost, point_of_label);
    double total = 0.0;
    for (size_t i = 0; i < n; ++i) {
      if (point_of_label[i] < 0) total += unassigned_cost[i];
    }
    for (const AssignmentCandidate& c : candidates) {
      if (point_of_label[c.label] == int32_t(c.point)) total += c.cost;
    }
    return total;
  }

  // Fits the head to the matched points; false when nothing could be fitted.
  bool FitHead(std::span<const Eigen::Vector3d> points, RigidTransform* head) {
    const std::vector<size_t>& head_markers = HeadMarkers();
    fit_reference.clear();
    fit_observed.clear();
    fit_labels.clear();
    for (size_t label : head_markers) {
      if (point_of_label[label] < 0) continue;
      fit_reference.push_back(HeadReference(label));
      fit_observed.push_back(points[size_t(point_of_label[label])]);
      fit_labels.push_back(label);
    }
    if (fit_labels.size() >= 3) {
      std::optional<RigidTransform> pose =
          options.head_method == HeadMethod::kTriangle ? FitTriangle(points) : FitHeadMarkers();
      if (pose) {
        *head = *pose;
        head_source = HeadSource::kHeadMarkers;
        return true;
      }
    }
    return FitSkin(points, head);
  }

  std::optional<RigidTransform> FitTriangle(std::span<const Eigen::Vector3d> points) {
    // The chosen triangle when all three are seen, else the largest visible one.
    std::array<size_t, 3> use = triangle;
    if (std::any_of(use.begin(), use.end(), [&](size_t l) { return point_of_label[l] < 0; })) {
      double best = -1.0;
      for (size_t a = 0; a < fit_labels.size(); ++a)
        for (size_t b = a + 1; b < fit_labels.size(); ++b)
          for (size_t c = b + 1; c < fit_labels.size(); ++c) {
            const double area =
                (fit_reference[b] - fit_reference[a]).cross(fit_reference[c] - fit_reference[a]).norm();
            if (area > best) {
              best = area;
              use = {fit_labels[a], fit_labels[b], fit_labels[c]};
            }
          }
    }
    std::array<Eigen::Vector3d, 3> reference, observed;
    for (int k = 0; k < 3; ++k) {
      reference[size_t(k)] = HeadReference(use[size_t(k)]);
      observed[size_t(k)] = points[size_t(point_of_label[use[size_t(k)]])];
    }
    head_markers_used = 3;
    return FitRigidTriangle(reference, observed);
  }

  // Least squares over the visible head markers, dropping the worst one while it is an outlier
  // and four or more remain.
  std::optional<RigidTransform> FitHeadMarkers() {
    fit_weights.assign(fit_labels.size(), 1.0);
    int remaining = int(fit_labels.size());
    std::optional<RigidTransform> pose;
    while (true) {
      pose = FitRigid(fit_reference, fit_observed, fit_weights);
      if (!pose) return std::nullopt;
      if (remaining <= 3) break;
      size_t worst = 0;
      double worst_error = -1.0;
      for (size_t k = 0; k < fit_labels.size(); ++k) {
        if (fit_weights[k] == 0.0) continue;
        const double e = (pose->Apply(fit_reference[k]) - fit_observed[k]).norm();
        if (e > worst_error) {
          worst_error = e;
          worst = k;
        }
      }
      if (worst_error <= options.head_outlier_mm) break;
      fit_weights[worst] = 0.0;
      --remaining;
    }
    head_markers_used = remaining;
    return pose;
  }

  // Without the headband: every matched marker, weighted by how little it has moved in head
  // coordinates so far (forehead, nose bridge, ears first), with robust reweighting against the
  // ones that deform now.
  bool FitSkin(std::span<const Eigen::Vector3d> points, RigidTransform* head) {
    fit_reference.clear();
    fit_observed.clear();
    fit_labels.clear();
    std::vector<double>& prior = fit_weights;
    prior.clear();
    for (size_t i = 0; i < marker_template.size(); ++i) {
      if (point_of_label[i] < 0) continue;
      const MotionStats& m = state.motion[i];
      const double sigma = m.count >= 10 ? m.Sigma() : 3.0;
      fit_reference.push_back(m.count >= 10 ? m.mean : state.reference[i]);
      fit_observed.push_back(points[size_t(point_of_label[i])]);
      fit_labels.push_back(i);
      prior.push_back(1.0 / (sigma * sigma + 0.1));
    }
    if (fit_labels.size() < 3) return false;
    std::vector<double>& weights = skin_weights;
    weights = prior;
    std::optional<RigidTransform> pose;
    for (int iteration = 0; iteration < 4; ++iteration) {
      pose = FitRigid(fit_reference, fit_observed, weights);
      if (!pose) return false;
      for (size_t k = 0; k < fit_labels.size(); ++k) {
        const double r = (pose->Apply(fit_reference[k]) - fit_observed[k]).norm() / kSkinFitScaleMm;
        weights[k] = prior[k] / (1.0 + r * r);  // Cauchy
      }
    }
    *head = *pose;
    head_source = HeadSource::kSkinFallback;
    head_markers_used = int(fit_labels.size());
    return true;
  }

  // Largest difference between two head poses over the template's extent (mm).
  double PoseDifferenceMm(const RigidTransform& a, const RigidTransform& b) const {
    double worst = 0.0;
    for (size_t i = 0; i < marker_template.size(); i += std::max<size_t>(1, marker_template.size() / 16)) {
      worst = std::max(worst, (a.Apply(predicted_reference[i]) - b.Apply(predicted_reference[i])).norm());
    }
    return worst;
  }

  void Update(std::span<const Eigen::Vector3d> points, const RigidTransform& head, bool learn) {
    const size_t n = marker_template.size();
    for (size_t i = 0; i < n; ++i) {
      if (point_of_label[i] >= 0) {
        const Eigen::Vector3d s = head.ApplyInverse(points[size_t(point_of_label[i])]);
        if (state.lost[i] == 0) {
          // Damped, bounded velocity: a jitter spike or a noisy head pose must not throw the next
          // prediction far.
          Eigen::Vector3d v = 0.5 * (s - state.reference[i]);
          const double speed = v.norm();
          if (speed > 4.0) v *= 4.0 / speed;
          state.velocity[i] = v;
        } else {
          state.velocity[i].setZero();
        }
        state.reference[i] = s;
        state.lost[i] = 0;
        if (learn) state.motion[i].Add(s);
      }
    }
    for (size_t i = 0; i < n; ++i) {
      if (point_of_label[i] >= 0) continue;
      if (state.lost[i] == 0) {
        state.at_loss[i] = state.reference[i];
        for (int k = 0; k < kNeighbours; ++k) {
          const int32_t j = neighbours[i][size_t(k)];
          state.neighbours_at_loss[i][size_t(k)] =
              j >= 0 && point_of_label[size_t(j)] >= 0
                  ? state.reference[size_t(j)]
                  : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
        }
      }
      state.reference[i] = predicted_reference[i];
      state.velocity[i] *= 0.5;
      ++state.lost[i];
    }
    // A neighbour that was lost when this marker was lost is picked up as a reference later.
    for (size_t i = 0; i < n; ++i) {
      if (state.lost[i] == 0) continue;
      for (int k = 0; k < kNeighbours; ++k) {
        const int32_t j = neighbours[i][size_t(k)];
        if (j >= 0 && state.lost[size_t(j)] == 0 &&
            !std::isfinite(state.neighbours_at_loss[i][size_t(k)].x())) {
          state.neighbours_at_loss[i][size_t(k)] = state.reference[size_t(j)];
        }
      }
    }
  }
};

Status LabelerOptions::Validate() const {
  if (!(gate_mm > 0.0) || !(max_gate_mm >= gate_mm))
    return InvalidArgument("the gate must be positive and at most the maximum gate");
  if (!(lost_gate_growth_mm >= 0.0))
    return InvalidArgument("the lost-marker gate growth must not be negative");
  if (!(head_outlier_mm > 0.0)) return InvalidArgument("the head outlier distance must be positive");
  return Status::Ok();
}

FrameLabeler::FrameLabeler(MarkerTemplate marker_template, LabelerOptions options)
    : impl_(std::make_unique<Impl>(std::move(marker_template), options)) {}
FrameLabeler::~FrameLabeler() = default;
FrameLabeler::FrameLabeler(FrameLabeler&&) noexcept = default;
FrameLabeler& FrameLabeler::operator=(FrameLabeler&&) noexcept = default;

std::span<const int32_t> FrameLabeler::point_of_label() const { return impl_->point_of_label; }
const RigidTransform& FrameLabeler::head() const { return impl_->state.head; }
HeadSource FrameLabeler::head_source() const { return impl_->head_source; }
int FrameLabeler::head_markers_used() const { return impl_->head_markers_used; }
Eigen::Vector3d FrameLabeler::PredictedPosition(size_t label) const {
  return impl_->state.head.Apply(impl_->state.reference[label]);
}
Eigen::Vector3d FrameLabeler::ReferencePosition(size_t label) const { return impl_->state.reference[label]; }
int FrameLabeler::frames_lost(size_t label) const { return impl_->state.lost[label]; }
std::vector<size_t> FrameLabeler::HeadMarkers() const { return impl_->HeadMarkers(); }
const LabelerStats& FrameLabeler::stats() const { return impl_->stats; }
const MarkerTemplate& FrameLabeler::marker_template() const { return impl_->marker_template; }

std::shared_ptr<const FrameLabeler::State> FrameLabeler::SaveState() const {
  return std::make_shared<const State>(impl_->state);
}
void FrameLabeler::RestoreState(const State& state) { impl_->state = state; }

Status FrameLabeler::Acquire(std::span<const Eigen::Vector3d> points) {
  Impl& m = *impl_;
  m.ResetState();
  const size_t n = m.marker_template.size();
  std::vector<Eigen::Vector3d> template_points(n);
  for (size_t i = 0; i < n; ++i) template_points[i] = m.marker_template.markers[i].position_mm;
  const std::optional<Registration> registration =
      RegisterTemplate(template_points, m.head_roles, points, m.options.gate_mm);
  if (!registration) {
    return FailedPrecondition("the template's " + std::to_string(n) +
                              " markers were not found among the frame's " + std::to_string(points.size()) +
                              " points");
  }
  m.grid.Build(points, 2.0 * m.options.gate_mm);
  RigidTransform head = registration->pose;
  std::fill(m.state.lost.begin(), m.state.lost.end(), 0);
  // Alternate matching and fitting: the face may wear another expression than the template.
  for (int iteration = 0; iteration < 3; ++iteration) {
    m.Predict(head);
    m.Match(points);
    if (!m.FitHead(points, &head)) break;
  }
  m.Predict(head);
  m.Match(points);
  const size_t matched = size_t(
      std::count_if(m.point_of_label.begin(), m.point_of_label.end(), [](int32_t p) { return p >= 0; }));
  if (matched < 3 || 2 * matched < n) {
    return FailedPrecondition("only " + std::to_string(matched) + " of the template's " + std::to_string(n) +
                              " markers were found in the frame");
  }
  m.Update(points, head, /*learn=*/false);
  std::fill(m.state.velocity.begin(), m.state.velocity.end(), Eigen::Vector3d::Zero());
  m.state.head = head;
  m.state.have_previous_head = false;
  if (m.head_source == HeadSource::kPredicted) m.head_source = HeadSource::kSkinFallback;
  return Status::Ok();
}

void FrameLabeler::Step(std::span<const Eigen::Vector3d> points) {
  Impl& m = *impl_;
  State& s = m.state;
  ++m.stats.frames;
  m.grid.Build(points, 2.0 * m.options.gate_mm);
  // Constant-velocity prediction of the head from its last two poses.
  RigidTransform predicted = s.head;
  if (s.have_previous_head) predicted = (s.head * s.previous_head.Inverse()) * s.head;
  m.Predict(predicted);
  const double predicted_cost = m.Match(points);
  RigidTransform head;
  bool fitted = m.FitHead(points, &head);
  if (fitted && m.PoseDifferenceMm(head, predicted) > 0.5) {
    // The head moved unlike its prediction: match again from the fitted pose, and keep whichever
    // matching explains the frame better (a fit thrown by a bad point must not relabel the face).
    ++m.stats.second_passes;
    m.first_pass = m.point_of_label;
    m.Predict(head);
    if (m.Match(points) <= predicted_cost) {
      fitted = m.FitHead(points, &head);
    } else {
      m.point_of_label = m.first_pass;
      m.Predict(predicted);
      fitted = m.FitHead(points, &head);
    }
  }
  if (!fitted) {
    head = predicted;
    m.head_source = HeadSource::kPredicted;
    m.head_markers_used = 0;
  }
  switch (m.head_source) {
    case HeadSource::kHeadMarkers: ++m.stats.head_from_markers; break;
    case HeadSource::kSkinFallback: ++m.stats.head_from_skin; break;
    case HeadSource::kPredicted: ++m.stats.head_predicted; break;
  }
  // Rigidity is learned only from poses the headband gave, or from every pose when there is no
  // headband role to trust.
  const bool learn = m.head_source == HeadSource::kHeadMarkers || m.head_roles.empty();
  m.Update(points, head, learn && fitted);
  s.previous_head = s.head;
  s.have_previous_head = fitted;
  s.head = head;
}

}  // namespace mimic::tracking
