#include "assignment.h"

#include <algorithm>
#include <limits>
#include <numeric>

namespace mimic::tracking {

uint32_t GatedAssignment::Find(uint32_t x) {
  while (parent_[x] != x) {
    parent_[x] = parent_[parent_[x]];
    x = parent_[x];
  }
  return x;
}

void GatedAssignment::Solve(size_t label_count,
                            size_t point_count,
                            std::span<const AssignmentCandidate> candidates,
                            std::span<const double> unassigned_cost,
                            std::span<int32_t> label_to_point) {
  std::fill(label_to_point.begin(), label_to_point.end(), -1);
  if (candidates.empty()) return;
  parent_.resize(label_count + point_count);
  std::iota(parent_.begin(), parent_.end(), 0u);
  for (const AssignmentCandidate& c : candidates) {
    const uint32_t a = Find(c.label), b = Find(uint32_t(label_count) + c.point);
    if (a != b) parent_[a] = b;
  }
  // Group the candidates by component, then solve each group on its own.
  sorted_.assign(candidates.begin(), candidates.end());
  component_of_.resize(sorted_.size());
  for (size_t i = 0; i < sorted_.size(); ++i) component_of_[i] = Find(sorted_[i].label);
  order_.resize(sorted_.size());
  std::iota(order_.begin(), order_.end(), 0u);
  std::sort(order_.begin(), order_.end(), [&](uint32_t a, uint32_t b) {
    return component_of_[a] < component_of_[b];
  });
  local_index_.assign(label_count + point_count, -1);

  for (size_t begin = 0; begin < order_.size();) {
    size_t end = begin + 1;
    while (end < order_.size() && component_of_[order_[end]] == component_of_[order_[begin]]) ++end;
    group_labels_.clear();
    group_points_.clear();
    group_candidates_.clear();
    for (size_t k = begin; k < end; ++k) {
      const AssignmentCandidate& c = sorted_[order_[k]];
      group_candidates_.push_back(c);
      if (local_index_[c.label] < 0) {
        local_index_[c.label] = int32_t(group_labels_.size());
        group_labels_.push_back(c.label);
      }
      const size_t point_node = label_count + c.point;
      if (local_index_[point_node] < 0) {
        local_index_[point_node] = int32_t(group_points_.size());
        group_points_.push_back(c.point);
      }
    }
    if (group_labels_.size() == 1 || group_points_.size() == 1) {
      // One label takes its cheapest point; one point goes to the label that gains most from it.
      const AssignmentCandidate* best = nullptr;
      double best_gain = -std::numeric_limits<double>::infinity();
      for (const AssignmentCandidate& c : group_candidates_) {
        const double gain = unassigned_cost[c.label] - c.cost;
        if (gain > best_gain) {
          best_gain = gain;
          best = &c;
        }
      }
      if (best_gain > 0.0) label_to_point[best->label] = int32_t(best->point);
    } else {
      SolveDense(group_labels_, group_points_, unassigned_cost, label_to_point);
    }
    for (uint32_t l : group_labels_) local_index_[l] = -1;
    for (uint32_t p : group_points_) local_index_[label_count + p] = -1;
    begin = end;
  }
}

void GatedAssignment::SolveDense(std::span<const uint32_t> labels,
                                 std::span<const uint32_t> points,
                                 std::span<const double> unassigned_cost,
                                 std::span<int32_t> label_to_point) {
  // Rows are labels; columns are the points, then one "unassigned" column per label, so every row
  // can always be matched. Pairs outside the gates cost more than any real solution.
  const size_t n = labels.size(), m = points.size() + labels.size();
  const size_t label_count = label_to_point.size();
  double max_cost = 0.0;
  for (uint32_t l : labels) max_cost = std::max(max_cost, unassigned_cost[l]);
  const double forbidden = 1.0 + 2.0 * double(n) * max_cost;
  matrix_.assign((n + 1) * (m + 1), forbidden);
  auto cost = [&](size_t row, size_t col) -> double& { return matrix_[row * (m + 1) + col]; };
  for (size_t r = 0; r < n; ++r) {
    for (size_t c = points.size(); c < m; ++c) cost(r + 1, c + 1) = unassigned_cost[labels[r]];
  }
  for (const AssignmentCandidate& c : group_candidates_) {
    const size_t r = size_t(local_index_[c.label]), col = size_t(local_index_[label_count + c.point]);
    cost(r + 1, col + 1) = c.cost;
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  u_.assign(n + 1, 0.0);
  v_.assign(m + 1, 0.0);
  match_.assign(m + 1, 0);
  way_.assign(m + 1, 0);
  for (size_t row = 1; row <= n; ++row) {
    match_[0] = int32_t(row);
    size_t col0 = 0;
    min_to_.assign(m + 1, kInf);
    used_.assign(m + 1, false);
    do {
      used_[col0] = true;
      const size_t row0 = size_t(match_[col0]);
      double delta = kInf;
      size_t col1 = 0;
      for (size_t col = 1; col <= m; ++col) {
        if (used_[col]) continue;
        const double reduced = cost(row0, col) - u_[row0] - v_[col];
        if (reduced < min_to_[col]) {
          min_to_[col] = reduced;
          way_[col] = int32_t(col0);
        }
        if (min_to_[col] < delta) {
          delta = min_to_[col];
          col1 = col;
        }
      }
      for (size_t col = 0; col <= m; ++col) {
        if (used_[col]) {
          u_[size_t(match_[col])] += delta;
          v_[col] -= delta;
        } else {
          min_to_[col] -= delta;
        }
      }
      col0 = col1;
    } while (match_[col0] != 0);
    do {
      const size_t col1 = size_t(way_[col0]);
      match_[col0] = match_[col1];
      col0 = col1;
    } while (col0 != 0);
  }
  for (size_t col = 1; col <= points.size(); ++col) {
    if (match_[col] == 0) continue;
    const size_t r = size_t(match_[col]) - 1;
    if (cost(r + 1, col) < forbidden) label_to_point[labels[r]] = int32_t(points[col - 1]);
  }
}

}  // namespace mimic::tracking
