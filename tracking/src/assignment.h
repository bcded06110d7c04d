// Optimal one-to-one matching of labels to points within gates (the Hungarian method, run on each
// connected group of competing labels and points separately, so a frame costs about as much as
// its conflicts).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace mimic::tracking {

struct AssignmentCandidate {
  uint32_t label;
  uint32_t point;
  double cost;  // below the label's cost of staying unassigned
};

class GatedAssignment {
 public:
  // Minimizes the sum of matched costs plus unassigned_cost[l] for every label left without a
  // point. label_to_point receives a point index or -1 per label.
  void Solve(size_t label_count,
             size_t point_count,
             std::span<const AssignmentCandidate> candidates,
             std::span<const double> unassigned_cost,
             std::span<int32_t> label_to_point);

 private:
  uint32_t Find(uint32_t x);
  void SolveDense(std::span<const uint32_t> labels,
                  std::span<const uint32_t> points,
                  std::span<const double> unassigned_cost,
                  std::span<int32_t> label_to_point);

  std::vector<uint32_t> parent_;
  std::vector<uint32_t> component_of_;
  std::vector<uint32_t> order_;
  std::vector<uint32_t> group_labels_, group_points_;
  std::vector<int32_t> local_index_;
  std::vector<AssignmentCandidate> group_candidates_;
  std::vector<double> matrix_, u_, v_, min_to_;
  std::vector<int32_t> match_, way_;
  std::vector<bool> used_;
  std::vector<uint32_t> component_start_;
  std::vector<AssignmentCandidate> sorted_;
};

}  // namespace mimic::tracking
