// Making a marker set for any marker layout from the actor's neutral markers: align them to the
// face model by a similarity (landmark hints optional), refine it by iterative closest points to
// the skin, then put each virtual marker on the skin under its marker.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/face_mesh.h"
#include "mimic/retarget/marker_set.h"
#include "mimic/retarget/similarity.h"
#include "mimic/tracking/marker_template.h"

namespace mimic::retarget {

// A marker whose place on the model is known: `hints.csv` rows `label,x,y,z` (model frame, mm)
// or `label,vertex` (a vertex of the mesh), after the header `label,x,y,z` or `label,vertex`.
struct LandmarkHint {
  std::string label;
  Eigen::Vector3d model_mm = Eigen::Vector3d::Zero();
};

Result<std::vector<LandmarkHint>> ParseHintsCsv(std::string_view text,
                                                std::string_view source,
                                                const face::FaceMesh& mesh);
Result<std::vector<LandmarkHint>> ReadHintsCsv(const std::filesystem::path& path, const face::FaceMesh& mesh);

struct MarkerSetFitOptions {
  std::string mesh_name;                                     // recorded in the set
  std::vector<std::string> skin_parts{"face", "head_neck"};  // where markers may sit
  float marker_offset_mm = 1.5f;  // marker centre over the skin (a 3 mm hemisphere)
  int iterations = 40;            // of the closest-point refinement
  // Markers further from the skin than this many times the median (and 2 mm) are left out of
  // each refinement step.
  double outlier_factor = 3.0;
  double min_scale = 0.7, max_scale = 1.4;  // the actor's head against the model's

  Status Validate() const;
};

struct MarkerSetFit {
  MarkerSet marker_set;
  Similarity capture_to_model;
  double rms_mm = 0.0;               // marker centres to the offset skin, after the alignment
  std::vector<double> distance_mm;   // per marker in the set
  std::vector<std::string> far_off;  // markers more than 8 mm from the skin: check their placement
  int candidates_tried = 0;
};

// Fits the template's face markers (role face or unknown; head markers are left out). With at
// least three hints the alignment starts from them; without, from every quarter turn of the
// markers' principal axes onto the model's, keeping the best.
Result<MarkerSetFit> FitMarkerSet(const face::FaceMesh& mesh,
                                  const tracking::MarkerTemplate& marker_template,
                                  std::span<const LandmarkHint> hints,
                                  const MarkerSetFitOptions& options);

}  // namespace mimic::retarget
