// A labeled take in reference (head) coordinates, where the cleaning steps work: with the head's
// motion removed, a marker moves only as the face deforms, so gaps, swaps and smoothing are
// judged on facial motion alone.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "mimic/core/session.h"
#include "mimic/tracking/cleaner.h"
#include "mimic/tracking/marker_template.h"
#include "mimic/tracking/rigid_transform.h"

namespace mimic::tracking {

struct GapFillCounts {
  int64_t gaps = 0;
  int64_t samples = 0;
};

class StabilizedTake {
 public:
  StabilizedTake(const MarkerTemplate& marker_template, int64_t frames);

  void SetMeasured(int64_t frame,
                   size_t label,
                   const Eigen::Vector3d& reference_mm,
                   float residual_mm,
                   uint16_t camera_mask);
  const Eigen::Vector3d& Position(int64_t frame, size_t label) const {
    return positions_[Index(frame, label)];
  }
  SampleKind Kind(int64_t frame, size_t label) const { return kinds_[Index(frame, label)]; }
  const std::vector<SampleKind>& kinds() const { return kinds_; }
  int64_t CountKind(SampleKind kind) const;
  bool EverMeasured(size_t label) const;

  // Finds pairs of markers closer than `max_pair_mm` in the template (the ones a tracker with that
  // widest gate can exchange) whose identities were exchanged for a run of frames: the swapped
  // positions fit the template's local shape (each marker against its neighbours) much better, and
  // exchanging them back opens no jump where the run begins or ends. Swaps them back and returns
  // how many runs were repaired.
  int64_t RepairSwaps(double max_pair_mm);
  // Fills gaps of up to `max_gap_frames` (also at the start and end of the take): the linear
  // interpolation of the report, plus the way the marker's visible neighbours departed from their
  // own linear interpolation over the same frames. Filled samples are marked kFilled.
  GapFillCounts FillGaps(int max_gap_frames);
  // Centred average over `frames` frames of each run of samples (window shrunk symmetrically at a
  // run's ends, so the average never leans to one side); 0 or 1 does nothing.
  void Smooth(int frames);

  // The take as a labeled Session with `layout`'s rate and numbering; with `head`, in capture
  // coordinates, else in reference coordinates. Filled samples carry residual 0 and no cameras,
  // C3D's mark of a sample that was not measured.
  Session ToSession(const Session& layout, const HeadTrack* head) const;

 private:
  size_t Index(int64_t frame, size_t label) const { return size_t(frame) * labels_ + label; }
  bool Usable(int64_t frame, size_t label) const {
    return kinds_[Index(frame, label)] != SampleKind::kMissing;
  }
  // Sums over each label's usable neighbours at `frame`, for LocalShapeError.
  void SumNeighbours(int64_t frame);
  bool SwapKeepsContinuity(size_t i, size_t j, int64_t boundary) const;
  double LocalShapeError(int64_t frame, size_t label, const Eigen::Vector3d& at, size_t excluded) const;

  const MarkerTemplate& marker_template_;
  size_t labels_;
  int64_t frames_;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<SampleKind> kinds_;
  std::vector<float> residuals_;
  std::vector<uint16_t> camera_masks_;
  std::vector<std::vector<size_t>> neighbours_;  // nearest template markers of the same role
  struct NeighbourSum {
    Eigen::Vector3d now = Eigen::Vector3d::Zero(), rest = Eigen::Vector3d::Zero();
    int count = 0;
  };
  std::vector<NeighbourSum> neighbour_sums_;
};

}  // namespace mimic::tracking
