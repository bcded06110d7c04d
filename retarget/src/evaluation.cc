#include "mimic/retarget/evaluation.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mimic::retarget {

std::vector<std::string> SpreadHoldout(const tracking::MarkerTemplate& marker_template,
                                       const MarkerSet& marker_set,
                                       double fraction) {
  std::vector<const tracking::TemplateMarker*> face;
  for (const auto& m : marker_template.markers) {
    if (m.role != tracking::MarkerRole::kHead && marker_set.Find(m.label) != nullptr) face.push_back(&m);
  }
  const size_t wanted = std::min(face.size(), size_t(std::llround(fraction * double(face.size()))));
  std::vector<std::string> chosen;
  if (wanted == 0) return chosen;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto* m : face) centre += m->position_mm;
  centre /= double(face.size());
  std::vector<double> distance(face.size(), std::numeric_limits<double>::infinity());
  size_t next = 0;
  for (size_t k = 1; k < face.size(); ++k) {
    if ((face[k]->position_mm - centre).norm() < (face[next]->position_mm - centre).norm()) next = k;
  }
  while (chosen.size() < wanted) {
    chosen.push_back(face[next]->label);
    for (size_t k = 0; k < face.size(); ++k) {
      distance[k] = std::min(distance[k], (face[k]->position_mm - face[next]->position_mm).norm());
    }
    next = size_t(std::max_element(distance.begin(), distance.end()) - distance.begin());
  }
  return chosen;
}

DisplacementScorer::DisplacementScorer(const Retargeter& retargeter, std::vector<std::string> labels)
    : retargeter_(retargeter) {
  const auto& markers = retargeter.marker_template().markers;
  const Similarity& a = retargeter.setup().face_to_capture;
  for (const std::string& label : labels) {
    for (size_t i = 0; i < markers.size(); ++i) {
      if (markers[i].label != label || !retargeter.rest_virtual_markers_mm()[i].allFinite()) continue;
      indices_.push_back(i);
      captured_reference_.push_back(markers[i].position_mm);
      driven_reference_.push_back(a.Apply(retargeter.rest_virtual_markers_mm()[i].cast<double>()));
    }
  }
}

void DisplacementScorer::Add(std::span<const Eigen::Vector3d> capture_mm,
                             std::span<const uint8_t> valid,
                             const DrivenFrame& driven) {
  const Similarity& a = retargeter_.setup().face_to_capture;
  for (size_t k = 0; k < indices_.size(); ++k) {
    const size_t i = indices_[k];
    if (i >= valid.size() || !valid[i] || !capture_mm[i].allFinite() ||
        !driven.virtual_markers_mm[i].allFinite()) {
      continue;
    }
    const Eigen::Vector3d captured = driven.head.ApplyInverse(capture_mm[i]) - captured_reference_[k];
    const Eigen::Vector3d moved = a.Apply(driven.virtual_markers_mm[i].cast<double>()) - driven_reference_[k];
    errors_.push_back(float((moved - captured).norm()));
    captured_sum_ += captured.norm();
  }
}

DisplacementErrors DisplacementScorer::Errors() const {
  DisplacementErrors e;
  e.samples = errors_.size();
  if (errors_.empty()) return e;
  std::vector<float> sorted = errors_;
  std::sort(sorted.begin(), sorted.end());
  auto quantile = [&](double q) {
    return double(sorted[size_t(std::min<double>(double(sorted.size() - 1), q * double(sorted.size())))]);
  };
  e.median_mm = quantile(0.5);
  e.p95_mm = quantile(0.95);
  e.max_mm = sorted.back();
  double sum = 0.0;
  for (float x : sorted) sum += x;
  e.mean_mm = sum / double(sorted.size());
  e.mean_captured_mm = captured_sum_ / double(sorted.size());
  e.ratio = e.mean_captured_mm > 0.0 ? e.mean_mm / e.mean_captured_mm : 0.0;
  return e;
}

}  // namespace mimic::retarget
