// Measuring a retarget: hold some markers out of driving the face and compare how their virtual
// markers on the driven skin move with how the captured markers moved.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "mimic/retarget/marker_set.h"
#include "mimic/retarget/retargeter.h"
#include "mimic/tracking/marker_template.h"

namespace mimic::retarget {

// About `fraction` of the template's face markers that have a virtual marker, spread over the face:
// farthest-point sampling from the marker nearest the face markers' centre.
std::vector<std::string> SpreadHoldout(const tracking::MarkerTemplate& marker_template,
                                       const MarkerSet& marker_set,
                                       double fraction);

struct DisplacementErrors {
  size_t samples = 0;
  double median_mm = 0.0, p95_mm = 0.0, max_mm = 0.0, mean_mm = 0.0;
  double mean_captured_mm = 0.0;  // mean |p_captured(f) - p_captured(ref)|
  double ratio = 0.0;             // mean error / mean captured displacement
};

// Per frame and marker: |(p_driven(f) - p_driven(ref)) - (p_captured(f) - p_captured(ref))|, both
// with the head's motion removed (the capture's coordinates at the reference pose). The reference
// is the neutral the retargeter was made from: the template's positions for the captured markers,
// the virtual markers on the morphed neutral face for the driven ones.
class DisplacementScorer {
 public:
  DisplacementScorer(const Retargeter& retargeter, std::vector<std::string> labels);

  // The frame's captured markers (template order, as given to Drive) and what Drive made of them.
  void Add(std::span<const Eigen::Vector3d> capture_mm,
           std::span<const uint8_t> valid,
           const DrivenFrame& driven);
  DisplacementErrors Errors() const;

 private:
  const Retargeter& retargeter_;
  std::vector<size_t> indices_;
  std::vector<Eigen::Vector3d> driven_reference_, captured_reference_;
  std::vector<float> errors_;
  double captured_sum_ = 0.0;
};

}  // namespace mimic::retarget
